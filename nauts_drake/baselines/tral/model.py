"""TRAL's model: the terrain features, the learned behaviour map, and its model files.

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

Model files (`WriteTralModel` / `ReadTralModel`): versioned .npz, no pickle.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from nauts_drake.io import (
    AtomicWriteBytes,
    NpzBytes,
    ReadModelNpz,
    UserInputError,
)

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
    AtomicWriteBytes(path, data)
    return len(data)

def ReadTralModel(path: str | Path) -> tuple[dict, dict[str, np.ndarray]]:
    name = str(path)
    header, stored = ReadModelNpz(path, FORMAT, VERSION, ARRAYS)
    arrays = {k: stored[k] for k in ARRAYS}
    if not all(np.all(np.isfinite(a)) for a in arrays.values()):
        raise UserInputError(f"{name}: model file holds non-finite values")
    return header, arrays
