"""What the stall recovery did in a benchmark run's trials (`<row>+recovery` rows).

    python benchmarks/recovery_outcomes.py out/dev_rec [more bench output folders ...]
        [--records results/bench/dev-v4]

Reads each trial's logs (`OUT/trials/<method>/c<course>/seed<seed>/logs.npz`, with the
`recovery_state` signal) and its result. Per method it prints the trials, those with at least
one recovery, the recoveries, how many of them were **held fast** (the true pose moved less
than 0.15 m while backing out: the robot is hung on the obstacle, high-centred, and no command
frees it), and the verdicts of the trials with a recovery. With `--records`, each trial is
paired with the same row's record without the suffix (the same course and seed): rescued
(failed without, reached the goal with) and lost (the other way), with the failure each had.
Offline: no simulation.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.control.stall_recovery import BACKING, RECOVERY_STATE  # noqa: E402
from nauts_drake.evaluation.benchmark import BenchTrialKeys  # noqa: E402
from nauts_drake.evaluation.records import RecordPath  # noqa: E402

HELD_FAST = 0.15
"""Metres the true pose must move while backing out for the recovery to count as moving it."""


def Recoveries(logs: dict) -> list[float]:
    """The true planar distance moved during each backing-out phase of a trial."""
    phase = logs[RECOVERY_STATE][:, 0]
    pose = logs["true_pose"][:, :2]
    backing = np.flatnonzero(phase == BACKING)
    if not len(backing):
        return []
    starts = backing[np.r_[True, np.diff(backing) > 1]]
    ends = backing[np.r_[np.diff(backing) > 1, True]]
    return [float(np.linalg.norm(pose[s:e + 1] - pose[s], axis=1).max())
            for s, e in zip(starts, ends, strict=True)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--records", type=Path, default=None,
                        help="the suite's records folder, to pair each trial with its row "
                             "without the recovery")
    args = parser.parse_args()
    rows: dict[str, dict] = {}
    for run in args.runs:
        for result_path in sorted(run.glob("trials/*/c*/seed*/result.json")):
            folder = result_path.parent
            method, course, seed = BenchTrialKeys(folder)
            logs = dict(np.load(folder / "logs.npz", allow_pickle=True))
            result = json.loads(result_path.read_text())
            row = rows.setdefault(method, {"trials": 0, "with": 0, "recoveries": 0, "held": 0,
                                           "verdicts": Counter(), "rescued": [], "lost": []})
            row["trials"] += 1
            moved = Recoveries(logs) if RECOVERY_STATE in logs else []
            if moved:
                row["with"] += 1
                row["recoveries"] += len(moved)
                row["held"] += sum(m < HELD_FAST for m in moved)
                row["verdicts"][result.get("failure") or "goal"] += 1
            if args.records is not None:
                record = RecordPath(args.records, method.rpartition("+")[0], course, seed)
                if record.exists():
                    before = json.loads(record.read_text())["result"]
                    key = f"c{course}: {before.get('failure') or 'goal'} -> " \
                          f"{result.get('failure') or 'goal'}"
                    if before.get("reached_goal") and not result.get("reached_goal"):
                        row["lost"].append(key)
                    elif result.get("reached_goal") and not before.get("reached_goal"):
                        row["rescued"].append(key)
    print("| method | trials | with a recovery | recoveries | held fast | verdicts of those "
          "trials | rescued | lost |")
    print("|---|---:|---:|---:|---:|---|---|---|")
    for method, row in sorted(rows.items()):
        verdicts = ", ".join(f"{k} {v}" for k, v in sorted(row["verdicts"].items()))
        print(f"| {method} | {row['trials']} | {row['with']} | {row['recoveries']} | "
              f"{row['held']} | {verdicts} | {len(row['rescued'])} | {len(row['lost'])} |")
    for method, row in sorted(rows.items()):
        for what in ("rescued", "lost"):
            if row[what]:
                print(f"{method} {what}: " + "; ".join(row[what]))


if __name__ == "__main__":
    main()
