"""GoToGoal: heading-proportional pursuit of the goal (a simple, terrain-blind controller block).

omega = heading_gain * e (clipped), e = heading error to the goal; v = cruise_speed * cos(e)
(zero when |e| exceeds `turn_in_place_angle`), ramped down inside `slow_radius`, zero inside
`stop_radius`. Reads only `estimated_state` and `goal`; `observation` is accepted and unused.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder

from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.signals import WrapAngle
from nauts_drake.spec.controllers import GoToGoal


class GoToGoalController(ControllerBlock):
    def __init__(self, config: GoToGoal, observation_size: int):
        super().__init__(config.period, observation_size)
        self._config = config

    def ComputeTwist(self, context: Context, estimated_state: np.ndarray,
                     observation: np.ndarray | None, goal: np.ndarray) -> np.ndarray:
        return GoToGoalTwist(self._config, estimated_state, goal)


def GoToGoalTwist(config: GoToGoal, estimated_state: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The pursuit law as a pure function of [x, y, yaw, v, omega] and [x_goal, y_goal]."""
    x, y, yaw = estimated_state[:3]
    dx, dy = goal[0] - x, goal[1] - y
    distance = float(np.hypot(dx, dy))
    if distance <= config.stop_radius:
        return np.zeros(2)
    error = WrapAngle(np.arctan2(dy, dx) - yaw)
    omega = float(np.clip(config.heading_gain * error, -config.max_yaw_rate, config.max_yaw_rate))
    if abs(error) > config.turn_in_place_angle:
        return np.array([0.0, omega])
    ramp = min(1.0, distance / config.slow_radius) if config.slow_radius > 0 else 1.0
    speed = max(config.cruise_speed * ramp, min(config.min_speed, config.cruise_speed))
    return np.array([speed * max(0.0, np.cos(error)), omega])


def AddGoToGoalController(builder: DiagramBuilder, config: GoToGoal,
                          setup: ControllerSetup) -> GoToGoalController:
    return builder.AddNamedSystem("controller",
                                  GoToGoalController(config, setup.observation_size))
