"""Where a campaign's failed trials ended: each one's last true pose and the nearest obstacle
of its world (the distance from the robot's centre to the obstacle's footprint).

    python examples/failure_places.py OUT --diagram diagrams/forest.yaml

OUT is a `nauts-drake campaign` folder of one diagram; the worlds are re-drawn from the
diagram at each trial's seed (no plant is built), as docs/results.md reads them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.spec.diagram import LoadDiagramSpec  # noqa: E402
from nauts_drake.world.obstacles import FootprintDistance  # noqa: E402
from nauts_drake.world.world import PatchworkObstacles  # noqa: E402

KINDS = ("rocks", "trees", "logs", "branches")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--diagram", required=True)
    args = parser.parse_args()
    layouts = {}
    print("| controller | seed | failure | t (s) | end (x, y) m | nearest | distance (m) |")
    print("|---|---:|---|---:|---|---|---:|")
    for path in sorted(args.folder.glob("trials/*/*/seed*/result.json")):
        result = json.loads(path.read_text())
        if result["reached_goal"]:
            continue
        controller, seed = path.parts[-3], int(path.parts[-2].removeprefix("seed"))
        if seed not in layouts:
            spec = LoadDiagramSpec(args.diagram, [f"scenario.seed={seed}"])
            layouts[seed] = PatchworkObstacles(spec.scenario)
        x, y = np.load(path.with_name("logs.npz"))["true_pose"][-1, :2]
        distance, kind = min(((FootprintDistance(o, x, y), kind[:-1]) for kind in KINDS
                              for o in getattr(layouts[seed], kind)), default=(np.inf, "none"))
        print(f"| {controller} | {seed} | {result['failure']} | {result['time_s']:.1f} | "
              f"({x:.2f}, {y:.2f}) | {kind} | {distance:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
