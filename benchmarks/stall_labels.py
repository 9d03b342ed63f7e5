"""What the teachers do where the learners stall: the DAgger labels of stalled states.

    python benchmarks/stall_labels.py --data data/dagger_rocks2/round1/data [more ...]
        [--policy MinSteering ...] [--window 2.0]

A state is **stalled** when the true planar speed over the last `window` seconds of its
episode (from the shards' `true_pose`, sample to sample) is below 0.05 m/s while the EKF's
speed is above 0.2 m/s: the wheels turn, the robot does not move (the shards of a DAgger round
hold the learner's states). A state is **moving** when the true speed is above 0.2 m/s. Per
policy it prints, for each group, the teacher's labelled commands over the first three steps
(mean v, mean |omega|, the share with any reverse command) and the true displacement its
forked run reached over the whole horizon (the median and the 10th and 90th percentiles):
what a learner taught by these labels would learn to do there. Beside them, the mean absolute
change of each observation channel against the state `window` seconds before, for the
stalled and the moving states: whether the camera shows the stall.
Offline: no simulation.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.data.shards import ReadShard  # noqa: E402
from nauts_drake.jobs.bench import POLICIES  # noqa: E402

STALLED_SPEED = 0.05
"""True speed (m/s) below which a state with the wheels turning is stalled."""
TURNING_WHEELS = 0.2
"""EKF speed (m/s) above which the wheels are taken to turn."""
MOVING_SPEED = 0.2
STEPS = 3


def StateRows(paths: list[Path], window: float) -> dict[str, np.ndarray]:
    """Per sample: true speed over the window, EKF speed, label v, |omega|, any reverse,
    label displacement over the horizon, the channel changes (C)."""
    columns: dict[str, list] = {k: [] for k in ("speed", "ekf_speed", "v", "omega", "reverse",
                                                "reach", "change")}
    for path in paths:
        a = ReadShard(path).arrays
        time, pose = a["time"], a["true_pose"]
        observation = a["observation"].astype(np.float64) / 255.0
        for k in range(len(time)):
            j = int(np.searchsorted(time, time[k] - window))
            span = time[k] - time[j]
            if span < 0.75 * window:
                continue
            columns["speed"].append(float(np.linalg.norm(pose[k, :2] - pose[j, :2])) / span)
            columns["ekf_speed"].append(float(a["estimated_state"][k, 3]))
            columns["v"].append(float(a["actions"][k, :STEPS, 0].mean()))
            columns["omega"].append(float(np.abs(a["actions"][k, :STEPS, 1]).mean()))
            columns["reverse"].append(bool((a["actions"][k, :, 0] < 0).any()))
            columns["reach"].append(float(np.linalg.norm(a["true_states"][k, -1, :2])))
            columns["change"].append(np.abs(observation[k] - observation[j]).mean(axis=(1, 2)))
    return {k: np.asarray(v) for k, v in columns.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", nargs="+", required=True, type=Path)
    parser.add_argument("--policy", nargs="*", default=list(POLICIES))
    parser.add_argument("--window", type=float, default=2.0)
    args = parser.parse_args()
    print("| policy | group | states | label v | label \\|omega\\| | any reverse | reached over "
          "the horizon (p10 / median / p90, m) | channel change (mean per channel) |")
    print("|---|---|---:|---:|---:|---:|---|---|")
    for policy in args.policy:
        paths = sorted(p for folder in args.data for p in (folder / policy).glob("*.npz"))
        rows = StateRows(paths, args.window)
        if not len(rows["speed"]):
            continue
        stalled = (rows["speed"] < STALLED_SPEED) & (rows["ekf_speed"] > TURNING_WHEELS)
        for name, group in (("stalled", stalled), ("moving", rows["speed"] > MOVING_SPEED)):
            if not group.any():
                print(f"| {policy} | {name} | 0 | | | | | |")
                continue
            reach = np.percentile(rows["reach"][group], [10, 50, 90])
            change = " / ".join(f"{c:.3f}" for c in rows["change"][group].mean(axis=0))
            print(f"| {policy} | {name} | {int(group.sum())} | {rows['v'][group].mean():.2f} | "
                  f"{rows['omega'][group].mean():.2f} | {rows['reverse'][group].mean():.2f} | "
                  f"{reach[0]:.2f} / {reach[1]:.2f} / {reach[2]:.2f} | {change} |")


if __name__ == "__main__":
    main()
