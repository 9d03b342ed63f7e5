# Test scenario "forest" (paper Sec. IV-C, unseen): 20 m through a deciduous forest whose looks
# and ground the training forest does not have -- wet leaf litter (slippery: friction 0.22,
# 0.35 with the tyres; soft), a wood-chip trail, birch trunks, mossy logs, fallen branches (soft:
# a wheel presses them flat; `free: true` makes them pushable bodies, at a high cost in speed)
# and rocks in the litter. Seeded: bumps, the trail's place and wobble, every tree, log, branch
# and rock.
# nauts-drake simulate diagrams/forest.yaml
scenario:
  terrain: !PatchworkTerrain
    size_x: 30.0
    size_y: 20.0
    center: [10.0, 0.0]
    resolution: 0.2
    base: leaf_litter
    relief: 0.12
    relief_wavelength: 12.0
    keep_clear: 1.5
    patches:
      - type: wood_chips
        center: [10.0, 2.5]
        size: [26.0, 1.6]
        center_jitter: [0.0, 1.5]
        yaw_jitter: 0.12
        edge_noise: 0.5
      - type: forest
        shape: ellipse
        center: [10.0, -4.0]
        size: [4.0, 3.0]
        center_jitter: [8.0, 3.0]
        edge_noise: 0.5
        count: 2
    trees:
      - ground: leaf_litter
        density: 0.045
        trunk_radius: [0.10, 0.22]
        min_spacing: 2.4
        look: bark_birch
    logs:
      - ground: leaf_litter
        density: 0.006
        length: [1.5, 3.0]
        radius: [0.08, 0.14]
        look: log_mossy
    rocks:
      - ground: leaf_litter
        density: 0.03
        diameter: [0.15, 0.30]
        buried: 0.4
        min_spacing: 1.0
    branches:
      - ground: leaf_litter
        density: 0.02
        length: [0.6, 1.4]
        thickness: [0.025, 0.05]
        free: false
  start: [0.0, 0.0, 0.0]
  goal: [20.0, 0.0]
  goal_radius: 1.0
  time_limit: 90.0
  seed: 8
controller: !GoToGoal
  cruise_speed: 0.6
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
