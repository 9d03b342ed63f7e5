"""Collector throughput: samples per second per worker before issue 18 and now; 1 -> 2 workers.

    python benchmarks/collect.py [--episodes 12] [--policy max_speed] [--terrain T ...]
                                 [--repeats 2] [--after-set FIELD=VALUE ...] [--no-ray]

One fixed list of episodes (the collector's own planning: same seed, same worlds; episode k on
terrain k mod n, all six training terrains by default) runs through `Executor.Map(RunEpisode,
...)`, `repeats` times interleaved, each job into a fresh temp folder:

- **settings**, one worker: "before" = the settings before issue 18 (the camera's renderer in
  the plant's SceneGraph, `sensors.camera.pose_updates=per_step`, and the worker with the
  libraries' own thread counts) against "after" = today's defaults plus `--after-set` (e.g.
  `plant.time_step=0.01`). Prints samples/s per worker, the ratio (goal >= 2x, issue 18), and
  whether the shards are the same: every array of every episode compared between the two.
- **scaling**, at the "after" settings: local processes at 2 workers and, if Ray is installed,
  Ray tasks at 2 workers. Prints the scaling from 1 to 2 workers (goal >= 1.8x, issue 9) and
  Ray's overhead against local processes (goal <= 10 %), then the wall time projected to the
  paper's 108k samples per policy at the 2-worker rate.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.data.shards import ReadShard  # noqa: E402
from nauts_drake.jobs.collect import EpisodeTask, RunEpisode  # noqa: E402
from nauts_drake.jobs.executors import Executor  # noqa: E402
from nauts_drake.spec.diagram import DiagramSpec  # noqa: E402, F401  (registers the blocks)
from nauts_drake.spec.registry import EntryFromTag  # noqa: E402
from nauts_drake.world.terrain_types import TRAINING_SCENARIOS  # noqa: E402

PAPER_SAMPLES_PER_POLICY = 108_000
BEFORE = {"overrides": ("sensors.camera.pose_updates=per_step",), "worker_threads": None}


def RunJob(tag: str, terrains: tuple[str, ...], episodes: int, overrides: tuple[str, ...],
           kind: str, workers: int, worker_threads: int | None
           ) -> tuple[float, int, dict[int, dict[str, np.ndarray]]]:
    """(wall s, samples, episode -> the shard's arrays) of one collection job."""
    with tempfile.TemporaryDirectory() as tmp:
        tasks = [EpisodeTask(tag, terrains, k, 0, 0.2, 9, Path(tmp), overrides)
                 for k in range(episodes)]
        start = time.perf_counter()
        results = [r for _, r in Executor(kind, workers, worker_threads=worker_threads)
                   .Map(RunEpisode, tasks)]
        wall = time.perf_counter() - start
        errors = [r["error"] for r in results if "error" in r]
        if errors:
            raise SystemExit(f"{kind} x{workers}: {errors[0]}")
        shards = {t["episode"]: ReadShard(t["path"]).arrays for t in tasks}
    return wall, sum(r["samples"] for r in results), shards


def SameShards(a: dict[int, dict], b: dict[int, dict]) -> tuple[int, str]:
    """(episodes whose arrays are all equal, the largest difference of the others)."""
    same, worst = 0, ""
    for episode, arrays in a.items():
        other = b[episode]
        if all(np.array_equal(arrays[k], other[k]) for k in arrays):
            same += 1
            continue
        if len(arrays["time"]) != len(other["time"]):
            worst = f"e{episode}: {len(arrays['time'])} against {len(other['time'])} samples"
        elif not worst:
            gap = max(float(np.max(np.abs(arrays[k].astype(float) - other[k].astype(float))))
                      for k in ("actions", "states", "true_pose"))
            worst = f"e{episode}: same length, actions/states/poses differ by up to {gap:.3g}"
    return same, worst


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--policy", default="max_speed")
    parser.add_argument("--terrain", nargs="+", default=list(TRAINING_SCENARIOS))
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--after-set", action="append", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--no-ray", action="store_true")
    args = parser.parse_args()
    tag = EntryFromTag("controller", args.policy).tag
    terrains = tuple(args.terrain)
    after = tuple(args.after_set)

    cells = {"before, 1 worker": (BEFORE["overrides"], "local", 1, BEFORE["worker_threads"]),
             "after, 1 worker": (after, "local", 1, 1),
             "after, 2 workers": (after, "local", 2, 1)}
    if not args.no_ray and importlib.util.find_spec("ray") is not None:
        cells["after, 2 Ray tasks"] = (after, "ray", 2, 1)
    walls: dict[str, list[float]] = {name: [] for name in cells}
    samples: dict[str, int] = {}
    shards: dict[str, dict] = {}
    for _ in range(args.repeats):
        for name, (overrides, kind, workers, threads) in cells.items():
            wall, samples[name], shards[name] = RunJob(tag, terrains, args.episodes, overrides,
                                                        kind, workers, threads)
            walls[name].append(wall)
    if "after, 2 Ray tasks" in cells:
        import ray

        ray.shutdown()

    print(f"collector throughput: {args.episodes} episodes of {tag} on {', '.join(terrains)}, "
          f"median of {args.repeats} (interleaved); after = defaults"
          + (f" + {' '.join(after)}" if after else ""))
    print("| cell | samples | wall (s) | samples/s | per worker |\n|---|---:|---:|---:|---:|")
    per_worker = {}
    for name, (_, _, workers, _) in cells.items():
        wall = statistics.median(walls[name])
        per_worker[name] = samples[name] / wall / workers
        print(f"| {name} | {samples[name]} | {wall:.1f} | {samples[name] / wall:.1f} | "
              f"{per_worker[name]:.1f} |")
    ratio = per_worker["after, 1 worker"] / per_worker["before, 1 worker"]
    print(f"samples/s per worker, after / before: {ratio:.2f}x (goal >= 2x)")
    same, worst = SameShards(shards["before, 1 worker"], shards["after, 1 worker"])
    print(f"shards the same before and after: {same} of {args.episodes} episodes"
          + (f" (first difference: {worst})" if worst else ""))
    rate2 = per_worker["after, 2 workers"] * 2
    print(f"scaling 1 -> 2 workers: {rate2 / per_worker['after, 1 worker']:.2f}x (goal >= 1.8x)")
    if "after, 2 Ray tasks" in cells:
        overhead = rate2 / (per_worker["after, 2 Ray tasks"] * 2) - 1
        print(f"Ray overhead against local processes, 2 workers: {100 * overhead:+.1f} % "
              "(goal <= 10 %)")
    hours = PAPER_SAMPLES_PER_POLICY / rate2 / 3600
    print(f"projected: {PAPER_SAMPLES_PER_POLICY:,} samples per policy at the 2-worker rate: "
          f"{hours:.2f} h per policy, {5 * hours:.1f} h for all five (this machine)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
