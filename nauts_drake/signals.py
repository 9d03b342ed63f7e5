"""Every port name and size that crosses a block's boundary, defined once.

Data flows plant -> sensors -> EKF -> controller -> skid-steer driver -> plant. Units and frames:

**The controller contract** (`nauts_drake.control.contract` builds on these)
- `estimated_state` (5): [x, y, yaw, v, omega] -- planar pose in the world frame (m, m, rad),
  forward speed along the body x axis (m/s), yaw rate about world z (rad/s).
- `observation` (C*H*W): the flattened camera tensor (`nauts_drake.spec.sensors.ObservationConfig`).
- `goal` (2): [x_goal, y_goal] in the world frame, metres.
- `twist_command` (2): [v, omega] (m/s, rad/s).
- optional `local_plan` (2 T): the planned commands [v, omega] for steps 1..T, row-major;
  optional `policy_weights` (N): NAUTS's negotiated weights.

**NAUTS inside** (`nauts_drake.control.nauts`: predictors -> negotiator -> plan follower)
- `relative_goal` (2): the goal in the robot frame (x forward, y left), metres.
- per policy, `<policy>.predicted_actions` (2 T: [v, omega] per step),
  `<policy>.predicted_states` (3 T: [dx, dy, dyaw] from now, robot frame, m and rad),
  `<policy>.predicted_variance` (3 T: their predictive variances), `<policy>.prediction_time`
  (1: when the forecast was made, s).
- `regrets` (N T, row-major), `plan_time` (1: when the blended plan's forecasts were made, s).

**Sensors and estimation** (sample time stamps in seconds of simulation time)
- `imu` (7): gyro [x, y, z] rad/s, specific force [x, y, z] m/s^2 (sensor frame), stamp.
- `gps` (4): [x, y] (world, m), valid (1 or 0), stamp; `gps_valid` (1).
- `wheel_odometry` (3): forward speed m/s, yaw rate rad/s, stamp.
- the EKF's `covariance` (36, row-major), `covariance_diagonal` (6), `diagnostics`
  (`nauts_drake.estimation.ekf.DIAGNOSTIC_NAMES`).

**Ground truth** (privileged: logs, judges and demonstrators only)
- `husky_state` (21): the plant's state of the Husky (q 11, v 10: a floating base and four wheels).
- `true_pose` (6): [x, y, z, roll, pitch, yaw] of base_link in the world (m, rad).

Ports private to one block and its own `AddXxx` (a camera encoder's image inputs, a sensor's
inputs from the plant) are named where they are declared.
"""

from __future__ import annotations

import math

# --- The controller contract ------------------------------------------------------------------
ESTIMATED_STATE = "estimated_state"
OBSERVATION = "observation"
GOAL = "goal"
TWIST_COMMAND = "twist_command"
LOCAL_PLAN = "local_plan"
POLICY_WEIGHTS = "policy_weights"

ESTIMATED_STATE_SIZE = 5
GOAL_SIZE = 2
TWIST_SIZE = 2

# --- NAUTS inside -----------------------------------------------------------------------------
RELATIVE_GOAL = "relative_goal"
PREDICTED_ACTIONS = "predicted_actions"
PREDICTED_STATES = "predicted_states"
PREDICTED_VARIANCE = "predicted_variance"
PREDICTION_TIME = "prediction_time"
FORECAST_PORTS = (PREDICTED_ACTIONS, PREDICTED_STATES, PREDICTED_VARIANCE, PREDICTION_TIME)
"""A policy predictor's outputs, in the order the negotiator reads them."""
REGRETS = "regrets"
PLAN_TIME = "plan_time"

RELATIVE_GOAL_SIZE = 2
ACTION_SIZE = 2
"""[v, omega] per forecast step."""
DISPLACEMENT_SIZE = 3
"""[dx, dy, dyaw] per forecast step."""

# --- Sensors and estimation -------------------------------------------------------------------
IMU = "imu"
IMU_SIZE = 7
IMU_GYRO = slice(0, 3)
IMU_GYRO_Z = 2
IMU_ACCEL = slice(3, 6)
IMU_STAMP = 6

GPS = "gps"
GPS_VALID = "gps_valid"
GPS_SIZE = 4
GPS_POSITION = slice(0, 2)
GPS_VALID_INDEX = 2
GPS_STAMP = 3

WHEEL_ODOMETRY = "wheel_odometry"
ODOMETRY_SIZE = 3
ODOMETRY_SPEED = 0
ODOMETRY_YAW_RATE = 1
ODOMETRY_STAMP = 2

COVARIANCE = "covariance"
COVARIANCE_DIAGONAL = "covariance_diagonal"
DIAGNOSTICS = "diagnostics"

# --- Ground truth -----------------------------------------------------------------------------
HUSKY_STATE = "husky_state"
HUSKY_STATE_SIZE = 21
TRUE_POSE = "true_pose"
TRUE_POSE_SIZE = 6


def WrapAngle(angle: float) -> float:
    """angle wrapped to [-pi, pi), radians."""
    return (angle + math.pi) % (2 * math.pi) - math.pi
