# Test scenario "tall grass" (paper Sec. IV-B): start and goal 40 m apart on short grass, with a
# band of deformable tall grass (0.6-1.2 m) across the straight line between them. Rocks hide in
# the grass (at least 2 m inside its edge, invisible to the camera); the band leaves an open
# strip on the +y side: the way around is about 49 m. Seeded: band position, size, angle and
# border, tufts and rocks.
# nauts-drake simulate diagrams/tall_grass.yaml --record out/tall_grass.html
scenario:
  terrain: !PatchworkTerrain
    size_x: 52.0
    size_y: 34.0
    center: [20.0, 2.0]
    resolution: 0.2
    base: short_grass
    relief: 0.08
    relief_wavelength: 15.0
    flat_center: [0.0, 0.0]
    flat_radius: 1.0
    keep_clear: 1.5
    patches:
      - type: tall_grass
        center: [20.0, -2.5]
        size: [10.0, 24.0]
        center_jitter: [2.0, 1.0]
        size_jitter: [2.0, 1.5]
        yaw_jitter: 0.15
        edge_noise: 0.6
    rocks:
      - ground: tall_grass
        density: 0.03
        diameter: [0.28, 0.40]
        buried: 0.3
        inset: 2.0
        min_spacing: 2.0
    grass:
      - ground: tall_grass
        density: 2.5
        height: [0.6, 1.2]
  start: [0.0, 0.0, 0.0]
  goal: [40.0, 0.0]
  goal_radius: 1.0
  time_limit: 150.0
  seed: 11
controller: !GoToGoal
  cruise_speed: 0.8
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
recording:
  publish_rate: 10.0
