"""The soak (issue 21): many random trials with injected faults, two workers; no trial may error,
every verdict must be written, and the workers' memory must stay flat across rounds.

    python benchmarks/soak.py --out OUT [--trials 200] [--workers 2] [--seed 0]
        [--time-limit 45]
    python benchmarks/soak.py --out OUT --repeat 8 [--trial 0]

`--repeat N` is the leak check: drawn trial `--trial` run N times over in this one process,
its resident memory (current and peak) printed after each. A worker that only caches grows on
the first run and then stays; one that leaks grows with every run.

Each trial draws, from `--seed`: a scenario (a shipped diagram, or one of the first ten courses
of the benchmark's `dev` suite), a controller (NAUTS, GoToGoal, MPPI, TRAL, BADGR, LaND), a
scenario seed, and a fault of `nauts_drake.spec.faults.NAMED_FAULTS` (or none) beginning at a
random time in [2, 12] s. Every trial's time limit is capped at `--time-limit` s (the soak
judges the jobs, not the controllers). The trials run through the campaign's own worker
(`nauts_drake.jobs.campaign.RunTrial`) on the local executor, which replaces its workers after
every `workers x tasks_per_worker` trials (a round); each trial records its worker's peak RSS
(`ru_maxrss`) when it ends. Resumable: trials with a result are kept.

It writes `OUT/soak.csv` (one row per trial) and `OUT/soak.md`: errors, verdicts per
controller, and per round the workers' peak RSS, which must not grow from round to round.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.io import AtomicWriteText, RemoveStaleTemps  # noqa: E402
from nauts_drake.jobs.campaign import RunTrial, TrialOverrides, TrialPlan  # noqa: E402
from nauts_drake.jobs.executors import Executor  # noqa: E402
from nauts_drake.jobs.provenance import CodeVersion  # noqa: E402
from nauts_drake.spec.faults import NAMED_FAULTS, NamedFaultOverrides  # noqa: E402

SCENARIOS = ("flat_goto", "rough_goto", "tall_grass", "forest", "gravel", "large_rocks")
COURSES = 10
"""The first ten courses of the benchmark's dev suite join the shipped scenarios."""
CONTROLLERS = ("nauts", "gotogoal", "mppi", "tral", "badgr", "land")
TASKS_PER_WORKER = 8


def Draw(trials: int, seed: int, time_limit: float, out: Path) -> list[dict]:
    """The soak's trials: diagram path, controller, scenario seed, fault and its overrides."""
    from nauts_drake.jobs.bench import SuiteTrials, WriteCourseDiagram
    from nauts_drake.spec.diagram import LoadDiagramSpec

    rng = np.random.default_rng(seed)
    courses = SuiteTrials("dev", courses=COURSES)
    faults = list(NAMED_FAULTS)
    drawn = []
    for k in range(trials):
        place = int(rng.integers(len(SCENARIOS) + 1))
        if place < len(SCENARIOS):
            diagram = REPO / "diagrams" / f"{SCENARIOS[place]}.yaml"
            scenario_seed = LoadDiagramSpec(diagram).scenario.seed + int(rng.integers(1000))
            name = SCENARIOS[place]
        else:
            course, scenario_seed = courses[int(rng.integers(len(courses)))]
            diagram = WriteCourseDiagram(out, course, scenario_seed)
            name = f"c{course}"
        fault = faults[int(rng.integers(len(faults)))]
        start = round(float(rng.uniform(2.0, 12.0)), 1)
        drawn.append({
            "trial": k, "scenario": name, "diagram": str(diagram),
            "controller": CONTROLLERS[int(rng.integers(len(CONTROLLERS)))],
            "seed": scenario_seed, "fault": fault, "fault_start": start,
            "overrides": [*NamedFaultOverrides(fault, start), f"scenario.time_limit={time_limit}"]})
    return drawn


def SoakTrial(task: dict) -> dict:
    """Worker: one trial (the campaign's), with its round, this worker's pid and its peak RSS
    when the trial ended."""
    def Memory(run, summary) -> dict:
        return {"round": task["round"], "pid": os.getpid(),
                "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}

    return RunTrial(task, measure=Memory)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=45.0)
    parser.add_argument("--repeat", type=int, default=0,
                        help="the leak check: run one drawn trial this many times in-process")
    parser.add_argument("--trial", type=int, default=0, help="which drawn trial --repeat runs")
    args = parser.parse_args()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    RemoveStaleTemps(out)
    drawn = Draw(args.trials, args.seed, args.time_limit, out)
    if args.repeat > 0:
        return RepeatOne(drawn[args.trial], args.repeat, out)
    version = CodeVersion()
    round_size = args.workers * TASKS_PER_WORKER  # the executor's rounds, in task order
    tasks: list[dict] = []
    for trial in drawn:
        folder = out / "trials" / f"t{trial['trial']:03d}"
        trial["folder"] = folder
        if (folder / "result.json").exists():
            try:
                trial["result"] = json.loads((folder / "result.json").read_text())
                continue
            except json.JSONDecodeError:
                pass
        tasks.append({"diagram": trial["diagram"], "folder": str(folder),
                      "trial": trial["trial"], "round": len(tasks) // round_size,
                      "spec_yaml": SpecYaml(trial)})
    executor = Executor("local", args.workers, tasks_per_worker=TASKS_PER_WORKER)
    started = time.perf_counter()
    for k, result in executor.Map(SoakTrial, tasks):
        trial = drawn[tasks[k]["trial"]]
        if "error" in result:
            trial["folder"].mkdir(parents=True, exist_ok=True)
            AtomicWriteText(trial["folder"] / "error.txt", result["traceback"])
            trial["error"] = result["error"]
        else:
            trial["result"] = result
        trial["round"] = tasks[k]["round"]
        print(f"[{time.perf_counter() - started:7.0f} s] trial {trial['trial']:3d} "
              f"{trial['scenario']} {trial['controller']} {trial['fault']}: {Verdict(trial)}",
              flush=True)
    wall = time.perf_counter() - started
    WriteReport(out, drawn, wall, " ".join(sys.argv[1:]), len(tasks), version, round_size)
    print((out / "soak.md").read_text())
    return 0 if not any("error" in t for t in drawn) else 1


def Verdict(trial: dict) -> str:
    if "error" in trial:
        return "error"
    if "result" not in trial:
        return "missing"
    return ResultVerdict(trial["result"])


def ResultVerdict(result: dict) -> str:
    """"goal", or the failure or the stop of a finished trial's result."""
    return "goal" if result["reached_goal"] else str(result["failure"] or result["stopped"])


def SpecYaml(trial: dict) -> str:
    """The drawn trial's diagram spec, with its controller, seed and overrides, as YAML text."""
    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec

    plan = TrialPlan(trial["diagram"], trial["controller"], trial["seed"],
                     tuple(trial["overrides"]))
    return yaml_dump_typed(LoadDiagramSpec(trial["diagram"], TrialOverrides(plan)),
                           schema=DiagramSpec)


def RepeatOne(trial: dict, repeats: int, out: Path) -> int:
    """The leak check: one trial `repeats` times in this process, memory after each."""
    spec_yaml = SpecYaml(trial)
    print(f"trial {trial['trial']}: {trial['scenario']} {trial['controller']} seed "
          f"{trial['seed']} {trial['fault']}, {repeats} times in one process\n")
    print("| run | verdict | RSS now (MB) | peak RSS (MB) |\n|---:|---|---:|---:|")
    verdicts = set()
    for k in range(repeats):
        result = RunTrial({"diagram": trial["diagram"], "folder": str(out / "repeat" / f"r{k}"),
                           "spec_yaml": spec_yaml})
        verdict = ResultVerdict(result)
        verdicts.add((verdict, result["time_s"]))
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        now = pages * os.sysconf("SC_PAGE_SIZE") / 2**20
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"| {k + 1} | {verdict} {result['time_s']} s | {now:.0f} | {peak:.0f} |", flush=True)
    print(f"\nevery run the same verdict and time: {len(verdicts) == 1}")
    return 0


def WriteReport(out: Path, drawn: list[dict], wall: float, arguments: str, ran: int,
                version: str, round_size: int) -> None:
    fields = ("trial", "scenario", "controller", "seed", "fault", "fault_start", "verdict",
              "time_s", "wall_s", "round", "pid", "peak_rss_mb", "error")
    rows = []
    for t in drawn:
        result = t.get("result", {})
        rows.append({"trial": t["trial"], "scenario": t["scenario"],
                     "controller": t["controller"], "seed": t["seed"], "fault": t["fault"],
                     "fault_start": t["fault_start"], "verdict": Verdict(t),
                     "time_s": result.get("time_s", ""), "wall_s": result.get("wall_s", ""),
                     "round": result.get("round", t.get("round", "")),
                     "pid": result.get("pid", ""),
                     "peak_rss_mb": result.get("peak_rss_mb", ""), "error": t.get("error", "")})
    buffer = _Csv(rows, fields)
    AtomicWriteText(out / "soak.csv", buffer)
    errors = [r for r in rows if r["verdict"] == "error"]
    missing = [r for r in rows if r["verdict"] == "missing"]
    lines = [f"`python benchmarks/soak.py {arguments}` (code {version}): {len(rows)} trials, "
             f"{ran} run now in {wall:.0f} s; **{len(errors)} errors**, {len(missing)} without "
             "a verdict.", ""]
    lines += [f"- trial {r['trial']} ({r['scenario']} {r['controller']} {r['fault']}): "
              f"{r['error']}" for r in errors]
    verdicts = sorted({r["verdict"] for r in rows})
    lines += ["", "| controller | trials | " + " | ".join(verdicts) + " |",
              "|---|---:|" + "---:|" * len(verdicts)]
    for controller in CONTROLLERS:
        mine = [r for r in rows if r["controller"] == controller]
        lines.append(f"| {controller} | {len(mine)} | " + " | ".join(
            str(sum(r["verdict"] == v for r in mine)) for v in verdicts) + " |")
    lines += ["", "Workers' peak RSS per round (MB; each round a fresh pool of workers):", "",
              "| round | trials | workers | peak RSS, max | peak RSS, median |",
              "|---:|---:|---:|---:|---:|"]
    full: list[tuple[int, float]] = []
    for round_ in sorted({r["round"] for r in rows if r["round"] != ""}):
        mine = [r for r in rows if r["round"] == round_ and r["peak_rss_mb"] != ""]
        if not mine:
            continue
        peaks = {}
        for r in mine:
            peaks[r["pid"]] = max(peaks.get(r["pid"], 0.0), float(r["peak_rss_mb"]))
        median = float(np.median(list(peaks.values())))
        lines.append(f"| {round_} | {len(mine)} | {len(peaks)} | {max(peaks.values()):.0f} | "
                     f"{median:.0f} |")
        if len(mine) == round_size:  # full rounds only: a short last round peaks lower
            full.append((round_, median))
    if len(full) >= 3:
        from scipy.stats import spearmanr

        trend = spearmanr(*zip(*full, strict=True))
        lines += ["", f"Trend over the {len(full)} full rounds: Spearman's rho between the round "
                  f"and its median peak RSS {trend.statistic:.2f}, p = {trend.pvalue:.2f}."]
    lines += _GrowthWithinWorkers(rows)
    main_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    lines += ["", f"The main process's peak RSS: {main_rss:.0f} MB."]
    AtomicWriteText(out / "soak.md", "\n".join(lines) + "\n")


def _GrowthWithinWorkers(rows: list[dict]) -> list[str]:
    """The median peak RSS after a worker's k-th trial (the leak that retiring workers bounds),
    and after each controller's first trial in a worker (what a controller costs to load)."""
    by_worker: dict[str, list[dict]] = {}
    for r in rows:  # rows are in task order, so a worker's trials are in the order it ran them
        if r["peak_rss_mb"] != "" and r["pid"] != "":
            by_worker.setdefault(str(r["pid"]), []).append(r)
    if not by_worker:
        return []
    by_position: dict[int, list[float]] = {}
    first_by_controller: dict[str, list[float]] = {}
    for trials in by_worker.values():
        for k, r in enumerate(trials, start=1):
            by_position.setdefault(k, []).append(float(r["peak_rss_mb"]))
        first_by_controller.setdefault(trials[0]["controller"], []).append(
            float(trials[0]["peak_rss_mb"]))
    lines = ["", "Peak RSS after a worker's k-th trial (MB, median over workers):", "",
             "| k | workers | median |", "|---:|---:|---:|"]
    lines += [f"| {k} | {len(v)} | {np.median(v):.0f} |" for k, v in sorted(by_position.items())]
    lines += ["", "Peak RSS after a worker's first trial, by its controller (MB):", "",
              "| controller | workers | median |", "|---|---:|---:|"]
    lines += [f"| {c} | {len(v)} | {np.median(v):.0f} |"
              for c, v in sorted(first_by_controller.items())]
    return lines


def _Csv(rows: list[dict], fields: tuple[str, ...]) -> str:
    import io

    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fields)
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


if __name__ == "__main__":
    raise SystemExit(main())
