# Flat ground, goal 10 m ahead and 3 m to the left; GoToGoal pursuit.
# nauts-drake simulate diagrams/flat_goto.yaml --record out/flat_goto.html
scenario:
  terrain: !FlatTerrain
    size_x: 30.0
    size_y: 20.0
    center: [5.0, 0.0]
  start: [0.0, 0.0, 0.0]
  goal: [10.0, 3.0]
  goal_radius: 0.5
  time_limit: 40.0
  seed: 0
controller: !GoToGoal
  cruise_speed: 0.8
# The EKF over IMU, wheel odometry and GPS gives `estimated_state` (`!GroundTruthState {}`
# reads the plant: a debugging option only). GoToGoal does not read the camera observation, so
# the camera is off here: the run is faster and `observation` is zeros.
estimator: !Ekf {}
sensors:
  camera: {enabled: false}
plant:
  time_step: 0.005
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
recording:
  publish_rate: 20.0
