# Training scenario "concrete": a level slab yard (a few millimetres of relief, slab joints in the
# texture) with strips of short grass along its sides. Goal 18 m ahead. Seeded: bumps, the grass
# strips' places and borders.
# nauts-drake simulate diagrams/concrete.yaml
scenario:
  terrain: !PatchworkTerrain
    size_x: 30.0
    size_y: 20.0
    center: [9.0, 0.0]
    resolution: 0.25
    base: concrete
    patches:
      - type: short_grass
        center: [9.0, 8.5]
        size: [30.0, 3.0]
        center_jitter: [0.0, 1.0]
        edge_noise: 0.4
      - type: short_grass
        center: [9.0, -8.5]
        size: [30.0, 3.0]
        center_jitter: [0.0, 1.0]
        edge_noise: 0.4
  start: [0.0, 0.0, 0.0]
  goal: [18.0, 0.0]
  goal_radius: 1.0
  time_limit: 60.0
  seed: 1
controller: !GoToGoal
  cruise_speed: 0.8
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
