"""BADGR and LaND: self-supervised labels, the AUC, the model files, the shipped models'
held-out quality, and (slow) closed-loop drives at their fixed speed."""

from __future__ import annotations

import dataclasses as dc
import json

import numpy as np
import pytest
import torch

from nauts_drake.baselines.events.model import EventNet, ReadEventModel, WriteEventModel
from nauts_drake.baselines.events.training import Auc, EventTargets
from nauts_drake.io import UserInputError

from .conftest import DIAGRAMS, REPO

MODELS = REPO / "models" / "baselines"


def _Episodes() -> dict[str, np.ndarray]:
    """Two episodes of 12 samples; a collision at sample 6 of the first."""
    n = 24
    collision = np.zeros(n, bool)
    collision[6] = True
    return {"observation": np.zeros((n, 4, 24, 32), np.uint8),
            "actions": np.ones((n, 9, 2), np.float32), "states": np.ones((n, 9, 3), np.float32),
            "collision": collision, "stuck": np.zeros(n, bool), "flipped": np.zeros(n, bool),
            "bumpiness": np.arange(n, dtype=np.float32),
            "time": np.tile(np.arange(12) * 0.2, 2).astype(np.float32),
            "episode": np.repeat([0, 1], 12), "terrain": np.full(n, "gravel")}


def test_event_labels_accumulate_within_an_episode():
    targets = EventTargets(_Episodes(), "badgr", horizon=8)
    assert len(targets["commands"]) == 2 * (12 - 8)  # no window crosses an episode's end
    events = targets["events"][..., 0]
    # Sample 0 sees the collision at sample 6 from step 6 on; sample 3 from step 3 on.
    np.testing.assert_array_equal(events[0], [0, 0, 0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(events[3], [0, 0, 1, 1, 1, 1, 1, 1])
    assert not events[4:].any()  # the second episode has none
    np.testing.assert_array_equal(targets["bumpiness"][0], np.arange(1, 9))


def test_front_collision_label_keeps_the_contacts_the_camera_sees():
    from nauts_drake.data.labels import FOOTPRINT, FootprintTouches
    from nauts_drake.world.obstacles import ObstacleLayout, Tree

    trunk = ObstacleLayout(trees=[Tree((2.0, 0.0, 0.0), 0.2, 6.0, "bark_brown")])
    touching = FOOTPRINT[0] + 0.2 + 0.02  # centre to trunk axis at the bumper, 2 cm apart
    poses = np.array([
        [2.0 - touching, 0.0, 0.0],                     # driving into it: front
        [2.0 + touching, 0.0, np.pi],                   # the same, the other way round
        [2.0 + touching, 0.0, 0.0],                     # backing into it: rear
        [2.0, -(FOOTPRINT[1] + 0.22), 0.0],             # beside the flank
        [2.0, -(FOOTPRINT[1] + 0.22), np.pi / 2],       # turned to face it
        [2.0 - touching - 0.5, 0.0, 0.0],               # 0.5 m short of it: no contact
    ])
    np.testing.assert_array_equal(FootprintTouches(trunk, poses),
                                  [True, True, True, True, True, False])
    np.testing.assert_array_equal(FootprintTouches(trunk, poses, front_only=True),
                                  [True, True, False, False, True, False])


@pytest.mark.slow
def test_collision_labels_recomputed_from_a_shard_match_the_collectors(tmp_path):
    """The world rebuilt from a shard's spec (no plant) gives the collector's own label back."""
    from nauts_drake.data.labels import EpisodeCollisions
    from nauts_drake.data.shards import ReadShard
    from nauts_drake.jobs.collect import Collect

    Collect(["random_explorer"], ["trunks_train"], samples=40, out=tmp_path, seed=4,
            progress=False)
    shards = [ReadShard(p) for p in sorted(tmp_path.glob("RandomExplorer/*.npz"))]
    assert any(shard.arrays["collision"].any() for shard in shards), "no contact to compare"
    for shard in shards:
        again = EpisodeCollisions(shard, front_only=False)
        np.testing.assert_array_equal(again, shard.arrays["collision"])
        assert not (EpisodeCollisions(shard, front_only=True) & ~again).any()
    # a shard written before `keep_clear_mode` existed was drawn with `redraw`, and is read so
    from pydrake.common.yaml import yaml_load_typed

    from nauts_drake.data.labels import FootprintTouches
    from nauts_drake.spec.diagram import DiagramSpec
    from nauts_drake.world.world import PatchworkObstacles

    shard = next(s for s in shards if s.arrays["collision"].any())
    assert "keep_clear_mode: remove" in shard.meta.spec_yaml
    text = shard.meta.spec_yaml.replace("keep_clear_mode: remove", "")
    old = dc.replace(shard, meta=dc.replace(shard.meta, spec_yaml=text))
    scenario = yaml_load_typed(schema=DiagramSpec, data=text).scenario
    scenario.terrain.keep_clear_mode = "redraw"
    redrawn = PatchworkObstacles(scenario)
    assert redrawn != PatchworkObstacles(yaml_load_typed(schema=DiagramSpec, data=text).scenario)
    planar = shard.arrays["true_pose"][:, [0, 1, 5]].astype(float)
    np.testing.assert_array_equal(EpisodeCollisions(old, front_only=False),
                                  FootprintTouches(redrawn, planar))


def test_auc_is_the_rank_statistic():
    metrics = pytest.importorskip("sklearn.metrics")
    rng = np.random.default_rng(0)
    labels = rng.random(500) < 0.1
    scores = rng.random(500) + labels * 0.5
    assert Auc(scores, labels) == pytest.approx(metrics.roc_auc_score(labels, scores))
    assert Auc(scores, np.zeros(500, bool)) is None


def test_model_files_round_trip_and_name_what_is_wrong(tmp_path):
    net = EventNet("land")
    path = tmp_path / "land.npz"
    WriteEventModel(path, net, {"stats": {}})
    _, again = ReadEventModel(path, "land")
    o, c = torch.zeros(1, 4, 24, 32), torch.zeros(3, 8, 2)
    with torch.no_grad():
        torch.testing.assert_close(again.Roll(again.Encode(o), c), net.Roll(net.Encode(o), c))
    with pytest.raises(UserInputError, match="a land model, not a badgr one"):
        ReadEventModel(path, "badgr")
    with pytest.raises(UserInputError, match="no such model file"):
        ReadEventModel(tmp_path / "none.npz", "land")
    path.write_bytes(path.read_bytes()[:300])
    with pytest.raises(UserInputError, match="truncated"):
        ReadEventModel(path, "land")


@pytest.mark.parametrize("kind", ["badgr", "land"])
def test_shipped_models_predict_events_better_than_chance(kind):
    header, _ = ReadEventModel(MODELS / f"{kind}.npz", kind)
    held = header["held_out"]
    assert held["samples"] > 2000 and held["auc"] > 0.7
    # m, after 1.6 s: standing still would be off by the 1.28 m driven at 0.8 m/s
    assert held["rmse_position_T"] < 0.5
    if kind == "badgr":
        assert held["rmse_bumpiness"] < held["rmse_bumpiness_mean"]
        assert held["bumpiness_correlation"] > 0.15


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["badgr", "land"])
def test_fixed_speed_and_reaches_the_goal_on_rough_goto(kind, tmp_path, capsys):
    from nauts_drake.cli import main

    logs = tmp_path / "logs.npz"
    assert main(["simulate", str(DIAGRAMS / "rough_goto.yaml"), "--controller", kind,
                 "--logs", str(logs)]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["reached_goal"]
    v = np.load(logs)["twist_command"][:, 0]
    moving = v[v > 0]
    np.testing.assert_allclose(moving[: len(moving) * 9 // 10], 0.8, atol=1e-9)


def test_training_pools_datasets_and_policies_and_names_what_is_missing(tmp_path):
    from nauts_drake.data.dataset import WriteSplit
    from nauts_drake.data.shards import WriteShard
    from nauts_drake.jobs.train_baseline import TrainEvents, _Pooled

    from .test_data import _Shard

    demos, explore = tmp_path / "demos", tmp_path / "explore"
    for folder, policy in ((demos, "MaxSpeed"), (demos, "MinSteering"),
                           (explore, "RandomExplorer")):
        for episode in range(5):
            WriteShard(folder / policy / f"gravel_e{episode:05d}.npz",
                       _Shard(size=14, episode=episode, terrain="gravel", policy=policy))
        WriteSplit(folder, 0.2, seed=0)
    both = [demos, explore]
    everything = _Pooled(both, "train", ("command", "episode", "terrain"))
    assert len(everything["command"]) == 3 * 4 * 14  # 4 of 5 episodes of 3 policies train
    # episodes stay apart across policies and datasets (the windows never cross them)
    assert len(np.unique(np.char.add(everything["terrain"], everything["episode"].astype(str)))
               ) == 12
    only = _Pooled(both, "train", ("command",), ["random_explorer"])
    assert len(only["command"]) == 4 * 14
    with pytest.raises(UserInputError, match="NoBias"):
        _Pooled(both, "train", ("command",), ["no_bias"])
    with pytest.raises(UserInputError, match="no such dataset"):
        _Pooled([tmp_path / "nowhere"], "train")
    report = TrainEvents("land", both, tmp_path / "land.npz", epochs=1, progress=False)
    header, _ = ReadEventModel(tmp_path / "land.npz", "land")
    assert header["data"]["policies"] == ["MaxSpeed", "MinSteering", "RandomExplorer"]
    assert header["data"]["train_samples"] == 3 * 4 * (14 - 8)  # windows inside episodes
    assert report["samples"] == header["held_out"]["samples"] > 0
    assert header["collision_label"] == "footprint"  # LaND's default: every contact
    TrainEvents("badgr", both, tmp_path / "badgr.npz", epochs=1, progress=False)
    header, _ = ReadEventModel(tmp_path / "badgr.npz", "badgr")
    assert header["collision_label"] == "front"  # BADGR's default: what the camera sees
    with pytest.raises(UserInputError, match="--collision-label side"):
        TrainEvents("badgr", both, tmp_path / "x.npz", progress=False, collision_label="side")


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["badgr", "land"])
def test_avoids_a_trunk_on_the_line_to_the_goal(kind):
    """Trained on random exploration that drives into trunks and rocks, both steer around one
    (the MPPI test's world: seed 1 puts a trunk at (6.3, -0.05), on the straight line to the
    goal) and reach the goal without touching it. LaND at event weight 5, the weight before
    its tuning on the benchmark's `dev` suite: its default there, 1, and 2 drive into this
    trunk, while on `dev` they cross 10 of 12 and 8 of 11 forest sections against 0 of 10 at
    5 (docs/baselines.md, "Tuning on `dev`"). What this test holds is that the model sees the
    trunk and its planner can steer by it."""
    from nauts_drake.data.labels import FootprintTouches
    from nauts_drake.run import Simulate
    from nauts_drake.spec.baselines import Badgr, Land
    from nauts_drake.spec.diagram import DiagramSpec
    from nauts_drake.spec.world import PatchworkTerrain, ScenarioConfig, TerrainPatch, TreeField

    terrain = PatchworkTerrain(size_x=20.0, size_y=14.0, center=[6.0, 0.0], resolution=0.25,
                               base="short_grass",
                               patches=[TerrainPatch(type="forest", center=[6.0, 0.0],
                                                     size=[1.0, 1.0])],
                               trees=[TreeField(ground="forest", density=1.0,
                                                trunk_radius=[0.25, 0.3], min_spacing=0.5)])
    spec = DiagramSpec(scenario=ScenarioConfig(terrain=terrain, goal=[12.0, 0.0],
                                               goal_radius=0.6, time_limit=45.0, seed=1),
                       controller=Badgr() if kind == "badgr" else Land(event_weight=5.0))
    result = Simulate(spec)
    trees = result.world.obstacles.trees
    assert trees and abs(trees[0].position[1]) < 0.2, "a tree must stand in the way"
    assert result.reached_goal, result.Summary()
    planar = result.logs["true_pose"][:, [0, 1, 5]]
    touching = FootprintTouches(result.world.obstacles, planar)  # the collector's own label
    assert not touching.any(), planar[touching][:3]
