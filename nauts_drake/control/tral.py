"""TRAL (Siva et al., RSS 2019: terrain representation and apprenticeship learning), simplified.

TRAL learns from demonstrations how a robot's behaviour should follow the terrain it sees: a
terrain representation from the robot's sensors, then a structured-sparse linear map from the
representation to behaviour controls, learned by apprenticeship. Here:

- **Terrain features** (`TerrainFeatures`, 60 per observation): for each of the observation's
  four channels (R, G, B, depth) the mean and standard deviation over the whole image and over
  each of four horizontal bands (top to bottom: far to near ground), and the texture: the mean
  absolute horizontal and vertical differences of neighbouring cells, over the whole image and
  over the near half. Groups: one per channel (15 features each), the structure of the sparsity.
- **Behaviour**: the forward speed v and the steering gain k of the heading law
  omega = k * heading error (the error toward the goal). Each is w . phi(o) + b on the
  standardized features.
- **Apprenticeship** (`FitTral`): least squares to the demonstrators' commands with a group-lasso
  penalty, lambda sum_g |w_g|_2 over the channel groups (structured sparsity: a channel that
  does not explain the behaviour drops out as a whole), by proximal gradient (ISTA) with the
  step from the largest eigenvalue. The speed is fit to the command's v; the gain through
  omega ~ (w . phi + b) * heading error, where the heading error is the hindsight goal's
  bearing (the demonstrator's actual heading change over the horizon).

Simplified from the paper: no learned multi-modal representation (hand-made colour, depth and
texture statistics instead of the paper's learned features), no online representation update,
and the behaviour space is two controls (speed and steering gain) rather than the paper's set.

The block (`TralController`, `!Tral`) reads its model file (`WriteTralModel` / `ReadTralModel`,
versioned .npz, no pickle), computes the features of each observation and drives toward the goal
with the learned speed (clipped to [min_speed, max_speed]) and gain.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder

from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.io import (
    NpzBytes,
    ReadModelNpz,
    ResolveModelPath,
    UserInputError,
    atomic_write_bytes,
)
from nauts_drake.signals import WrapAngle
from nauts_drake.spec.baselines import Tral

FORMAT, VERSION = "nauts-drake-tral-model", 1
BANDS = 4
FEATURES_PER_CHANNEL = 2 + 2 * BANDS + 4 + 1  # whole mean/std, band means/stds, texture, count
GROUP_NAMES = ("red", "green", "blue", "depth")


def TerrainFeatures(observations: np.ndarray) -> np.ndarray:
    """(N, C, H, W) observations in [0, 1] -> (N, 15 C) features, grouped by channel."""
    x = np.asarray(observations, np.float64)
    n, c, h, _ = x.shape
    features = []
    for ch in range(c):
        image = x[:, ch]
        columns = [image.mean(axis=(1, 2)), image.std(axis=(1, 2))]
        for band in np.array_split(np.arange(h), BANDS):
            columns += [image[:, band].mean(axis=(1, 2)), image[:, band].std(axis=(1, 2))]
        dx = np.abs(np.diff(image, axis=2))
        dy = np.abs(np.diff(image, axis=1))
        columns += [dx.mean(axis=(1, 2)), dy.mean(axis=(1, 2)),
                    dx[:, h // 2:].mean(axis=(1, 2)), dy[:, h // 2:].mean(axis=(1, 2))]
        columns.append((image > 0.98).mean(axis=(1, 2)))  # share at the far limit / saturated
        features.append(np.stack(columns, axis=1))
    return np.concatenate(features, axis=1)


def FitGroupLasso(x: np.ndarray, y: np.ndarray, groups: np.ndarray, penalty: float,
                  iterations: int = 2000) -> tuple[np.ndarray, float]:
    """argmin_w,b (1/2n)|y - X w - b|^2 + penalty sum_g |w_g|_2 by ISTA; (w, b)."""
    n = len(y)
    mean_x, mean_y = x.mean(axis=0), y.mean()
    xc, yc = x - mean_x, y - mean_y
    step = 1.0 / max(np.linalg.eigvalsh(xc.T @ xc / n).max(), 1e-12)
    w = np.zeros(x.shape[1])
    for _ in range(iterations):
        w = w - step * (xc.T @ (xc @ w - yc) / n)
        for g in np.unique(groups):
            members = groups == g
            norm = np.linalg.norm(w[members])
            w[members] *= max(0.0, 1.0 - step * penalty * math.sqrt(members.sum()) / max(
                norm, 1e-300))
    return w, float(mean_y - mean_x @ w)


def FitTral(observations: np.ndarray, commands: np.ndarray, goals: np.ndarray,
            penalty: float = 0.01) -> dict[str, np.ndarray]:
    """The model's arrays from demonstrations: observations (N, C, H, W) uint8, the commands
    [v, omega] (N, 2) and the hindsight goals (N, 2, robot frame)."""
    phi = TerrainFeatures(observations / 255.0)
    mean, std = phi.mean(axis=0), np.maximum(phi.std(axis=0), 1e-6)
    z = (phi - mean) / std
    groups = np.repeat(np.arange(observations.shape[1]), FEATURES_PER_CHANNEL)
    w_v, b_v = FitGroupLasso(z, commands[:, 0].astype(np.float64), groups, penalty)
    bearing = np.arctan2(goals[:, 1], goals[:, 0]).astype(np.float64)
    # omega = (w . z + b) * bearing: regress omega on [z * bearing, bearing].
    turning = np.abs(bearing) > 0.05
    zb = z[turning] * bearing[turning, None]
    design = np.concatenate([zb, bearing[turning, None]], axis=1)
    w_all, _ = FitGroupLasso(design, commands[turning, 1].astype(np.float64),
                             np.append(groups, -1), penalty)
    return {"feature_mean": mean, "feature_std": std, "groups": groups, "w_speed": w_v,
            "b_speed": np.array(b_v), "w_gain": w_all[:-1], "b_gain": np.array(w_all[-1])}


def PredictBehaviour(arrays: dict[str, np.ndarray], observations: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(speed (N,), steering gain (N,)) for observations (N, C, H, W) in [0, 1]."""
    z = (TerrainFeatures(observations) - arrays["feature_mean"]) / arrays["feature_std"]
    return (z @ arrays["w_speed"] + float(arrays["b_speed"]),
            z @ arrays["w_gain"] + float(arrays["b_gain"]))


ARRAYS = ("feature_mean", "feature_std", "groups", "w_speed", "b_speed", "w_gain", "b_gain")


def WriteTralModel(path: str | Path, arrays: dict[str, np.ndarray], header: dict) -> int:
    data = NpzBytes({"header": np.array(json.dumps({**header, "format": FORMAT,
                                                    "version": VERSION})),
                     **{k: np.asarray(arrays[k]) for k in ARRAYS}})
    atomic_write_bytes(path, data)
    return len(data)


def ReadTralModel(path: str | Path) -> tuple[dict, dict[str, np.ndarray]]:
    name = str(path)
    header, stored = ReadModelNpz(path, FORMAT, VERSION, ARRAYS)
    arrays = {k: stored[k] for k in ARRAYS}
    if not all(np.all(np.isfinite(a)) for a in arrays.values()):
        raise UserInputError(f"{name}: model file holds non-finite values")
    return header, arrays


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
    _, arrays = ReadTralModel(ResolveModelPath(config.model))
    return builder.AddNamedSystem("tral", TralController(config, setup, arrays))
