"""MPPI's numerics (no Drake): command sampling, unicycle rollouts, the path-integral update, the
occupancy grid from depth and the cost-to-go. `MppiCore` is shared with the BADGR / LaND planner
(`nauts_drake.baselines.events.planner`) and timed against pytorch-mppi by `benchmarks/mppi.py`;
the algorithm is written out in `nauts_drake.baselines.mppi.controller`.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph

from nauts_drake.spec.baselines import Mppi


@dc.dataclass
class Rollouts:
    """One MPPI iteration's samples: commands (K, H, 2), positions (K, H, 2), costs (K,)."""

    commands: np.ndarray
    positions: np.ndarray
    costs: np.ndarray

class MppiCore:
    """The sampler, the rollout, the cost and the update (numpy)."""

    def __init__(self, config: Mppi):
        self.config = config
        c = config
        self.low = np.array([c.min_speed, -c.max_yaw_rate])
        self.high = np.array([c.max_speed, c.max_yaw_rate])
        self.noise = np.array(c.noise)
        self.cells = int(round(c.grid_size / c.grid_resolution))
        r = int(np.ceil(c.inflation / c.grid_resolution))
        dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
        disk = dx**2 + dy**2 <= (c.inflation / c.grid_resolution) ** 2
        self.stamp = np.stack([dx[disk], dy[disk]], axis=1)

    # --- the map -----------------------------------------------------------------------------

    def AddObstacles(self, grid: np.ndarray, origin: np.ndarray, pose: np.ndarray,
                     points_b: np.ndarray) -> int:
        """Marks (in place) the inflated cells of the obstacles in a depth frame; returns how
        many depth cells were obstacles. `points_b`: (H, W, 3) base-frame points of the frame
        (NaN: no depth), `pose`: the robot's [x, y, yaw] (world), `origin`: the world position
        of the grid's centre.

        A depth cell is an obstacle where the surface rises steeply from the cell below it in
        the image (the ground nearer along the same column): by more than `min_step` metres at
        a slope above `max_slope` (rise over horizontal run; a vertical face has run ~ 0). A
        slope, not a height above an assumed ground plane, because the EKF's state has no
        pitch: on 12 cm bumps the robot pitches by up to ~15 degrees, which tilts a plane test
        by 0.8 m at 3 m ahead, while it changes a slope by only about tan(15 deg) = 0.27."""
        c = self.config
        upper, lower = points_b[:-1], points_b[1:]
        rise = upper[..., 2] - lower[..., 2]
        run = np.hypot(upper[..., 0], upper[..., 1]) - np.hypot(lower[..., 0], lower[..., 1])
        with np.errstate(invalid="ignore"):
            steep = (rise > c.min_step) & (rise > c.max_slope * np.maximum(run, 0.0))
            near = np.hypot(upper[..., 0], upper[..., 1]) < c.max_range
        tall = upper[steep & near]
        if len(tall) == 0:
            return 0
        cos, sin = np.cos(pose[2]), np.sin(pose[2])
        xy = np.column_stack([pose[0] + cos * tall[:, 0] - sin * tall[:, 1],
                              pose[1] + sin * tall[:, 0] + cos * tall[:, 1]])
        cells = self.Cells(xy, origin)
        marks = (cells[:, None, :] + self.stamp[None, :, :]).reshape(-1, 2)
        inside = np.all((marks >= 0) & (marks < self.cells), axis=1)
        grid[marks[inside, 1], marks[inside, 0]] = 1.0
        return len(tall)

    def Cells(self, xy: np.ndarray, origin: np.ndarray) -> np.ndarray:
        """World (..., 2) -> integer grid [column, row] (may lie outside the grid)."""
        return np.floor((xy - origin) / self.config.grid_resolution + self.cells / 2).astype(int)

    def Occupied(self, grid: np.ndarray, origin: np.ndarray, xy: np.ndarray) -> np.ndarray:
        cells = self.Cells(xy, origin)
        inside = np.all((cells >= 0) & (cells < self.cells), axis=-1)
        values = np.zeros(xy.shape[:-1])
        values[inside] = grid[cells[inside][:, 1], cells[inside][:, 0]]
        return values

    # --- one iteration -----------------------------------------------------------------------

    def Rollout(self, commands: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Positions (K, H, 2) of command sequences (K, H, 2) from [x, y, yaw]."""
        dt = self.config.step
        yaw = pose[2] + np.cumsum(commands[..., 1], axis=1) * dt
        heading = yaw - commands[..., 1] * dt / 2  # midpoint heading of each step
        x = pose[0] + np.cumsum(commands[..., 0] * np.cos(heading), axis=1) * dt
        y = pose[1] + np.cumsum(commands[..., 0] * np.sin(heading), axis=1) * dt
        return np.stack([x, y], axis=-1)

    def CostToGo(self, grid: np.ndarray, origin: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Path length (m) from each coarse cell to the goal around the known obstacles: an
        8-connected Dijkstra on the grid max-pooled by `cost_to_go_pool` (unknown = free;
        blocked or cut-off cells get the largest finite value + 10 m). A pure function of
        (grid, goal), memoized on the occupied-cell count: the grid only ever gains cells."""
        key = (int(grid.sum()), tuple(np.round(goal, 6)), tuple(np.round(origin, 6)))
        if getattr(self, "_cost_to_go_key", None) == key:
            return self._cost_to_go
        pool = self.config.cost_to_go_pool
        n = self.cells // pool
        blocked = grid[:n * pool, :n * pool].reshape(n, pool, n, pool).max(axis=(1, 3)) > 0
        index = np.arange(n * n).reshape(n, n)
        rows, cols, weights = [], [], []
        cell = self.config.grid_resolution * pool
        for dr, dc_ in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a = index[max(0, -dr):n - max(0, dr), max(0, -dc_):n - max(0, dc_)]
            b = index[max(0, dr):n + min(0, dr) or None, max(0, dc_):n + min(0, dc_) or None]
            free = ~blocked.ravel()[a.ravel()] & ~blocked.ravel()[b.ravel()]
            rows.append(a.ravel()[free])
            cols.append(b.ravel()[free])
            weights.append(np.full(free.sum(), cell * np.hypot(dr, dc_)))
        graph = scipy.sparse.coo_matrix(
            (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n * n, n * n)).tocsr()
        column, row = np.clip(self.Cells(goal[None], origin)[0] // pool, 0, n - 1)
        distance = scipy.sparse.csgraph.dijkstra(graph, directed=False,
                                                 indices=int(index[row, column]))
        finite = np.isfinite(distance)
        distance[~finite] = (distance[finite].max() if finite.any() else 0.0) + 10.0
        self._cost_to_go, self._cost_to_go_key = distance.reshape(n, n), key
        return self._cost_to_go

    def GoalDistance(self, positions: np.ndarray, goal: np.ndarray, grid: np.ndarray,
                     origin: np.ndarray) -> np.ndarray:
        """(K, H) distance to the goal: straight (`goal_cost: euclidean`) or around the known
        obstacles (`cost_to_go`: the coarse cost-to-go plus the straight distance to the
        goal within the last cell)."""
        straight = np.linalg.norm(positions - goal, axis=-1)
        if self.config.goal_cost == "euclidean":
            return straight
        table = self.CostToGo(grid, origin, goal)
        n, pool = len(table), self.config.cost_to_go_pool
        cells = np.clip(self.Cells(positions, origin) // pool, 0, n - 1)
        around = table[cells[..., 1], cells[..., 0]]
        cell = self.config.grid_resolution * pool
        return np.where(around <= cell * 1.5, straight, np.maximum(around, straight))

    def Cost(self, commands: np.ndarray, positions: np.ndarray, goal: np.ndarray,
             grid: np.ndarray, origin: np.ndarray, pose: np.ndarray | None = None
             ) -> np.ndarray:
        """(K,) cost of each sequence; the heading term needs the start `pose` [x, y, yaw]."""
        c = self.config
        distance = self.GoalDistance(positions, goal, grid, origin)  # (K, H)
        cost = c.goal_weight * distance.mean(axis=1) + c.terminal_weight * distance[:, -1]
        cost += c.obstacle_weight * self.Occupied(grid, origin, positions).sum(axis=1)
        cost += c.control_weight * (commands**2).sum(axis=(1, 2)) * c.step
        cost += c.reverse_weight * np.maximum(-commands[..., 0], 0.0).sum(axis=1) * c.step
        if c.heading_weight > 0 and pose is not None:
            yaw = pose[2] + commands[..., 1].sum(axis=1) * c.step  # (K,) at the horizon's end
            to_goal = goal - positions[:, -1]
            error = np.abs(np.angle(np.exp(1j * (np.arctan2(to_goal[:, 1], to_goal[:, 0])
                                                 - yaw))))
            far = np.linalg.norm(to_goal, axis=1) > c.stop_radius + 1.0
            cost += c.heading_weight * np.where(far, np.maximum(error - c.heading_free, 0.0),
                                                0.0)
        return cost

    def Iterate(self, nominal: np.ndarray, pose: np.ndarray, goal: np.ndarray,
                grid: np.ndarray, origin: np.ndarray, rng: np.random.Generator
                ) -> tuple[np.ndarray, Rollouts]:
        """The updated nominal sequence (H, 2) and the samples it came from."""
        commands, eps = self.SampleCommands(nominal, rng)
        positions = self.Rollout(commands, pose)
        costs = self.Cost(commands, positions, goal, grid, origin, pose)
        return self.UpdateNominal(nominal, eps, costs), Rollouts(commands, positions, costs)

    def SampleCommands(self, nominal: np.ndarray, rng: np.random.Generator
                       ) -> tuple[np.ndarray, np.ndarray]:
        """K sequences (K, H, 2) around the nominal (H, 2), clipped to the limits, and their
        offsets from it; the first is the nominal itself. The sampler of every sampling
        planner here (MPPI, and BADGR's and LaND's, which fix the speed by its limits)."""
        c = self.config
        eps = rng.standard_normal((c.samples, c.horizon_steps, 2)) * self.noise
        eps[0] = 0.0  # the nominal itself is always a candidate
        commands = np.clip(nominal[None] + eps, self.low, self.high)
        return commands, commands - nominal[None]

    def UpdateNominal(self, nominal: np.ndarray, eps: np.ndarray, costs: np.ndarray
                      ) -> np.ndarray:
        """The path-integral update: nominal + sum_k w_k eps_k, w = softmax(-(S - min S)/lambda),
        clipped to the limits."""
        weights = np.exp(-(costs - costs.min()) / self.config.temperature)
        weights /= weights.sum()
        return np.clip(nominal + np.einsum("k,khc->hc", weights, eps), self.low, self.high)
