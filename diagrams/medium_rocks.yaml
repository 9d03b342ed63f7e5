# Training scenario "medium rocks": dirt strewn with 10-20 cm rocks (0.5 per square metre, a
# third buried), which the wheels climb. Goal 18 m ahead. Seeded: bumps, every rock.
# nauts-drake simulate diagrams/medium_rocks.yaml
scenario:
  terrain: !PatchworkTerrain
    size_x: 30.0
    size_y: 20.0
    center: [9.0, 0.0]
    resolution: 0.2
    base: medium_rocks
    relief: 0.06
    relief_wavelength: 12.0
    keep_clear: 1.0
    rocks:
      - ground: medium_rocks
        density: 0.5
        diameter: [0.10, 0.20]
        buried: 0.35
        min_spacing: 0.5
  start: [0.0, 0.0, 0.0]
  goal: [18.0, 0.0]
  goal_radius: 1.0
  time_limit: 60.0
  seed: 4
controller: !GoToGoal
  cruise_speed: 0.6
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
