"""How a tuft bends (numpy, no Drake system): the hull the grass feels, the bending moment, the
spring-back time, bend rotations and a spatial index of tuft bases. The `TallGrass` system
(`nauts_drake.world.grass.system`) steps these; the design is in `nauts_drake.world.grass`.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from scipy.linalg import expm

from nauts_drake.spec.world import TallGrassField
from nauts_drake.world.husky import HUSKY

REST_ANGLE = 0.01
"""Below this bend (rad) and rate (rad/s) a tuft is at rest (snapped upright)."""


@dc.dataclass(frozen=True)
class HullModel:
    """The robot's hull as the grass feels it, in base_link B."""

    front: float = 0.545
    """x of the front bumper, metres."""
    rear: float = -0.494
    """x of the rear face, metres."""
    half_width: float = HUSKY.track / 2 + 0.1143 / 2
    """Half the width over the wheels, metres."""
    underside: float = 0.07 - 0.2475 / 2
    """z of the chassis' underside in B, metres (B's origin is at axle height)."""
    face_height: float = 0.07
    """z in B where the grass's push on the leading face acts (the chassis' middle), m."""


HULL = HullModel()


def BendingMoment(theta: np.ndarray, stiffness: float, yield_angle: float) -> np.ndarray:
    """Moment at a tuft's base (N*m) bent by theta (rad): stiffness * theta up to the yield
    angle; past it the blades buckle and the moment falls linearly to 20% of its peak at twice
    the yield angle, and stays there."""
    theta = np.asarray(theta, float)
    peak = stiffness * yield_angle
    buckled = peak * np.maximum(0.2, 1.0 - 0.8 * (theta - yield_angle) / yield_angle)
    return np.where(theta <= yield_angle, stiffness * theta, buckled)


def ReturnTime(field: TallGrassField, from_angle: float = np.pi / 2,
               to_angle: float = 0.1) -> float:
    """Seconds a released tuft takes to spring back from `from_angle` to within `to_angle` of
    upright for good (the discretized spring-back of `TallGrass`). Defaults: 0.72 s."""
    w, z = field.natural_frequency, field.damping_ratio
    Phi = expm(np.array([[0.0, 1.0], [-w * w, -2 * z * w]]) * field.update_period)
    state, t, settled = np.array([from_angle, 0.0]), 0.0, 0.0
    while t < 60.0:
        state = Phi @ state
        t += field.update_period
        if abs(state[0]) >= to_angle:
            settled = t
        elif t - settled > 5.0 / (z * w):
            break
    return settled + field.update_period


def YawMatrices(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(np.shape(angle) + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def BendRotation(beta: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations tilting +z towards the horizontal direction of `beta` (..., 2) by
    |beta| radians (about the axis z x beta)."""
    beta = np.asarray(beta, float)
    theta = np.linalg.norm(beta, axis=-1)
    safe = np.maximum(theta, 1e-12)
    ax, ay = -beta[..., 1] / safe, beta[..., 0] / safe
    K = np.zeros(beta.shape[:-1] + (3, 3))
    K[..., 0, 2], K[..., 1, 2] = ay, -ax
    K[..., 2, 0], K[..., 2, 1] = -ay, ax
    K[..., 0, 1] = K[..., 1, 0] = 0.0
    s, c = np.sin(theta)[..., None, None], np.cos(theta)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


class BinIndex:
    """Points binned on a square grid, for "which points lie within r of p" queries."""

    def __init__(self, points: np.ndarray, size: float):
        self._size = size
        self._points = np.asarray(points, float).reshape(-1, 2)
        keys = np.floor(self._points / size).astype(int)
        self._bins: dict[tuple[int, int], np.ndarray] = {}
        if len(keys):
            order = np.lexsort((keys[:, 1], keys[:, 0]))
            uniq, start = np.unique(keys[order], axis=0, return_index=True)
            ends = np.append(start[1:], len(order))
            for key, a, b in zip(uniq, start, ends, strict=True):
                self._bins[(int(key[0]), int(key[1]))] = order[a:b]

    def Query(self, p: np.ndarray, r: float) -> np.ndarray:
        lo = np.floor((np.asarray(p) - r) / self._size).astype(int)
        hi = np.floor((np.asarray(p) + r) / self._size).astype(int)
        found = [self._bins[(i, j)] for i in range(lo[0], hi[0] + 1)
                 for j in range(lo[1], hi[1] + 1) if (i, j) in self._bins]
        if not found:
            return np.zeros(0, int)
        idx = np.concatenate(found)
        close = np.hypot(*(self._points[idx] - p[:2]).T) <= r
        return np.sort(idx[close])


def QuatToMatrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
