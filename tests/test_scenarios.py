"""The shipped scenarios (diagrams/*.yaml): what each is meant to be, for several seeds."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from nauts_drake.run import Simulate
from nauts_drake.spec.world import PatchworkTerrain
from nauts_drake.world.husky import AddHusky
from nauts_drake.world.terrain_types import TERRAIN_TYPES
from nauts_drake.world.world import AddWorld, ConnectWorld, PatchworkObstacles
from tests.conftest import load

TRAINING = ("concrete", "short_grass", "gravel", "medium_rocks", "large_rocks", "forest_train")
TESTS = ("tall_grass", "forest")
EXPLORATION = ("trunks_train",)
SEEDS = (0, 1, 2)


def _world(name: str, seed: int | None = None):
    spec = load(name)
    scenario = spec.scenario if seed is None else dc.replace(spec.scenario, seed=seed)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.005), builder)
    world = AddWorld(builder, plant, scene_graph, scenario)
    husky = AddHusky(plant)
    plant.Finalize()
    ConnectWorld(builder, world, plant, husky)
    return scenario, world


def _distance(scenario) -> float:
    return float(np.hypot(scenario.goal[0] - scenario.start[0],
                          scenario.goal[1] - scenario.start[1]))


@pytest.mark.parametrize("name", TRAINING + TESTS + EXPLORATION)
def test_every_scenario_is_a_patchwork_decided_by_its_seed(name):
    scenario, world = _world(name)
    assert isinstance(scenario.terrain, PatchworkTerrain)
    assert abs(world.heightfield.height(*scenario.start[:2])) < 1e-9  # level start
    clear = scenario.terrain.keep_clear
    for x, y in (scenario.start[:2], scenario.goal):
        assert all(np.hypot(r.center[0] - x, r.center[1] - y) >= clear
                   for r in world.obstacles.rocks)
        assert all(np.hypot(t.position[0] - x, t.position[1] - y) >= clear
                   for t in world.obstacles.trees)
    again = _world(name)[1]
    other = _world(name, seed=scenario.seed + 1)[1]
    assert world.Fingerprint() == again.Fingerprint() != other.Fingerprint()
    # the labels' world, rebuilt without a plant, is the very one simulated
    assert PatchworkObstacles(scenario) == world.obstacles


@pytest.mark.parametrize("seed", SEEDS)
def test_trunks_exploration_world_is_dense_with_trunks_on_both_grounds(seed):
    """BADGR's exploration world: random driving meets a trunk every few metres."""
    scenario, world = _world("trunks_train", seed)
    t = scenario.terrain
    trees = world.obstacles.trees
    assert len(trees) / (t.size_x * t.size_y) > 0.1  # forest_train: 0.04
    grounds = {str(world.terrain_type_at(*tree.position[:2])) for tree in trees}
    assert grounds == {"forest", "short_grass"}


@pytest.mark.parametrize("name", TRAINING)
def test_training_scenarios_teach_their_own_terrain(name):
    scenario, world = _world(name)
    own = "forest" if name == "forest_train" else name
    counts = world.terrain_map.type_counts()
    assert max(counts, key=counts.get) == own
    assert all(TERRAIN_TYPES[t].in_training for t in counts)
    assert 15.0 <= _distance(scenario) <= 25.0
    rocks = world.obstacles.rocks
    if name == "medium_rocks":
        assert len(rocks) > 100
        assert all(0.10 <= 2 * r.semi_axes[0] <= 0.20 for r in rocks)
    if name == "large_rocks":
        assert len(rocks) > 30
        assert all(0.20 <= 2 * r.semi_axes[0] <= 0.35 for r in rocks)
    if name == "forest_train":
        trees = np.array([t.position[:2] for t in world.obstacles.trees])
        assert len(trees) >= 10 and world.obstacles.logs
        gaps = np.hypot(*(trees[:, None] - trees[None]).transpose(2, 0, 1))
        assert np.min(gaps + 1e3 * np.eye(len(trees))) >= 2.5
        assert {t.look for t in world.obstacles.trees} == {"bark_brown"}


def _shortest_path_avoiding(world, scenario, avoid: str) -> float:
    """Length (m) of the shortest 8-connected path over grid cells not of type `avoid`."""
    tmap = world.terrain_map
    ok = ~np.any(tmap.tri_type == tmap.type_names.index(avoid), axis=2)
    nx, ny = ok.shape
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, cost = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = index[max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj)]
        b = index[max(0, di):nx - max(0, -di) or None, max(0, dj):ny - max(0, -dj) or None]
        good = ok.ravel()[a.ravel()] & ok.ravel()[b.ravel()]
        rows += list(a.ravel()[good])
        cols += list(b.ravel()[good])
        cost += [np.hypot(di, dj) * tmap.field.dx] * int(good.sum())
    graph = coo_matrix((cost, (rows, cols)), shape=(nx * ny, nx * ny)).tocsr()
    i, j, _ = tmap.field.triangle_index(*scenario.start[:2])
    gi, gj, _ = tmap.field.triangle_index(*scenario.goal)
    return float(dijkstra(graph, directed=False, indices=index[i, j])[index[gi, gj]])


@pytest.mark.parametrize("seed", SEEDS)
def test_tall_grass_band_blocks_the_straight_line_with_a_longer_way_around(seed):
    scenario, world = _world("tall_grass", seed)
    distance = _distance(scenario)
    assert 35.0 <= distance <= 45.0
    s = np.linspace(0.0, 1.0, 400)
    xs = scenario.start[0] + s * (scenario.goal[0] - scenario.start[0])
    ys = scenario.start[1] + s * (scenario.goal[1] - scenario.start[1])
    crossing = np.mean(world.terrain_type_at(xs, ys) == "tall_grass") * distance
    assert crossing > 5.0  # metres of tall grass on the straight line
    around = _shortest_path_avoiding(world, scenario, "tall_grass")
    assert 1.08 * distance < around < 1.6 * distance
    rocks = world.obstacles.rocks
    assert len(rocks) >= 3
    for rock in rocks:  # hidden: in the grass, at least 2 m (minus a grid cell) from its edge
        assert world.terrain_type_at(*rock.center[:2]) == "tall_grass"
        assert world.terrain_map.depth_inside("tall_grass", *rock.center[:2]) >= 2.0 - 0.3
        assert rock.height_above_ground > 0.12
    tufts = world.grass_layouts[0]
    assert len(tufts) > 400 and np.all((tufts.height >= 0.6) & (tufts.height <= 1.2))


@pytest.mark.parametrize("seed", SEEDS)
def test_test_forest_is_unseen(seed):
    scenario, world = _world("forest", seed)
    assert 18.0 <= _distance(scenario) <= 22.0
    counts = world.terrain_map.type_counts()
    unseen = {t for t in counts if not TERRAIN_TYPES[t].in_training}
    assert unseen == {"leaf_litter", "wood_chips"}
    assert max(counts, key=counts.get) == "leaf_litter"
    obstacles = world.obstacles
    assert {t.look for t in obstacles.trees} == {"bark_birch"}  # not the training bark
    assert obstacles.logs and {log.look for log in obstacles.logs} == {"log_mossy"}
    assert len(obstacles.branches) >= 5 and obstacles.rocks
    trees = np.array([t.position[:2] for t in obstacles.trees])
    gaps = np.hypot(*(trees[:, None] - trees[None]).transpose(2, 0, 1))
    assert np.min(gaps + 1e3 * np.eye(len(trees))) >= 2.4


@pytest.mark.slow
@pytest.mark.parametrize("name", TRAINING + TESTS + EXPLORATION)
def test_every_scenario_drives(name):
    """Each shipped diagram, with its own controller and sensors, runs 3 s: the robot moves
    towards its goal and stays upright."""
    spec = load(name)
    result = Simulate(spec, duration=3.0)
    pose = result.logs["true_pose"]
    assert pose[-1, 0] - pose[0, 0] > 0.8
    assert np.max(np.abs(pose[:, 3:5])) < 0.4
