# Exploration scenario "trunks" (BADGR's and LaND's data, not a comparison world): short grass
# scattered with patches of forest floor, and brown-barked trunks standing close (1.4 m apart
# at least) on both grounds, so that random driving meets a trunk every few seconds. The
# forest_train world has one trunk per 25 m²: its 0.5 h of exploration met 30 trunks head-on.
# Goal 16 m ahead. Seeded: the patches, every trunk.
# nauts-drake simulate diagrams/trunks_train.yaml
scenario:
  terrain: !PatchworkTerrain
    size_x: 26.0
    size_y: 18.0
    center: [8.0, 0.0]
    resolution: 0.25
    base: short_grass
    relief: 0.05
    relief_wavelength: 10.0
    keep_clear: 1.2
    patches:
      - type: forest
        shape: ellipse
        count: 12
        center: [8.0, 0.0]
        size: [5.0, 4.0]
        center_jitter: [11.0, 7.0]
        edge_noise: 0.5
    trees:
      - ground: forest
        density: 0.25
        trunk_radius: [0.12, 0.3]
        min_spacing: 1.4
        look: bark_brown
      - ground: short_grass
        density: 0.08
        trunk_radius: [0.12, 0.3]
        min_spacing: 1.4
        look: bark_brown
  start: [0.0, 0.0, 0.0]
  goal: [16.0, 0.0]
  goal_radius: 1.0
  time_limit: 90.0
  seed: 3
controller: !GoToGoal
  cruise_speed: 0.6
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
