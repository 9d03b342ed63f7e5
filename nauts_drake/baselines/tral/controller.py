"""TRAL (Siva et al., RSS 2019: terrain representation and apprenticeship learning), simplified,
as a controller block.

TRAL learns from demonstrations how a robot's behaviour should follow the terrain it sees. The
terrain features and the behaviour they map to (a forward speed and a steering gain of the
heading law omega = k * heading error) are in `nauts_drake.baselines.tral.model`; the
apprenticeship (a group-lasso fit to the demonstrators' commands) in `...tral.training`.

Simplified from the paper: no learned multi-modal representation (hand-made colour, depth and
texture statistics instead of the paper's learned features), no online representation update,
and the behaviour space is two controls (speed and steering gain) rather than the paper's set.

The block (`TralController`, `!Tral`) reads its model file (`ReadTralModel`, versioned .npz, no
pickle), computes the features of each observation and drives toward the goal with the learned
speed (clipped to [min_speed, max_speed]) and gain.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder

from nauts_drake.baselines.tral.model import FEATURES_PER_CHANNEL, PredictBehaviour, ReadTralModel
from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.io import UserInputError
from nauts_drake.shipped import ResolveModelPath
from nauts_drake.signals import WrapAngle
from nauts_drake.spec.baselines import Tral


class TralController(ControllerBlock):
    """Goal-directed heading with the learned terrain-dependent speed and steering gain."""

    def __init__(self, config: Tral, setup: ControllerSetup, arrays: dict[str, np.ndarray]):
        super().__init__(config.period, setup.observation_size)
        self._config, self._arrays = config, arrays
        layout = setup.observation
        self._shape = (layout.channels, layout.height, layout.width) if layout else None

    def Behaviour(self, observation: np.ndarray) -> tuple[float, float]:
        """(speed, gain) from one observation (the prior means when it is blank or NaN)."""
        c = self._config
        if observation is None or not np.all(np.isfinite(observation)) or not np.any(
                observation):
            speed, gain = float(self._arrays["b_speed"]), float(self._arrays["b_gain"])
        else:
            s, g = PredictBehaviour(self._arrays, np.asarray(observation).reshape(
                (1,) + self._shape))
            speed, gain = float(s[0]), float(g[0])
        return (float(np.clip(speed, c.min_speed, c.max_speed)),
                float(np.clip(gain, c.min_gain, c.max_gain)))

    def ComputeTwist(self, context: Context, estimated_state: np.ndarray,
                     observation: np.ndarray | None, goal: np.ndarray) -> np.ndarray:
        c = self._config
        x, y, yaw = estimated_state[:3]
        distance = math.hypot(goal[0] - x, goal[1] - y)
        if distance < c.stop_radius:
            return np.zeros(2)
        error = WrapAngle(math.atan2(goal[1] - y, goal[0] - x) - yaw)
        speed, gain = self.Behaviour(observation)
        if abs(error) > c.turn_in_place_angle:
            speed = 0.0
        return np.array([speed, gain * error])

def AddTralController(builder: DiagramBuilder, config: Tral, setup: ControllerSetup
                      ) -> TralController:
    path = ResolveModelPath(config.model)
    _, arrays = ReadTralModel(path)
    channels = setup.observation.channels if setup.observation is not None else None
    features = FEATURES_PER_CHANNEL * channels if channels else None
    if features is not None and arrays["w_speed"].shape != (features,):
        raise UserInputError(f"{path}: a TRAL model of {arrays['w_speed'].shape[0]} terrain "
                             f"features; this diagram's {channels}-channel observation gives "
                             f"{features} (train one on data of this observation)")
    return builder.AddNamedSystem("tral", TralController(config, setup, arrays))
