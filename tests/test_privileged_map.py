"""The demonstrators' planning map: obstacles block, the path goes around, grass can count."""

from __future__ import annotations

import types

import numpy as np

from nauts_drake.policies.privileged_map import PrivilegedMap
from nauts_drake.spec.demonstrators import Avoidance
from nauts_drake.world.obstacles import ObstacleLayout, Tree


def _World(trees=(), grass_x=None):
    field = types.SimpleNamespace(x0=-2.0, y0=-5.0, x_max=14.0, y_max=5.0)

    def terrain_type_at(x, y):
        x = np.asarray(x)
        inside = np.zeros_like(x, bool) if grass_x is None else (x > grass_x[0]) & (
            x < grass_x[1]) & (np.abs(np.asarray(y)) < 3.0)
        return np.where(inside, "tall_grass", "short_grass")

    obstacles = ObstacleLayout(trees=[Tree((x, y, 0.0), r, 6.0, "bark_brown")
                                      for x, y, r in trees])
    return types.SimpleNamespace(heightfield=field, obstacles=obstacles,
                                 terrain_type_at=terrain_type_at)


def _Path(plan: PrivilegedMap, start, goal, step=0.5, limit=200, yaw=0.0):
    """Follow the carrot in small steps, as the robot would (heading along the last step)."""
    p, path = np.array(start, float), [np.array(start, float)]
    for _ in range(limit):
        carrot = plan.Carrot(p[0], p[1], np.array(goal), 1.5, yaw)
        d = carrot - p
        if np.linalg.norm(np.array(goal) - p) < 0.3:
            break
        p = p + d / max(np.linalg.norm(d), 1e-9) * min(step, np.linalg.norm(d))
        yaw = float(np.arctan2(d[1], d[0]))
        path.append(p.copy())
    return np.array(path)


def test_nothing_in_the_way_steers_straight_at_the_goal():
    plan = PrivilegedMap(_World(), Avoidance())
    np.testing.assert_allclose(plan.Carrot(0.0, 0.0, np.array([10.0, 2.0]), 1.5), [10.0, 2.0])


def test_the_path_goes_around_a_tree_with_its_margin():
    world = _World(trees=[(5.0, 0.0, 0.3)])
    avoid = Avoidance(margin=0.25)
    plan = PrivilegedMap(world, avoid)
    path = _Path(plan, (0.0, 0.0), (10.0, 0.0))
    assert np.linalg.norm(path[-1] - [10.0, 0.0]) < 0.5
    clearance = np.min(np.linalg.norm(path - [5.0, 0.0], axis=1))
    assert clearance >= 0.3 + 0.34 + 0.25 - 0.2  # trunk + half width + margin (grid slack)


def test_a_sighted_plan_knows_only_the_obstacles_in_the_camera_sector():
    """`sight: camera`: a tree beyond the sight range or behind the robot changes nothing (the
    carrot is the goal, as on open ground); the same tree in the sector ahead bends the path,
    and following the carrot goes around it with the margin and arrives."""
    world = _World(trees=[(5.0, 0.0, 0.3)])
    sighted = PrivilegedMap(world, Avoidance(margin=0.25, sight="camera", sight_range=4.0))
    goal = np.array([10.0, 0.0])
    np.testing.assert_allclose(sighted.Carrot(0.0, 0.0, goal, 1.5, 0.0), goal)  # 5 m: too far
    np.testing.assert_allclose(sighted.Carrot(3.0, 0.0, goal, 1.5, np.pi), goal)  # behind
    np.testing.assert_allclose(sighted.Carrot(3.0, 0.0, goal, 1.5, 1.2), goal)  # beside
    full = PrivilegedMap(world, Avoidance(margin=0.25))
    assert not np.allclose(full.Carrot(0.0, 0.0, goal, 1.5), goal)  # the full map plans now
    ahead = sighted.Carrot(3.0, 0.0, goal, 1.5, 0.0)  # in sight: the full map's path
    assert abs(ahead[1]) > 0.5
    np.testing.assert_allclose(ahead, full.Carrot(3.0, 0.0, goal, 1.5))
    path = _Path(sighted, (0.0, 0.0), (10.0, 0.0))
    assert np.linalg.norm(path[-1] - goal) < 0.5
    # A little less slack than the full plan's: it wobbles as the tree leaves the sector.
    assert np.min(np.linalg.norm(path - [5.0, 0.0], axis=1)) >= 0.3 + 0.34 + 0.25 - 0.25


def test_a_sighted_plan_sees_the_goal_inside_its_window():
    """The goal 2 m past a tree that is in sight: the path goes round and ends on the goal."""
    world = _World(trees=[(3.0, 0.0, 0.3)])
    sighted = PrivilegedMap(world, Avoidance(margin=0.25, sight="camera"))
    path = _Path(sighted, (0.0, 0.0), (5.0, 0.0))
    assert np.linalg.norm(path[-1] - [5.0, 0.0]) < 0.5
    assert np.min(np.linalg.norm(path - [3.0, 0.0], axis=1)) >= 0.3 + 0.34 + 0.25 - 0.2


def test_tall_grass_is_an_obstacle_only_when_asked():
    world = _World(grass_x=(4.0, 7.0))
    through = _Path(PrivilegedMap(world, Avoidance()), (0.0, 0.0), (10.0, 0.0))
    around = _Path(PrivilegedMap(world, Avoidance(terrain_types=["tall_grass"])), (0.0, 0.0),
                   (10.0, 0.0))

    def in_grass(path):
        return np.any((path[:, 0] > 4.0) & (path[:, 0] < 7.0) & (np.abs(path[:, 1]) < 3.0))

    assert in_grass(through) and not in_grass(around)
    assert np.linalg.norm(around[-1] - [10.0, 0.0]) < 0.5


def test_no_bias_noise_does_not_accumulate_in_the_yaw_rate():
    """NoBias adds held noise to its commands; a rate-limited style (MinSteering) must not
    integrate it: driving a unicycle with the commands toward a goal dead ahead, the yaw rate
    stays small and the robot arrives."""
    from nauts_drake.policies.demonstrators import NoBiasPolicy
    from nauts_drake.spec.demonstrators import NoBias

    config = NoBias(segment_duration=[20.0, 40.0])
    for seed in range(6):
        policy = NoBiasPolicy(config, _World(), seed)
        state, previous = np.zeros(5), np.zeros(2)
        goal, peak = np.array([12.0, 0.0]), 0.0
        for k in range(400):
            t = k * config.period
            twist = policy.Twist(t, state, goal, previous)
            twist = np.clip(twist, [-1.0, -2.0], [1.0, 2.0])
            peak = max(peak, abs(twist[1]))
            state[2] += twist[1] * config.period
            state[0] += twist[0] * np.cos(state[2]) * config.period
            state[1] += twist[0] * np.sin(state[2]) * config.period
            previous = twist
            if np.hypot(*(goal - state[:2])) < 0.5:
                break
        assert np.hypot(*(goal - state[:2])) < 0.5, seed
        assert peak < 1.0, (seed, peak)
