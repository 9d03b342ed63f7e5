"""The benchmark: the course generator, the fixed suites, the section crossings, the statistics
and the report (nauts_drake.world.courses, nauts_drake.jobs.bench,
nauts_drake.evaluation.benchmark, nauts_drake.evaluation.sections)."""

import json
import math

import numpy as np
import pytest
import scipy.stats

from nauts_drake.evaluation.benchmark import (
    FormatQualification,
    InterquartileMean,
    ReadTrials,
    Report,
    Score,
)
from nauts_drake.evaluation.metrics import EvaluateTrial, TrialJudge
from nauts_drake.evaluation.paired import BootstrapMean, ExactMcNemar, Wilson
from nauts_drake.evaluation.sections import Qualification, SectionCrossings
from nauts_drake.jobs.bench import (
    SUITES_FILES,
    BenchError,
    LoadSuites,
    SuiteTrials,
    WriteCourseDiagram,
)
from nauts_drake.policies.privileged_map import PrivilegedMap
from nauts_drake.spec.demonstrators import MaxSpeed, ObstacleAvoidance
from nauts_drake.spec.diagram import LoadDiagramSpec
from nauts_drake.spec.run import FailureConfig
from nauts_drake.spec.world import FlatTerrain
from nauts_drake.world.courses import (
    EDGE_MARGIN,
    GENERATOR_VERSION,
    HAZARD_GRIDS,
    LENGTH_RANGE,
    RESOLUTION,
    RIDE_LIMIT,
    RIPPLES,
    ROOTS,
    SECTION_TYPES,
    CourseDifficulty,
    GenerateCourse,
)
from nauts_drake.world.obstacles import PlaceObstacles
from nauts_drake.world.patchwork import MakeTerrainMap
from nauts_drake.world.world import KeepClearDiscs, World


def test_a_course_is_a_pure_function_of_its_seed_and_its_sections_tile_the_route():
    first, again, other = GenerateCourse(1003), GenerateCourse(1003), GenerateCourse(1004)
    assert first == again and first.Scenario(5) == again.Scenario(5)
    assert first != other
    headings, turns = [], []
    for seed in range(40):
        course = GenerateCourse(seed)
        assert LENGTH_RANGE[0] <= course.length_m <= LENGTH_RANGE[1]
        assert 3 <= len(course.sections) <= 5
        types = [s.type for s in course.sections]
        assert len(set(types)) == len(types) and set(types) <= set(SECTION_TYPES)
        assert course.sections[0].start_m == 0 and course.sections[-1].end_m == course.length_m
        for a, b in zip(course.sections, course.sections[1:], strict=False):
            assert a.end_m == b.start_m and a.length_m >= 5.0 - 1e-9
        scenario = course.Scenario(seed)
        assert scenario.terrain.Contains(scenario.start[:2])
        assert scenario.terrain.Contains(scenario.goal)
        assert math.isclose(np.hypot(*scenario.goal), course.length_m, abs_tol=2e-3)
        headings.append(course.heading)
        turns.append(abs(math.remainder(course.start_yaw - course.heading, 2 * math.pi)))
    # Routes go every way, and the goal is sometimes behind the robot.
    assert np.ptp(headings) > 5.0 and max(turns) > 2.5 and min(turns) < 0.8
    # The ground under the route follows the sections.
    course = GenerateCourse(1003)
    tmap = MakeTerrainMap(course.Scenario(1003).terrain, 1003)
    for section in course.sections:
        middle = 0.5 * (section.start_m + section.end_m) * course.direction
        expected = "short_grass" if section.type == "tall_grass" else section.type
        assert tmap.terrain_type_at(*middle) in (expected, "tall_grass")


def test_the_suites_are_fixed_disjoint_and_tied_to_the_generator_version(tmp_path):
    suites = LoadSuites()
    assert len(suites.dev.courses) >= 24 and len(suites.test.courses) >= 40
    assert not set(suites.dev.courses) & set(suites.test.courses)
    trials = SuiteTrials("dev", suites)
    assert trials[0] == (suites.dev.courses[0], suites.dev.courses[0])
    # Every section type is on some course of each suite, unseen ones included.
    for name in ("dev", "test"):
        seen = {s.type for c in getattr(suites, name).courses for s in GenerateCourse(c).sections}
        assert seen == set(SECTION_TYPES), name
    stale = tmp_path / "suites.yaml"
    stale.write_text("generator_version: 0\ndev: {courses: [1]}\ntest: {courses: [2]}\n")
    with pytest.raises(BenchError, match="generator version 0"):
        LoadSuites(stale)
    overlapping = tmp_path / "overlap.yaml"
    overlapping.write_text(f"generator_version: {GENERATOR_VERSION}\ndev: {{courses: [1, 2]}}\n"
                           "test: {courses: [2]}\n")
    with pytest.raises(BenchError, match="share courses"):
        LoadSuites(overlapping)


def test_version_5_is_version_4_with_the_ground_of_some_types_rippled(tmp_path, capsys):
    """The same routes and sections for a seed, the same obstacles; only the patches of the
    rippled types differ, the rooted types' sections gain their roots on top, the grid is
    version 5's, and a version-5 course is a pure function of its seed too."""
    suites = LoadSuites(version=5)
    assert len(suites.dev.courses) == len(suites.test.courses) == 90
    assert not set(suites.dev.courses) & set(suites.test.courses)
    assert set(LoadSuites().dev.courses) <= set(suites.dev.courses)
    rippled = rooted = 0
    for seed in suites.dev.courses[:30]:
        four, five = GenerateCourse(seed, 4), GenerateCourse(seed, 5)
        assert five == GenerateCourse(seed, 5) and five.version == 5
        assert (four.sections, four.length_m, four.heading) == (five.sections, five.length_m,
                                                               five.heading)
        a, b = four.Terrain(), five.Terrain()
        assert (a.resolution, b.resolution) == (RESOLUTION, RESOLUTION)
        assert (a.hazard_resolution, b.hazard_resolution) == (HAZARD_GRIDS[4], HAZARD_GRIDS[5])
        roots = b.patches[len(a.patches):]
        assert [p.type for p in a.patches] == [p.type for p in b.patches[:len(a.patches)]]
        for pa, pb in zip(a.patches, b.patches, strict=False):
            assert pa.ripples == []
            assert pb.ripples == (list(RIPPLES[pb.type]) if pb.type in RIPPLES else [])
            rippled += bool(pb.ripples)
        # One root every `spacing` metres along each rooted section, all of its ground, across
        # the route (the patch's x axis along it), inside the section.
        for section in five.sections:
            if section.type not in ROOTS:
                continue
            amplitude, wavelength, spacing = ROOTS[section.type]
            mine = [p for p in roots if section.start_m <= five.Station(
                np.array(p.center)) <= section.end_m]
            assert len(mine) == int((section.length_m - 0.5 * spacing - wavelength) // spacing) + 1
            for patch in mine:
                assert (patch.type, patch.ripples, patch.size[0]) == (
                    section.type, [amplitude, wavelength], wavelength)
                assert patch.yaw == five.heading
            rooted += len(mine)
        assert (a.rocks, a.trees, a.logs) == (b.rocks, b.trees, b.logs)
    assert rippled >= 5 and rooted >= 20
    course, seed = SuiteTrials("dev", version=5)[0]
    spec = LoadDiagramSpec(WriteCourseDiagram(tmp_path, course, seed, version=5))
    assert spec.scenario == GenerateCourse(course, 5).Scenario(seed)
    with pytest.raises(BenchError, match="not version 5"):
        LoadSuites(SUITES_FILES[4], version=5)
    with pytest.raises(ValueError, match="generator version 6"):
        GenerateCourse(1000, 6)
    # The command line: `bench generate --generator 5` writes version 5's diagrams.
    from nauts_drake.cli import main

    assert main(["bench", "generate", "--suite", "dev", "--generator", "5", "--courses", "2",
                 "--out", str(tmp_path / "v5")]) == 0
    for course, seed in SuiteTrials("dev", version=5)[:2]:
        written = LoadDiagramSpec(tmp_path / "v5" / "courses" / f"c{course}_s{seed}.yaml")
        assert written.scenario == GenerateCourse(course, 5).Scenario(seed)
    # `--hazards` draws version 5's relief; version 4 has none to draw, and says so.
    assert main(["bench", "generate", "--suite", "dev", "--courses", "1", "--out",
                 str(tmp_path / "v4"), "--hazards", str(tmp_path / "h.png")]) == 2
    assert "--hazards: generator version 4 has no hazards" in capsys.readouterr().err
    assert not (tmp_path / "v4").exists()  # refused before anything was written


def _CourseIsDrivable(course_seed: int, trial_seed: int) -> bool:
    """Some demonstrator has a path from start to goal around every obstacle it avoids: the
    most cautious first (ObstacleAvoidance: trees, logs, rocks >= 0.2 m, tall grass, with a
    0.45 m margin), else MaxSpeed (trees, logs, rocks taller than 12 cm)."""
    scenario = GenerateCourse(course_seed).Scenario(trial_seed)
    tmap = MakeTerrainMap(scenario.terrain, trial_seed)
    layout = PlaceObstacles(scenario.terrain, tmap, trial_seed, KeepClearDiscs(scenario))
    world = World(scenario, tmap, layout, [], [], [], [], None)
    for avoid in (ObstacleAvoidance().avoid, MaxSpeed().avoid):
        plan = PrivilegedMap(world, avoid)
        if math.isfinite(plan.CostToGo(np.asarray(scenario.goal))[plan.Index(0.0, 0.0)]):
            return True
    return False


def test_the_first_dev_courses_build_and_a_demonstrator_can_plan_through_them(tmp_path):
    for course, seed in SuiteTrials("dev")[:3]:
        spec = LoadDiagramSpec(WriteCourseDiagram(tmp_path, course, seed))
        assert spec.scenario == GenerateCourse(course).Scenario(seed)
        assert spec.failure.max_vertical_acceleration == RIDE_LIMIT
        assert spec.failure.edge_margin == EDGE_MARGIN
        assert _CourseIsDrivable(course, seed)
        difficulty = CourseDifficulty(GenerateCourse(course), seed)
        assert 0 <= difficulty["unseen_fraction"] <= 1 and difficulty["narrowest_gap_m"] >= 0


@pytest.mark.slow
@pytest.mark.parametrize("suite", ["dev", "test"])
def test_every_course_of_both_suites_builds_and_is_drivable(tmp_path, suite):
    for course, seed in SuiteTrials(suite):
        spec = LoadDiagramSpec(WriteCourseDiagram(tmp_path, course, seed))
        assert _CourseIsDrivable(course, seed), (course, seed)
        # The edge rule never ends a trial at its start or its goal.
        terrain, margin = spec.scenario.terrain, spec.failure.edge_margin
        assert terrain.Contains(spec.scenario.start[:2], margin + 1.0), (course, seed)
        assert terrain.Contains(spec.scenario.goal, margin + spec.scenario.goal_radius), course


def _Ride(heights: np.ndarray, dt: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Poses [x, y, z, roll, pitch, yaw] driving along +x at 0.5 m/s with these heights."""
    t = dt * np.arange(len(heights))
    pose = np.zeros((len(t), 6))
    pose[:, 0], pose[:, 2] = 0.5 * t, heights
    return t, pose


def test_the_ride_limit_fails_a_hard_landing_and_not_a_bumpy_ride():
    t = 0.05 * np.arange(200)
    bumpy = 0.2 + 0.05 * np.sin(2 * np.pi * 1.0 * t)  # 5 cm at 1 Hz: 2.0 m/s^2 at most
    ledge = np.where(t < 3.0, 0.2, 0.0)  # off a 20 cm ledge within one sample: a landing
    ride = FailureConfig(max_vertical_acceleration=RIDE_LIMIT)
    for heights, limit, verdict in ((bumpy, ride, None), (ledge, ride, "shock"),
                                    (ledge, FailureConfig(), None)):
        summary = EvaluateTrial(*_Ride(heights), goal=np.array([50.0, 0.0]), goal_radius=1.0,
                                time_limit=100.0, failure=limit, end_time=5.0)
        assert summary.failure == verdict, (verdict, summary)
        if verdict == "shock":  # judged on the sample after the drop, and the trial ends there
            assert summary.time_s == pytest.approx(3.0)
    # Falling at 0.98 g is within the limit; then a pull 10 % beyond g is not.
    judge = TrialJudge(np.array([50.0, 0.0]), 1.0, 100.0, ride)
    a = 0.98 * 9.81 * 0.05 ** 2
    for k, z in enumerate([1.0, 1.0 - 0.5 * a, 1.0 - 2 * a]):
        assert judge.Observe(0.05 * k, np.array([0.0, 0.0, z, 0.0, 0.0, 0.0])) is None
    z3 = 2 * (1.0 - 2 * a) - (1.0 - 0.5 * a) - 1.1 * 9.81 * 0.05 ** 2
    assert judge.Observe(0.15, np.array([0.0, 0.0, z3, 0.0, 0.0, 0.0])) == "shock"


def test_section_crossings_follow_the_robot_along_the_route():
    course = GenerateCourse(1003)
    ends = [s.end_m for s in course.sections]
    # Straight along the route at 0.5 m/s, stopping (a failure) inside the third section.
    stop = 0.5 * (course.sections[2].start_m + course.sections[2].end_m)
    t = np.arange(0.0, 2 * stop, 0.1)
    s = np.minimum(0.5 * t, stop)
    xy = s[:, None] * course.direction
    crossings = SectionCrossings(course, t, xy, reached_goal=False, failure="stuck")
    assert [c.entered for c in crossings] == [True, True, True, False, False]
    assert [c.crossed for c in crossings] == [True, True, False, False, False]
    assert [c.failed for c in crossings] == [False, False, True, False, False]
    assert crossings[0].time_s == pytest.approx(2 * ends[0], abs=0.11)
    assert crossings[1].pace_s_per_m == pytest.approx(2.0, abs=0.05)
    # A run to the goal crosses every section; the last one ends with the goal.
    t = np.arange(0.0, 2 * course.length_m, 0.1)
    xy = np.minimum(0.5 * t, course.length_m - 1.0)[:, None] * course.direction
    crossings = SectionCrossings(course, t, xy, reached_goal=True, failure=None)
    assert all(c.crossed for c in crossings) and not any(c.failed for c in crossings)


def test_the_qualification_rule_is_crossings_first_then_pace():
    rows = []
    for method, crossed, time_s in (("demo_a", [True, True], [10, 10]),
                                    ("demo_b", [True, False], [5, None]),
                                    ("demo_c", [True, True], [8, 9])):
        for k in range(2):
            rows.append({"method": method, "type": "mud", "entered": True,
                         "crossed": crossed[k], "time_s": time_s[k], "length_m": 5.0})
    table, best = Qualification(rows)
    assert best == {"mud": "demo_c"}  # b is fastest but crossed 1 of 2
    assert table["mud"]["demo_b"].crossed == 1
    assert table["mud"]["demo_c"].median_pace == pytest.approx(1.7)
    # The verdict: the rule (no one best on more than half the types) and issue 36's margin
    # (no one on more than a third), on nine types: each type's winner is the fastest there.
    types = ["concrete", "short_grass", "gravel", "medium_rocks", "large_rocks", "forest",
             "tall_grass", "leaf_litter", "mud"]

    def Verdict(fast: int, mid: int) -> str:
        winners = ["demo_fast"] * fast + ["demo_mid"] * mid
        winners += ["demo_slow"] * (len(types) - len(winners))
        return FormatQualification([
            {"method": m, "type": t, "entered": True, "crossed": True, "length_m": 5.0,
             "time_s": 4.0 if m == w else 6.0}
            for t, w in zip(types, winners, strict=True)
            for m in ("demo_fast", "demo_mid", "demo_slow")]).splitlines()[-1]

    assert "fast (4 of 9): the suite **qualifies**" in Verdict(4, 3)
    assert Verdict(4, 3).endswith("(none best on more than 3 of 9): not met.")
    assert Verdict(3, 3).endswith("(none best on more than 3 of 9): met.")
    assert "fast (5 of 9): the suite **does not qualify**" in Verdict(5, 2)


def test_statistics_match_scipy():
    for k, n in ((0, 10), (3, 10), (17, 20), (50, 50)):
        low, high = scipy.stats.binomtest(k, n).proportion_ci(method="wilson")
        assert Wilson(k, n) == pytest.approx((low, high), abs=1e-9)
    for a, b in ((0, 5), (2, 9), (7, 7)):
        assert ExactMcNemar(a, b) == pytest.approx(
            scipy.stats.binomtest(min(a, b), a + b, 0.5).pvalue, abs=1e-12)
    rng = np.random.default_rng(3)
    values = rng.uniform(size=48)
    assert InterquartileMean(values) == pytest.approx(scipy.stats.trim_mean(values, 0.25))
    mean, low, high = BootstrapMean(values, np.random.default_rng(0))
    reference = scipy.stats.bootstrap((values,), np.mean, method="percentile",
                                      random_state=0).confidence_interval
    assert mean == pytest.approx(values.mean())
    assert (low, high) == pytest.approx((reference.low, reference.high), abs=0.01)
    # The score: time-sensitive between OT and 4 OT, 0 for a failure.
    assert Score(True, 20.0, 20.0) == 1.0 and Score(True, 40.0, 20.0) == 0.5
    assert Score(True, 200.0, 20.0) == 0.25 and Score(False, 10.0, 20.0) == 0.0


def _HandMadeTrial(out, method, course, seed, reached, time_s, sections):
    folder = out / "trials" / method / f"c{course}" / f"seed{seed}"
    folder.mkdir(parents=True)
    result = {"reached_goal": reached, "failure": None if reached else "stuck",
              "time_s": time_s, "distance_m": time_s * 0.8, "optimal_time_s": 20.0,
              "score": Score(reached, time_s, 20.0), "privileged": method.startswith("demo_"),
              "wall_s": time_s / 2, "sections": sections}
    (folder / "result.json").write_text(json.dumps(result))


def test_report_on_a_hand_made_run_gives_the_known_table(tmp_path):
    def Sections(crossed_second: bool, second_time: float | None):
        return [{"index": 0, "type": "concrete", "length_m": 10.0, "entered": True,
                 "crossed": True, "failed": False, "time_s": 10.0},
                {"index": 1, "type": "mud", "length_m": 10.0, "entered": True,
                 "crossed": crossed_second, "failed": not crossed_second,
                 "time_s": second_time}]

    # nauts: 4 of 4 at 40 s (score 0.5); demo_x: 2 of 4 at 20 s (score 1 or 0).
    for k in range(4):
        _HandMadeTrial(tmp_path, "nauts", 1, k, True, 40.0, Sections(True, 30.0))
        _HandMadeTrial(tmp_path, "demo_x", 1, k, k < 2, 20.0, Sections(k < 2, 10.0))
    (tmp_path / "trials" / "demo_x" / "c2" / "seed0").mkdir(parents=True)
    (tmp_path / "trials" / "demo_x" / "c2" / "seed0" / "error.txt").write_text(
        "Traceback...\nRuntimeError: boom\n")
    Report(tmp_path, figures=False)
    trials, sections = ReadTrials(tmp_path)
    assert len(trials) == 9 and sum(bool(t["error"]) for t in trials) == 1
    assert len(sections) == 16
    text = (tmp_path / "results.md").read_text()
    assert "| nauts | 4 | 4/4 [51%, 100%] | 0.500 [0.500, 0.500] | 0.500 |" in text
    assert "| demo_x (privileged) | 4 (1 errors) | 2/4 [15%, 85%] |" in text
    # Paired: nauts alone succeeded on 2 pairs; McNemar p = 0.5; score difference 0.
    assert "| demo_x | 4 | 2 / 0 | 0.500 | 0.000 [" in text
    assert "| mud | 2/4, 1.00 s/m | x |" in text
    assert "| demo_x | 4/4 | 2/4 |" in text
    # Cost: each trial's wall time is half its simulated time here.
    assert "| nauts | 4 | 20.0 | 80 |" in text and "| demo_x | 4 | 10.0 | 40 |" in text
    assert "Every row here: 120 s of trial time, about 0.02 h at 2 workers" in text
    rows = (tmp_path / "results.csv").read_text().splitlines()
    assert rows[0].startswith("method,course,seed,reached_goal") and len(rows) == 10
    page = (tmp_path / "report.html").read_text()
    # methods, paired, qualification, sections, cost, machines, trials
    assert page.count("<table>") == 7
    assert "| nauts | unrecorded (4) | `unrecorded` (4) |" in text  # made before records
    assert '<a href="trials/demo_x/c2/seed0/error.txt">error</a>' in page
    assert "logs.npz" not in page  # the page links the files that exist
    assert "http" not in page and "<script" not in page  # self-contained, no code


def test_the_oracle_drives_with_the_style_its_table_names_for_the_ground_ahead():
    from nauts_drake.policies.demonstrators import OracleSwitchPolicy
    from nauts_drake.spec.demonstrators import OracleSwitch, TerrainChoice

    course = GenerateCourse(1000)  # leaf_litter, concrete, medium_rocks
    scenario = course.Scenario(1000)
    tmap = MakeTerrainMap(scenario.terrain, 1000)
    layout = PlaceObstacles(scenario.terrain, tmap, 1000, KeepClearDiscs(scenario))
    world = World(scenario, tmap, layout, [], [], [], [], None)
    goal = np.asarray(scenario.goal)

    def Middle(k: int) -> np.ndarray:
        x, y = 0.5 * (course.sections[k].start_m + course.sections[k].end_m) * course.direction
        return np.array([x, y, course.heading, 0.5, 0.0])

    oracle = OracleSwitchPolicy(OracleSwitch(), world)  # the qualification's table
    for k, expected in ((0, "min_steering"), (1, "max_speed")):
        assert oracle.StyleAt(Middle(k)) == expected
        np.testing.assert_array_equal(
            oracle.Twist(1.0, Middle(k), goal, np.zeros(2)),
            oracle.styles[expected].Twist(1.0, Middle(k), goal, np.zeros(2)))
    custom = OracleSwitchPolicy(OracleSwitch(choices=[TerrainChoice("concrete", "min_steering")],
                                             default="adaptive_maneuvers"), world)
    assert custom.StyleAt(Middle(1)) == "min_steering"
    assert custom.StyleAt(Middle(2)) == "adaptive_maneuvers"
    # facing back over the border into section 0: by heading its style; toward the goal, not
    facing_back = Middle(1) - [*(0.5 * (course.sections[1].end_m - course.sections[1].start_m)
                                 - 0.5) * course.direction, 0.0, 0.0, 0.0]
    facing_back[2] = course.heading + math.pi
    goalward = OracleSwitchPolicy(OracleSwitch(preview_direction="goal"), world)
    assert oracle.StyleAt(facing_back) == "min_steering"
    assert goalward.StyleAt(facing_back, goal) == "max_speed"
    with pytest.raises(Exception, match="demonstrator"):
        LoadDiagramSpec("diagrams/bench/base.yaml",
                        ["controller=!OracleSwitch {choices: [{type: mud, demonstrator: fast}]}"])


def test_the_slower_switch_slows_before_a_washboard_and_speeds_up_only_past_it():
    """Course 1018 of version 5: concrete, gravel (the washboard, 6.5-18.55 m), a strip of the
    base's short grass (edge noise), tall grass. `ahead` names MaxSpeed for the strip a metre
    before the washboard ends; `slower` keeps ObstacleAvoidance until the robot is off it."""
    from nauts_drake.policies.demonstrators import OracleSwitchPolicy
    from nauts_drake.spec.demonstrators import ORACLE_V5_CHOICES, OracleSwitch, TerrainChoice

    course = GenerateCourse(1018, 5)
    scenario = course.Scenario(1018)
    tmap = MakeTerrainMap(scenario.terrain, 1018)
    layout = PlaceObstacles(scenario.terrain, tmap, 1018, KeepClearDiscs(scenario))
    world = World(scenario, tmap, layout, [], [], [], [], None)
    goal = np.asarray(scenario.goal)
    choices = [TerrainChoice(t, d) for t, d in ORACLE_V5_CHOICES]
    ahead, slower = (OracleSwitchPolicy(OracleSwitch(choices=choices, preview_direction="goal",
                                                     switch=rule), world)
                     for rule in ("ahead", "slower"))

    def At(station: float) -> np.ndarray:
        return np.array([*(station * course.direction), course.heading, 0.5, 0.0])

    assert str(tmap.terrain_type_at(*At(18.0)[:2])) == "gravel"
    assert ahead.StyleAt(At(18.0), goal) == "max_speed"  # the strip ahead
    assert slower.StyleAt(At(18.0), goal) == "obstacle_avoidance"  # still on the washboard
    assert slower.StyleAt(At(6.0), goal) == "obstacle_avoidance"  # slows before it
    assert slower.StyleAt(At(3.0), goal) == ahead.StyleAt(At(3.0), goal) == "max_speed"
    assert slower.StyleSpeed("adaptive_maneuvers", "large_rocks") == 0.3
    with pytest.raises(Exception, match="switch"):
        LoadDiagramSpec("diagrams/bench/base.yaml", ["controller=!OracleSwitch {switch: never}"])


def test_the_sections_oracle_reads_the_course_section_and_keeps_the_furthest_reached():
    """Course 1064 of version 5: tall grass (0-6.45 m, the band open on the left 4.9 m off
    the route), concrete. Beside the band the map names the short grass the robot detours over;
    the section is tall grass. Once the robot has reached the concrete, turning back over the
    border does not bring the tall-grass style back."""
    from pydrake.systems.analysis import Simulator

    from nauts_drake.policies.demonstrators import DemonstratorBlock, OracleSwitchPolicy
    from nauts_drake.spec.demonstrators import ORACLE_V5_CHOICES, OracleSwitch, TerrainChoice

    course = GenerateCourse(1064, 5)
    scenario = course.Scenario(1064)
    assert [(s.type, s.end_m) for s in scenario.sections] == [
        (s.type, s.end_m) for s in course.sections]
    tmap = MakeTerrainMap(scenario.terrain, 1064)
    layout = PlaceObstacles(scenario.terrain, tmap, 1064, KeepClearDiscs(scenario))
    world = World(scenario, tmap, layout, [], [], [], [], None)
    goal = np.asarray(scenario.goal)
    choices = [TerrainChoice(t, d) for t, d in ORACLE_V5_CHOICES]
    by_map, by_section = (OracleSwitchPolicy(OracleSwitch(
        choices=choices, preview_direction="goal", switch="slower", read=read), world)
        for read in ("map", "sections"))
    left = np.array([-course.direction[1], course.direction[0]])

    def At(station: float, lateral: float = 0.0) -> np.ndarray:
        return np.array([*(station * course.direction + lateral * left), course.heading, 0.5, 0])

    beside_band = At(3.0, 5.4)
    assert str(tmap.terrain_type_at(*beside_band[:2])) == "short_grass"
    assert by_map.StyleAt(beside_band, goal) == "max_speed"
    assert by_section.StyleAt(beside_band, goal) == "obstacle_avoidance"
    assert scenario.Station(*beside_band[:2]) == pytest.approx(3.0, abs=1e-3)  # goal rounded
    back_on_the_border = At(6.3)
    assert by_section.StyleAt(back_on_the_border, goal) == "obstacle_avoidance"
    assert by_section.StyleAt(back_on_the_border, goal, reached=6.6) == "max_speed"
    _, memory = by_section.TwistAndMemory(1.0, At(6.6), goal, np.zeros(2), np.array([2.0]))
    assert memory[0] == pytest.approx(6.6, abs=1e-3)
    _, memory = by_section.TwistAndMemory(1.0, At(6.3), goal, np.zeros(2), memory)
    assert memory[0] == pytest.approx(6.6, abs=1e-3)  # the furthest, not the latest
    assert by_map.InitialMemory().size == 0

    # In the block the memory is discrete state: the robot reported on the concrete, then
    # back on the border, drives with the concrete's style.
    block = DemonstratorBlock(by_section, 0.1, 3)
    simulator = Simulator(block)
    context = simulator.get_mutable_context()
    block.get_input_port(1).FixValue(context, np.zeros(3))
    block.get_input_port(2).FixValue(context, goal)
    state_port = block.get_input_port(0).FixValue(context, At(6.6))
    simulator.AdvanceTo(0.05)
    state_port.GetMutableData().set_value(back_on_the_border)
    simulator.AdvanceTo(0.15)
    np.testing.assert_allclose(
        block.LastTwist(context),
        by_section.styles["max_speed"].Twist(0.1, back_on_the_border, goal, np.zeros(2)),
        atol=1e-9)

    scenario.sections = []
    with pytest.raises(ValueError, match="names none"):
        OracleSwitchPolicy(OracleSwitch(read="sections"), world)
    with pytest.raises(Exception, match="read"):
        LoadDiagramSpec("diagrams/bench/base.yaml", ["controller=!OracleSwitch {read: eyes}"])
    with pytest.raises(Exception, match=r"sections\[1\]\.end_m"):
        LoadDiagramSpec("diagrams/bench/base.yaml", [
            "scenario.sections=[{type: mud, end_m: 5}, {type: gravel, end_m: 4}]"])


def test_bench_run_refuses_bad_settings_before_any_trial(tmp_path):
    from nauts_drake.jobs.bench import RunBench

    with pytest.raises(BenchError, match="unknown nots"):
        RunBench("dev", ["nots"], tmp_path / "a")
    with pytest.raises(BenchError, match="named twice"):
        RunBench("dev", ["nauts", "nauts"], tmp_path / "a")
    with pytest.raises(BenchError, match="--suite train"):
        RunBench("train", ["nauts"], tmp_path / "a")
    out = tmp_path / "run"
    out.mkdir()
    (out / "bench.json").write_text(json.dumps({"suite": "test", "generator_version": 1,
                                                "courses": [2000], "trials": 1}))
    with pytest.raises(BenchError, match="suite 'test' there, 'dev' here"):
        RunBench("dev", ["nauts"], out, resume=True, courses=1)
    (out / "trials" / "nauts" / "c2000" / "seed2000").mkdir(parents=True)
    (out / "trials" / "nauts" / "c2000" / "seed2000" / "result.json").write_text("{}")
    with pytest.raises(BenchError, match="already holds trial results"):
        RunBench("test", ["nauts"], out, courses=1)
    assert not (out / "courses").exists()


def test_every_method_loads_onto_the_base_diagram_as_the_block_it_names():
    """A method is overrides on a course's diagram: a typo in one would only surface when its
    first trial runs, hours into a suite."""
    from nauts_drake.jobs.bench import BASE_DIAGRAM, METHODS

    for name, method in METHODS.items():
        spec = LoadDiagramSpec(BASE_DIAGRAM, list(method.overrides))
        block = method.overrides[0].split("!")[1].split()[0]
        assert type(spec.controller).__name__ == block, name
    tuned = LoadDiagramSpec(BASE_DIAGRAM, list(METHODS["land_slow"].overrides)).controller
    assert tuned.speed == 0.6 and tuned.goal_weight == 3.0 and tuned.event_weight == 5.0
    # The defaults are the dev tuning's choice, the same as the candidate that won.
    for default, winner in (("badgr", "badgr_goal10"), ("land", "land_event1")):
        assert LoadDiagramSpec(BASE_DIAGRAM, list(METHODS[default].overrides)).controller == (
            LoadDiagramSpec(BASE_DIAGRAM, list(METHODS[winner].overrides)).controller)


@pytest.mark.slow
def test_bench_run_drives_a_course_end_to_end_and_resumes(tmp_path):
    from nauts_drake.jobs.bench import RunBench

    out = tmp_path / "run"
    RunBench("dev", ["demo_max_speed"], out, courses=1, progress=False, command="test")
    result = json.loads((out / "trials" / "demo_max_speed" / "c1000" / "seed1000"
                         / "result.json").read_text())
    assert result["reached_goal"] and result["privileged"]
    assert [s["crossed"] for s in result["sections"]] == [True, True, True]
    assert result["score"] == Score(True, result["time_s"], GenerateCourse(1000).optimal_time_s)
    text = (out / "results.md").read_text()
    assert "| demo_max_speed (privileged) | 1 | 1/1 [21%, 100%] |" in text
    assert (out / "scores.png").stat().st_size > 0 and (out / "sections.csv").exists()
    # Resuming with nothing left to do runs nothing and keeps the result.
    before = (out / "trials" / "demo_max_speed" / "c1000" / "seed1000" / "result.json"
              ).stat().st_mtime_ns
    RunBench("dev", ["demo_max_speed"], out, courses=1, progress=False, resume=True)
    assert (out / "trials" / "demo_max_speed" / "c1000" / "seed1000" / "result.json"
            ).stat().st_mtime_ns == before


@pytest.mark.slow
def test_the_html_report_opens_in_headless_chromium(tmp_path):
    """report.html with its figures, from disk with no network: the tables are in the DOM,
    the page is not blank, the console has no error."""
    from matplotlib.image import imread

    from tests.conftest import HeadlessChromium

    for k in range(4):
        _HandMadeTrial(tmp_path, "nauts", 1, k, k != 3, 30.0 + k, [])
        _HandMadeTrial(tmp_path, "gotogoal", 1, k, k < 2, 25.0 + k, [])
    Report(tmp_path)
    page = tmp_path / "report.html"
    dom = HeadlessChromium(page, tmp_path, "--dump-dom")
    assert dom.stdout.count("<table>") >= 3 and "data:image/png;base64," in dom.stdout
    assert "Uncaught" not in dom.stderr and ":CONSOLE" not in dom.stderr, dom.stderr[-2000:]
    shot = tmp_path / "shot.png"
    HeadlessChromium(page, tmp_path, f"--screenshot={shot}")
    image = imread(shot)[..., :3]
    assert image.std() > 0.05


def test_the_adaptation_statistic_sees_a_leader_chosen_by_the_ground():
    from collections import Counter

    from nauts_drake.evaluation.adaptation import Adaptation, UncertaintyCoefficient

    # Known cases: independent -> 0; the section decides the leader -> 1; one leader -> 0.
    assert UncertaintyCoefficient(Counter({("a", "x"): 5, ("a", "y"): 5, ("b", "x"): 5,
                                           ("b", "y"): 5})) == pytest.approx(0.0)
    assert UncertaintyCoefficient(Counter({("a", "x"): 7, ("b", "y"): 3})) == pytest.approx(1.0)
    assert UncertaintyCoefficient(Counter({("a", "x"): 7, ("b", "x"): 3})) == 0.0
    # Half-determined: leader x on a, a fair coin on b (H(L), I by hand, in nats).
    pairs = Counter({("a", "x"): 2, ("b", "x"): 1, ("b", "y"): 1})
    h = -(0.75 * math.log(0.75) + 0.25 * math.log(0.25))
    i = 0.5 * math.log(0.5 / (0.5 * 0.75)) + 0.25 * math.log(0.25 / (0.5 * 0.75)) + 0.25 * \
        math.log(0.25 / (0.5 * 0.25))
    assert UncertaintyCoefficient(pairs) == pytest.approx(i / h)

    rng = np.random.default_rng(3)
    sections = [["gravel"] * 40 + ["mud"] * 40 + ["concrete"] * 40 for _ in range(12)]
    follows = [{"section": s, "leader": ["slow" if x != "concrete" else "fast" for x in s],
                "margin": [0.5] * len(s)} for s in sections]
    ignores = [{"section": s, "leader": list(rng.choice(["slow", "fast"], len(s))),
                "margin": [0.5] * len(s)} for s in sections]
    by_a_hair = [dict(f, margin=[0.01] * len(f["section"])) for f in follows]
    assert Adaptation("follows", follows).adapts
    assert not Adaptation("ignores", ignores).adapts
    assert not Adaptation("by a hair", by_a_hair).adapts  # U = 1, but the lead is 0.01
    row = Adaptation("follows", follows)
    assert row.u == pytest.approx(1.0) and row.leaders["concrete"] == {"fast": 1.0}


def test_rejudge_cuts_a_trial_at_a_shock_the_new_rules_see_and_copies_the_rest(tmp_path):
    import dataclasses as dc

    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.io import NpzBytes
    from nauts_drake.jobs.bench import Rejudge
    from nauts_drake.spec.diagram import DiagramSpec

    course, seed = SuiteTrials("dev")[0]
    generated = GenerateCourse(course)
    source = tmp_path / "v2"
    path = WriteCourseDiagram(source, course, seed)
    written = LoadDiagramSpec(path)
    # no ride limit, and no sections (written before course diagrams carried them)
    older = dc.replace(written, failure=FailureConfig(),
                       scenario=dc.replace(written.scenario, sections=[]))
    path.write_text(yaml_dump_typed(older, schema=DiagramSpec))
    (source / "bench.json").write_text(json.dumps({"suite": "dev", "generator_version": 2}))
    t = 0.05 * np.arange(int(generated.length_m / 0.5 / 0.05) + 1)
    pose = np.zeros((len(t), 6))
    pose[:, :2] = (0.5 * t)[:, None] * generated.direction[None]
    pose[:, 5] = generated.heading
    for method, ledge in (("bumped", True), ("smooth", False), ("stuck", False)):
        folder = source / "trials" / method / f"c{course}" / f"seed{seed}"
        folder.mkdir(parents=True)
        heights = pose.copy()
        heights[:, 2] = np.where(t < 3.0, 0.2, 0.0) if ledge else 0.2
        (folder / "logs.npz").write_bytes(NpzBytes({"t": t, "true_pose": heights,
                                                    "twist_command": np.zeros((len(t), 2))}))
        result = {"reached_goal": method != "stuck", "failure": "stuck" if method == "stuck"
                  else None, "stopped": None, "time_s": float(t[-1]),
                  "sim_time_s": float(t[-1]), "distance_m": 1.0, "score": 0.5,
                  "method": method, "course": course, "seed": seed}
        (folder / "result.json").write_text(json.dumps(result))
    Rejudge(source, tmp_path / "v3")
    bumped = json.loads((tmp_path / "v3/trials/bumped" / f"c{course}/seed{seed}/result.json"
                         ).read_text())
    assert (bumped["reached_goal"], bumped["failure"], bumped["score"]) == (False, "shock", 0.0)
    assert bumped["time_s"] == pytest.approx(3.0) and bumped["sections"][0]["failed"]
    with np.load(tmp_path / "v3/trials/bumped" / f"c{course}/seed{seed}/logs.npz") as logs:
        assert logs["t"][-1] == pytest.approx(3.0)
    smooth = json.loads((tmp_path / "v3/trials/smooth" / f"c{course}/seed{seed}/result.json"
                         ).read_text())
    assert smooth["reached_goal"] and smooth["score"] == 0.5  # copied as it was
    # A recorded "stuck" that the replay does not see again (the monitor judged it on its own
    # samples) stands: only the new rule's verdict replaces an old one.
    stuck = json.loads((tmp_path / "v3/trials/stuck" / f"c{course}/seed{seed}/result.json"
                        ).read_text())
    assert stuck["failure"] == "stuck"
    recorded = json.loads((tmp_path / "v3/bench.json").read_text())
    assert recorded["generator_version"] == GENERATOR_VERSION
    assert recorded["rejudged_from"]["verdicts_changed"] == 1
    # With records: a method this code does not know is refused; a known one (the bumped
    # trial as GoToGoal's) gets its new verdict recorded under this version, and the
    # rejudged run's report reads those records.
    from nauts_drake.evaluation.records import BenchRecordsFolder, ReadRecord, RecordPath

    with pytest.raises(BenchError, match="'bumped' is not one this code knows"):
        Rejudge(source, tmp_path / "v3_records", records=tmp_path / "records")
    for method in ("smooth", "stuck"):
        import shutil

        shutil.rmtree(source / "trials" / method)
    (source / "trials" / "bumped").rename(source / "trials" / "gotogoal")
    Rejudge(source, tmp_path / "v3_records", records=tmp_path / "records")
    record = ReadRecord(RecordPath(BenchRecordsFolder(tmp_path / "records", "dev",
                                                      GENERATOR_VERSION), "gotogoal", course, seed))
    assert record["result"]["failure"] == "shock" and record["trajectory"]
    text = (tmp_path / "v3_records" / "results.md").read_text()
    assert "trials from the records in" in text and "| gotogoal | 1 | 0/1 " in text
    # A source whose course differs in more than its failure rules is refused.
    path.write_text(yaml_dump_typed(dc.replace(older, scenario=dc.replace(
        older.scenario, time_limit=1.0)), schema=DiagramSpec))
    with pytest.raises(BenchError, match="more than its failure rules"):
        Rejudge(source, tmp_path / "v3b")


def test_the_edge_rule_judges_the_chassis_centre_against_the_terrain_extent():
    terrain = FlatTerrain(size_x=6.0, size_y=6.0, center=[1.0, 0.0])  # x -2..4, y -3..3
    rule = FailureConfig(edge_margin=0.5)
    t, pose = _Ride(np.full(200, 0.2))  # along +x at 0.5 m/s from the origin
    summary = EvaluateTrial(t, pose, goal=np.array([50.0, 0.0]), goal_radius=1.0,
                            time_limit=100.0, failure=rule, end_time=10.0, terrain=terrain)
    assert summary.failure == "off_terrain"
    assert summary.time_s == pytest.approx(7.05)  # the first sample past x = 3.5 m
    # No rule, no verdict (a log that ends level and inside the time limit is stopped early).
    assert EvaluateTrial(t, pose, np.array([50.0, 0.0]), 1.0, 100.0, FailureConfig(),
                         end_time=10.0).failure is None
    # The goal within the margin still counts: the goal is judged first.
    assert EvaluateTrial(t, pose, np.array([3.8, 0.0]), 1.0, 100.0, rule, end_time=10.0,
                         terrain=terrain).reached_goal
    with pytest.raises(ValueError, match="extent"):
        TrialJudge(np.array([50.0, 0.0]), 1.0, 100.0, rule)
    assert [field for field, _ in FailureConfig(edge_margin=-0.1).Problems()] == ["edge_margin"]


def test_a_rejudge_gives_only_the_verdicts_the_versions_since_the_run_added(monkeypatch):
    import nauts_drake.world.courses
    from nauts_drake.jobs.bench import FailuresAddedSince

    assert FailuresAddedSince(GENERATOR_VERSION) == ()  # a run of this version: nothing new
    assert "shock" in FailuresAddedSince(None) and "shock" in FailuresAddedSince(2)
    assert "shock" not in FailuresAddedSince(3)  # version 3 already had the ride limit
    # A version-3 run gains the edge rule only, a version-2 run both rules, in the order the
    # versions added them; a version-4 run nothing once the courses are version 5.
    assert FailuresAddedSince(3) == ("off_terrain",)
    assert FailuresAddedSince(2) == ("shock", "off_terrain")
    monkeypatch.setattr(nauts_drake.world.courses, "GENERATOR_VERSION", 5)
    assert FailuresAddedSince(4) == ()
