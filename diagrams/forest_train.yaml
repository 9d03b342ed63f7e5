# Training scenario "forest" (obstacle avoidance): a pine forest floor (dark soil and needles)
# with brown-barked trees at least 2.5 m apart and a few fallen logs, around a grassy clearing.
# Goal 18 m ahead. Seeded: bumps, the clearing, every tree and log.
# nauts-drake simulate diagrams/forest_train.yaml
scenario:
  terrain: !PatchworkTerrain
    size_x: 30.0
    size_y: 20.0
    center: [9.0, 0.0]
    resolution: 0.2
    base: forest
    relief: 0.1
    relief_wavelength: 12.0
    keep_clear: 1.5
    patches:
      - type: short_grass
        shape: ellipse
        center: [9.0, 0.0]
        size: [5.0, 4.0]
        center_jitter: [4.0, 5.0]
        edge_noise: 0.6
    trees:
      - ground: forest
        density: 0.04
        trunk_radius: [0.12, 0.25]
        min_spacing: 2.5
        look: bark_brown
    logs:
      - ground: forest
        density: 0.006
        length: [1.5, 3.0]
        radius: [0.08, 0.14]
        look: log_brown
  start: [0.0, 0.0, 0.0]
  goal: [18.0, 0.0]
  goal_radius: 1.0
  time_limit: 90.0
  seed: 6
controller: !GoToGoal
  cruise_speed: 0.6
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
