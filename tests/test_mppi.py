"""MPPI: the rollout, the update, the depth-built obstacle map, and (slow) closed-loop drives
around an obstacle and around a tall-grass patch, which MPPI sees as geometry."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nauts_drake.baselines.mppi.sampler import MppiCore
from nauts_drake.sensors.camera import DepthPoints
from nauts_drake.spec.baselines import Mppi
from nauts_drake.spec.diagram import DiagramSpec
from nauts_drake.spec.sensors import CameraConfig, ObservationConfig
from nauts_drake.spec.world import (
    PatchworkTerrain,
    ScenarioConfig,
    TallGrassField,
    TerrainPatch,
    TreeField,
)

from .conftest import DIAGRAMS


def test_rollout_integrates_the_unicycle():
    core = MppiCore(Mppi(horizon_steps=20, step=0.1))
    straight = np.tile([1.0, 0.0], (1, 20, 1))
    np.testing.assert_allclose(core.Rollout(straight, np.array([1.0, 2.0, np.pi / 2]))[0, -1],
                               [1.0, 4.0], atol=1e-12)
    turn = np.tile([1.0, 1.0], (1, 20, 1))  # a circle of radius 1: 2 rad after 2 s
    end = core.Rollout(turn, np.zeros(3))[0, -1]
    np.testing.assert_allclose(end, [np.sin(2.0), 1 - np.cos(2.0)], atol=2e-3)


def test_iterations_lower_the_cost_and_avoid_an_occupied_wall():
    config = Mppi(samples=500)
    core = MppiCore(config)
    grid = np.zeros((core.cells, core.cells))
    origin = np.array([0.0, 0.0])
    wall = np.array([[1.2, y] for y in np.arange(-0.75, 0.76, 0.25)])  # 1.5 m across the way
    cells = core.Cells(wall, origin)
    grid[cells[:, 1], cells[:, 0]] = 1.0
    goal, pose = np.array([5.0, 0.0]), np.zeros(3)
    rng = np.random.default_rng(0)
    nominal = np.zeros((config.horizon_steps, 2))
    standing = core.Cost(nominal[None], core.Rollout(nominal[None], pose), goal, grid, origin)[0]
    costs = []
    for _ in range(30):
        nominal, _ = core.Iterate(nominal, pose, goal, grid, origin, rng)
        path = core.Rollout(nominal[None], pose)
        costs.append(core.Cost(nominal[None], path, goal, grid, origin)[0])
    assert standing > 15.0  # 5 m mean + 2 x 5 m final in the open; the wall adds its detour
    assert costs[-1] < min(costs[:3]) and costs[-1] < 0.9 * standing
    assert core.Occupied(grid, origin, path).sum() == 0  # the plan never enters the wall
    assert abs(path[0, -1, 1]) > 0.75  # ... it heads around it (the wall ends at |y| = 0.75)


def _Unicycle(config: Mppi, pose: np.ndarray, goal: np.ndarray, seconds: float) -> np.ndarray:
    """The core in closed loop with a perfect unicycle, no obstacles: the pose after."""
    core = MppiCore(config)
    grid, origin = np.zeros((core.cells, core.cells)), (pose[:2] + goal) / 2
    nominal = np.zeros((config.horizon_steps, 2))
    rng = np.random.default_rng(3)
    for _ in range(int(seconds / config.period)):
        nominal, _ = core.Iterate(nominal, pose, goal, grid, origin, rng)
        v, omega = nominal[0]
        pose = pose + config.period * np.array([v * np.cos(pose[2] + omega * config.period / 2),
                                                v * np.sin(pose[2] + omega * config.period / 2),
                                                omega])
        nominal = np.vstack([nominal[1:], nominal[-1:]])
    return pose


def test_a_goal_behind_the_robot_turns_it_round_at_once():
    """The issue's case (start facing away from the goal). The 2.5 s horizon alone barely sees
    that turning round pays: on an ideal unicycle MPPI turns late, and on the Husky, whose skid
    steering does not turn for small yaw-rate commands, it crept backwards. The heading term
    turns it within 3 s."""
    goal, start = np.array([-6.0, 0.0]), np.zeros(3)
    for weight, faces in ((1.0, True), (0.0, False)):
        pose = _Unicycle(Mppi(samples=300, heading_weight=weight), start, goal, seconds=3.0)
        error = abs(np.angle(np.exp(1j * (np.pi - pose[2]))))
        assert (error < 0.6) == faces, (weight, pose)


def test_depth_points_and_steep_cells_from_a_synthetic_frame():
    camera, layout = CameraConfig(), ObservationConfig()
    core = MppiCore(Mppi())
    # Flat ground seen by the pitched camera: ray-cast the depth of each cell's centre ray.
    ones = np.ones(layout.size)
    rays = DepthPoints(np.zeros(layout.size) + (1.0 - camera.depth_range[0]) /
                       (camera.depth_range[1] - camera.depth_range[0]), camera, layout)
    origin_b = np.asarray(camera.position)
    direction = rays - origin_b  # points at 1 m depth: the rays' directions (times a scale)
    ground_z = -0.165
    scale = (ground_z - origin_b[2]) / direction[..., 2]
    depth = np.where(scale > 0, scale * 1.0, np.inf)  # depth along the axis scales the same
    d_min, d_max = camera.depth_range
    normalized = (np.clip(depth, d_min, d_max) - d_min) / (d_max - d_min)
    observation = ones.copy().reshape(layout.channels, layout.height, layout.width)
    observation[3] = normalized
    points = DepthPoints(observation.ravel(), camera, layout)
    valid = np.isfinite(points[..., 2])
    assert valid.sum() > 200
    np.testing.assert_allclose(points[valid][:, 2], ground_z, atol=1e-9)
    grid = np.zeros((core.cells, core.cells))
    assert core.AddObstacles(grid, np.zeros(2), np.zeros(3), points) == 0  # ground: no obstacle
    # The same ground with the robot pitched 15 degrees: still no obstacle.
    pitch = np.deg2rad(15.0)
    rotation = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0],
                         [-np.sin(pitch), 0, np.cos(pitch)]])
    assert core.AddObstacles(grid, np.zeros(2), np.zeros(3), points @ rotation.T) == 0
    # A wall 2 m ahead in the upper half of the image: obstacle cells, and the grid marked.
    wall = points.copy()
    rows = slice(0, layout.height // 2)
    wall[rows, :, 0] = 2.0
    wall[rows, :, 2] = np.linspace(1.0, 0.0, layout.height // 2)[:, None]
    assert core.AddObstacles(grid, np.zeros(2), np.zeros(3), wall) > 10
    assert core.Occupied(grid, np.zeros(2), np.array([[2.0, 0.0]]))[0] == 1.0


def _Scenario(patches, grass=(), trees=(), seed: int = 3) -> DiagramSpec:
    terrain = PatchworkTerrain(size_x=20.0, size_y=14.0, center=[6.0, 0.0], resolution=0.25,
                               base="short_grass", patches=list(patches), grass=list(grass),
                               trees=list(trees))
    return DiagramSpec(scenario=ScenarioConfig(terrain=terrain, goal=[12.0, 0.0],
                                               goal_radius=0.6, time_limit=45.0, seed=seed),
                       controller=Mppi())


def _Drive(spec: DiagramSpec):
    from nauts_drake.run import Simulate

    result = Simulate(spec)
    return result, result.logs["true_pose"][:, :2]


@pytest.mark.slow
def test_mppi_drives_around_a_tall_grass_patch():
    spec = _Scenario([TerrainPatch(type="tall_grass", center=[6.0, 0.0], size=[2.0, 3.0])],
                     grass=[TallGrassField(ground="tall_grass", density=2.5,
                                           height=[0.6, 1.0])])
    result, path = _Drive(spec)
    assert result.reached_goal, result.Summary()
    types = np.asarray(result.world.terrain_type_at(path[:, 0], path[:, 1]), dtype=str)
    assert not np.any(types == "tall_grass")  # it went around: grass is geometry to MPPI
    assert np.abs(path[:, 1]).max() > 1.5


@pytest.mark.slow
def test_mppi_drives_around_a_tree():
    # Seed 1 puts one trunk (r 0.25-0.3 m) at (6.3, -0.05), on the straight line to the goal.
    spec = _Scenario([TerrainPatch(type="forest", center=[6.0, 0.0], size=[1.0, 1.0])],
                     trees=[TreeField(ground="forest", density=1.0, trunk_radius=[0.25, 0.3],
                                      min_spacing=0.5)], seed=1)
    result, path = _Drive(spec)
    trees = result.world.obstacles.trees
    assert trees and abs(trees[0].position[1]) < 0.2, "a tree must stand in the way"
    assert result.reached_goal, result.Summary()
    for tree in trees:
        x, y, _ = tree.position
        gap = np.hypot(path[:, 0] - x, path[:, 1] - y).min() - tree.radius
        assert gap > 0.3, (tree, gap)


@pytest.mark.slow
def test_mppi_reaches_a_goal_behind_it_on_gravel(capsys):
    """Seed 7 of the issue's scenario: MPPI covered 0.36 m in 10 s and was judged stuck."""
    from nauts_drake.cli import main

    assert main(["simulate", str(DIAGRAMS / "gravel.yaml"), "--controller", "mppi", "--set",
                 "scenario.start=[0.0, 0.0, 3.14159]", "--set", "scenario.seed=7", "--set",
                 "scenario.time_limit=40"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["reached_goal"]


@pytest.mark.slow
def test_mppi_reaches_the_goal_on_rough_goto(capsys):
    from nauts_drake.cli import main

    assert main(["simulate", str(DIAGRAMS / "rough_goto.yaml"), "--controller", "mppi"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["reached_goal"]
