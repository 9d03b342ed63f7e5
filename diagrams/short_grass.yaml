# Training scenario "short grass": a mown field with gentle bumps (3 cm) and a slow 8 cm swell,
# crossed by a concrete path. Goal 18 m ahead. Seeded: bumps, swell, the path's place and angle.
# nauts-drake simulate diagrams/short_grass.yaml
scenario:
  terrain: !PatchworkTerrain
    size_x: 30.0
    size_y: 20.0
    center: [9.0, 0.0]
    resolution: 0.2
    base: short_grass
    relief: 0.08
    relief_wavelength: 12.0
    patches:
      - type: concrete
        center: [10.0, 0.0]
        size: [1.5, 24.0]
        center_jitter: [4.0, 0.0]
        yaw_jitter: 0.5
  start: [0.0, 0.0, 0.0]
  goal: [18.0, 0.0]
  goal_radius: 1.0
  time_limit: 60.0
  seed: 2
controller: !GoToGoal
  cruise_speed: 0.8
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
