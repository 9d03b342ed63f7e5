"""How a tuft bends (numpy, no Drake system): the hull the grass feels and the bend it forces
(`HullConstraint`), the bending moment and the wrench it puts on the robot (`HullWrench`), the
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


def HullConstraint(base: np.ndarray, h: np.ndarray, field: TallGrassField, R_WB: np.ndarray,
                   p_WB: np.ndarray, direction: float):
    """For tufts with bases `base` (K, 3; world, m) and heights `h` (K,; m), the robot's base at
    `p_WB` with rotation `R_WB` moving forward (`direction` +1) or back (-1): the bend the hull
    requires along the push direction (rad), the push direction (world xy unit rows), the
    effective lever arm of a tuft the leading face pushes (m; 0 for tufts lying flat under the
    chassis), whether the hull holds the tuft, whether it is within `wake_margin` of being
    touched, and the contact point in B."""
    p_B = (base - p_WB) @ R_WB  # rows: R_WB^T (p - p_WB)
    bx, by = p_B[:, 0], p_B[:, 1]
    # Clearance of the chassis' underside above this tuft's foot (follows rocks, bumps).
    c = np.maximum(HULL.underside - p_B[:, 2], 0.03)
    lead = HULL.front if direction > 0 else HULL.rear
    length = HULL.front - HULL.rear
    e = direction * (lead - bx) + field.tuft_radius
    beside = np.abs(by) - (HULL.half_width + field.tuft_radius)
    flat = np.arccos(np.clip(c / h, 0.0, 1.0))
    edge = np.arctan2(np.maximum(e, 0.0), c)
    release = length + h * np.sin(flat)
    theta = np.where(e <= 0, 0.0,
                     np.where(e <= length, np.minimum(edge, flat),
                              np.where(e < release, flat, 0.0)))
    held = (beside <= 0) & (theta > 0)
    margin = field.wake_margin
    close = (beside <= margin) & (e > -margin) & (e < release + margin)
    under_edge = (e <= length) & (edge < flat)
    # The leading face pushes a tuft over its lower part: lever at least a third of it.
    lever = np.where(under_edge, np.maximum(np.hypot(np.maximum(e, 0), c), h / 3), 0.0)
    contact_B = np.column_stack([np.full(len(base), lead), by,
                                 np.full(len(base), HULL.face_height)])
    heading = R_WB[:2, 0] * direction
    heading = heading / max(np.linalg.norm(heading), 1e-9)
    u = np.tile(heading, (len(base), 1))
    return np.where(held, theta, 0.0), u, lever, held, close, contact_B


def HullWrench(theta, u, lever, contact_B, R_WB, stiffness: float, yield_angle: float
               ) -> np.ndarray:
    """[torque, force] on base_link about its origin (world frame) from the tufts its
    leading face pushes: each M(theta) / lever, horizontal, against the push direction."""
    if len(theta) == 0:
        return np.zeros(6)
    magnitude = BendingMoment(theta, stiffness, yield_angle) / lever
    forces = -magnitude[:, None] * np.column_stack([u, np.zeros(len(u))])
    torque = np.cross(contact_B @ R_WB.T, forces).sum(axis=0)
    return np.concatenate([torque, forces.sum(axis=0)])
