# Training scenario "large rocks": stony ground with 20-35 cm rocks (0.12 per square metre, 40%
# buried: tops 8-20 cm above the ground), to be crossed slowly or around. Goal 18 m ahead.
# Seeded: bumps, every rock.
# nauts-drake simulate diagrams/large_rocks.yaml
scenario:
  terrain: !PatchworkTerrain
    size_x: 30.0
    size_y: 20.0
    center: [9.0, 0.0]
    resolution: 0.2
    base: large_rocks
    relief: 0.1
    relief_wavelength: 12.0
    keep_clear: 1.5
    rocks:
      - ground: large_rocks
        density: 0.12
        diameter: [0.20, 0.35]
        buried: 0.4
        min_spacing: 1.0
  start: [0.0, 0.0, 0.0]
  goal: [18.0, 0.0]
  goal_radius: 1.0
  time_limit: 90.0
  seed: 5
controller: !GoToGoal
  cruise_speed: 0.4
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
