"""Campaign trials per hour: the same trials at the settings before issue 18 and at today's.

    python benchmarks/campaign_throughput.py [--seeds 3] [--workers 2] [--out out/throughput]

Runs the shipped comparison's trials (`tall_grass` and `forest`, the six controllers of
docs/results.md, seeds = each diagram's seed + 0 .. seeds-1) twice, interleaved seed by seed so
that the machine's drift falls on both: once at the settings before issue 18 and once at today's
defaults, each block of trials through `Executor` with the campaign's `RunTrial`, as
`nauts-drake campaign --workers 2` runs them. Prints trials per hour of each setting and the
speed-up, then compares every trial's summary between the two (the verdict, TT, DT).

"before": `sensors.camera.pose_updates=per_step` (the renderer in the plant's SceneGraph),
workers with the libraries' own thread counts (`worker_threads=None`) and, for NAUTS, the
separate float64 forecasts (`controller.forecasts=separate`, `controller.precision=float64`).
What cannot be switched back is in both: the world meshes' hashing by arrays (about 1.2 s off
each tall_grass build). `--after-set FIELD=VALUE` adds overrides to the "after" runs only (e.g.
`plant.time_step=0.01`): a change that alters the physics or the
forecasts moves the trajectories, so its trials are compared as paired samples, not seed by
seed.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.io import AtomicWriteText  # noqa: E402
from nauts_drake.jobs.campaign import RunTrial, TrialOverrides, TrialPlan  # noqa: E402
from nauts_drake.jobs.executors import Executor  # noqa: E402

CONTROLLERS = ("mppi", "tral", "badgr", "land", "nauts", "gotogoal")
BEFORE = {"overrides": ["sensors.camera.pose_updates=per_step"], "worker_threads": None,
          "nauts": ["controller.forecasts=separate", "controller.precision=float64"]}


def Tasks(diagrams, controllers, seed_offset: int, overrides: list[str], nauts: list[str],
          out: Path, setting: str) -> list[dict]:
    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec

    tasks = []
    for diagram in diagrams:
        base = LoadDiagramSpec(diagram).scenario.seed
        for controller in controllers:
            extra = nauts if controller == "nauts" else []
            plan = TrialPlan(diagram, controller, base + seed_offset,
                             tuple(overrides) + tuple(extra))
            spec = LoadDiagramSpec(diagram, TrialOverrides(plan))
            folder = out / setting / Path(diagram).stem / controller / f"seed_{plan.seed}"
            tasks.append({"diagram": diagram, "folder": str(folder), "key": [
                Path(diagram).stem, controller, plan.seed],
                "spec_yaml": yaml_dump_typed(spec, schema=DiagramSpec)})
    return tasks


def Verdict(result: dict) -> str:
    if "error" in result:
        return "error"
    return "goal" if result["reached_goal"] else str(result["failure"] or result["stopped"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--diagrams", nargs="+",
                        default=[str(REPO / "diagrams" / f"{d}.yaml")
                                 for d in ("tall_grass", "forest")])
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--after-set", nargs="*", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--out", default="out/throughput")
    args = parser.parse_args()
    out = Path(args.out)
    settings = {"before": BEFORE,
                "after": {"overrides": list(args.after_set), "worker_threads": 1}}
    wall = {name: 0.0 for name in settings}
    results: dict[str, dict[tuple, dict]] = {name: {} for name in settings}
    for offset in range(args.seeds):
        order = list(settings) if offset % 2 == 0 else list(settings)[::-1]
        for name in order:
            setting = settings[name]
            tasks = Tasks(args.diagrams, args.controllers, offset, setting["overrides"],
                          setting.get("nauts", []), out, name)
            executor = Executor("local", args.workers, worker_threads=setting["worker_threads"])
            start = time.perf_counter()
            for k, result in executor.Map(RunTrial, tasks):
                results[name][tuple(tasks[k]["key"])] = result
            elapsed = time.perf_counter() - start
            wall[name] += elapsed
            print(f"seed offset {offset} {name}: {len(tasks)} trials in {elapsed:.0f} s",
                  flush=True)
    trials = {name: len(r) for name, r in results.items()}
    rate = {name: 3600 * trials[name] / wall[name] for name in settings}
    print("\n| setting | trials | wall (s) | trials/h |\n|---|---:|---:|---:|")
    for name in settings:
        print(f"| {name} | {trials[name]} | {wall[name]:.0f} | {rate[name]:.1f} |")
    print(f"speed-up: {rate['after'] / rate['before']:.2f}x (goal >= 3x)")
    print("\n| diagram | controller | seed | before | after | TT before | TT after | same |")
    print("|---|---|---:|---|---|---:|---:|---|")
    same = 0
    sim_time = {name: [] for name in settings}
    for key in sorted(results["before"]):
        b, a = results["before"][key], results["after"].get(key, {"error": "missing"})
        identical = all(b.get(f) == a.get(f) for f in ("reached_goal", "failure", "stopped",
                                                       "time_s", "distance_m"))
        same += identical
        for name, r in (("before", b), ("after", a)):
            if "sim_time_s" in r:
                sim_time[name].append(r["wall_s"] / r["sim_time_s"])
        print(f"| {key[0]} | {key[1]} | {key[2]} | {Verdict(b)} | {Verdict(a)} | "
              f"{b.get('time_s', '-')} | {a.get('time_s', '-')} | {'yes' if identical else 'NO'} |")
    print(f"\n{same} of {len(results['before'])} trials give the same verdict, TT and DT")
    for name in settings:
        if sim_time[name]:
            print(f"{name}: median simulation wall per simulated second "
                  f"{statistics.median(sim_time[name]):.3f} s")
    out.mkdir(parents=True, exist_ok=True)
    AtomicWriteText(out / "throughput.json", json.dumps(
        {"wall_s": wall, "trials": trials, "trials_per_hour": rate,
         "same": same, "args": vars(args)}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
