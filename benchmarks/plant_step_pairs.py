"""The 10 ms plant step on trial: paired campaigns at 5 ms and 10 ms, controller by controller.

    python benchmarks/plant_step_pairs.py [--controllers mppi tral ...] [--trials 25]
                                          [--workers 2] [--compare-only]

Issue 18's rule: a setting that moves the trajectories becomes the default only if >= 50 paired
trials per controller show FR and TT unchanged within their intervals. For each controller this
runs `nauts-drake campaign` on tall_grass and forest (`--trials` seeds each) at the shipped 5 ms
step, then the same seeds with `--set plant.time_step=0.01`, each trial's record kept in
`results/campaign/step/step5` and `.../step10` (tracked in git, so a stopped run resumes from a
fresh clone and the pairs add up across sessions), and finally prints `nauts-drake compare` of
the two folders: per (diagram, controller) FR with Wilson intervals, the discordant pairs and
McNemar's exact p, the paired TT difference with its bootstrap interval and what the pairs can
detect. Controllers run one after the other, each at both steps, so whatever stops the run
leaves whole pairs behind. The wall time of each campaign is printed (a speed ratio is only
meaningful when nothing else ran on the machine).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DIAGRAMS = ("tall_grass", "forest")
CONTROLLERS = ("Mppi", "Tral", "Badgr", "Land", "MaxSpeed", "ObstacleAvoidance", "MinSteering",
               "AdaptiveManeuvers", "NoBias", "Nauts", "GoToGoal")
STEPS = {"step5": [], "step10": ["--set", "plant.time_step=0.01"]}


def Campaign(controller: str, label: str, trials: int, workers: int, out: Path,
             records: Path) -> float:
    """Runs (or resumes) one controller's campaign at one step; returns its wall time (s)."""
    command = [sys.executable, "-m", "nauts_drake.cli", "campaign", "--diagram", *DIAGRAMS,
               "--controller", controller, "--trials", str(trials), "--workers", str(workers),
               "--out", str(out / f"{label}_{controller.lower()}"), "--records",
               str(records / label), "--resume", "--quiet", *STEPS[label]]
    start = time.perf_counter()
    subprocess.run(command, cwd=REPO, check=True)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--trials", type=int, default=25, help="seeds per diagram")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=REPO / "out" / "paired" / "step")
    parser.add_argument("--records", type=Path, default=REPO / "results" / "campaign" / "step")
    parser.add_argument("--compare-only", action="store_true",
                        help="only print the comparison of the records there are")
    args = parser.parse_args()
    if not args.compare_only:
        for controller in args.controllers:
            walls = {label: Campaign(controller, label, args.trials, args.workers, args.out,
                                     args.records) for label in STEPS}
            print(f"{controller}: " + ", ".join(f"{k} {v:.0f} s" for k, v in walls.items())
                  + f" (step5 / step10 {walls['step5'] / walls['step10']:.2f}x)", flush=True)
    return subprocess.run([sys.executable, "-m", "nauts_drake.cli", "compare",
                           *(str(args.records / label) for label in STEPS),
                           "--labels", *STEPS], cwd=REPO).returncode


if __name__ == "__main__":
    raise SystemExit(main())
