"""Privileged ground truth read off the plant: for logging, metrics and debugging only.

`GroundTruthState` publishes the Husky's *true* planar state under the contract's
`estimated_state` name. It exists as an explicitly named debugging estimator (the diagram's
`estimator: !GroundTruthState {}`); controllers never read the plant any other way.
`TruePose` gives the full pose for the logs and the failure metrics.

Input of both: `husky_state`, the Husky model instance's state [q (11), v (10)] from the plant:
q = [qw, qx, qy, qz, x, y, z, 4 wheel angles], v = [w_WB (3), v_WB (3), 4 wheel rates], world
frame.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from nauts_drake.signals import (
    ESTIMATED_STATE,
    ESTIMATED_STATE_SIZE,
    HUSKY_STATE,
    HUSKY_STATE_SIZE,
    TRUE_POSE,
    TRUE_POSE_SIZE,
)


class GroundTruthState(LeafSystem):
    """Output `estimated_state`: true [x, y, yaw, v_forward, omega_z] (m, m, rad, m/s, rad/s)."""

    def __init__(self):
        super().__init__()
        state = self.DeclareVectorInputPort(HUSKY_STATE, HUSKY_STATE_SIZE)
        self.DeclareVectorOutputPort(ESTIMATED_STATE, ESTIMATED_STATE_SIZE, self._Calc,
                                     prerequisites_of_calc={state.ticket()})

    def _Calc(self, context: Context, output: BasicVector) -> None:
        output.set_value(PlanarState(self.get_input_port(0).Eval(context)))


class TruePose(LeafSystem):
    """Output `true_pose`: [x, y, z, roll, pitch, yaw] of base_link in the world (m, rad)."""

    def __init__(self):
        super().__init__()
        state = self.DeclareVectorInputPort(HUSKY_STATE, HUSKY_STATE_SIZE)
        self.DeclareVectorOutputPort(TRUE_POSE, TRUE_POSE_SIZE, self._Calc,
                                     prerequisites_of_calc={state.ticket()})

    def _Calc(self, context: Context, output: BasicVector) -> None:
        x = self.get_input_port(0).Eval(context)
        rpy = RollPitchYaw(Quaternion(x[:4] / np.linalg.norm(x[:4]))).vector()
        output.set_value(np.concatenate([x[4:7], rpy]))


def PlanarState(husky_state: np.ndarray) -> np.ndarray:
    """[x, y, yaw, forward speed, yaw rate] from the Husky instance's state vector."""
    q = husky_state[:4] / np.linalg.norm(husky_state[:4])
    R = Quaternion(q).rotation()
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    w_W, v_W = husky_state[11:14], husky_state[14:17]
    return np.array([husky_state[4], husky_state[5], yaw, float(R[:, 0] @ v_W), float(w_W[2])])
