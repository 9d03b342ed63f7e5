"""Collector throughput: samples per second per worker, 1 -> 2 workers, Ray against processes.

    python benchmarks/collect.py [--episodes 8] [--policy max_speed] [--terrain concrete]
                                 [--repeats 2] [--no-ray]

One fixed list of episodes (the collector's own planning: same seed, same worlds) runs through
`Executor.Map(RunEpisode, ...)` with local processes at 1 and 2 workers and, if Ray is
installed, Ray tasks at 2 workers, `repeats` times interleaved; each job writes its shards to a
fresh temp folder. Prints the median wall time, samples/s, samples/s per worker, the scaling
from 1 to 2 workers and Ray's overhead against local processes (both measured in this run), and
the wall time projected to the paper's 108k samples per policy at the 2-worker rate.
Goals (issue 9): >= 1.8x from 1 to 2 workers; Ray overhead <= 10 %.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import tempfile
import time
from pathlib import Path

from nauts_drake.jobs.collect import EpisodeTask, RunEpisode
from nauts_drake.jobs.executors import Executor
from nauts_drake.spec.registry import EntryFromTag

PAPER_SAMPLES_PER_POLICY = 108_000


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--policy", default="max_speed")
    parser.add_argument("--terrain", default="concrete")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--no-ray", action="store_true")
    args = parser.parse_args()
    tag = EntryFromTag("controller", args.policy).tag

    cells = [("local", 1), ("local", 2)]
    if not args.no_ray and importlib.util.find_spec("ray") is not None:
        cells.append(("ray", 2))
    walls: dict[tuple[str, int], list[float]] = {c: [] for c in cells}
    samples = 0
    for _ in range(args.repeats):
        for kind, workers in cells:
            with tempfile.TemporaryDirectory() as tmp:
                tasks = [EpisodeTask(tag, (args.terrain,), k, 0, 0.2, 9, Path(tmp))
                         for k in range(args.episodes)]
                start = time.perf_counter()
                results = [r for _, r in Executor(kind, workers).Map(RunEpisode, tasks)]
                walls[(kind, workers)].append(time.perf_counter() - start)
                errors = [r["error"] for r in results if "error" in r]
                if errors:
                    raise SystemExit(f"{kind} x{workers}: {errors[0]}")
                samples = sum(r["samples"] for r in results)
    if ("ray", 2) in walls:
        import ray

        ray.shutdown()

    print(f"collector throughput: {args.episodes} episodes of {tag} on {args.terrain}, "
          f"{samples} samples per job, median of {args.repeats} (interleaved)")
    print(f"{'executor':>10} | workers | wall (s) | samples/s | per worker")
    rate = {}
    for (kind, workers), values in walls.items():
        wall = statistics.median(values)
        rate[(kind, workers)] = samples / wall
        print(f"{kind:>10} | {workers:>7} | {wall:8.1f} | {samples / wall:9.1f} | "
              f"{samples / wall / workers:10.1f}")
    scaling = rate[("local", 2)] / rate[("local", 1)]
    print(f"scaling 1 -> 2 workers: {scaling:.2f}x (goal >= 1.8x)")
    if ("ray", 2) in rate:
        overhead = rate[("local", 2)] / rate[("ray", 2)] - 1
        print(f"Ray overhead against local processes, 2 workers: {100 * overhead:+.1f} % "
              "(goal <= 10 %)")
    hours = PAPER_SAMPLES_PER_POLICY / rate[("local", 2)] / 3600
    print(f"projected: {PAPER_SAMPLES_PER_POLICY:,} samples per policy at the 2-worker rate: "
          f"{hours:.1f} h per policy, {5 * hours:.1f} h for all five (this machine)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
