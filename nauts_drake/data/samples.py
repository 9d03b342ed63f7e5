"""Training samples from an episode's logs: hindsight goals, relative states, the next commands.

Pure numpy (no Drake). The logs are sampled every `logging.period`; samples are taken every
`stride` log rows (dt = stride * logging.period). For sample index k (log row r = k * stride):

- states s_{t+1..t+T}: the pose at rows r + stride, ..., r + T * stride as [dx, dy, dyaw]
  relative to the pose at r, in the robot frame at r (x forward, y left), dyaw wrapped;
- hindsight goal g_t = (dx, dy) of s_{t+T}: the displacement actually reached at t + T;
- actions a_{t+1..t+T}: the command in force at rows r + stride, ..., r + T * stride;
- bumpiness: std of the IMU's vertical specific force over the rows (r - stride, r] (its
  finite values; 0 before the first IMU sample).

Only samples with a full horizon inside the episode are made: S = (rows - 1) // stride - T + 1.
"""

from __future__ import annotations

import numpy as np


def RelativePoses(origin: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """[dx, dy, dyaw] of planar poses (..., 3) [x, y, yaw] in the frame of `origin` (3,)."""
    c, s = np.cos(origin[2]), np.sin(origin[2])
    d = poses[..., :2] - origin[:2]
    dx = c * d[..., 0] + s * d[..., 1]
    dy = -s * d[..., 0] + c * d[..., 1]
    dyaw = (poses[..., 2] - origin[2] + np.pi) % (2 * np.pi) - np.pi
    return np.stack([dx, dy, dyaw], axis=-1)


def SampleRows(rows: int, stride: int, horizon: int) -> np.ndarray:
    """Log rows at which samples are taken (each with `horizon` further steps in the log)."""
    count = (rows - 1) // stride - horizon + 1
    return np.arange(max(count, 0)) * stride


def MakeSamples(planar_estimate: np.ndarray, planar_truth: np.ndarray, command: np.ndarray,
                accel_z: np.ndarray, stride: int, horizon: int) -> dict[str, np.ndarray]:
    """goal, states, true_states, actions, bumpiness for every sample row (see the module doc).

    planar_estimate, planar_truth: (rows, 3) [x, y, yaw]; command: (rows, 2); accel_z: (rows,).
    """
    rows = len(planar_estimate)
    at = SampleRows(rows, stride, horizon)
    ahead = at[:, None] + stride * np.arange(1, horizon + 1)[None, :]  # (S, T)
    states = np.stack([RelativePoses(planar_estimate[r], planar_estimate[a])
                       for r, a in zip(at, ahead, strict=True)]) if len(at) else \
        np.zeros((0, horizon, 3))
    true_states = np.stack([RelativePoses(planar_truth[r], planar_truth[a])
                            for r, a in zip(at, ahead, strict=True)]) if len(at) else \
        np.zeros((0, horizon, 3))
    bumpiness = np.array([_Std(accel_z[max(r - stride + 1, 0):r + 1]) for r in at])
    return {"goal": states[:, -1, :2] if len(at) else np.zeros((0, 2)),
            "states": states, "true_states": true_states,
            "actions": command[ahead] if len(at) else np.zeros((0, horizon, 2)),
            "bumpiness": bumpiness.reshape(len(at))}


def TeacherGoals(planar_estimate: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The episode's goal [x, y] (world, m) seen from each estimated pose (S, 3) [x, y, yaw]:
    (S, 2) [dx, dy] in the robot frame -- what the controller's `relative_goal` carried then
    (the goal the teacher drove to), unlike the hindsight goal never short of the real one."""
    goal = np.asarray(goal, np.float64)[:2]
    poses = np.zeros((len(planar_estimate), 3))
    poses[:, :2] = goal
    return np.stack([RelativePoses(np.asarray(p, np.float64)[:3], poses[k])[:2]
                     for k, p in enumerate(planar_estimate)]) if len(planar_estimate) else \
        np.zeros((0, 2))


def PlanarTruth(true_pose: np.ndarray) -> np.ndarray:
    """[x, y, yaw] from logged true poses (rows, 6) [x, y, z, roll, pitch, yaw]."""
    return np.stack([true_pose[:, 0], true_pose[:, 1], true_pose[:, 5]], axis=1)


def _Std(values: np.ndarray) -> float:
    """Std of the finite values (the IMU reads NaN before its first sample); 0 if none."""
    finite = values[np.isfinite(values)]
    return float(np.std(finite)) if len(finite) else 0.0
