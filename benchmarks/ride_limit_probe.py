"""Would a lower ride limit make the suite qualify? A finished demonstrator run, replayed.

The courses (generator version 4) qualify on `dev` by the smallest margin the rule allows and
fail the same check on `test`, where MaxSpeed is best on 6 of 9 section types
(docs/benchmark.md, "Qualification"). The ride limit (1 g, `RIDE_LIMIT`) is the course
design's only cost of speed. This probe asks how the verdict moves with that bound, without
driving again: each demonstrator trial of a bench folder replays through the judge at every
limit given (the trajectory up to a verdict does not depend on the judge, which only stops
the simulation), is cut at the first `shock` the lower limit sees, and its section crossings
are measured again. Printed per limit: each demonstrator's successes, the best demonstrator
per section type (most crossings per attempt, then the lowest median pace) and the verdict.

A design probe for the next generator version: run it on a `dev` folder only (`test`
confirms, it does not choose). At the folder's own limit the recorded verdicts stand (a
replay can see a borderline shock that the online monitor, one plant step later, did not).

    python benchmarks/ride_limit_probe.py out/bench/dev_v4_qualify --limits 9.81 8 7 6 5
"""

import argparse
import dataclasses as dc
import json
from collections import Counter
from pathlib import Path

import numpy as np

from nauts_drake.evaluation.benchmark import BenchTrialKeys
from nauts_drake.evaluation.metrics import EvaluateTrial
from nauts_drake.evaluation.report import ReadTrialResult
from nauts_drake.evaluation.sections import Qualification, QualificationVerdict, SectionCrossings
from nauts_drake.jobs.bench import QUALIFIERS, CourseDiagramPath
from nauts_drake.spec.diagram import LoadDiagramSpec
from nauts_drake.world.courses import GenerateCourse


def Replay(folder: Path, run: Path, limits: list[float]) -> list[tuple[dict, list[dict]]]:
    """One trial's verdict and section rows at each ride limit (m/s^2), its files read once."""
    result = ReadTrialResult(folder / "result.json")
    method, course_seed, seed = BenchTrialKeys(folder)
    spec = LoadDiagramSpec(CourseDiagramPath(run, course_seed, seed))
    course, scenario = GenerateCourse(course_seed), spec.scenario
    with np.load(folder / "logs.npz") as stored:
        t, pose = stored["t"], stored["true_pose"]
    replays = []
    for limit in limits:
        reached, failure, end = result["reached_goal"], result["failure"], float(result["time_s"])
        if limit != spec.failure.max_vertical_acceleration:
            verdict = EvaluateTrial(t, pose, np.asarray(scenario.goal), scenario.goal_radius,
                                    scenario.time_limit,
                                    dc.replace(spec.failure, max_vertical_acceleration=limit),
                                    end_time=float(result["sim_time_s"]),
                                    terrain=scenario.terrain)
            if verdict.failure == "shock" and verdict.time_s <= end + 1e-9:
                reached, failure, end = False, "shock", verdict.time_s
        keep = t <= end + 1e-9
        crossings = SectionCrossings(course, t[keep], pose[keep, :2], reached, failure)
        replays.append(({"method": method, "reached_goal": reached, "failure": failure},
                        [{"method": method, **dc.asdict(c)} for c in crossings]))
    return replays


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a finished bench folder with the demonstrators")
    parser.add_argument("--limits", type=float, nargs="+", default=[9.81, 8.0, 7.0, 6.0, 5.0],
                        help="ride limits to replay at, m/s^2")
    args = parser.parse_args()
    suite = json.loads((args.run / "bench.json").read_text())["suite"]
    folders = sorted(f for m in QUALIFIERS for f in args.run.glob(f"trials/{m}/c*/seed*")
                     if (f / "logs.npz").exists() and ReadTrialResult(f / "result.json"))
    print(f"{args.run} (suite {suite}): {len(folders)} demonstrator trials")
    replays = [Replay(folder, args.run, args.limits) for folder in folders]
    for k, limit in enumerate(args.limits):
        verdicts = [trial[k][0] for trial in replays]
        _, best = Qualification([row for trial in replays for row in trial[k][1]])
        leader, count, qualifies = QualificationVerdict(best)
        print(f"\nride limit {limit:.2f} m/s^2 ({limit / 9.81:.2f} g)")
        for method in QUALIFIERS:
            mine = [v for v in verdicts if v["method"] == method]
            failures = Counter(v["failure"] for v in mine if not v["reached_goal"])
            print(f"  {method:26s} {sum(v['reached_goal'] for v in mine):3d}/{len(mine)}  "
                  + ", ".join(f"{n} {f}" for f, n in sorted(failures.items())))
        print("  best by type: " + ", ".join(f"{k}: {v.removeprefix('demo_')}"
                                             for k, v in sorted(best.items())))
        print(f"  {leader.removeprefix('demo_')} best on {count} of {len(best)}: "
              + ("qualifies" if qualifies else "does not qualify"))


if __name__ == "__main__":
    main()
