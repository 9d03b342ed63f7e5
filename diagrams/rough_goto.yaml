# Rough ground (bumps up to 12 cm, wavelengths 1.5-6 m), goal 15 m away; GoToGoal pursuit.
# Swap the controller block by changing one line, e.g. `controller: !ScriptedTwist {}`.
# nauts-drake simulate diagrams/rough_goto.yaml --record out/rough_goto.html \
#     --logs out/rough_goto.npz --graph out/rough_goto.dot
scenario:
  terrain: !RoughTerrain
    size_x: 30.0
    size_y: 24.0
    center: [6.0, 3.0]
    resolution: 0.2
    bump_amplitude: 0.12
    wavelengths: [1.5, 3.0, 6.0]
    flat_radius: 1.0
  start: [0.0, 0.0, 0.0]
  goal: [13.5, 6.5]          # 14.98 m from the start
  goal_radius: 0.5
  time_limit: 60.0
  seed: 7
controller: !GoToGoal
  cruise_speed: 0.8
# The EKF over IMU, wheel odometry and GPS gives `estimated_state` (`!GroundTruthState {}`
# reads the plant: a debugging option only). The camera feeds `observation`; GoToGoal ignores it.
estimator: !Ekf {}
sensors:
  camera: {enabled: true, period: 0.2}
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
recording:
  publish_rate: 20.0
