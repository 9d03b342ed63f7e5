"""TRAL's apprenticeship: a group-lasso fit from terrain features to the demonstrators' behaviour.

`FitTral`: least squares to the demonstrators' commands with a group-lasso
penalty, lambda sum_g |w_g|_2 over the channel groups (structured sparsity: a channel that
does not explain the behaviour drops out as a whole), by proximal gradient (ISTA) with the
step from the largest eigenvalue. The speed is fit to the command's v; the gain through
omega ~ (w . phi + b) * heading error, where the heading error is the hindsight goal's
bearing (the demonstrator's actual heading change over the horizon).

The features and the behaviour are in `nauts_drake.baselines.tral.model`.
"""

from __future__ import annotations

import math

import numpy as np

from nauts_drake.baselines.tral.model import FEATURES_PER_CHANNEL, TerrainFeatures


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
