"""The fault table (issue 21): FR and TT per controller under each injected fault, on tall grass.

    python examples/fault_table.py --out OUT [--trials 10] [--workers 2]
        [--controllers nauts gotogoal mppi badgr] [--faults none camera_blackout ...]
        [--table-only]

Each fault is one campaign (`nauts_drake.jobs.campaign`, the same runner and judge as
`nauts-drake campaign`) of `diagrams/tall_grass.yaml` with the fault's `--set` overrides, in its
own folder `OUT/<fault>/`, on the same seeds (11, 12, ...) for every fault: the `none` folder
is the paired reference. Resumable: run it again and it goes on where it stopped. At the end
(and with `--table-only`) it prints the table: per (fault, controller) the failures with a
Wilson 95 % interval and the kinds, the mean TT over the successes with a bootstrap 95 %
interval, and against `none` on the same seeds the discordant pairs and the exact McNemar p
(`nauts_drake.evaluation.paired`).

The faults start at 15 s of sim time: by then every controller has left the start and is near
the grass band's near edge (x about 12 m of 40).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.evaluation.paired import (  # noqa: E402
    ComparePaired,
    ReadCampaign,
    Wilson,
)
from nauts_drake.jobs.campaign import Campaign  # noqa: E402
from nauts_drake.jobs.provenance import CodeVersion  # noqa: E402
from nauts_drake.spec.faults import NAMED_FAULTS, NamedFaultOverrides  # noqa: E402

FAULT_START = 15.0
"""Sim time every fault begins, s."""

DEFAULT_FAULTS = ("none", "camera_blackout", "gps_dropout", "imu_bias", "odometry_slip",
                  "actuator_delay", "wheel_stalled")


def Table(out: Path, faults: list[str]) -> str:
    reference = ReadCampaign(out / "none") if (out / "none" / "results.csv").exists() else {}
    lines = ["| fault | controller | trials | failures [95 %] | kinds | TT (s) [95 %] | "
             "vs none: fails only with / only without | McNemar p |",
             "|---|---|---:|---|---|---|---|---:|"]
    for fault in faults:
        if not (out / fault / "results.csv").exists():
            continue
        trials = ReadCampaign(out / fault)
        kinds = _FailureKinds(out / fault)
        rows = {r.controller: r for r in ComparePaired(trials, trials) if r.diagram == "all"}
        against = ({r.controller: r for r in ComparePaired(reference, trials)
                    if r.diagram == "all"} if reference and fault != "none" else {})
        for controller, row in rows.items():
            low, high = Wilson(row.failures_a, row.pairs)
            mean, tt_low, tt_high = row.tt_a
            tt = "—" if mean != mean else f"{mean:.1f} [{tt_low:.1f}, {tt_high:.1f}]"
            paired = against.get(controller)
            versus = ("" if paired is None else
                      f"{paired.only_b_failed} / {paired.only_a_failed} (of {paired.pairs})")
            p = "" if paired is None else f"{paired.mcnemar_p:.2f}"
            lines.append(f"| {NAMED_FAULTS[fault].description} | {controller} | {row.pairs} | "
                         f"{row.failures_a} [{low:.0%}, {high:.0%}] | "
                         f"{kinds.get(controller, '')} | {tt} | {versus} | {p} |")
    return "\n".join(lines)


BEHAVIOUR_SPAN = 10.0
"""The span after FAULT_START that `Behaviour` looks at for a fault lasting from then on, s."""


def Behaviour(out: Path, faults: list[str]) -> str:
    """What each controller does while its input is bad, from the trials' logs: the mean
    commanded speed in the 5 s before the fault and over its window, and the EKF's largest
    position error over the window (the trials still driving at the fault's start only)."""
    import numpy as np

    lines = ["| fault | controller | trials | speed before (m/s) | speed during (m/s) | "
             "largest EKF error during (m) |", "|---|---|---:|---:|---:|---:|"]
    for fault in faults:
        if fault == "none":
            continue
        span = NAMED_FAULTS[fault].window or BEHAVIOUR_SPAN
        for folder in sorted((out / fault / "trials" / "tall_grass").glob("*")):
            before, during, error = [], [], []
            for path in sorted(folder.glob("seed*/logs.npz")):
                logs = np.load(path)
                t = logs["t"]
                if t[-1] < FAULT_START + span:
                    continue
                pre = (t >= FAULT_START - 5) & (t < FAULT_START)
                win = (t >= FAULT_START) & (t < FAULT_START + span)
                before.append(logs["twist_command"][pre, 0].mean())
                during.append(logs["twist_command"][win, 0].mean())
                gap = logs["estimated_state"][win, :2] - logs["true_pose"][win, :2]
                error.append(np.linalg.norm(gap, axis=1).max())
            if before:
                lines.append(f"| {NAMED_FAULTS[fault].description} | {folder.name} | "
                             f"{len(before)} | "
                             f"{np.mean(before):.2f} | {np.mean(during):.2f} | "
                             f"{np.mean(error):.2f} |")
    return "\n".join(lines)


def _FailureKinds(folder: Path) -> dict[str, str]:
    """controller -> "stuck 2, timeout 1" over the campaign's failed trials."""
    counts: dict[str, dict[str, int]] = {}
    for path in sorted((folder / "trials").glob("*/*/seed*/result.json")):
        result = json.loads(path.read_text())
        if not result["reached_goal"]:
            kind = result["failure"] or result["stopped"] or "?"
            per = counts.setdefault(path.parts[-3], {})
            per[kind] = per.get(kind, 0) + 1
    return {c: ", ".join(f"{k} {n}" for k, n in sorted(per.items())) for c, per in counts.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--controllers", nargs="+",
                        default=["nauts", "gotogoal", "mppi", "badgr"])
    parser.add_argument("--faults", nargs="+", default=list(DEFAULT_FAULTS),
                        choices=NAMED_FAULTS)
    parser.add_argument("--table-only", action="store_true")
    args = parser.parse_args()
    if not args.table_only:
        for fault in args.faults:
            print(f"{fault} ...", flush=True)
            Campaign([str(REPO / "diagrams" / "tall_grass.yaml")], args.controllers,
                     args.trials, args.out / fault,
                     overrides=NamedFaultOverrides(fault, FAULT_START),
                     workers=args.workers, resume=True, progress=False,
                     command=" ".join(sys.argv))
    version = CodeVersion()
    print(f"\n`python examples/fault_table.py {' '.join(sys.argv[1:])}` (code {version})\n")
    print(Table(args.out, args.faults))
    print("\nWhile the input is bad (means over the trials still driving when the fault "
          "began):\n")
    print(Behaviour(args.out, args.faults))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
