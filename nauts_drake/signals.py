"""Names and sizes of the signals that cross floors, defined once.

The estimator publishes `estimated_state`, the camera encoder `observation`, the goal source
`goal`; controller blocks read them and publish `twist_command` (see
`nauts_drake.control.contract` for the contract built on these). Units and frames:

- `estimated_state` (5): [x, y, yaw, v, omega] -- planar pose in the world frame (m, m, rad),
  forward speed along the body x axis (m/s), yaw rate about world z (rad/s).
- `observation` (C*H*W): the flattened camera tensor (`nauts_drake.spec.sensors.ObservationConfig`).
- `goal` (2): [x_goal, y_goal] in the world frame, metres.
- `twist_command` (2): [v, omega] (m/s, rad/s).
"""

from __future__ import annotations

import math

ESTIMATED_STATE = "estimated_state"
OBSERVATION = "observation"
GOAL = "goal"
TWIST_COMMAND = "twist_command"

ESTIMATED_STATE_SIZE = 5
GOAL_SIZE = 2
TWIST_SIZE = 2


def WrapAngle(angle: float) -> float:
    """angle wrapped to [-pi, pi), radians."""
    return (angle + math.pi) % (2 * math.pi) - math.pi
