# Training scenario "gravel": a gravel yard -- short, high-frequency bumps (2.5 cm, 0.3-0.9 m
# waves, on a 0.1 m grid) and lower friction (0.5; 0.62 with the tyres) -- with a concrete apron
# at the start. Goal 18 m ahead. Seeded: bumps, relief, the apron's border.
# nauts-drake simulate diagrams/gravel.yaml
scenario:
  terrain: !PatchworkTerrain
    size_x: 26.0
    size_y: 14.0
    center: [9.0, 0.0]
    resolution: 0.1
    base: gravel
    relief: 0.05
    relief_wavelength: 10.0
    patches:
      - type: concrete
        center: [-2.5, 0.0]
        size: [4.0, 14.0]
        edge_noise: 0.3
  start: [0.0, 0.0, 0.0]
  goal: [18.0, 0.0]
  goal_radius: 1.0
  time_limit: 60.0
  seed: 3
controller: !GoToGoal
  cruise_speed: 0.8
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
