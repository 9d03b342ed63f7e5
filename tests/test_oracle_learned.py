"""The learned oracle (issue 36): its table is written from `dev` and refuses `test`, it follows
the policy the table names for the ground ahead, and with one policy everywhere it drives as that
policy alone."""

from __future__ import annotations

import dataclasses as dc
import json
import math
import shutil

import numpy as np
import pytest

from nauts_drake.evaluation.oracle_table import (
    BuildLearnedOracleTable,
    DemonstratorOracleChoices,
)
from nauts_drake.io import AtomicWriteBytes, FileDigest, NpzBytes
from nauts_drake.policies.oracle_table import (
    LearnedOracleTable,
    OracleTableError,
    ReadLearnedOracleTable,
    WriteLearnedOracleTable,
)
from nauts_drake.shipped import ResolveModelPath
from tests.conftest import REPO

DEV = REPO / "results" / "bench" / "dev-v4"
TEST = REPO / "results" / "bench" / "test-v4"
DEV5 = REPO / "results" / "bench" / "dev-v5"


def test_the_table_is_the_qualification_rule_on_the_dev_rows_and_reads_back(tmp_path):
    table = BuildLearnedOracleTable(DEV)
    assert (table.suite, table.generator_version, table.pairs) == ("dev", 4, 30)
    for section_type, by_policy in table.cells.items():
        chosen = by_policy[table.choices[section_type]]
        for crossed, entered, pace in by_policy.values():  # none crosses more, or as often faster
            assert crossed / entered <= chosen[0] / chosen[1]
            if crossed / entered == chosen[0] / chosen[1]:
                assert pace >= chosen[2]
    path = tmp_path / "table.npz"
    WriteLearnedOracleTable(path, table)
    assert ReadLearnedOracleTable(path) == table
    assert table.models["MaxSpeed"] == FileDigest(ResolveModelPath("models/policies/MaxSpeed.npz"))
    shipped = ReadLearnedOracleTable(ResolveModelPath("models/policies/oracle_learned.npz"))
    assert (shipped.choices, shipped.default, shipped.models) == (
        table.choices, table.default, table.models)  # the shipped table is these records'


def test_a_table_from_test_is_refused_when_written_and_when_read(tmp_path):
    folder = tmp_path / "test-v4"
    # A model set's rows, which stay on `test` whichever set is shipped.
    for policy in ("MaxSpeed", "ObstacleAvoidance", "MinSteering", "AdaptiveManeuvers", "NoBias"):
        name = f"alone_{policy}@dagger_rocks_r1"
        shutil.copytree(TEST / name, folder / name)
    with pytest.raises(OracleTableError, match="suite test.*from `dev` only"):
        BuildLearnedOracleTable(folder, "dagger_rocks_r1")
    table = dc.replace(BuildLearnedOracleTable(DEV), suite="test")
    with pytest.raises(OracleTableError, match="from `dev` only"):
        WriteLearnedOracleTable(tmp_path / "t.npz", table)
    header = {"format": "nauts_drake.learned_oracle_table", "version": 1, **dc.asdict(table)}
    AtomicWriteBytes(tmp_path / "t.npz", NpzBytes({"header": np.array(json.dumps(header))}))
    with pytest.raises(OracleTableError, match=r"t\.npz: the table was written from suite `test`"):
        ReadLearnedOracleTable(tmp_path / "t.npz")
    with pytest.raises(OracleTableError, match=r"no records of alone_Adaptive\w+@nope, alone_Max"):
        BuildLearnedOracleTable(DEV, "nope")


def test_the_score_rule_trades_a_crossing_rate_for_time_as_the_score_does():
    from nauts_drake.evaluation.oracle_table import ScoreModelChoices
    from nauts_drake.evaluation.sections import QualificationCell

    # "rocks": fast crosses 9 of 10 at 1 s/m, slow 10 of 10 at 3 s/m; "grass": both always,
    # fast at 1 s/m. The qualification's rule takes slow on rocks; the score, on courses of
    # 10 m of each (OT 20 s), is 0.9 * 20 / 20 = 0.9 with fast and 20 / 40 = 0.5 with slow.
    Cell = QualificationCell
    cells = {"rocks": {"fast": Cell(10, 9, 1.0), "slow": Cell(10, 10, 3.0)},
             "grass": {"fast": Cell(10, 10, 1.0), "slow": Cell(10, 10, 2.0)}}
    courses = [(20.0, [("rocks", 10.0), ("grass", 10.0)])] * 3
    assert ScoreModelChoices(cells, courses, ("slow", "fast")) == {"grass": "fast", "rocks": "fast"}
    # A rate of 4 in 10 is not worth the time: 0.4 * 20 / 20 < 20 / 40.
    cells["rocks"]["fast"] = Cell(10, 4, 1.0)
    assert ScoreModelChoices(cells, courses, ("slow", "fast")) == {"grass": "fast", "rocks": "slow"}
    # A style that never crossed a type is a failure there, whatever its pace.
    cells["rocks"]["fast"] = Cell(10, 0, math.nan)
    assert ScoreModelChoices(cells, courses, ("fast", "slow"))["rocks"] == "slow"


def test_the_demonstrators_oracle_tables_are_the_rule_on_their_dev_rows(tmp_path):
    from nauts_drake.spec.demonstrators import (
        ORACLE_DEFAULT_CHOICES,
        ORACLE_V5_CHOICES,
        ORACLE_V5_DEFAULT,
        ORACLE_V5_SCORE_CHOICES,
    )

    # Version 4's dev gives back the default table (written from version 3's qualification).
    assert DemonstratorOracleChoices(DEV) == (dict(ORACLE_DEFAULT_CHOICES), "max_speed", 4, 30)
    assert DemonstratorOracleChoices(DEV5) == (dict(ORACLE_V5_CHOICES), ORACLE_V5_DEFAULT, 5, 90)
    assert DemonstratorOracleChoices(DEV5, "score") == (
        dict(ORACLE_V5_SCORE_CHOICES), ORACLE_V5_DEFAULT, 5, 90)
    # The learned parts' table takes the rule too: on large rocks the fast part, by the score.
    assert BuildLearnedOracleTable(DEV5).choices["large_rocks"] == "AdaptiveManeuvers"
    assert BuildLearnedOracleTable(DEV5, "", "score").choices["large_rocks"] == "MaxSpeed"
    folder = tmp_path / "test-v4"
    for style in ("max_speed", "obstacle_avoidance", "min_steering", "adaptive_maneuvers"):
        shutil.copytree(TEST / f"demo_{style}", folder / f"demo_{style}")
    with pytest.raises(OracleTableError, match="suite test.*from `dev` only"):
        DemonstratorOracleChoices(folder)


def _World(course_seed: int):
    from nauts_drake.world.courses import GenerateCourse
    from nauts_drake.world.obstacles import PlaceObstacles
    from nauts_drake.world.patchwork import MakeTerrainMap
    from nauts_drake.world.world import KeepClearDiscs, World

    course = GenerateCourse(course_seed)
    scenario = course.Scenario(course_seed)
    tmap = MakeTerrainMap(scenario.terrain, course_seed)
    layout = PlaceObstacles(scenario.terrain, tmap, course_seed, KeepClearDiscs(scenario))
    return course, scenario, World(scenario, tmap, layout, [], [], [], [], None)


def test_the_switch_follows_the_policy_the_table_names_for_the_ground_ahead():
    from nauts_drake.policies.oracle_learned import LearnedSwitch

    course, scenario, world = _World(1000)  # leaf_litter, concrete, medium_rocks
    table = ReadLearnedOracleTable(ResolveModelPath("models/policies/oracle_learned.npz"))
    names = ["max_speed", "obstacle_avoidance", "min_steering", "adaptive_maneuvers", "no_bias"]
    tags = ["MaxSpeed", "ObstacleAvoidance", "MinSteering", "AdaptiveManeuvers", "NoBias"]
    choose = {t: tags.index(p) for t, p in table.choices.items()}
    goal = np.asarray(scenario.goal)
    goalward = LearnedSwitch(names, 9, 0.2, world, choose, tags.index(table.default), 1.0, "goal")
    heading = LearnedSwitch(names, 9, 0.2, world, choose, tags.index(table.default), 1.0,
                            "heading")
    for k, section in enumerate(course.sections):
        x, y = 0.5 * (section.start_m + section.end_m) * course.direction
        state = np.array([x, y, course.heading, 0.5, 0.0])
        assert tags[goalward.Choice(state, goal)] == table.choices[section.type], k
    # At the start of the concrete section, facing back into the leaf litter: by the heading
    # the leaf litter's policy, toward the goal the concrete's.
    x, y = (course.sections[1].start_m + 0.5) * course.direction
    back = np.array([x, y, course.heading + np.pi, 0.5, 0.0])
    assert tags[heading.Choice(back, goal)] == table.choices["leaf_litter"]
    assert tags[goalward.Choice(back, goal)] == table.choices["concrete"]
    assert goalward.Choice(np.array([np.nan, 0.0, 0.0, 0.0, 0.0]), goal) is None


def _OneTable(tmp_path, policy: str, digest: str | None = None):
    path = tmp_path / f"{policy}.npz"
    model = ResolveModelPath(f"models/policies/{policy}.npz")
    WriteLearnedOracleTable(path, LearnedOracleTable(
        "dev", 4, "made by hand", "", {policy: digest or FileDigest(model)}, {}, policy, 1, {}))
    return path


def test_a_table_of_other_models_is_refused_before_the_run(tmp_path):
    from nauts_drake.diagram import BuildDiagram
    from nauts_drake.spec.diagram import LoadDiagramSpec

    table = _OneTable(tmp_path, "MinSteering", digest="0123456789abcdef")
    spec = LoadDiagramSpec(REPO / "diagrams" / "concrete.yaml",
                           [f"controller=!OracleLearned {{table: {table}}}"])
    with pytest.raises(OracleTableError, match="MinSteering's model 0123456789abcdef"):
        BuildDiagram(spec)


@pytest.mark.slow
def test_with_one_policy_everywhere_the_oracle_drives_as_that_policy_alone(tmp_path):
    from nauts_drake.run import Simulate
    from nauts_drake.spec.diagram import LoadDiagramSpec

    table = _OneTable(tmp_path, "MinSteering")
    diagram = REPO / "diagrams" / "medium_rocks.yaml"
    oracle = Simulate(LoadDiagramSpec(diagram, [f"controller=!OracleLearned {{table: {table}}}"]),
                      duration=6.0)
    alone = Simulate(LoadDiagramSpec(diagram, [
        "controller=!Nauts {policies: [models/policies/MinSteering.npz]}"]), duration=6.0)
    assert oracle.privileged and not alone.privileged
    moved = np.hypot(*(oracle.logs["true_pose"][-1, :2] - oracle.logs["true_pose"][0, :2]))
    assert moved > 2.0
    np.testing.assert_array_equal(oracle.logs["twist_command"], alone.logs["twist_command"])
    np.testing.assert_array_equal(oracle.logs["true_pose"], alone.logs["true_pose"])
    weights = oracle.logs["policy_weights"]
    assert list(oracle.logs["policy_names"])[int(np.argmax(weights[-1]))] == "min_steering"
    assert np.all(weights[weights.sum(axis=1) > 0].max(axis=1)[-10:] == 1.0)


def test_the_room_is_the_oracle_over_the_best_part_and_a_row_captures_its_share():
    from nauts_drake.evaluation.room import FormatRoom, RoomRows

    rng = np.random.default_rng(3)
    base = rng.uniform(0.3, 0.6, 40)
    offsets = {"alone_MaxSpeed": 0.10, "alone_ObstacleAvoidance": 0.0, "alone_MinSteering": 0.02,
               "alone_AdaptiveManeuvers": -0.1, "alone_NoBias": 0.05, "oracle_learned": 0.30,
               "nauts": 0.20, "nauts_hedge": 0.10, "gotogoal": 0.5, "nauts@other": 0.4}
    trials = [{"method": m, "course": k, "seed": k, "score": base[k] + d + rng.normal(0, 0.01),
               "error": ""} for m, d in offsets.items() for k in range(40)]
    rows = {r.method: r for r in RoomRows(trials, draws=2000)}
    assert set(rows) == {"nauts", "nauts_hedge"}  # not GoToGoal; no parts of set `other`
    nauts = rows["nauts"]
    assert nauts.best_part == "alone_MaxSpeed" and nauts.pairs == 40
    assert abs(nauts.room[0] - 0.2) < 0.01 and nauts.room[1] < nauts.room[0] < nauts.room[2]
    assert abs(nauts.share[0] - 0.5) < 0.05 and nauts.share[1] < nauts.share[0] < nauts.share[2]
    assert abs(rows["nauts_hedge"].share[0]) < 0.05
    assert ("| nauts | 40 | alone_MaxSpeed | oracle_learned: +0.20"
            in FormatRoom(list(rows.values())))
    # Version 5's oracle (its own table) is the one judged against where it ran.
    trials += [{"method": "oracle_learned_v5", "course": k, "seed": k, "score": base[k] + 0.4,
                "error": ""} for k in range(40)]
    nauts = next(r for r in RoomRows(trials, draws=200) if r.method == "nauts")
    assert nauts.oracle == "oracle_learned_v5" and abs(nauts.room[0] - 0.3) < 0.01
