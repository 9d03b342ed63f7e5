"""The benchmark's statistics and report (docs/benchmark.md), from a bench run's trial folders:
results.csv, sections.csv, results.md, the figures and report.html (the same, self-contained,
each trial linked to its files).

Per method over its (course, seed) trials:
- success rate with a Wilson 95 % interval;
- **score**, BARN's form with our clip: success x OT / clip(T, OT, 4 OT), with OT the route's
  length at the top speed (1 m/s): the average speed along the straight line as a share of
  the top speed, 0.25 at and beyond 4 OT, 0 for a failure. (BARN clips at [4 OT, 8 OT]: its
  clutter keeps its robot far below top speed, so every quick success scores the same; ours
  keeps telling a faster success from a slower one.) Mean with a bootstrap 95 % interval and
  the interquartile mean (IQM, as rliable recommends);
- TT and DT over the successful trials with bootstrap intervals;
- against a reference method (the NAUTS default) on the pairs both ran: the discordant pairs,
  the exact McNemar p on success, and the paired bootstrap interval of the score difference;
- per section type: crossings / attempts (`nauts_drake.evaluation.sections`).

The qualification table (the five demonstrators per section type) comes first when they ran.
Everything is deterministic: bootstrap draws come from `numpy.random.default_rng(0)`.

The trials come from a run's records (`nauts_drake.evaluation.records`) when the run kept them
(bench.json names the folder), else from its trial folders; `ReportRecords` reports a records
folder alone. Both read the same fields, so a report from records equals the report from the
run folder. The last table says where each row's trials ran (machine and code version).
"""

from __future__ import annotations

import csv
import dataclasses as dc
import io
import json
import math
from collections import Counter
from pathlib import Path

import numpy as np

from nauts_drake.evaluation.adaptation import (
    MIN_ADAPTATION,
    MIN_LEAD,
    Adaptation,
    FormatAdaptation,
)
from nauts_drake.evaluation.html_report import WriteHtmlReport
from nauts_drake.evaluation.paired import BootstrapMean, DetectableDifference, ExactMcNemar, Wilson
from nauts_drake.evaluation.records import MachineLabel, ReadRecords, RecordPath, TrialResult
from nauts_drake.evaluation.report import ReadTrialResult
from nauts_drake.evaluation.room import FormatRoom, RoomRows
from nauts_drake.evaluation.sections import (
    QUALIFICATION_MARGIN,
    IsTrue,
    Qualification,
    QualificationVerdict,
)
from nauts_drake.io import AtomicWriteBytes, AtomicWriteText

SCORE_FULL = 1.0
"""Times OT within which a success scores 1 (at 1, only a run at top speed all along)."""
SCORE_FLOOR = 4.0
"""Times OT beyond which a success scores SCORE_FULL / SCORE_FLOOR."""
TRIAL_FIELDS = ("method", "course", "seed", "reached_goal", "failure", "time_s", "distance_m",
                "optimal_time_s", "score", "privileged", "wall_s", "error", "machine",
                "code_version", "trajectory")
SECTION_FIELDS = ("method", "course", "seed", "index", "type", "length_m", "entered",
                  "crossed", "failed", "time_s")


def Score(reached_goal: bool, time_s: float, optimal_time_s: float) -> float:
    """The trial's score (see the module docstring)."""
    if not reached_goal:
        return 0.0
    clipped = min(max(time_s, SCORE_FULL * optimal_time_s), SCORE_FLOOR * optimal_time_s)
    return SCORE_FULL * optimal_time_s / clipped


def InterquartileMean(values) -> float:
    """The mean of the middle 50 % (the 25 % at each end dropped, fractional weights at the
    cuts, as scipy.stats.trim_mean with 0.25 for sizes divisible by 4)."""
    values = np.sort(np.asarray(values, float))
    n = values.size
    if n == 0:
        return math.nan
    low, high = 0.25 * n, 0.75 * n
    edges = np.arange(n + 1)
    weights = np.clip(np.minimum(edges[1:], high) - np.maximum(edges[:-1], low), 0.0, 1.0)
    return float(weights @ values / weights.sum())


@dc.dataclass
class MethodRow:
    method: str
    trials: int
    errors: int
    successes: int
    success_interval: tuple[float, float]
    score: tuple[float, float, float]
    score_iqm: float
    tt: tuple[float, float, float]
    dt: tuple[float, float, float]
    privileged: bool


@dc.dataclass
class PairedScoreRow:
    method: str
    reference: str
    pairs: int
    only_reference_succeeded: int
    only_method_succeeded: int
    mcnemar_p: float
    score_difference: tuple[float, float, float]
    """Mean of score(method) - score(reference) over the pairs, bootstrap 95 % interval."""


def BenchTrialKeys(folder: Path) -> tuple[str, int, int]:
    """(method, course seed, scenario seed) of a trial folder OUT/trials/<method>/c<course>/
    seed<seed>."""
    return folder.parts[-3], int(folder.parts[-2][1:]), int(folder.name[4:])


def ReadTrials(out: str | Path, records: str | Path | None = None,
               keys: set[tuple[str, int, int]] | None = None
               ) -> tuple[list[dict], list[dict]]:
    """(trial rows, section rows): with `records`, of the records there (only `keys`, the
    (method, course, seed) of a run, when given) and of the trials under OUT/trials that raised
    and have no record; else of every trial folder under OUT/trials (errors included)."""
    return _Rows(_Trials(out, _Load(records), keys))


def _Rows(entries: list[tuple]) -> tuple[list[dict], list[dict]]:
    """`ReadTrials`' rows of `_Trials` entries."""
    trials, sections = [], []
    for method, course, seed, result, error in entries:
        row = {"method": method, "course": course, "seed": seed}
        if result is not None:
            row.update({k: result.get(k) for k in TRIAL_FIELDS if k not in row})
            row["machine"] = MachineLabel(result.get("machine"))
            row["code_version"] = result.get("code_version") or "unrecorded"
            row["error"] = ""
            for crossing in result.get("sections", []):
                sections.append({"method": method, "course": course, "seed": seed,
                                 **{k: crossing.get(k) for k in SECTION_FIELDS[3:]}})
        else:
            row["error"] = error
        trials.append(row)
    return trials, sections


def _Load(records: str | Path | None) -> list[dict] | None:
    return ReadRecords(records) if records is not None else None


def _Trials(out: str | Path | None, records: list[dict] | None,
            keys: set[tuple[str, int, int]] | None) -> list[tuple]:
    """(method, course, seed, result or None, error text or None) of each trial, sorted: from
    `records` (read records; only `keys` when given), then the trial folders under OUT/trials
    that have none."""
    found: dict[tuple[str, int, int], tuple[dict | None, str | None]] = {}
    if records is not None:
        for record in records:
            key = (record["method"], int(record["course"]), int(record["seed"]))
            if keys is None or key in keys:
                found[key] = (TrialResult(record), None)
    for folder in sorted(Path(out).glob("trials/*/c*/seed*")) if out is not None else []:
        key = BenchTrialKeys(folder)
        if key in found or (records is not None and keys is not None and key not in keys):
            continue
        result = ReadTrialResult(folder / "result.json")  # a trial whose record is missing
        if result is not None:
            found[key] = (result, None)
        elif (folder / "error.txt").exists():
            lines = (folder / "error.txt").read_text().strip().splitlines()
            found[key] = (None, lines[-1] if lines else "error")
    return [(*key, *found[key]) for key in sorted(found)]


def ReadLeaderSequences(out: str | Path, records: str | Path | None = None,
                        keys: set[tuple[str, int, int]] | None = None
                        ) -> dict[str, list[dict]]:
    """Per method, the `LeaderSequence` of each NAUTS trial: from its result, or recomputed
    from its logs (a run made before results kept them)."""
    return _Leaders(out, _Trials(out, _Load(records), keys))


def _Leaders(out: str | Path | None, entries: list[tuple]) -> dict[str, list[dict]]:
    """`ReadLeaderSequences` of `_Trials` entries."""
    from nauts_drake.evaluation.adaptation import LeaderSequence
    from nauts_drake.world.courses import GenerateCourse

    found: dict[str, list[dict]] = {}
    for method, course, seed, result, _ in entries:
        if result is None:
            continue
        sequence = result.get("leaders")
        logs_path = (Path(out) / "trials" / method / f"c{course}" / f"seed{seed}" / "logs.npz"
                     if out is not None else None)
        if sequence is None and logs_path is not None and logs_path.exists():
            with np.load(logs_path) as logs:
                if "policy_weights" in logs.files and "policy_names" in logs.files:
                    sequence = LeaderSequence(
                        GenerateCourse(course), logs["t"], logs["true_pose"],
                        logs["policy_weights"], [str(n) for n in logs["policy_names"]])
        if sequence is not None:
            found.setdefault(method, []).append(sequence)
    return found


def RunRecords(out: str | Path, settings: dict
               ) -> tuple[Path | None, set[tuple[str, int, int]] | None]:
    """The records folder a bench run kept (bench.json's `records`, when it still exists) and
    the run's trial keys (its methods on its (course, seed) pairs); (None, None) for a run
    without records, whose trial folders are the source."""
    folder = settings.get("records")
    if not folder or not Path(folder).is_dir() or "pairs" not in settings:
        return None, None
    keys = {(method, int(course), int(seed)) for method in settings.get("methods", [])
            for course, seed in settings["pairs"]}
    return Path(folder), keys


def MethodRows(trials: list[dict]) -> list[MethodRow]:
    rng = np.random.default_rng(0)
    rows = []
    for method in dict.fromkeys(t["method"] for t in trials):
        mine = [t for t in trials if t["method"] == method]
        judged = [t for t in mine if not t["error"]]
        wins = [t for t in judged if t["reached_goal"]]
        scores = [float(t["score"]) for t in judged]
        rows.append(MethodRow(
            method, len(mine), len(mine) - len(judged), len(wins), Wilson(len(wins), len(judged)),
            BootstrapMean(scores, rng), InterquartileMean(scores),
            BootstrapMean([float(t["time_s"]) for t in wins], rng),
            BootstrapMean([float(t["distance_m"]) for t in wins], rng),
            any(bool(t["privileged"]) for t in judged)))
    return rows


def PairedRows(trials: list[dict], reference: str) -> list[PairedScoreRow]:
    """Every other method against `reference` on the (course, seed) pairs both judged."""
    rng = np.random.default_rng(0)
    by_key = {(t["method"], t["course"], t["seed"]): t for t in trials if not t["error"]}
    ref = {(c, s): t for (m, c, s), t in by_key.items() if m == reference}
    rows = []
    for method in dict.fromkeys(t["method"] for t in trials):
        if method == reference:
            continue
        pairs = [(ref[c, s], t) for (m, c, s), t in by_key.items() if m == method and (c, s) in ref]
        if not pairs:
            continue
        only_ref = sum(a["reached_goal"] and not b["reached_goal"] for a, b in pairs)
        only_me = sum(b["reached_goal"] and not a["reached_goal"] for a, b in pairs)
        rows.append(PairedScoreRow(
            method, reference, len(pairs), only_ref, only_me, ExactMcNemar(only_ref, only_me),
            BootstrapMean([float(b["score"]) - float(a["score"]) for a, b in pairs], rng)))
    return rows


def SectionRates(sections: list[dict]) -> dict[str, dict[str, tuple[int, int]]]:
    """method -> section type -> (crossed, attempts)."""
    rates: dict[str, dict[str, tuple[int, int]]] = {}
    for row in sections:
        if not IsTrue(row["entered"]):
            continue
        crossed, attempts = rates.setdefault(row["method"], {}).get(row["type"], (0, 0))
        rates[row["method"]][row["type"]] = (crossed + IsTrue(row["crossed"]), attempts + 1)
    return rates


def Report(out: str | Path, reference: str = "nauts", wall_s: float | None = None,
           figures: bool = True) -> Path:
    """Writes results.csv, sections.csv, results.md (and the figures) of a bench run: from the
    records it kept (`RunRecords`), else from its trial folders."""
    out = Path(out)
    settings = json.loads((out / "bench.json").read_text()) if (out / "bench.json").exists() else {}
    records, keys = RunRecords(out, settings)
    entries = _Trials(out, _Load(records), keys)  # every record and result read once
    trials, sections = _Rows(entries)
    return _WriteReport(out, settings, trials, sections, _Leaders(out, entries), reference,
                        wall_s, figures)


def ReportRecords(records: str | Path, out: str | Path, reference: str = "nauts",
                  figures: bool = True) -> Path:
    """Writes the report of every record in a records folder into `out` (no logs needed; the
    trial table links each record)."""
    records, out = Path(records), Path(out)
    found = ReadRecords(records)
    suites = sorted({f"{r['suite']} (generator version {r['generator_version']})" for r in found})
    settings = {"suite": ", ".join(suites) or "?",
                "commands": list(dict.fromkeys(r.get("command") or "" for r in found)),
                "records": str(records)}
    settings["commands"] = [c for c in settings["commands"] if c]
    entries = _Trials(None, found, None)
    trials, sections = _Rows(entries)
    leaders = _Leaders(None, entries)
    for trial in trials:
        trial["record"] = RecordPath(records, trial["method"], trial["course"], trial["seed"])
    return _WriteReport(out, settings, trials, sections, leaders, reference, None, figures)


def _WriteReport(out: Path, settings: dict, trials: list[dict], sections: list[dict],
                 leaders: dict[str, list[dict]], reference: str, wall_s: float | None,
                 figures: bool) -> Path:
    from nauts_drake.world.courses import SECTION_TYPES

    out.mkdir(parents=True, exist_ok=True)
    WriteCsv(out / "results.csv", trials, TRIAL_FIELDS)
    WriteCsv(out / "sections.csv", sections, SECTION_FIELDS)
    rows = MethodRows(trials)
    lines = [f"# Benchmark: suite `{settings.get('suite', '?')}`", ""]
    if settings.get("records"):
        lines.append(f"- trials from the records in `{settings['records']}`")
    for command in settings.get("commands", []):
        lines.append(f"- `{command}`")
    source = settings.get("rejudged_from")
    if source:
        lines.append(f"- rejudged (`nauts-drake bench rejudge`) from `{source['folder']}` "
                     f"(generator version {source['generator_version']}): "
                     f"{source['verdicts_changed']} of {source['trials']} verdicts changed")
    keys = {(t["course"], t["seed"]) for t in trials}
    lines += ["", f"{len(trials)} trials on {len(keys)} (course, seed) pairs"
              + (f"; this run's wall time {wall_s:.0f} s" if wall_s is not None else "") + ".",
              "", FormatMethodTable(rows)]
    if rows:
        n = max(r.trials - r.errors for r in rows)
        pooled = sum(r.trials - r.errors - r.successes for r in rows) / max(
            sum(r.trials - r.errors for r in rows), 1)
        lines += ["", f"With {n} pairs at the pooled failure rate {pooled:.0%}, a two-sided 5 % "
                  f"test has 80 % power for a success-rate difference of about "
                  f"{DetectableDifference(n, pooled):.0%} (normal approximation, "
                  "unpaired: the paired McNemar test sees less when failures are shared)."]
    paired = PairedRows(trials, reference)
    if paired:
        lines += ["", f"## Paired against `{reference}`", "", FormatPairedTable(paired)]
    room = RoomRows(trials)
    if room:
        lines += ["", "## The room among the learned parts, and the share each row captures",
                  "", "Paired on the pairs every row of the line ran (nauts_drake.evaluation."
                  "room): the best part is the policy alone with the best mean score there.", "",
                  FormatRoom(room)]
    qualifiers = [r for r in sections if r["method"].startswith("demo_")]
    if qualifiers:
        lines += ["", "## Qualification: the demonstrators by section type", "",
                  FormatQualification(qualifiers)]
    if leaders:
        lines += ["", "## Do the weights follow the terrain? (leading policy by section type)",
                  "", "U = I(leader; section) / H(leader), pooled over the method's trials "
                  "(nauts_drake.evaluation.adaptation): a method adapts when U beats the "
                  f"circular-shift chance level, U >= {MIN_ADAPTATION} and the median lead "
                  f"(largest weight less the second) >= {MIN_LEAD}.", "",
                  FormatAdaptation([Adaptation(m, s) for m, s in leaders.items()])]
    rates = SectionRates(sections)
    if rates:
        types = [t for t in SECTION_TYPES if any(t in v for v in rates.values())]
        lines += ["", "## Sections crossed / entered, by type", "",
                  "| method | " + " | ".join(types) + " |",
                  "|---|" + "---:|" * len(types)]
        for method, by_type in rates.items():
            cells = [f"{by_type[t][0]}/{by_type[t][1]}" if t in by_type else "—" for t in types]
            lines.append(f"| {method} | " + " | ".join(cells) + " |")
    cost = FormatCost(trials)
    if cost:
        lines += ["", "## What the rows cost (each trial's own wall time)", "", cost]
    machines = FormatMachines(trials)
    if machines:
        lines += ["", "## Where the trials ran", "", machines]
    if figures and rows:
        PlotScores(rows, out / "scores.png")
        if rates:
            PlotSectionRates(rates, out / "sections.png")
        PlotProfile(trials, out / "profile.png")
        lines += ["", "Figures: `scores.png` (score per method, 95 % intervals), `sections.png` "
                  "(sections crossed by type), `profile.png` (performance profile)."]
    path = out / "results.md"
    AtomicWriteText(path, "\n".join(lines) + "\n")
    WriteHtmlReport("\n".join(lines), out / "report.html",
                    [out / "scores.png", out / "sections.png", out / "profile.png"] if figures
                    else [], [_TrialLink(out, t) for t in trials],
                    title=f"nauts-drake benchmark: {settings.get('suite', '?')}")
    return path


def _TrialLink(out: Path, trial: dict) -> dict:
    """The trial's row in report.html, linked to the files of it that exist: its result and
    logs under OUT/trials, its error, or (a report of records) its record."""
    import os

    folder = f"trials/{trial['method']}/c{trial['course']}/seed{trial['seed']}"
    verdict = ("error" if trial["error"] else "goal" if trial["reached_goal"]
               else trial["failure"])
    candidates = ({"error": f"{folder}/error.txt"} if trial["error"] else
                  {"result": f"{folder}/result.json", "logs": f"{folder}/logs.npz"})
    files = {name: path for name, path in candidates.items() if (out / path).exists()}
    if "record" in trial:
        files["record"] = os.path.relpath(Path(trial["record"]).resolve(), out.resolve())
    return {"label": {"method": trial["method"], "course": trial["course"],
                      "seed": trial["seed"], "verdict": verdict,
                      "time (s)": "" if trial["error"] else f"{float(trial['time_s']):.1f}",
                      "score": "" if trial["error"] else f"{float(trial['score']):.3f}"},
            "files": files}


def FormatMethodTable(rows: list[MethodRow]) -> str:
    lines = ["| method | trials | success [95 % CI] | score [95 % CI] | score IQM | TT (s) "
             "[95 % CI] | DT (m) [95 % CI] |", "|---|---:|---|---|---:|---|---|"]
    for r in rows:
        judged = r.trials - r.errors
        name = f"{r.method} (privileged)" if r.privileged else r.method
        errors = f" ({r.errors} errors)" if r.errors else ""
        lines.append(
            f"| {name} | {judged}{errors} | {r.successes}/{judged} [{r.success_interval[0]:.0%}, "
            f"{r.success_interval[1]:.0%}] | {_Interval(r.score)} | {r.score_iqm:.3f} | "
            f"{_Interval(r.tt, 1)} | {_Interval(r.dt, 1)} |")
    return "\n".join(lines)


def FormatCost(trials: list[dict], workers: int = 2) -> str:
    """Per method, the median and the sum of its trials' wall times (the simulation and the
    judge, as `result.json` records them: a worker's start-up and the diagram builds between
    trials come on top), and what every row together costs at `workers` workers."""
    walls: dict[str, list[float]] = {}
    for t in trials:
        if not t["error"] and t.get("wall_s") not in (None, ""):
            walls.setdefault(t["method"], []).append(float(t["wall_s"]))
    if not walls:
        return ""
    lines = ["| method | trials | median per trial (s) | sum (s) |", "|---|---:|---:|---:|"]
    for method, values in walls.items():
        lines.append(f"| {method} | {len(values)} | {np.median(values):.1f} | "
                     f"{sum(values):.0f} |")
    total = sum(sum(v) for v in walls.values())
    hours = total / workers / 3600
    lines += ["", f"Every row here: {total:.0f} s of trial time, about {hours:.2f} h at "
              f"{workers} workers before start-up and builds."]
    return "\n".join(lines)


def FormatMachines(trials: list[dict]) -> str:
    """Per method, how many of its trials ran on each machine and with which code versions."""
    judged = [t for t in trials if not t["error"]]
    if not judged:
        return ""
    lines = ["| method | machines (trials) | code versions (trials) |", "|---|---|---|"]
    for method in dict.fromkeys(t["method"] for t in judged):
        mine = [t for t in judged if t["method"] == method]
        machines = Counter(t.get("machine") or "unrecorded" for t in mine)
        codes = Counter(t.get("code_version") or "unrecorded" for t in mine)
        lines.append(f"| {method} | " + "; ".join(f"{m} ({n})" for m, n in machines.items())
                     + " | " + "; ".join(f"`{c}` ({n})" for c, n in codes.items()) + " |")
    return "\n".join(lines)


def FormatPairedTable(rows: list[PairedScoreRow]) -> str:
    lines = ["| method | pairs | reference only / method only succeeded | McNemar p | score "
             "difference (method − reference) [95 % CI] |", "|---|---:|---|---:|---|"]
    for r in rows:
        lines.append(f"| {r.method} | {r.pairs} | {r.only_reference_succeeded} / "
                     f"{r.only_method_succeeded} | {r.mcnemar_p:.3f} | "
                     f"{_Interval(r.score_difference)} |")
    return "\n".join(lines)


def FormatQualification(sections: list[dict]) -> str:
    """Per section type: each demonstrator's crossings / attempts and median pace; the best."""
    from nauts_drake.world.courses import SECTION_TYPES

    table, best = Qualification(sections)
    methods = sorted({r["method"] for r in sections})
    lines = ["| section type | " + " | ".join(m.removeprefix("demo_") for m in methods)
             + " | best |", "|---|" + "---|" * len(methods) + "---|"]
    for section_type in [t for t in SECTION_TYPES if t in table]:
        cells = []
        for m in methods:
            cell = table[section_type].get(m)
            cells.append("—" if cell is None else f"{cell.crossed}/{cell.attempts}, "
                         + ("—" if math.isnan(cell.median_pace) else f"{cell.median_pace:.2f} s/m"))
        lines.append(f"| {section_type} | " + " | ".join(cells)
                     + f" | {best[section_type].removeprefix('demo_')} |")
    leader, count, qualifies = QualificationVerdict(best)
    verdict = "qualifies" if qualifies else "does not qualify"
    margin = int(len(best) * QUALIFICATION_MARGIN)
    lines += ["", f"Best on the most types: {leader.removeprefix('demo_')} ({count} of "
              f"{len(best)}): the suite **{verdict}** (rule: no demonstrator best on more than "
              "half of the section types; best = most crossings per attempt, then the lowest "
              f"median pace). With the margin (none best on more than {margin} of {len(best)}): "
              + ("met." if count <= margin else "not met.")]
    return "\n".join(lines)


# --- Files and figures -----------------------------------------------------------------------


def WriteCsv(path: str | Path, rows: list[dict], fields: tuple[str, ...] | None = None) -> None:
    text = io.StringIO()
    fields = fields or tuple(rows[0]) if rows else (fields or ())
    writer = csv.DictWriter(text, fieldnames=list(fields), extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    AtomicWriteText(path, text.getvalue())


def PlotCourses(pairs: list[tuple[int, int]], path: str | Path) -> None:
    """Top views of (course, seed) pairs: ground types, obstacles, route, start pose, goal."""
    from nauts_drake.evaluation.plots import _Pyplot
    from nauts_drake.world.courses import GenerateCourse, ObstacleDiscs
    from nauts_drake.world.obstacles import PlaceObstacles
    from nauts_drake.world.patchwork import MakeTerrainMap
    from nauts_drake.world.world import KeepClearDiscs

    plt = _Pyplot()
    columns = min(3, len(pairs))
    rows = math.ceil(len(pairs) / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 4.2 * rows),
                                squeeze=False)
    for ax, (course_seed, seed) in zip(axes.flat, pairs, strict=False):
        course = GenerateCourse(course_seed)
        scenario = course.Scenario(seed)
        tmap = MakeTerrainMap(scenario.terrain, seed)
        f = tmap.field
        gx, gy = np.meshgrid(np.linspace(f.x0, f.x_max, 240), np.linspace(f.y0, f.y_max, 240))
        ax.imshow(_TypeImage(tmap, gx, gy), origin="lower", extent=(f.x0, f.x_max, f.y0, f.y_max))
        discs = ObstacleDiscs(PlaceObstacles(scenario.terrain, tmap, seed,
                                             KeepClearDiscs(scenario)))
        for x, y, r in discs:
            ax.add_patch(plt.Circle((x, y), max(r, 0.12), color="black", lw=0))
        goal = course.goal
        ax.plot([0, goal[0]], [0, goal[1]], "w--", lw=1)
        ax.arrow(0, 0, 1.5 * math.cos(course.start_yaw), 1.5 * math.sin(course.start_yaw),
                 width=0.25, color="red")
        ax.plot(*goal, marker="*", color="gold", markersize=14, markeredgecolor="black")
        ax.set_title(f"c{course_seed}: " + ", ".join(s.type for s in course.sections),
                     fontsize=8)
        ax.set_aspect("equal")
    for ax in list(axes.flat)[len(pairs):]:
        ax.axis("off")
    figure.tight_layout()
    _SavePng(figure, path)


def PlotHazardRelief(courses: list[int], version: int, path: str | Path,
                     sample: float = 0.025) -> None:
    """Top views of version `version`'s hazards on courses `courses`: the ground's height minus
    version 4's on the same course (cm; the two share route, sections and ground, docs/
    benchmark.md), sampled every `sample` m so that the 40 cm washboard is not aliased, beside
    the ground types."""
    from nauts_drake.evaluation.plots import _Pyplot
    from nauts_drake.world.courses import GenerateCourse
    from nauts_drake.world.patchwork import MakeTerrainMap

    plt = _Pyplot()
    figure, axes = plt.subplots(len(courses), 2, figsize=(9.0, 4.2 * len(courses)),
                                squeeze=False)
    for (types_ax, relief_ax), course_seed in zip(axes, courses, strict=True):
        course = GenerateCourse(course_seed, version)
        tmap = MakeTerrainMap(course.Scenario(course_seed).terrain, course_seed)
        ground = MakeTerrainMap(GenerateCourse(course_seed, 4).Scenario(course_seed).terrain,
                                course_seed).field
        f = tmap.field
        xs = np.arange(f.x0, f.x_max, sample)
        ys = np.arange(f.y0, f.y_max, sample)
        gx, gy = np.meshgrid(xs, ys)
        relief = 100.0 * (f.height(gx, gy) - ground.height(gx, gy))
        extent = (f.x0, f.x_max, f.y0, f.y_max)
        types_ax.imshow(_TypeImage(tmap, gx[::8, ::8], gy[::8, ::8]), origin="lower",
                        extent=extent)
        shown = relief_ax.imshow(relief, origin="lower", extent=extent, cmap="RdBu_r",
                                 vmin=-8, vmax=8)
        figure.colorbar(shown, ax=relief_ax, label="height − version 4's (cm)", shrink=0.8)
        for ax in (types_ax, relief_ax):
            ax.plot([0, course.goal[0]], [0, course.goal[1]], "k--", lw=0.6)
            ax.set_aspect("equal")
        types_ax.set_title(f"c{course_seed}: " + ", ".join(sec.type for sec in course.sections),
                           fontsize=8)
        relief_ax.set_title(f"c{course_seed}, version {version}'s hazards", fontsize=8)
    figure.tight_layout()
    _SavePng(figure, path)


def _TypeImage(tmap, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """The ground types' colours at the grid points (gx, gy): an RGB image of gx's shape."""
    from nauts_drake.world.terrain_types import GetTerrainType

    names = tmap.terrain_type_at(gx.ravel(), gy.ravel())
    colors = {n: GetTerrainType(n).color for n in tmap.type_names}
    return np.array([colors[n] for n in names]).reshape(*gx.shape, 3)


def PlotScores(rows: list[MethodRow], path: Path) -> None:
    from nauts_drake.evaluation.plots import _Pyplot

    plt = _Pyplot()
    figure, ax = plt.subplots(figsize=(7, 0.35 * len(rows) + 1.2))
    y = np.arange(len(rows))[::-1]
    means = np.array([r.score[0] for r in rows])
    low = means - np.array([r.score[1] for r in rows])
    high = np.array([r.score[2] for r in rows]) - means
    ax.errorbar(means, y, xerr=[low, high], fmt="o", color="black", capsize=3)
    ax.set_yticks(y, [r.method + (" *" if r.privileged else "") for r in rows], fontsize=8)
    ax.set_xlabel("score (mean, 95 % bootstrap interval; * privileged)")
    ax.set_xlim(0, 1)
    figure.tight_layout()
    _SavePng(figure, path)


def PlotSectionRates(rates: dict[str, dict[str, tuple[int, int]]], path: Path) -> None:
    from nauts_drake.evaluation.plots import _Pyplot
    from nauts_drake.world.courses import SECTION_TYPES

    plt = _Pyplot()
    types = [t for t in SECTION_TYPES if any(t in v for v in rates.values())]
    methods = list(rates)
    grid = np.full((len(methods), len(types)), np.nan)
    for i, m in enumerate(methods):
        for j, t in enumerate(types):
            if t in rates[m]:
                crossed, attempts = rates[m][t]
                grid[i, j] = crossed / attempts
    figure, ax = plt.subplots(figsize=(0.8 * len(types) + 2.5, 0.35 * len(methods) + 1.5))
    shown = ax.imshow(grid, vmin=0, vmax=1, cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(types)), types, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(methods)), methods, fontsize=8)
    figure.colorbar(shown, ax=ax, label="sections crossed / entered")
    figure.tight_layout()
    _SavePng(figure, path)


def PlotProfile(trials: list[dict], path: Path) -> None:
    """Performance profile: the share of a method's trials scoring above each threshold."""
    from nauts_drake.evaluation.plots import _Pyplot

    plt = _Pyplot()
    figure, ax = plt.subplots(figsize=(6, 4))
    thresholds = np.linspace(0, 1, 101)
    for method in dict.fromkeys(t["method"] for t in trials):
        scores = np.array([float(t["score"]) for t in trials
                           if t["method"] == method and not t["error"]])
        if scores.size:
            ax.plot(thresholds, [(scores > tau).mean() for tau in thresholds], label=method)
    ax.set_xlabel("score threshold τ")
    ax.set_ylabel("share of trials with score > τ")
    ax.legend(fontsize=6, ncol=2)
    figure.tight_layout()
    _SavePng(figure, path)


def _SavePng(figure, path: str | Path) -> None:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    plt.close(figure)
    AtomicWriteBytes(path, buffer.getvalue())


def _Interval(t: tuple[float, float, float], digits: int = 3) -> str:
    if math.isnan(t[0]):
        return "—"
    return f"{t[0]:.{digits}f} [{t[1]:.{digits}f}, {t[2]:.{digits}f}]"

