"""The robot's sensors: IMU, GPS, wheel odometry and the RGB-D camera with its observation
encoder (see docs/estimation.md). `suite.AddSensors` adds them all to a diagram."""
