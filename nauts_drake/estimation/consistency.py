"""Consistency and accuracy measures of an estimator, computed from a run's logs.

- position error: estimated [x, y] minus the true [x, y] (privileged: for evaluation only);
- position NEES (normalized estimation error squared): e^T P_xy^-1 e with the EKF's 2 x 2
  position covariance. For a consistent filter it is chi-square distributed with 2 degrees of
  freedom, so each step's NEES lies in the two-sided 95% band [0.0506, 7.38] with probability
  0.95 (`Chi2Band`).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np


def Chi2Band(dof: int, probability: float = 0.95) -> tuple[float, float]:
    """The two-sided `probability` band of a chi-square variable with `dof` degrees of freedom."""
    tail = (1.0 - probability) / 2
    if dof == 2:  # closed form: the chi-square(2) CDF is 1 - exp(-x / 2)
        return -2.0 * math.log(1.0 - tail), -2.0 * math.log(tail)
    from scipy.stats import chi2

    return float(chi2.ppf(tail, dof)), float(chi2.ppf(1.0 - tail, dof))


def PositionErrors(logs: dict[str, np.ndarray]) -> np.ndarray:
    """(K, 2) estimated minus true planar position at each logged step, metres."""
    return logs["estimated_state"][:, :2] - logs["true_pose"][:, :2]


def YawErrors(logs: dict[str, np.ndarray]) -> np.ndarray:
    """(K,) estimated minus true yaw, wrapped to [-pi, pi), radians."""
    d = logs["estimated_state"][:, 2] - logs["true_pose"][:, 5]
    return (d + np.pi) % (2 * np.pi) - np.pi


def PositionNees(logs: dict[str, np.ndarray]) -> np.ndarray:
    """(K,) position NEES from the logged full covariance (`ekf_covariance`, 36 per step)."""
    e = PositionErrors(logs)
    P = logs["ekf_covariance"].reshape(-1, 6, 6)[:, :2, :2]
    return np.einsum("ki,ki->k", e, np.linalg.solve(P, e[..., None])[..., 0])


@dc.dataclass
class EstimationSummary:
    position_rms: float
    """RMS planar position error, metres."""
    position_max: float
    yaw_rms: float
    """RMS yaw error, radians."""
    nees_mean: float
    """Mean position NEES (2 for a consistent filter)."""
    nees_inside_95: float
    """Fraction of steps whose position NEES lies in the two-sided 95% chi-square(2) band."""


def Summarize(logs: dict[str, np.ndarray], mask: np.ndarray | None = None) -> EstimationSummary:
    """Accuracy and consistency over the logged steps (those in `mask`, if given)."""
    mask = np.ones(len(logs["t"]), bool) if mask is None else np.asarray(mask, bool)
    error = np.linalg.norm(PositionErrors(logs), axis=1)[mask]
    nees = PositionNees(logs)[mask]
    lo, hi = Chi2Band(2)
    return EstimationSummary(
        position_rms=float(np.sqrt(np.mean(error ** 2))), position_max=float(error.max()),
        yaw_rms=float(np.sqrt(np.mean(YawErrors(logs)[mask] ** 2))),
        nees_mean=float(nees.mean()), nees_inside_95=float(np.mean((nees > lo) & (nees < hi))))
