"""The NAUTS ablation campaign: which negotiation objective and regret drive best, against each
single policy alone and GoToGoal, on tall grass, forest and one training terrain.

    python examples/nauts_ablation.py --out OUT [--trials 10] [--workers 2]
        [--diagrams tall_grass forest large_rocks] [--groups nauts singles gotogoal]
        [--cells CELL ...]

Each cell is one campaign (`nauts_drake.jobs.campaign`, the same runner and judge as
`nauts-drake campaign`) in its own folder `OUT/<cell>/`, resumable: a stopped ablation goes on
where it stopped when run again. Cells:

- `nauts` group: `!Nauts` with the shipped models, objective in {paper, paper_normalize,
  hedge, simplex_qp} x regret in {paper, progress} (every other setting the block's default);
- `singles` group: `!Nauts` with one policy model (its weight is 1: the learned policy alone);
- `gotogoal` group: GoToGoal at 0.8 m/s (no learning, straight at the goal).

At the end (and with `--table-only`) it prints one markdown table per diagram: FR / TT / DT / AT
per cell, the command, and the code version.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.evaluation.report import SummarizeTrials  # noqa: E402
from nauts_drake.jobs.campaign import Campaign  # noqa: E402
from nauts_drake.jobs.provenance import CodeVersion  # noqa: E402
from nauts_drake.spec.controllers import SHIPPED_POLICY_MODELS  # noqa: E402

OBJECTIVES = ("paper", "paper_normalize", "hedge", "simplex_qp")
REGRETS = ("paper", "progress")


def Cells(groups: list[str]) -> dict[str, tuple[str, list[str]]]:
    """cell name -> (controller tag, overrides)."""
    cells: dict[str, tuple[str, list[str]]] = {}
    if "nauts" in groups:
        for objective in OBJECTIVES:
            for regret in REGRETS:
                cells[f"nauts_{objective}_{regret}"] = ("nauts", [
                    f"controller.objective={objective}", f"controller.regret={regret}"])
    if "singles" in groups:
        for model in SHIPPED_POLICY_MODELS:
            name = Path(model).stem
            cells[f"alone_{name}"] = ("nauts", [f"controller.policies=[{model}]"])
    if "gotogoal" in groups:
        cells["gotogoal_0.8"] = ("go_to_goal", ["controller.cruise_speed=0.8"])
    return cells


def Table(out: Path, diagrams: list[str], cells: dict) -> str:
    lines = []
    for diagram in diagrams:
        lines += [f"\n**{diagram}**\n", "| cell | trials | FR (/10) | stuck | flipped | timeout "
                  "| TT (s) | DT (m) | AT (s) |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for cell in cells:
            results = []
            for path in sorted((out / cell / "trials" / diagram).glob("*/seed*/result.json")):
                results.append({"diagram": diagram, "controller": cell,
                                "result": json.loads(path.read_text())})
            if not results:
                continue
            for row in SummarizeTrials(results):
                f = row.failures
                lines.append(
                    f"| {cell} | {row.trials} | {row.failure_rate:.1f} | {f.get('stuck', 0)} | "
                    f"{f.get('flipped', 0)} | {f.get('timeout', 0)} | "
                    f"{_MeanStd(row.values['time_s'])} | {_MeanStd(row.values['distance_m'])} | "
                    f"{_MeanStd(row.values['adaptation_time_s'])} |")
    return "\n".join(lines)


def _MeanStd(values: list[float]) -> str:
    import numpy as np

    return "—" if not values else f"{np.mean(values):.2f} ± {np.std(values):.2f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--diagrams", nargs="+", default=["tall_grass", "forest", "large_rocks"])
    parser.add_argument("--groups", nargs="+", default=["nauts", "singles", "gotogoal"])
    parser.add_argument("--cells", nargs="+", help="only these cells (names as in the table)")
    parser.add_argument("--table-only", action="store_true")
    args = parser.parse_args()
    cells = Cells(args.groups)
    if args.cells:
        cells = {k: v for k, v in cells.items() if k in args.cells}
    if not args.table_only:
        for diagram in args.diagrams:
            for cell, (controller, overrides) in cells.items():
                print(f"{diagram} / {cell} ...", flush=True)
                Campaign([str(REPO / "diagrams" / f"{diagram}.yaml")], [controller],
                         args.trials, args.out / cell, overrides=overrides,
                         workers=args.workers, resume=True, progress=False,
                         command=" ".join(sys.argv))
    version = CodeVersion()
    print(f"\n`python examples/nauts_ablation.py {' '.join(sys.argv[1:])}` (code {version})")
    print(Table(args.out, args.diagrams, cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
