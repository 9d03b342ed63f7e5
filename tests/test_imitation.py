"""Closed-loop imitation (issue 35): every goal bearing in the data, the teacher's goal as the
model's input, the competence table (each learned policy against its teacher)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from nauts_drake.data.samples import TeacherGoals
from nauts_drake.evaluation.competence import CompetenceRows, FormatCompetence
from nauts_drake.jobs.collect import (
    CollectionError,
    PlanEpisode,
    _CheckResumedSettings,
)
from nauts_drake.prediction.train import GoalReach, TeacherGoalInput
from nauts_drake.world.terrain_types import TRAINING_SCENARIOS

TERRAINS = tuple(TRAINING_SCENARIOS)


def _GoalBearing(plan) -> float:
    """The goal's bearing seen from the planned start pose (rad, in (-pi, pi])."""
    sx, sy, yaw = plan.start
    d = math.atan2(plan.goal[1] - sy, plan.goal[0] - sx) - yaw
    return math.atan2(math.sin(d), math.cos(d))


def test_the_full_circle_draw_puts_goals_in_every_bearing_sector():
    bearings = [_GoalBearing(PlanEpisode("MaxSpeed", TERRAINS, e, 0, "full"))
                for e in range(48)]
    counts, _ = np.histogram(bearings, bins=8, range=(-math.pi, math.pi))
    assert counts.min() >= 1, counts  # every 45-degree sector, the goal behind included
    assert max(abs(b) for b in bearings) > 2.7
    narrow = [_GoalBearing(PlanEpisode("MaxSpeed", TERRAINS, e, 0, "narrow"))
              for e in range(48)]
    assert max(abs(b) for b in narrow) < 1.0  # today's draw: the goal nearly ahead


def test_the_two_draws_share_worlds_and_goals_and_only_the_training_terrains():
    for e in range(12):
        full = PlanEpisode("NoBias", TERRAINS, e, 3, "full")
        narrow = PlanEpisode("NoBias", TERRAINS, e, 3, "narrow")
        assert (full.world_seed, full.goal, full.terrain) == (
            narrow.world_seed, narrow.goal, narrow.terrain)
        assert full.terrain in TRAINING_SCENARIOS
    assert not {"tall_grass", "leaf_litter", "mud"} & set(TRAINING_SCENARIOS)
    with pytest.raises(CollectionError, match="--bearing"):
        PlanEpisode("NoBias", TERRAINS, 0, 3, "sideways")


def test_a_collection_made_before_the_setting_resumes_only_as_narrow(tmp_path):
    settings = {"policies": ["MaxSpeed"], "terrains": ["concrete"], "samples_per_policy": 10,
                "seed": 0, "dt": 0.2, "horizon": 9, "overrides": []}
    path = tmp_path / "collection.json"
    path.write_text(json.dumps(settings))  # no "bearing": written before it existed
    _CheckResumedSettings(path, {**settings, "bearing": "narrow"})
    with pytest.raises(CollectionError, match="--bearing narrow there, full here"):
        _CheckResumedSettings(path, {**settings, "bearing": "full"})


def test_a_sighted_teacher_is_asked_of_every_style_and_kept_on_resume(tmp_path):
    """`--teacher-sight camera` reaches every plan a demonstrator makes (NoBias's four styles
    too, and DAgger's teacher); a folder collected with one sight does not resume with the
    other; an unknown sight is refused before any work."""
    from nauts_drake.jobs.collect import Collect, DaggerSettings, EpisodeSpecYaml
    from nauts_drake.spec.demonstrators import Dagger, MaxSpeed, NoBias, WithSight
    from nauts_drake.spec.diagram import DiagramSpec

    sighted = WithSight(NoBias(), "camera")
    assert [style.avoid.sight for style in (sighted.max_speed, sighted.obstacle_avoidance,
                                            sighted.min_steering, sighted.adaptive_maneuvers)
            ] == ["camera"] * 4
    assert NoBias().max_speed.avoid.sight == "all"  # a copy: the default is untouched
    assert WithSight(MaxSpeed(), "camera").avoid.sight == "camera"
    assert WithSight(Dagger(), "camera") == Dagger()  # not a demonstrator: as it is
    with pytest.raises(ValueError, match="sight 'x'"):
        WithSight(MaxSpeed(), "x")

    from pydrake.common.yaml import yaml_load_typed

    plan = PlanEpisode("NoBias", TERRAINS, 0, 0, "full")
    spec = yaml_load_typed(schema=DiagramSpec,
                           data=EpisodeSpecYaml(plan, 0.2, teacher_sight="camera"))
    assert spec.controller.min_steering.avoid.sight == "camera"
    spec = yaml_load_typed(schema=DiagramSpec, data=EpisodeSpecYaml(
        plan, 0.2, dagger=DaggerSettings("models/policies"), teacher_sight="camera"))
    assert spec.controller.teacher_sight == "camera"

    settings = {"policies": ["MaxSpeed"], "terrains": ["concrete"], "samples_per_policy": 10,
                "seed": 0, "dt": 0.2, "horizon": 9, "overrides": [], "bearing": "full"}
    path = tmp_path / "collection.json"
    path.write_text(json.dumps(settings))  # written before the setting: the whole map
    _CheckResumedSettings(path, {**settings, "teacher_sight": "all"})
    with pytest.raises(CollectionError, match="--teacher-sight all there, camera here"):
        _CheckResumedSettings(path, {**settings, "teacher_sight": "camera"})
    with pytest.raises(CollectionError, match="--teacher-sight sideways"):
        Collect(["max_speed"], ["concrete"], 10, tmp_path / "out", progress=False,
                teacher_sight="sideways")
    from nauts_drake.jobs.dagger import DaggerConfig, DaggerError, DaggerRounds

    with pytest.raises(DaggerError, match="--teacher-sight sideways"):
        DaggerRounds(DaggerConfig(policies=["max_speed"], data=[], start="models/policies",
                                  out=str(tmp_path / "rounds"), teacher_sight="sideways"))
    assert not (tmp_path / "out").exists() and not (tmp_path / "rounds").exists()


def test_the_teacher_goal_is_the_goal_seen_from_the_robot():
    poses = np.array([[0.0, 0.0, math.pi / 2], [1.0, 1.0, 0.0], [3.0, 0.0, 0.0]])
    goals = TeacherGoals(poses, np.array([0.0, 5.0]))
    np.testing.assert_allclose(goals[0], [5.0, 0.0], atol=1e-12)  # ahead
    np.testing.assert_allclose(goals[1], [-1.0, 4.0], atol=1e-12)  # to the left, behind
    np.testing.assert_allclose(goals[2], [-3.0, 5.0], atol=1e-12)
    assert TeacherGoals(np.zeros((0, 3)), np.zeros(2)).shape == (0, 2)


def test_the_teacher_goal_input_is_clipped_to_the_reach_and_keeps_the_hindsight_goal():
    data = {"goal": np.array([[1.0, 0.0], [0.5, 0.5], [2.0, 0.0], [0.0, 0.1]]),
            "teacher_goal": np.array([[10.0, 0.0], [-6.0, 8.0], [0.3, 0.0], [0.0, -4.0]])}
    reach = GoalReach(data)
    assert reach == pytest.approx(np.percentile([1.0, math.sqrt(0.5), 2.0, 0.1], 95))
    out = TeacherGoalInput(data, reach)
    np.testing.assert_array_equal(out["hindsight_goal"], data["goal"])
    np.testing.assert_allclose(np.linalg.norm(out["goal"][[0, 1, 3]], axis=1), reach)
    np.testing.assert_allclose(out["goal"][1] / reach, [-0.6, 0.8])  # the bearing kept
    np.testing.assert_allclose(out["goal"][2], [0.3, 0.0])  # shorter than the reach: as is


def _Trial(method: str, course: int, success: bool, failure: str | None = None,
           time_s: float = 20.0, distance: float = 15.0) -> dict:
    return {"method": method, "course": course, "seed": course, "reached_goal": success,
            "failure": None if success else failure, "time_s": time_s,
            "distance_m": distance, "score": 0.5 if success else 0.0, "error": ""}


def test_the_competence_ratio_pairs_a_learned_policy_with_its_own_teacher():
    trials = [_Trial("demo_min_steering", c, c != 4) for c in range(10)]
    trials += [_Trial("alone_MinSteering", c, c < 4, "off_terrain" if c < 8 else "stuck")
               for c in range(10)]
    trials += [_Trial("alone_MinSteering@new", c, c != 3, "stuck") for c in range(10)]
    trials.append(_Trial("alone_MinSteering", 11, True))  # no teacher trial: not a pair
    sections = [{"method": m, "course": c, "seed": c, "type": "gravel", "entered": True,
                 "crossed": ok} for m, c, ok in (("demo_min_steering", 0, True),
                                                ("alone_MinSteering", 0, False))]
    (row,) = CompetenceRows(trials, sections)
    assert (row.pairs, row.learned_successes, row.teacher_successes) == (10, 4, 9)
    assert row.ratio == pytest.approx(4 / 9)
    assert (row.only_teacher, row.only_learned, row.off_edge) == (5, 0, 4)
    assert row.learned_failures == {"off_terrain": 4, "stuck": 2}
    assert row.sections == {"gravel": ((0, 1), (1, 1))}
    (retrained,) = CompetenceRows(trials, sections, "new")
    assert retrained.learned == "alone_MinSteering@new" and retrained.ratio == pytest.approx(1.0)
    assert (retrained.only_teacher, retrained.only_learned) == (1, 1)
    table = FormatCompetence([row, retrained])
    assert "| alone_MinSteering | 10 | 4/10" in table and "0.44" in table
    # A variant's rows (the stall recovery), against the plain teacher or the teacher's variant.
    trials += [_Trial("alone_MinSteering+recovery", c, c < 6, "stuck") for c in range(10)]
    trials += [_Trial("demo_min_steering+recovery", c, True) for c in range(10)]
    (plain_teacher,) = CompetenceRows(trials, sections, "shipped+recovery")
    assert plain_teacher.learned == "alone_MinSteering+recovery"
    assert plain_teacher.ratio == pytest.approx(6 / 9)
    (same_help,) = CompetenceRows(trials, sections, "+recovery", teacher_variant="recovery")
    assert same_help.teacher == "demo_min_steering+recovery"
    assert same_help.ratio == pytest.approx(6 / 10)


def test_the_competence_method_set_expands_to_the_learned_rows_and_their_teachers():
    from nauts_drake.jobs.bench import COMPETENCE, ExpandMethods

    rows = ExpandMethods(["competence"])
    assert rows == list(COMPETENCE) and len(rows) == 10
    on_set = ExpandMethods(["competence@x", "gotogoal"])
    assert on_set[:5] == [f"{m}@x" for m in COMPETENCE[:5]]
    assert on_set[5:10] == list(COMPETENCE[5:]) and on_set[-1] == "gotogoal"
    both = ExpandMethods(["competence", "competence@x"])  # the demonstrators once
    assert len(both) == 15 and both[10:] == [f"{m}@x" for m in COMPETENCE[:5]]
    assert ExpandMethods(["nauts", "nauts"]) == ["nauts", "nauts"]  # refused by RunBench


def test_a_folder_of_the_five_model_files_is_a_model_set(tmp_path):
    from nauts_drake.jobs.bench import POLICIES, ModelSets, _ModelSetMethods

    for name, count in (("complete", 5), ("partial", 4)):
        (tmp_path / name).mkdir()
        for policy in POLICIES[:count]:
            (tmp_path / name / f"{policy}.npz").write_bytes(b"")
    assert ModelSets(tmp_path) == ["complete"]
    methods = {m.name: m for m in _ModelSetMethods("complete")}
    assert set(methods) == {"nauts@complete", "uniform_blend@complete",
                            *(f"alone_{p}@complete" for p in POLICIES)}
    assert methods["alone_NoBias@complete"].overrides == (
        "controller=!Nauts {policies: [models/policies/complete/NoBias.npz]}",)


def _DaggerTask(tmp_path, name: str, dagger, policy: str = "MaxSpeed"):
    from nauts_drake.jobs.collect import EpisodeTask

    return EpisodeTask(policy, ("concrete",), 0, 0, 0.2, 9, tmp_path / name,
                       ("scenario.time_limit=4.6",), "full", dagger)


def test_a_dagger_label_is_the_demonstrators_own_sample_on_its_own_states(tmp_path):
    """With beta = 1 the demonstrator drives the whole episode: each fork must repeat the run,
    so every label (the next T commands, the states they lead to, the hindsight goal) equals
    the sample the demonstration's own logs give at that time."""
    from nauts_drake.data.shards import ReadShard
    from nauts_drake.jobs.collect import DaggerSettings, RunEpisode

    dagger = _DaggerTask(tmp_path, "dagger.npz", DaggerSettings("models/policies", 1.0, 4))
    demo = _DaggerTask(tmp_path, "demo.npz", None)
    RunEpisode(dagger)
    RunEpisode(demo)
    labels, own = ReadShard(dagger["path"]).arrays, ReadShard(demo["path"]).arrays
    np.testing.assert_allclose(labels["time"], [0.2, 1.0, 1.8, 2.6])  # every 4th, full T
    rows = np.searchsorted(np.round(own["time"], 6), np.round(labels["time"], 6))
    for key in ("goal", "states", "true_states", "actions", "bumpiness", "observation",
                "estimated_state", "command"):
        np.testing.assert_array_equal(labels[key], own[key][rows], err_msg=key)
    assert not labels["stuck"].any() and not labels["flipped"].any()
    assert "!Dagger" in ReadShard(dagger["path"]).meta.spec_yaml


def test_a_dagger_episode_with_the_learner_driving_is_labelled_by_the_teacher(tmp_path):
    """beta = 0: the learner drives, so the robot's states are the learner's, and the labels
    the teacher's from there (they differ from the learner's own commands)."""
    from nauts_drake.data.shards import ReadShard
    from nauts_drake.jobs.collect import DaggerSettings, RunEpisode

    task = _DaggerTask(tmp_path, "learner.npz", DaggerSettings("models/policies", 0.0, 3),
                       "MinSteering")
    summary = RunEpisode(task)
    shard = ReadShard(task["path"]).arrays
    assert summary["samples"] == len(shard["time"]) >= 3
    assert np.all(np.isfinite(shard["actions"])) and np.all(np.isfinite(shard["states"]))
    # MinSteering's own law: 0.75 m/s always (the label), whatever the learner drove
    np.testing.assert_allclose(shard["actions"][:, 1:, 0], 0.75, atol=1e-9)


def test_dagger_refuses_unseen_terrains_and_learners_that_do_not_fit(tmp_path):
    import shutil

    from nauts_drake.jobs.collect import Collect, CollectionError, DaggerSettings
    from nauts_drake.prediction.model_file import ModelFile, ReadModelFile, WriteModelFile

    kwargs = dict(policies=["max_speed"], samples=10, progress=False, out=tmp_path / "out")
    good = DaggerSettings("models/policies", 0.5, 2)
    with pytest.raises(CollectionError, match="tall_grass: DAgger drives only on the training"):
        Collect(terrains=["tall_grass"], dagger=good, **kwargs)
    with pytest.raises(CollectionError, match="no MaxSpeed.npz"):
        Collect(terrains=["concrete"], dagger=DaggerSettings(str(tmp_path), 0.5), **kwargs)
    shipped = ReadModelFile("models/policies/MaxSpeed.npz")
    folder = tmp_path / "other_horizon"
    folder.mkdir()
    WriteModelFile(folder / "MaxSpeed.npz", ModelFile(
        {k: v for k, v in shipped.header.items() if k not in ("format", "version")},
        shipped.arrays))
    with pytest.raises(CollectionError, match=r"MaxSpeed.npz: a learner of horizon T 9 \(the "
                       r"collection's: 5\)"):
        Collect(terrains=["concrete"], dagger=DaggerSettings(str(folder), 0.5), horizon=5,
                **kwargs)
    shutil.copy(folder / "MaxSpeed.npz", folder / "NoBias.npz")
    with pytest.raises(CollectionError, match="NoBias.npz: a learner of policy MaxSpeed"):
        Collect(terrains=["concrete"], dagger=DaggerSettings(str(folder), 0.5),
                **{**kwargs, "policies": ["no_bias"]})
    narrow = {**shipped.arrays,
              "inducing_observations": shipped.arrays["inducing_observations"][..., :16]}
    WriteModelFile(folder / "MaxSpeed.npz", ModelFile(
        {k: v for k, v in shipped.header.items() if k not in ("format", "version")}, narrow))
    with pytest.raises(CollectionError, match=r"MaxSpeed.npz: a learner of observation "
                       r"\(4, 24, 16\) \(the collection's: \(4, 24, 32\)\)"):
        Collect(terrains=["concrete"], dagger=DaggerSettings(str(folder), 0.5), **kwargs)
    with pytest.raises(CollectionError, match="--beta 1.5"):
        Collect(terrains=["concrete"], dagger=DaggerSettings("models/policies", 1.5), **kwargs)
    assert not (tmp_path / "out").exists()  # refused before any episode


def test_a_dagger_round_on_chosen_terrains_keeps_to_the_training_ones(tmp_path, capsys):
    from nauts_drake.cli import main

    data = tmp_path / "demos"
    data.mkdir()
    (data / "split.json").write_text('{"validation": {}}')  # refused before it is read
    code = main(["dagger", "--policy", "max_speed", "--data", str(data), "--start",
                 "models/policies", "--terrain", "large_rocks", "tall_grass", "--rounds", "1",
                 "--out", str(tmp_path / "out"), "--quiet"])
    error = capsys.readouterr().err.strip()
    assert code == 2 and len(error.splitlines()) == 1
    assert "--terrain tall_grass: DAgger drives only on the training terrains" in error
    assert not (tmp_path / "out").exists()


def test_a_learner_with_observation_features_fits_the_collections_observation(tmp_path):
    """Its kernel reads 5 channels, the camera gives 4: it is checked by what it reads; a start
    set whose learners compute different features is refused, naming them."""
    from nauts_drake.jobs.collect import CheckLearners, DaggerSettings
    from nauts_drake.jobs.dagger import DaggerError, LearnerFeatures
    from nauts_drake.prediction.features import FeatureCamera
    from nauts_drake.prediction.model_file import ModelFile, ReadModelFile, WriteModelFile

    shipped = ReadModelFile("models/policies/bc/MaxSpeed.npz")  # a model without features
    header = {k: v for k, v in shipped.header.items() if k not in ("format", "version")}
    inducing = shipped.arrays["inducing_observations"]
    featured = {**shipped.arrays,
                "inducing_observations": np.concatenate([inducing, inducing[:, 3:]], axis=1),
                "observation_mean": np.append(shipped.arrays["observation_mean"], 0.05),
                "observation_std": np.append(shipped.arrays["observation_std"], 0.1)}
    WriteModelFile(tmp_path / "MaxSpeed.npz", ModelFile(
        {**header, "observation_features": ["steepness"], "feature_camera": FeatureCamera()},
        featured))
    CheckLearners(DaggerSettings(str(tmp_path), 0.5), ["MaxSpeed"], 0.2, 9, "concrete")
    assert LearnerFeatures(tmp_path, ["MaxSpeed"]) == ["steepness"]
    WriteModelFile(tmp_path / "NoBias.npz", ModelFile({**header, "policy": "NoBias"},
                                                       shipped.arrays))
    with pytest.raises(DaggerError, match="compute different observation features"):
        LearnerFeatures(tmp_path, ["MaxSpeed", "NoBias"])


@pytest.mark.slow
def test_a_dagger_round_aggregates_retrains_and_resumes(tmp_path, monkeypatch):
    """One round on one terrain: DAgger samples collected with the shipped learner, split,
    trained with the demonstrations into a whole model set with its card; a round stopped after
    its collection resumes without driving again, and a finished one is kept as it is."""
    import nauts_drake.jobs.train as train_job
    from nauts_drake.data.dataset import WriteSplit
    from nauts_drake.jobs.collect import Collect
    from nauts_drake.jobs.dagger import DaggerConfig, DaggerRounds

    Collect(["max_speed"], ["concrete"], samples=100, out=tmp_path / "demos", seed=1,
            progress=False)
    WriteSplit(tmp_path / "demos", 0.5, 0)
    config = DaggerConfig(policies=["max_speed"], data=[str(tmp_path / "demos")],
                          start="models/policies", out=str(tmp_path / "dagger"), rounds=1,
                          samples=15, beta=0.5, label_every=4, steps=2, inducing=16,
                          competence=False, models_root=str(tmp_path / "sets"),
                          terrains=["concrete"], teacher_sight="camera")
    real_train = train_job.TrainPolicies

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(train_job, "TrainPolicies", stopped)
    with pytest.raises(KeyboardInterrupt):
        DaggerRounds(config, progress=False)
    shards = sorted((tmp_path / "dagger" / "round1" / "data" / "MaxSpeed").glob("*.npz"))
    assert shards and sum(np.load(p)["time"].shape[0] for p in shards) >= 15
    stamps = {p: p.stat().st_mtime_ns for p in shards}
    monkeypatch.setattr(train_job, "TrainPolicies", real_train)
    (card,) = DaggerRounds(config, progress=False)
    assert {p: p.stat().st_mtime_ns for p in shards} == stamps  # not driven again
    model_set = tmp_path / "sets" / "dagger_r1"
    assert sorted(p.name for p in model_set.glob("*.npz")) == sorted(
        f"{p}.npz" for p in ("AdaptiveManeuvers", "MaxSpeed", "MinSteering", "NoBias",
                             "ObstacleAvoidance"))
    policy = card["policies"]["MaxSpeed"]
    assert card["round"] == 1 and card["beta"] == 0.5 and policy["dagger_samples_this_round"] >= 15
    assert card["terrains"] == ["concrete"] and card["teacher_sight"] == "camera"
    recorded = json.loads((tmp_path / "dagger" / "round1" / "data" / "collection.json")
                          .read_text())
    assert recorded["teacher_sight"] == "camera"
    assert sum(policy["bearing_histogram"]) == policy["train_samples"]
    assert json.loads((model_set / "card.json").read_text()) == card
    before = (model_set / "MaxSpeed.npz").read_bytes()
    DaggerRounds(config, progress=False)
    assert (model_set / "MaxSpeed.npz").read_bytes() == before


def test_the_goal_bearing_histogram_counts_every_sample_of_every_policy(tmp_path):
    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.data.dataset import FormatGoalBearings, GoalBearings, PlotGoalBearings
    from nauts_drake.data.shards import ARRAYS, Shard, ShardMeta, WriteShard
    from nauts_drake.jobs.collect import DIAGRAMS
    from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec

    spec = yaml_dump_typed(LoadDiagramSpec(DIAGRAMS / "concrete.yaml",
                                           ["scenario.goal=[5.0, 1.0]"]), schema=DiagramSpec)
    for policy, yaw in (("MaxSpeed", 0.0), ("MinSteering", math.pi)):
        arrays = {key: np.zeros(tuple(3 if d == "S" else {"T": 9, "C": 4, "H": 24, "W": 32}.get(
            d, d) for d in shape), dtype) for key, (shape, dtype) in ARRAYS.items()}
        arrays["estimated_state"][:, 2] = yaw
        meta = ShardMeta(policy=policy, terrain="concrete", episode=0, seed=0, world_seed=1,
                         dt=0.2, horizon=9, terrain_types=["concrete"], verdict="goal",
                         samples=3, sim_time=2.4, project_version="test", spec_yaml=spec)
        WriteShard(tmp_path / "d" / policy / "concrete_e00000.npz", Shard(meta, arrays))
    counts = GoalBearings([tmp_path / "d"])
    assert counts[(str(tmp_path / "d"), "MaxSpeed")] == [0, 0, 0, 0, 3, 0, 0, 0]  # ahead
    assert counts[(str(tmp_path / "d"), "MinSteering")] == [3, 0, 0, 0, 0, 0, 0, 0]  # behind
    assert "| MaxSpeed | 3 | 0.0 | 0.0 | 0.0 | 0.0 | 100.0 |" in FormatGoalBearings(counts)
    PlotGoalBearings(counts, tmp_path / "bearings.png")
    assert (tmp_path / "bearings.png").read_bytes()[:4] == b"\x89PNG"


def test_bench_competence_reads_the_committed_records(capsys, tmp_path):
    """The competence table from the records run 5 left on `test` (docs/benchmark.md): NoBias
    alone, with the behaviour-cloned models shipped then (now the set bc), 32/40 against its
    demonstrator's 35/40; a folder without records is refused."""
    from nauts_drake.cli import main
    from tests.conftest import REPO

    assert main(["bench", "competence", str(REPO / "results" / "bench" / "test-v4"),
                 "--models", "bc"]) == 0
    out = capsys.readouterr().out
    assert "| alone_NoBias@bc | 40 | 32/40 [0.65, 0.90] | 35/40 [0.74, 0.95] | 0.91 |" in out
    assert main(["bench", "competence", str(tmp_path)]) == 2
    assert "not a records folder" in capsys.readouterr().err


def test_two_model_sets_are_compared_on_the_pairs_both_ran():
    from nauts_drake.evaluation.competence import CompareSets, FormatSetComparison

    trials = [_Trial("alone_MinSteering", c, c < 3, "off_terrain") for c in range(8)]
    trials += [_Trial("alone_MinSteering@new", c, c != 0) for c in range(6)]
    (row,) = CompareSets(trials, "", "new")
    assert (row.pairs, row.first_successes, row.second_successes) == (6, 3, 5)
    assert (row.only_first, row.only_second) == (1, 3)
    assert row.score_difference[0] == pytest.approx((5 - 3) * 0.5 / 6)
    assert "| MinSteering (shipped -> new) | 6 | 3 / 5 | 1 / 3 |" in FormatSetComparison([row])


def test_the_rounds_stop_when_the_competence_stops_rising_round_0_included():
    """Round 0 is the start set's competence on `dev` (from the committed records): DAgger's
    round 1 on `dev-v4` gave 0.754 against the start's 0.760, so the rounds stop after it."""
    from nauts_drake.jobs.dagger import DaggerConfig, StartRatio, StoppedRising
    from tests.conftest import REPO

    def Config(start: str) -> DaggerConfig:
        return DaggerConfig(policies=["max_speed"], data=["unused"], start=start,
                            out="unused", records=str(REPO / "results" / "bench"),
                            models_root=str(REPO / "models" / "policies"))

    start = StartRatio(Config(str(REPO / "models" / "policies" / "full_teacher")))
    first = StartRatio(Config(str(REPO / "models" / "policies" / "dagger_r1")))
    assert start == pytest.approx(0.760, abs=5e-4) and first == pytest.approx(0.754, abs=5e-4)
    assert StoppedRising([start, first])
    assert not StoppedRising([start]) and not StoppedRising([None, first])
    assert not StoppedRising([0.70, 0.75])
    assert StartRatio(Config("/somewhere/else")) is None  # not a model set: no round 0
