"""The benchmark: generated courses, fixed `dev` and `test` suites, every method on the same
(course, seed) pairs, and the report (docs/benchmark.md).

- `LoadSuites()` reads `diagrams/bench/suites.yaml`: the generator version the suites were fixed
  with and each suite's course seeds (`nauts_drake.world.courses`); a trial of course c with
  repeat r runs with scenario seed `TrialSeed(c, r)` (c itself for r = 0).
- `METHODS` names every row the benchmark runs: a method is overrides on the course's diagram
  (the controller block swapped in, its settings), as `nauts-drake campaign --set` takes them.
  A model set (a folder `models/policies/<set>/` holding the five policy model files, e.g.
  retrained ones) adds the learned rows on it as `<row>@<set>` (`alone_MaxSpeed@<set>`,
  `nauts@<set>`, `uniform_blend@<set>`); `METHOD_SETS` name groups of rows (`competence`:
  each learned policy alone and each demonstrator, `competence@<set>` on a model set); a
  `VARIANTS` suffix adds settings to any row or group (`alone_MaxSpeed+recovery`,
  `competence+recovery`: with the stall recovery).
- `Generate(suite, out)` writes each course's diagram (`OUT/courses/c<course>_s<seed>.yaml`:
  the shipped `diagrams/bench/base.yaml` with the course's scenario), its difficulty metrics
  (`OUT/courses.csv`) and, with `figure`, top views of six courses that together show the
  most section types.
- `RunBench(suite, methods, out, ...)` runs every (method, course, seed) trial through the
  campaign's worker (`nauts_drake.jobs.campaign.RunTrial`: the same judge and metrics), adds
  the score, the section crossings, the machine, the code version and the trajectory's digest
  to each `result.json`, and writes the report. Trials keep their own folders
  (`OUT/trials/<method>/c<course>/seed<seed>/`: the logs and the result), written atomically;
  with `records`, each finished trial also leaves its small record in the tracked records
  folder (`<records>/<suite>-v<version>/<method>/c<course>_s<seed>.json`,
  `nauts_drake.evaluation.records`). `resume` skips the trials that have a record or a result
  (in a fresh clone with no `OUT`, the records alone), refuses a record of another trial naming
  the field, a corrupt record naming the file, and another suite or generator version
  (`bench.json`); a trial that raises is recorded in `error.txt` and the run goes on.
- The report (`nauts_drake.evaluation.benchmark`) is rebuilt from the records (or, for a run
  made without them, from the trial folders) by `Report(out)`; `ReportRecords(records, out)`
  reports a records folder alone, every method in it.
- `Rejudge(source, out)` carries a finished run of an older generator version over to this
  one when the two differ only in their failure rules (version 2 -> 3: the ride limit): each
  logged trial replays through this version's judge.
"""

import dataclasses as dc
import json
import time
from pathlib import Path

import numpy as np

from nauts_drake.evaluation.records import (
    BenchRecordsFolder,
    MakeRecord,
    ReadRecord,
    RecordError,
    RecordPath,
    WriteRecord,
)
from nauts_drake.evaluation.report import ReadTrialResult
from nauts_drake.io import AtomicWriteBytes, AtomicWriteText, RemoveStaleTemps, UserInputError
from nauts_drake.jobs.collect import DEMONSTRATORS
from nauts_drake.jobs.executors import Executor
from nauts_drake.jobs.folders import OutputFolder
from nauts_drake.jobs.progress import ProgressBar
from nauts_drake.shipped import ShippedPath
from nauts_drake.spec.controllers import POLICY_NAMES
from nauts_drake.spec.demonstrators import (
    ORACLE_STYLES,
    ORACLE_V5_CHOICES,
    ORACLE_V5_DEFAULT,
    ORACLE_V5_SCORE_CHOICES,
)

SUITES_FILE = ShippedPath("diagrams/bench/suites.yaml")
"""Version 4's suites (the default version's)."""
SUITES_FILES = {4: SUITES_FILE, 5: ShippedPath("diagrams/bench/suites-v5.yaml")}
"""Generator version -> its suites file."""
BASE_DIAGRAM = ShippedPath("diagrams/bench/base.yaml")
SUITE_NAMES = ("dev", "test")
REPEAT_STRIDE = 100_000
"""Scenario seed of repeat r on course c: c + r * REPEAT_STRIDE."""
POLICIES = POLICY_NAMES
"""The demonstrators' tags, in `DEMONSTRATORS`' order (each names its shipped policy model)."""


class BenchError(UserInputError):
    """Benchmark settings that cannot run (the message says why)."""


@dc.dataclass
class Suite:
    courses: list[int] = dc.field(default_factory=list)
    """Generator seeds of the suite's courses."""
    repeats: int = 1
    """Trials per course (scenario seeds `TrialSeed(course, 0..repeats-1)`)."""


@dc.dataclass
class SuitesFile:
    generator_version: int = 0
    dev: Suite = dc.field(default_factory=Suite)
    test: Suite = dc.field(default_factory=Suite)


@dc.dataclass(frozen=True)
class Method:
    name: str
    overrides: tuple[str, ...]
    description: str


BASELINE_TUNING: tuple[tuple[str, str, str, str], ...] = (
    # Round 1, at the failures the default rows showed on `dev`.
    ("badgr_goal3", "Badgr", "goal_weight: 3.0", "BADGR, goal weight 3: it timed out, wandering"),
    ("badgr_slow", "Badgr", "speed: 0.6, goal_weight: 2.0", "BADGR at 0.6 m/s: it flipped"),
    ("land_event10", "Land", "event_weight: 10.0", "LaND, event weight 10: it stuck on trunks"),
    ("land_slow", "Land", "speed: 0.6, event_weight: 5.0", "LaND at 0.6 m/s: it stuck"),
    # Round 2: a larger goal weight had helped BADGR, a larger event weight had hurt LaND.
    ("badgr_goal5", "Badgr", "goal_weight: 5.0", "BADGR, goal weight 5: 3 had helped"),
    ("land_goal5", "Land", "goal_weight: 5.0, event_weight: 5.0", "LaND, goal weight 5"),
    ("land_event2", "Land", "event_weight: 2.0", "LaND, event weight 2: 10 had hurt"),
    # Round 3: the second round's best lay at the edge of what was tried.
    ("badgr_goal10", "Badgr", "goal_weight: 10.0", "BADGR, goal weight 10: 5 beat 3"),
    ("land_event1", "Land", "event_weight: 1.0", "LaND, event weight 1: 2 beat 5"),
    # Round 4: every round favoured less weight on the learned term; none at all (the same
    # sampler and goal term, the model's output unused) tells what the model adds.
    ("land_event0", "Land", "event_weight: 0.0", "LaND's planner with its learned term off"),
)
"""BADGR's and LaND's tuning budget on `dev` (docs/baselines.md, "Tuning on `dev`"): (method,
block, settings, why). Each names every weight it changes from the defaults it ran against
(BADGR goal weight 2, LaND event weight 5), so that it still means what it ran as now that the
defaults are the tuning's choice."""


def _Methods() -> dict[str, Method]:
    methods = [
        Method("nauts", ("controller=!Nauts {}",), "NAUTS, the shipped default"),
        Method("nauts_hedge_progress",
               ("controller=!Nauts {objective: hedge, regret: progress}",),
               "NAUTS with exponential weights over the progress regret"),
        Method("nauts_outcome", ("controller=!Nauts {outcome_weight: 40}",),
               "NAUTS, the paper's regret plus the outcome regret"),
        Method("nauts_hedge_progress_outcome",
               ("controller=!Nauts {objective: hedge, regret: progress, outcome_weight: 40}",),
               "hedge over the progress regret plus the outcome regret"),
        Method("nauts_hedge_progress_linucb",
               ("controller=!Nauts {objective: hedge, regret: progress, outcome_weight: 40, "
                "outcome_model: linucb}",),
               "hedge over the progress regret plus LinUCB's contextual outcome regret (what "
               "ground like this view yielded when each policy was followed)"),
        Method("nauts_hedge_risk",
               ("controller=!Nauts {objective: hedge, regret: progress_uncertainty, "
                "uncertainty_weight: 500}",),
               "hedge over the progress regret plus the GP's predicted variance (risk; 500/m^2 "
               "puts the policies' usual spread of 0.016 m^2 at 8, the progress term's scale)"),
        Method("nauts_trained", ("controller=!Nauts {v_start: trained}",),
               "NAUTS started from V* trained per Eq. 3 (models/policies/negotiation.npz)"),
        Method("nauts_v_prior", ("controller=!Nauts {v_start: trained, v_prior_weight: 1.0}",),
               "NAUTS from V* with every negotiation pulled toward V*'s weights (kappa 1: as "
               "much as one forecast step at the largest regret)"),
        Method("nauts_v_prior_strong",
               ("controller=!Nauts {v_start: trained, v_prior_weight: 9.0}",),
               "NAUTS with the V* prior at kappa 9 (a whole horizon at the largest regret: "
               "the trained weights lead)"),
        Method("uniform_blend", ("controller=!Nauts {objective: uniform}",),
               "the five forecasts blended with w = 1/N (negotiation off)"),
        *(Method(f"alone_{p}", (f"controller=!Nauts {{policies: [models/policies/{p}.npz]}}",),
                 f"the learned {p} policy alone (its forecast followed)") for p in POLICIES),
        Method("gotogoal", ("controller=!GoToGoal {}",), "pure pursuit of the goal"),
        Method("mppi", ("controller=!Mppi {}",), "MPPI on the depth obstacle map"),
        Method("tral", ("controller=!Tral {}",), "TRAL"),
        Method("badgr", ("controller=!Badgr {}",), "BADGR"),
        Method("land", ("controller=!Land {}",), "LaND"),
        *(Method(name, (f"controller=!{block} {{{settings}}}",), f"{what} (tuning candidate)")
          for name, block, settings, what in BASELINE_TUNING),
        *(Method(f"demo_{d}", (f"controller=!{p} {{}}",), f"the {p} demonstrator (privileged)")
          for d, p in zip(DEMONSTRATORS, POLICIES, strict=True)),
        *(Method(f"sighted_{d}", (f"controller=!{p} {_SightedSettings(p)}",),
                 f"the {p} demonstrator planning only on what the camera could show "
                 "(privileged; the teacher of the sighted data)")
          for d, p in zip(DEMONSTRATORS, POLICIES, strict=True)),
        Method("oracle", ("controller=!OracleSwitch {}",),
               "the best demonstrator for the ground under the robot (privileged)"),
        Method("oracle_goalward", ("controller=!OracleSwitch {preview_direction: goal}",),
               "the oracle, the ground ahead taken toward the goal, not along the heading "
               "(privileged)"),
        *(Method(f"oracle_v5{suffix}",
                 (f"controller=!OracleSwitch {_OracleV5Settings(direction)}",),
                 f"the oracle with version 5's table (the best style per type on version 5's "
                 f"`dev`), the ground ahead taken {where} (privileged)")
          for suffix, direction, where in (("", "heading", "along the heading"),
                                           ("_goalward", "goal", "toward the goal"))),
        Method("oracle_v5_slower",
               (f"controller=!OracleSwitch {_OracleV5Settings('goal', 'slower')}",),
               "the goalward oracle with version 5's table, of the styles for the ground under "
               "the robot and ahead the slower (privileged)"),
        Method("oracle_v5_sections",
               (f"controller=!OracleSwitch {_OracleV5Settings('goal', 'slower', 'sections')}",),
               "the slower goalward oracle with version 5's table, the ground named by the "
               "course section there, not the map (privileged)"),
        Method("oracle_v5_score",
               ("controller=!OracleSwitch "
                + _OracleV5Settings("goal", "slower", "sections", ORACLE_V5_SCORE_CHOICES),),
               "the section oracle with version 5's table by the score rule (the table with "
               "the best modelled score on `dev`; privileged)"),
        Method("oracle_learned", ("controller=!OracleLearned {}",),
               "the learned policy that did best alone on `dev` on the ground ahead, its "
               "forecast followed (privileged; table models/policies/oracle_learned.npz)"),
        Method("oracle_learned_v5",
               ("controller=!OracleLearned {table: models/policies/oracle_learned_v5.npz, "
                "read: sections}",),
               "the learned policy that did best alone on version 5's `dev` on the course "
               "section ahead, its forecast followed (privileged; table "
               "models/policies/oracle_learned_v5.npz)"),
    ]
    return {m.name: m for m in methods}


def _OracleV5Settings(direction: str, switch: str = "ahead", read: str = "map",
                      table: tuple[tuple[str, str], ...] = ORACLE_V5_CHOICES) -> str:
    """`!OracleSwitch`'s YAML settings with a version 5 table (type, style), the point ahead
    along `direction` (`heading` or `goal`), the switch rule `switch`, the ground named by
    `read`."""
    choices = ", ".join(f"{{type: {t}, demonstrator: {d}}}" for t, d in table)
    # The earlier rows' overrides are kept as they ran (a default left unwritten).
    rule = "" if switch == "ahead" else f", switch: {switch}"
    rule += "" if read == "map" else f", read: {read}"
    return (f"{{choices: [{choices}], default: {ORACLE_V5_DEFAULT}, "
            f"preview_direction: {direction}{rule}}}")


def _SightedSettings(policy: str) -> str:
    """The YAML settings of demonstrator `policy` with `avoid.sight: camera` in every plan."""
    sighted = "{avoid: {sight: camera}}"
    if policy == "NoBias":
        return "{" + ", ".join(f"{style}: {sighted}" for style in ORACLE_STYLES) + "}"
    return sighted


MODELS = ShippedPath("models/policies")


def ModelSets(root: Path = MODELS) -> list[str]:
    """The model sets: the folders under `models/policies/` that hold all five policy models."""
    return sorted(folder.name for folder in root.iterdir() if folder.is_dir()
                  and all((folder / f"{p}.npz").exists() for p in POLICIES)) \
        if root.is_dir() else []


def _ModelSetMethods(name: str) -> list[Method]:
    """The learned rows on model set `name` (see the module docstring)."""
    files = [f"models/policies/{name}/{p}.npz" for p in POLICIES]
    return [
        Method(f"nauts@{name}", (f"controller=!Nauts {{policies: [{', '.join(files)}]}}",),
               f"NAUTS, the shipped default, on the {name} models"),
        Method(f"uniform_blend@{name}",
               (f"controller=!Nauts {{objective: uniform, policies: [{', '.join(files)}]}}",),
               f"the five {name} forecasts blended with w = 1/N"),
        *(Method(f"alone_{p}@{name}", (f"controller=!Nauts {{policies: [{f}]}}",),
                 f"the learned {p} policy of the {name} models alone")
          for p, f in zip(POLICIES, files, strict=True))]


METHODS: dict[str, Method] = {**_Methods(), **{m.name: m for name in ModelSets()
                                               for m in _ModelSetMethods(name)}}


def RefreshModelSets() -> None:
    """Adds to `METHODS` the rows of model sets written since this module was imported (a
    DAgger round's models)."""
    for name in ModelSets():
        for method in _ModelSetMethods(name):
            METHODS.setdefault(method.name, method)


VARIANTS: dict[str, tuple[str, str]] = {
    "recovery": ("recovery.enabled=true",
                 "with the stall recovery (nauts_drake.control.stall_recovery)"),
}
"""Suffixes any row takes, `<row>+<variant>` (`alone_MaxSpeed+recovery`, `nauts@<set>+recovery`,
`competence+recovery`): the row's overrides, then the variant's."""


def AddVariantMethods(names: list[str]) -> None:
    """Adds to `METHODS` each `<row>+<variant>` in `names` whose row and variant are known."""
    for name in names:
        row, plus, variant = name.rpartition("+")
        if plus and row in METHODS and variant in VARIANTS and name not in METHODS:
            override, what = VARIANTS[variant]
            base = METHODS[row]
            METHODS[name] = Method(name, (*base.overrides, override),
                                   f"{base.description}, {what}")


COMPETENCE = (*(f"alone_{p}" for p in POLICIES), *(f"demo_{d}" for d in DEMONSTRATORS))
"""The rows of the competence table: each learned policy alone, then each demonstrator."""


def ExpandMethods(names: list[str]) -> list[str]:
    """`names` with each method set replaced by its rows (`competence`, `competence@<set>`),
    in order; a set's row already listed is not listed again (`competence competence@a`
    runs the demonstrators once), a row named twice by hand stays twice (and is refused)."""
    rows: list[str] = []
    for name in names:
        named, plus, variant = name.partition("+")
        base, _, model_set = named.partition("@")
        if base == "competence":
            rows += [row for row in (f"{m}@{model_set}{plus}{variant}"
                                     if model_set and m.startswith("alone_")
                                     else f"{m}{plus}{variant}" for m in COMPETENCE)
                     if row not in rows]
        else:
            rows.append(name)
    return rows

QUALIFIERS = tuple(f"demo_{d}" for d in DEMONSTRATORS)
"""The methods the qualification judges the suite by (the five demonstrators)."""


def TrialSeed(course: int, repeat: int) -> int:
    return int(course) + int(repeat) * REPEAT_STRIDE


def GeneratorVersion(version: int | None) -> int:
    """`version`, or `GENERATOR_VERSION` (the benchmark's default) when None."""
    from nauts_drake.world.courses import GENERATOR_VERSION

    return GENERATOR_VERSION if version is None else int(version)


def LoadSuites(path: str | Path | None = None, version: int | None = None) -> SuitesFile:
    """The committed suites of a generator version (default: `GENERATOR_VERSION`'s file);
    refused if fixed with another version or overlapping."""
    from pydrake.common.yaml import yaml_load_typed

    version = GeneratorVersion(version)
    if path is None:
        if version not in SUITES_FILES:
            raise BenchError(f"--generator {version}: suites exist for versions "
                             + ", ".join(map(str, SUITES_FILES)))
        path = SUITES_FILES[version]
    path = Path(path)
    try:
        suites = yaml_load_typed(schema=SuitesFile, data=path.read_text())
    except Exception as e:  # noqa: BLE001 - any unreadable file is the same user error
        raise BenchError(f"{path}: not a suites file: {e}") from e
    if suites.generator_version != version:
        raise BenchError(f"{path}: the suites were fixed with generator version "
                         f"{suites.generator_version}, not version {version}: "
                         "the same seeds would give other courses")
    overlap = set(suites.dev.courses) & set(suites.test.courses)
    if overlap:
        raise BenchError(f"{path}: dev and test share courses {sorted(overlap)}")
    return suites


def SuiteTrials(suite_name: str, suites: SuitesFile | None = None,
                courses: int | None = None, version: int | None = None
                ) -> list[tuple[int, int]]:
    """(course seed, scenario seed) of every trial of a suite (the first `courses` only), of
    generator `version`'s suites (default: `GENERATOR_VERSION`'s) unless `suites` are given."""
    if suite_name not in SUITE_NAMES:
        raise BenchError(f"--suite {suite_name}: expected one of {SUITE_NAMES}")
    suite: Suite = getattr(suites or LoadSuites(version=version), suite_name)
    if courses is not None and not 1 <= courses <= len(suite.courses):
        raise BenchError(f"--courses {courses}: the {suite_name} suite has "
                         f"{len(suite.courses)} courses; give 1 to {len(suite.courses)} (or "
                         "leave it out for all)")
    chosen = suite.courses[:courses] if courses else suite.courses
    return [(c, TrialSeed(c, r)) for c in chosen for r in range(suite.repeats)]


def CourseDiagramPath(out: Path, course: int, trial_seed: int) -> Path:
    return out / "courses" / f"c{course}_s{trial_seed}.yaml"


def WriteCourseDiagram(out: Path, course: int, trial_seed: int,
                       version: int | None = None) -> Path:
    """The diagram of one (course, seed) of generator `version` (default:
    `GENERATOR_VERSION`): the base diagram with the course's scenario."""
    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
    from nauts_drake.world.courses import GenerateCourse

    version = GeneratorVersion(version)
    generated = GenerateCourse(course, version)
    spec = dc.replace(LoadDiagramSpec(BASE_DIAGRAM), scenario=generated.Scenario(trial_seed),
                      failure=generated.Failure())
    path = CourseDiagramPath(out, course, trial_seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = (f"# Benchmark course c{course} (generator version {version}), scenario "
              f"seed {trial_seed}: {generated.length_m:.1f} m, sections "
              + ", ".join(f"{s.type} {s.start_m:.1f}-{s.end_m:.1f} m" for s in generated.sections)
              + f"\n# nauts-drake simulate {path}\n")
    AtomicWriteText(path, header + yaml_dump_typed(spec, schema=DiagramSpec))
    return path


def Generate(suite_name: str, out: str | Path, courses: int | None = None,
             figure: str | Path | None = None, version: int | None = None,
             hazards: str | Path | None = None) -> list[dict]:
    """Writes the suite's course diagrams and `courses.csv` (difficulty metrics) for generator
    `version` (default: `GENERATOR_VERSION`), and the figures asked for; returns its rows."""
    from nauts_drake.evaluation.benchmark import PlotCourses, PlotHazardRelief, WriteCsv
    from nauts_drake.world.courses import HAZARD_GRIDS, CourseDifficulty, GenerateCourse

    version = GeneratorVersion(version)
    if hazards and not HAZARD_GRIDS[version]:  # refused before anything is written
        raise BenchError(f"--hazards: generator version {version} has no hazards (the first "
                         "with them is 5)")
    out = Path(out)
    rows = []
    for course, seed in SuiteTrials(suite_name, courses=courses, version=version):
        WriteCourseDiagram(out, course, seed, version)
        generated = GenerateCourse(course, version)
        rows.append({"suite": suite_name, "course": course, "seed": seed,
                     "sections": " ".join(s.type for s in generated.sections),
                     **{k: round(v, 3) for k, v in CourseDifficulty(generated, seed).items()}})
    WriteCsv(out / "courses.csv", rows)
    if figure:
        PlotCourses(_Showcase(SuiteTrials(suite_name, courses=courses, version=version)),
                    figure)
    if hazards:
        PlotHazardRelief(_MostHazards([c for c, _ in SuiteTrials(
            suite_name, courses=courses, version=version)], version), version, hazards)
    return rows


def _MostHazards(courses: list[int], version: int, count: int = 2) -> list[int]:
    """The `count` courses with the most sections of hazard types (ripples or roots), the first
    in suite order on a tie."""
    from nauts_drake.world.courses import RIPPLES, ROOTS, GenerateCourse

    def Hazards(course: int) -> int:
        return sum(s.type in RIPPLES or s.type in ROOTS
                   for s in GenerateCourse(course, version).sections)

    return sorted(courses, key=lambda c: -Hazards(c))[:count]  # stable: ties in suite order


def _Showcase(trials: list[tuple[int, int]], count: int = 6) -> list[tuple[int, int]]:
    """`count` trials that together show the most section types (greedy, in suite order)."""
    from nauts_drake.world.courses import GenerateCourse

    chosen: list[tuple[int, int]] = []
    shown: set[str] = set()
    remaining = list(trials)
    while remaining and len(chosen) < count:
        best = max(remaining, key=lambda trial: len(
            {s.type for s in GenerateCourse(trial[0]).sections} - shown))
        chosen.append(best)
        shown |= {s.type for s in GenerateCourse(best[0]).sections}
        remaining.remove(best)
    return chosen


def RunBenchTrial(task: dict) -> dict:
    """Worker: one trial (the campaign's), plus its score, section crossings and, for NAUTS,
    the leading policy by section (`nauts_drake.evaluation.adaptation`)."""
    from nauts_drake.jobs.campaign import RunTrial

    return RunTrial(task, lambda run, summary: MeasureBenchTrial(task, run.logs, summary))


def MeasureBenchTrial(task: dict, logs: dict, summary: dict) -> dict:
    """The benchmark's own fields of a finished trial: its keys, OT, the score, the section
    crossings and, for NAUTS (logs with `policy_weights`), the leader sequence."""
    from nauts_drake.evaluation.adaptation import LeaderSequence
    from nauts_drake.evaluation.benchmark import Score
    from nauts_drake.evaluation.sections import SectionCrossings
    from nauts_drake.world.courses import GenerateCourse

    course = GenerateCourse(task["course"])
    crossings = SectionCrossings(course, logs["t"], logs["true_pose"][:, :2],
                                 summary["reached_goal"], summary["failure"])
    measured = {"method": task["method"], "course": task["course"], "seed": task["seed"],
                "optimal_time_s": course.optimal_time_s,
                "score": Score(summary["reached_goal"], summary["time_s"],
                               course.optimal_time_s),
                "sections": [dc.asdict(c) for c in crossings]}
    if "policy_weights" in logs and "policy_names" in logs:
        measured["leaders"] = LeaderSequence(course, logs["t"], logs["true_pose"],
                                             logs["policy_weights"],
                                             [str(n) for n in logs["policy_names"]])
    return measured


def Rejudge(source: str | Path, out: str | Path, records: str | Path | None = None) -> Path:
    """A finished bench run of an older generator version judged by this version's rules,
    where only the rules differ: every course diagram of `source` must equal this version's
    but for `failure`. Each trial's logs replay through `TrialJudge` with this version's
    failure rules (the trajectory up to a verdict does not depend on the judge: the judge
    only stops the simulation). A trial that a rule the old version did not have ends before
    its recorded end (`NewVerdict`) is cut there, and its result, metrics, score and crossings
    are recomputed; the others are copied as they were. Writes a bench run folder (bench.json
    records the source) and, with `records`, each rejudged trial's record under this version's
    records folder (none may be there yet); returns results.md's path."""
    import shutil

    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.evaluation.benchmark import BenchTrialKeys, Report
    from nauts_drake.evaluation.metrics import METRICS, EvaluateTrial, TrialRun
    from nauts_drake.evaluation.records import TrajectoryDigest
    from nauts_drake.io import NpzBytes
    from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
    from nauts_drake.world.courses import GENERATOR_VERSION
    from nauts_drake.world.patchwork import MakeTerrainMap

    def Dump(spec) -> str:
        return yaml_dump_typed(spec, schema=DiagramSpec)

    source, out = Path(source), Path(out)
    recorded = json.loads((source / "bench.json").read_text())
    if (out / "trials").exists():
        raise BenchError(f"--out {out}: already holds trials")
    added = FailuresAddedSince(recorded.get("generator_version"))
    changed = 0
    folders = sorted(source.glob("trials/*/c*/seed*"))
    suite_name = recorded.get("suite", "?")
    folder_of_records = (BenchRecordsFolder(records, suite_name, GENERATOR_VERSION)
                         if records is not None else None)
    if folder_of_records is not None:
        for folder in folders:
            method, course, seed = BenchTrialKeys(folder)
            if method not in METHODS:
                raise BenchError(f"{folder}: method {method!r} is not one this code knows; its "
                                 "record would have no overrides (rejudge with --no-records)")
            if RecordPath(folder_of_records, method, course, seed).exists():
                raise BenchError(f"--records {records}: already holds "
                                 f"{RecordPath(folder_of_records, method, course, seed)}")
    kept = []
    for folder in folders:
        result = ReadTrialResult(folder / "result.json")
        if result is None or not (folder / "logs.npz").exists():
            continue
        method, course, seed = BenchTrialKeys(folder)
        old = LoadDiagramSpec(CourseDiagramPath(source, course, seed))
        new = LoadDiagramSpec(CourseDiagramPath(out, course, seed) if CourseDiagramPath(
            out, course, seed).exists() else WriteCourseDiagram(out, course, seed))
        # The rules may differ, and the sections (read by reference rows only, written into
        # the course diagrams since 2026-12-25): neither changes the world a trial drove in.
        like_new = dc.replace(old, failure=new.failure, scenario=dc.replace(
            old.scenario, sections=new.scenario.sections))
        if Dump(like_new) != Dump(new):  # (some configs hold NaN)
            raise BenchError(f"{source}: course c{course} seed {seed} differs from this "
                             "version's in more than its failure rules; run it again")
        with np.load(folder / "logs.npz") as stored:
            logs = {key: stored[key] for key in stored.files}
        scenario = new.scenario
        verdict = EvaluateTrial(logs["t"], logs["true_pose"], np.asarray(scenario.goal),
                                scenario.goal_radius, scenario.time_limit, new.failure,
                                end_time=float(result["sim_time_s"]),
                                terrain=scenario.terrain)
        target = out / "trials" / method / f"c{course}" / f"seed{seed}"
        target.mkdir(parents=True, exist_ok=True)
        kept.append((method, course, seed))
        if not NewVerdict(verdict, result, added):
            shutil.copy2(folder / "logs.npz", target / "logs.npz")
            AtomicWriteText(target / "result.json", json.dumps(result, indent=2) + "\n")
            if folder_of_records is not None:
                WriteRecord(RecordPath(folder_of_records, method, course, seed), MakeRecord(
                    _Identity(suite_name, method, course, seed), result, "bench rejudge"))
            continue
        changed += 1
        keep = logs["t"] <= verdict.time_s + 1e-9
        logs = {key: value[keep] if value.shape[:1] == keep.shape else value
                for key, value in logs.items()}
        summary = {**result, "reached_goal": verdict.reached_goal, "failure": verdict.failure,
                   "stopped": verdict.stopped, "time_s": verdict.time_s,
                   "distance_m": verdict.distance_m, "sim_time_s": verdict.time_s,
                   "rejudged_from": str(folder)}
        terrain = MakeTerrainMap(scenario.terrain, scenario.seed)
        run = TrialRun(summary, logs, terrain.terrain_type_at)
        for metric in METRICS.values():
            summary[metric.name] = metric.compute(run)
        summary.update(MeasureBenchTrial({"method": method, "course": course, "seed": seed},
                                         logs, summary))
        summary["trajectory"] = TrajectoryDigest(logs)  # the cut logs; machine and code
        # version stay the source's: the trajectory was simulated there
        AtomicWriteBytes(target / "logs.npz", NpzBytes(logs))
        AtomicWriteText(target / "result.json", json.dumps(summary, indent=2) + "\n")
        if folder_of_records is not None:
            WriteRecord(RecordPath(folder_of_records, method, course, seed), MakeRecord(
                _Identity(suite_name, method, course, seed), summary, "bench rejudge"))
    settings = {**recorded, "generator_version": GENERATOR_VERSION,
                "rejudged_from": {"folder": str(source),
                                  "generator_version": recorded.get("generator_version"),
                                  "trials": len(folders), "verdicts_changed": changed}}
    settings.pop("records", None)  # the source's records are of its own version
    settings.pop("pairs", None)
    if folder_of_records is not None:
        settings["records"] = str(folder_of_records)
        settings["pairs"] = sorted({(c, s) for _, c, s in kept})
        settings["methods"] = list(dict.fromkeys([*settings.get("methods", []),
                                                  *(m for m, _, _ in kept)]))
    AtomicWriteText(out / "bench.json", json.dumps(settings, indent=2) + "\n")
    return Report(out)


def RunBench(suite_name: str, methods: list[str], out: str | Path, workers: int = 1,
             executor: str = "local", address: str | None = None, resume: bool = False,
             courses: int | None = None, progress: bool = True, command: str = "",
             records: str | Path | None = None, version: int | None = None) -> Path:
    """Runs the suite for every method (see the module docstring); returns results.md's path.
    `records`: the root of the tracked records (the CLI's `results/bench`), or None for none;
    `version`: the generator version's suites and courses (default: `GENERATOR_VERSION`)."""
    with OutputFolder(out, "bench", command):
        return _RunBench(suite_name, methods, out, workers, executor, address, resume, courses,
                         progress, command, records, version)


def _RunBench(suite_name: str, methods: list[str], out: str | Path, workers: int = 1,
              executor: str = "local", address: str | None = None, resume: bool = False,
              courses: int | None = None, progress: bool = True, command: str = "",
              records: str | Path | None = None, version: int | None = None) -> Path:
    """`RunBench` inside its folder's lock."""
    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.evaluation.benchmark import Report
    from nauts_drake.jobs.provenance import CodeVersion
    from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec

    RefreshModelSets()
    methods = ExpandMethods(list(methods))
    AddVariantMethods(methods)
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise BenchError(f"--methods: unknown {', '.join(unknown)}; known: "
                         + ", ".join(METHODS))
    if len(set(methods)) != len(methods):
        raise BenchError(f"--methods: a method is named twice ({' '.join(methods)})")
    out = Path(out)
    version = GeneratorVersion(version)
    trials = SuiteTrials(suite_name, courses=courses, version=version)
    settings = {"suite": suite_name, "generator_version": version,
                "courses": sorted({c for c, _ in trials}), "trials": len(trials)}
    _CheckSettings(out, settings, resume)
    folder_of_records = (BenchRecordsFolder(records, suite_name, version)
                         if records is not None else None)
    recorded_trials = _RecordedTrials(folder_of_records, suite_name, methods, trials, resume,
                                      version)
    executor_ = Executor(executor, workers, address)
    if resume:
        RemoveStaleTemps(out)
    recorded = json.loads((out / "bench.json").read_text()) if (
        resume and (out / "bench.json").exists()) else {}
    settings["methods"] = list(dict.fromkeys([*recorded.get("methods", []), *methods]))
    settings["commands"] = [*recorded.get("commands", []), command]
    if folder_of_records is not None:
        settings["records"] = str(folder_of_records)
        settings["pairs"] = [list(pair) for pair in trials]
    out.mkdir(parents=True, exist_ok=True)
    AtomicWriteText(out / "bench.json", json.dumps(settings, indent=2) + "\n")
    code_version = CodeVersion()
    tasks, done = [], 0
    for course, seed in trials:  # course by course: a stopped run has every method alike
        for method in methods:
            folder = out / "trials" / method / f"c{course}" / f"seed{seed}"
            if (method, course, seed) in recorded_trials:
                done += 1
                continue
            finished = ReadTrialResult(folder / "result.json", seed)
            if finished is not None:
                if folder_of_records is not None:  # a trial of a run made before its records
                    WriteRecord(RecordPath(folder_of_records, method, course, seed), MakeRecord(
                        _Identity(suite_name, method, course, seed, version), finished,
                        command))
                done += 1
                continue
            (folder / "error.txt").unlink(missing_ok=True)
            diagram = CourseDiagramPath(out, course, seed)
            if not diagram.exists():
                WriteCourseDiagram(out, course, seed, version)
            spec = LoadDiagramSpec(diagram, list(METHODS[method].overrides))
            tasks.append({"diagram": str(diagram), "folder": str(folder), "method": method,
                          "course": course, "seed": seed, "code_version": code_version,
                          "spec_yaml": yaml_dump_typed(spec, schema=DiagramSpec)})
    bar = ProgressBar(done + len(tasks), "trial", progress, initial=done)
    started = time.perf_counter()
    try:
        for k, result in executor_.Map(RunBenchTrial, tasks):
            task = tasks[k]
            if "error" in result:
                folder = Path(task["folder"])
                folder.mkdir(parents=True, exist_ok=True)
                AtomicWriteText(folder / "error.txt", result["traceback"])
            elif folder_of_records is not None:
                WriteRecord(RecordPath(folder_of_records, task["method"], task["course"],
                                       task["seed"]),
                            MakeRecord(_Identity(suite_name, task["method"], task["course"],
                                                 task["seed"], version), result, command))
            bar.Advance(f"{task['method']} c{task['course']} seed {task['seed']}: "
                        + ("error" if "error" in result else "goal" if result["reached_goal"]
                           else str(result["failure"] or result["stopped"])))
    finally:
        bar.Close()
    return Report(out, wall_s=time.perf_counter() - started)


def _Identity(suite_name: str, method: str, course: int, seed: int,
              version: int | None = None) -> dict:
    """The identity fields of a trial's record (`nauts_drake.evaluation.records.IDENTITY`)."""
    return {"suite": suite_name, "generator_version": GeneratorVersion(version), "method": method,
            "overrides": list(METHODS[method].overrides), "models": MethodModels(method),
            "course": course, "seed": seed}


_METHOD_MODEL_FILES: dict[tuple[str, tuple[str, ...]], list[tuple[str, str]]] = {}


def MethodModels(method: str) -> dict[str, str]:
    """{dotted field: content digest} of the model files `method`'s blocks read
    (`nauts_drake.evaluation.records.ModelDigests`). Every course's diagram is the shipped
    base with its own scenario, and a method swaps the whole controller in, so the files
    follow from the method alone: they are read off the base diagram with its overrides."""
    from nauts_drake.evaluation.records import ModelDigests
    from nauts_drake.spec.checks import ModelFiles
    from nauts_drake.spec.diagram import LoadDiagramSpec

    key = (method, METHODS[method].overrides)
    if key not in _METHOD_MODEL_FILES:
        spec = LoadDiagramSpec(BASE_DIAGRAM, list(METHODS[method].overrides))
        _METHOD_MODEL_FILES[key] = ModelFiles(spec)
    return ModelDigests(_METHOD_MODEL_FILES[key])


def _RecordedTrials(folder: Path | None, suite_name: str, methods: list[str],
                    trials: list[tuple[int, int]], resume: bool,
                    version: int | None = None) -> set[tuple[str, int, int]]:
    """The (method, course, seed) of this run that `folder` holds records of, each checked to
    be that trial's (another trial's or a corrupt record raises, naming the file and field).
    Without `resume`, any record refuses the run: it would be run again beside its record."""
    if folder is None:
        return set()
    found = set()
    for course, seed in trials:
        for method in methods:
            path = RecordPath(folder, method, course, seed)
            if path.exists():
                try:
                    ReadRecord(path, _Identity(suite_name, method, course, seed, version))
                except RecordError as e:
                    raise BenchError(str(e)) from e
                found.add((method, course, seed))
    if found and not resume:
        example = RecordPath(folder, *sorted(found)[0])
        raise BenchError(f"--records {folder.parent}: holds the records of {len(found)} of "
                         f"this run's trials (e.g. {example}); pass --resume to continue from "
                         "them, or another --records folder")
    return found


NEW_FAILURES: dict[int, tuple[str, ...]] = {3: ("shock",), 4: ("off_terrain",)}
"""Generator version -> the verdicts its rules added (3: the ride limit; 4: the edge rule)."""


def FailuresAddedSince(version: int | None) -> tuple[str, ...]:
    """The verdicts the rules of the versions after `version` (None: version 1) up to this one
    added: the only ones a rejudge of a run of that version may give."""
    from nauts_drake.world.courses import GENERATOR_VERSION

    since = 1 if version is None else int(version)
    return tuple(failure for added, failures in sorted(NEW_FAILURES.items())
                 if since < added <= GENERATOR_VERSION for failure in failures)


def NewVerdict(replayed, recorded: dict, added: tuple[str, ...]) -> bool:
    """Whether a replay under the new rules ends the trial with a failure one of them `added`,
    no later than it ended. Other differences are not the rules': the monitor judged on its
    own samples, one plant step after the logger's, so a replay may miss a borderline "stuck"
    window or see a borderline "shock" the monitor did not."""
    return (replayed.failure in added and recorded.get("failure") != replayed.failure
            and replayed.time_s <= float(recorded["time_s"]) + 1e-9)


def _CheckSettings(out: Path, settings: dict, resume: bool) -> None:
    record = out / "bench.json"
    if out.exists() and not out.is_dir():
        raise BenchError(f"--out {out}: is a file, not a folder")
    if not resume:
        if (out / "trials").exists() and any((out / "trials").rglob("result.json")):
            raise BenchError(f"--out {out}: already holds trial results; pass --resume to "
                             "continue that run, or another folder")
        return
    if not record.exists():
        if (out / "trials").exists():
            raise BenchError(f"--out {out}: has trials but no bench.json; not a bench run")
        return
    try:
        recorded = json.loads(record.read_text())
    except (OSError, ValueError) as e:
        raise BenchError(f"--resume {out}: bench.json unreadable ({e})") from e
    differences = [f"{key} {recorded.get(key)!r} there, {value!r} here"
                   for key, value in settings.items() if recorded.get(key) != value]
    if differences:
        raise BenchError(f"--resume {out}: that run has other settings: "
                         + "; ".join(differences))
