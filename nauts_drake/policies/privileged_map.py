"""PRIVILEGED: the demonstrators' map of the world, and the paths they plan on it.

The demonstrators play the paper's human expert, who sees the terrain: they may read the
scenario's world (`nauts_drake.world.world.World`) -- the terrain type under any point, where
every tree, log and rock is, where the tall grass is. No other controller block gets it (the
diagram builder hands the world only to blocks registered `privileged=True`).

`PrivilegedMap` rasterizes the obstacles a demonstrator *avoids* (its `Avoidance` config) into
an occupancy grid over the terrain, inflated by the robot's half-width plus a margin, and
computes the cost-to-go to the goal on it (8-connected Dijkstra, cell centres). `Carrot(x, y,
lookahead)` walks the descending cost-to-go from the robot's cell and returns the point about
`lookahead` metres along that path: the robot re-plans from wherever it is at every control
step. With nothing in the way the carrot is on the straight line to the goal.

With `sight: camera` the plan knows only the obstacles the robot's camera could show now (a
sector ahead of the heading): at every step it plans on a window around the robot, where the
obstacles whose centre is in the sector (and those within `sight_near` all around: what it has
just passed) block, and the window's rim costs the straight-line distance to the goal (unseen
ground is taken as free). A pure function of the pose and the goal, like the
full plan, so a reset or a cloned context replays it.

Frames: world W, metres.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy.ndimage import binary_dilation

from nauts_drake.signals import WrapAngle
from nauts_drake.spec.demonstrators import Avoidance
from nauts_drake.world.world import World

_NEIGHBOURS = [(di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1)
               if di or dj]


ROBOT_HALF_WIDTH = 0.34
"""Half the Husky's width over the wheels (0.5708 / 2 + 0.1143 / 2 ~ 0.34 m)."""


class PrivilegedMap:
    def __init__(self, world: World, avoid: Avoidance):
        field = world.heightfield
        self.avoid = avoid
        self.cell = avoid.cell
        self.x0, self.y0 = field.x0, field.y0
        self.nx = max(2, int(math.ceil((field.x_max - field.x0) / avoid.cell)))
        self.ny = max(2, int(math.ceil((field.y_max - field.y0) / avoid.cell)))
        xs = self.x0 + (np.arange(self.nx) + 0.5) * avoid.cell
        ys = self.y0 + (np.arange(self.ny) + 0.5) * avoid.cell
        self._X, self._Y = np.meshgrid(xs, ys, indexing="ij")
        inflate = ROBOT_HALF_WIDTH + avoid.margin
        blocked = np.zeros((self.nx, self.ny), bool)
        obstacles = world.obstacles
        discs: list[tuple[float, float, float]] = []
        if avoid.trees:
            discs += [(t.position[0], t.position[1], t.radius) for t in obstacles.trees]
        if avoid.logs:
            for log in obstacles.logs:  # a lying cylinder: discs along its axis
                c, s = math.cos(log.yaw), math.sin(log.yaw)
                for u in np.linspace(-log.length / 2, log.length / 2,
                                     max(2, int(log.length / 0.2) + 1)):
                    discs.append((log.center[0] + c * u, log.center[1] + s * u, log.radius))
        for rock in obstacles.rocks:
            diameter = 2 * max(rock.semi_axes[0], rock.semi_axes[1])
            if (avoid.rocks and diameter >= avoid.rock_min_diameter
                    and rock.height_above_ground >= avoid.rock_min_height):
                discs.append((rock.center[0], rock.center[1], diameter / 2))
        for x, y, r in discs:
            blocked |= np.hypot(self._X - x, self._Y - y) <= r + inflate
        self._discs = np.array(discs, float).reshape(-1, 3)
        self._inflate = inflate
        self._ground = np.zeros_like(blocked)
        if avoid.terrain_types:
            types = world.terrain_type_at(self._X.ravel(), self._Y.ravel()).reshape(blocked.shape)
            ground = np.isin(types, list(avoid.terrain_types))
            self._ground = _Dilate(ground, int(math.ceil(inflate / avoid.cell)))
            blocked |= self._ground
        self.blocked = blocked
        self._cost_to_go: dict[tuple[float, float], np.ndarray] = {}

    def Index(self, x: float, y: float) -> tuple[int, int]:
        i = int(np.clip((x - self.x0) / self.cell, 0, self.nx - 1))
        j = int(np.clip((y - self.y0) / self.cell, 0, self.ny - 1))
        return i, j

    def Center(self, i: int, j: int) -> np.ndarray:
        return np.array([self._X[i, j], self._Y[i, j]])

    def CostToGo(self, goal: np.ndarray) -> np.ndarray:
        """(nx, ny) path length to `goal` over free cells (inf where blocked or cut off); a memo
        per goal (a pure function of the map and the goal)."""
        key = (round(float(goal[0]), 6), round(float(goal[1]), 6))
        cost = self._cost_to_go.get(key)
        if cost is None:
            cost = self._Dijkstra(self.Index(*key))
            self._cost_to_go[key] = cost
        return cost

    def Carrot(self, x: float, y: float, goal: np.ndarray, lookahead: float,
               yaw: float = 0.0) -> np.ndarray:
        """The point about `lookahead` metres along the planned path from (x, y) to `goal` (the
        goal itself when it is closer, or when no path is known from here). `yaw` (rad, world)
        is the robot's heading, read only with `sight: camera`."""
        goal = np.asarray(goal, float)[:2]
        if math.hypot(goal[0] - x, goal[1] - y) <= lookahead or not self.blocked.any():
            return goal
        if self.avoid.sight == "camera":
            return self._SightedCarrot(x, y, yaw, goal, lookahead)
        cost = self.CostToGo(goal)
        i, j = _NearestFree(*self.Index(x, y), cost)
        if not math.isfinite(cost[i, j]):
            return goal
        point = _Descend(cost, self._X, self._Y, i, j, self.Index(*goal), (x, y), lookahead,
                         self.cell)
        return goal if point is None else point

    def _SightedCarrot(self, x: float, y: float, yaw: float, goal: np.ndarray,
                       lookahead: float) -> np.ndarray:
        """`Carrot` on the window of `sight_range` around the robot, knowing only the obstacles
        in sight (the camera's sector and `sight_near`)."""
        avoid = self.avoid
        reach = int(math.ceil(avoid.sight_range / self.cell)) + 1
        ci, cj = self.Index(x, y)
        i0, i1 = max(0, ci - reach), min(self.nx, ci + reach + 1)
        j0, j1 = max(0, cj - reach), min(self.ny, cj + reach + 1)
        X, Y = self._X[i0:i1, j0:j1], self._Y[i0:i1, j0:j1]
        # An obstacle is known whole once its centre is in sight or its edge within
        # `sight_near`; forbidden ground cell by cell.
        discs = self._discs
        seen = _InSight(discs[:, 0] - x, discs[:, 1] - y, yaw, avoid, near_slack=discs[:, 2])
        blocked = np.zeros(X.shape, bool)
        for cx, cy, r in discs[seen]:
            blocked |= np.hypot(X - cx, Y - cy) <= r + self._inflate
        if self._ground.any():
            blocked |= self._ground[i0:i1, j0:j1] & _InSight(X - x, Y - y, yaw, avoid)
        if not blocked.any():
            return goal
        gi, gj = self.Index(*goal)
        goal_cell = (gi - i0, gj - j0) if i0 <= gi < i1 and j0 <= gj < j1 else None
        # Sources: the window's rim at its straight-line distance to the goal (free beyond
        # sight), and the goal itself when it is inside the window.
        rim = np.zeros(blocked.shape, bool)
        rim[0, :] = rim[-1, :] = rim[:, 0] = rim[:, -1] = True
        rim &= ~blocked
        to_goal = np.hypot(X - goal[0], Y - goal[1])
        sources = [(float(to_goal[a, b]), int(a), int(b)) for a, b in np.argwhere(rim)]
        if goal_cell is not None:
            blocked[goal_cell] = False
            sources.append((0.0, *goal_cell))
        cost = _Dijkstra(blocked, sources, self.cell)
        i, j = _NearestFree(ci - i0, cj - j0, cost)
        if not math.isfinite(cost[i, j]):
            return goal
        point = _Descend(cost, X, Y, i, j, goal_cell, (x, y), lookahead, self.cell)
        return goal if point is None else point

    def _Dijkstra(self, goal: tuple[int, int]) -> np.ndarray:
        blocked = self.blocked.copy()
        blocked[goal] = False  # the goal is reachable even inside a margin
        return _Dijkstra(blocked, [(0.0, goal[0], goal[1])], self.cell)


def _Dijkstra(blocked: np.ndarray, sources: list[tuple[float, int, int]],
              cell: float) -> np.ndarray:
    """Path length over the free cells of `blocked` to the nearest source (each with its own
    starting cost); inf where blocked or cut off."""
    nx, ny = blocked.shape
    cost = np.full((nx, ny), math.inf)
    heap = []
    for c, i, j in sources:
        if c < cost[i, j]:
            cost[i, j] = c
            heap.append((c, i, j))
    heapq.heapify(heap)
    while heap:
        c, i, j = heapq.heappop(heap)
        if c > cost[i, j]:
            continue
        for di, dj, step in _NEIGHBOURS:
            a, b = i + di, j + dj
            if 0 <= a < nx and 0 <= b < ny and not blocked[a, b]:
                new = c + step * cell
                if new < cost[a, b]:
                    cost[a, b] = new
                    heapq.heappush(heap, (new, a, b))
    return cost


def _NearestFree(i: int, j: int, cost: np.ndarray) -> tuple[int, int]:
    """(i, j) itself if free, else the nearest cell with a finite cost-to-go (the robot may
    stand inside an inflated margin)."""
    if math.isfinite(cost[i, j]):
        return i, j
    finite = np.argwhere(np.isfinite(cost))
    if len(finite) == 0:
        return i, j
    k = int(np.argmin((finite[:, 0] - i) ** 2 + (finite[:, 1] - j) ** 2))
    return int(finite[k, 0]), int(finite[k, 1])


def _Descend(cost: np.ndarray, X: np.ndarray, Y: np.ndarray, i: int, j: int,
             goal_cell: tuple[int, int] | None, start: tuple[float, float], lookahead: float,
             cell: float) -> np.ndarray | None:
    """Walks the descending `cost` from cell (i, j) for about `lookahead` metres; the point
    reached, or None when the walk ends on `goal_cell`."""
    nx, ny = cost.shape
    travelled, point = 0.0, np.array(start, float)
    while travelled < lookahead and (i, j) != goal_cell:
        best = min(((cost[i + di, j + dj] + step * cell, i + di, j + dj)
                    for di, dj, step in _NEIGHBOURS
                    if 0 <= i + di < nx and 0 <= j + dj < ny),
                   default=(math.inf, i, j))
        if not cost[best[1], best[2]] < cost[i, j]:
            break  # no neighbour nearer the goal (at the goal, or on the window's rim)
        i, j = best[1], best[2]
        nxt = np.array([X[i, j], Y[i, j]])
        travelled += float(np.linalg.norm(nxt - point))
        point = nxt
    return None if (i, j) == goal_cell else point


def _InSight(dx: np.ndarray, dy: np.ndarray, yaw: float, avoid: Avoidance,
             near_slack: np.ndarray | float = 0.0) -> np.ndarray:
    """Whether the points at (dx, dy) from the robot (world frame, metres) are in sight: in
    the sector of `sight_range` and `sight_half_angle` about the heading `yaw`, or within
    `sight_near` (+ `near_slack`, e.g. an obstacle's radius) all around."""
    distance = np.hypot(dx, dy)
    return (((distance <= avoid.sight_range)
             & (np.abs(WrapAngle(np.arctan2(dy, dx) - yaw)) <= avoid.sight_half_angle))
            | (distance - near_slack <= avoid.sight_near))


def _Dilate(mask: np.ndarray, cells: int) -> np.ndarray:
    """`mask` grown by a disc of `cells` grid cells (nothing wraps around the edges)."""
    if cells <= 0:
        return mask.copy()
    r = np.arange(-cells, cells + 1)
    disc = (r[:, None] ** 2 + r[None, :] ** 2) <= cells * cells
    return binary_dilation(mask, structure=disc)
