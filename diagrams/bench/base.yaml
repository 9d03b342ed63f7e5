# The benchmark's base diagram: everything but the scenario, which each course replaces
# (nauts_drake.jobs.bench.WriteCourseDiagram; the courses: nauts_drake.world.courses). The
# controller is swapped in per method (nauts_drake.jobs.bench.METHODS).
controller: !GoToGoal
  cruise_speed: 0.8
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
recording:
  publish_rate: 10.0
