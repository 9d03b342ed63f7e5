"""Soft ground as rolling resistance: a force opposing the robot's motion, by terrain type.

The ground mesh is rigid (see `nauts_drake.world.terrain_types` for why), so what makes leaf
litter or tall grass "soft" for the robot is this force: at each wheel's foot, the type's
`rolling_resistance` coefficient times a quarter of the robot's weight, against the planar
velocity of the base (smoothed to zero below `SMOOTHING_SPEED`). It is held between updates
(every `period`), computed from the true state -- it is the world, not a controller.

Frames: world W; base_link B. Units SI.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from nauts_drake.signals import HUSKY_STATE, HUSKY_STATE_SIZE
from nauts_drake.world.ground_truth import PlanarState
from nauts_drake.world.husky import HUSKY
from nauts_drake.world.patchwork import TerrainMap
from nauts_drake.world.terrain_types import GetTerrainType

GRAVITY = 9.81
SMOOTHING_SPEED = 0.1
"""Below this speed (m/s) the force scales down linearly to zero."""
WHEEL_FEET = np.array([[sx * HUSKY.wheelbase / 2, sy * HUSKY.track / 2] for sx in (1, -1)
                       for sy in (1, -1)])
"""The four wheels' ground points in base_link (x, y), metres."""


class RollingResistance(LeafSystem):
    """Input `husky_state` (21); output `spatial_forces`: one force on base_link, applied at
    the ground below its origin, world frame, held between updates."""

    def __init__(self, terrain_map: TerrainMap, robot_mass: float, body_index: BodyIndex,
                 period: float = 0.02):
        super().__init__()
        self._map = terrain_map
        self._weight = robot_mass * GRAVITY
        self._body = body_index
        self._coefficient = np.array([GetTerrainType(name).rolling_resistance
                                      for name in terrain_map.type_names])
        self._force = self.DeclareDiscreteState(3)
        self._husky = self.DeclareVectorInputPort(HUSKY_STATE, HUSKY_STATE_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Update)
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._CalcForces, prerequisites_of_calc={self.xd_ticket()})

    def Coefficient(self, x: float, y: float, yaw: float) -> float:
        """Mean rolling-resistance coefficient under the four wheels of a robot at (x, y, yaw)."""
        c, s = np.cos(yaw), np.sin(yaw)
        px = x + c * WHEEL_FEET[:, 0] - s * WHEEL_FEET[:, 1]
        py = y + s * WHEEL_FEET[:, 0] + c * WHEEL_FEET[:, 1]
        return float(np.mean(self._coefficient[self._map.type_index_at(px, py)]))

    def _Update(self, context: Context, discrete_state: DiscreteValues) -> None:
        q = self._husky.Eval(context)
        x, y, yaw = PlanarState(q)[:3]
        v = np.array([q[14], q[15], 0.0])
        speed = np.linalg.norm(v[:2])
        scale = 1.0 / max(speed, SMOOTHING_SPEED)
        force = -self.Coefficient(x, y, yaw) * self._weight * v * scale
        discrete_state.set_value(self._force, force)

    def _CalcForces(self, context: Context, output: AbstractValue) -> None:
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._body
        force.p_BoBq_B = np.array([0.0, 0.0, -HUSKY.axle_height])
        force.F_Bq_W = SpatialForce(np.zeros(3), context.get_discrete_state(
            self._force).get_value())
        output.set_value([force])
