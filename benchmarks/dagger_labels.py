"""What a DAgger label costs: wall seconds per sample of a DAgger episode against a
demonstration of the same episode, measured side by side in one process.

    python benchmarks/dagger_labels.py [--policy MaxSpeed] [--terrain concrete]
                                       [--every 1 2 4] [--repeats 2] [--learner models/policies]

One episode of the collector's own planning (episode 0 of the terrain, seed 0, every bearing)
runs as a demonstration and as DAgger episodes with the learner driving (beta = 0), labelling
every K-th sample time; `repeats` times, interleaved. Prints per variant the median wall time,
the samples, the wall time per sample and its ratio to the demonstration's. A label costs a
fork of T dt simulated seconds from a cloned context; the ratio, not the absolute time, is what
carries to another machine. The forks render no camera frames (`ObservationEncoder.HoldFrames`:
the teacher reads none, the labels hold none); the variant "frames in forks" renders them, as
before, for the first K, and the last line says whether its shards equal the shipped ones.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from nauts_drake.data.shards import ReadShard  # noqa: E402
from nauts_drake.jobs.collect import DaggerSettings, EpisodeTask, RunEpisode  # noqa: E402
from nauts_drake.sensors.camera import ObservationEncoder  # noqa: E402

HOLD_FRAMES = ObservationEncoder.HoldFrames


def Main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="MaxSpeed")
    parser.add_argument("--terrain", default="concrete")
    parser.add_argument("--every", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--learner", default=str(REPO / "models" / "policies"))
    args = parser.parse_args()
    variants = [("demonstration", None)] + [
        (f"DAgger, every {k}", DaggerSettings(args.learner, 0.0, k)) for k in args.every]
    first = f"DAgger, every {args.every[0]}"
    variants.append((f"{first}, frames in forks", dict(variants)[first]))
    walls: dict[str, list[float]] = {name: [] for name, _ in variants}
    samples: dict[str, int] = {}
    shards: dict[str, Path] = {}
    with tempfile.TemporaryDirectory() as folder:
        for repeat in range(args.repeats):
            for k, (name, dagger) in enumerate(variants):
                ObservationEncoder.HoldFrames = (HOLD_FRAMES if "frames in forks" not in name
                                                 else lambda self, context: None)
                shards[name] = Path(folder) / f"{repeat}_{k}"
                task = EpisodeTask(args.policy, (args.terrain,), 0, 0, 0.2, 9, shards[name],
                                   (), "full", dagger)
                start = time.perf_counter()
                summary = RunEpisode(task)
                walls[name].append(time.perf_counter() - start)
                samples[name] = summary["samples"]
        ObservationEncoder.HoldFrames = HOLD_FRAMES
        held, rendered = (ReadShard(next(shards[n].rglob("*.npz"))).arrays
                          for n in (first, f"{first}, frames in forks"))
        same = held.keys() == rendered.keys() and all(
            np.array_equal(held[key], rendered[key]) for key in held)
    reference = statistics.median(walls["demonstration"]) / max(samples["demonstration"], 1)
    print(f"{args.policy} on {args.terrain}, episode 0, {args.repeats} repeats (medians)")
    print(f"{'variant':>18} | wall (s) | samples | s per sample | per sample vs demo")
    for name, _ in variants:
        wall = statistics.median(walls[name])
        per = wall / max(samples[name], 1)
        print(f"{name:>18} | {wall:8.1f} | {samples[name]:7d} | {per:12.3f} | "
              f"{per / reference:6.1f}x")
    print(f"shards with and without the forks' frames the same, every array: "
          f"{'yes' if same else 'NO'}")


if __name__ == "__main__":
    Main()
