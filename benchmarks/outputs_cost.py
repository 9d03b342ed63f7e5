"""What each optional output costs, and that a run without it pays nothing: RTF side by side.

    python benchmarks/outputs_cost.py [--diagram diagrams/tall_grass.yaml] [--controller nauts]
                                      [--duration 10] [--repeats 3]

Rows, interleaved `repeats` times on the same seeded world and controller: no output (the
reference), `--logs` .npz and .mcap (the .mcap also logs the camera's observation), `--video`
.gif and .mp4 (the .mcap and .mp4 rows only with the viz extra). Each prints the median sim RTF
(`AdvanceTo` alone), the end-to-end RTF (building, the run and writing the file), the ratio of
each to the reference, and the file size.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import importlib.util
import statistics
import sys
import tempfile
import time
from pathlib import Path

from nauts_drake.run import Simulate
from nauts_drake.spec.diagram import LoadDiagramSpec

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--diagram", default=str(REPO / "diagrams" / "tall_grass.yaml"))
    parser.add_argument("--controller", default=None, help="a controller tag, e.g. nauts")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    overrides = [f"controller=!{_Tag(args.controller)} {{}}"] if args.controller else []
    spec = LoadDiagramSpec(args.diagram, overrides)
    spec = dc.replace(spec, scenario=dc.replace(spec.scenario, time_limit=1e3))
    rows = [None, "logs.npz"] + (["logs.mcap"] if importlib.util.find_spec("mcap") else []) + [
        "video.gif"] + (["video.mp4"] if importlib.util.find_spec("cv2") else [])
    sim: dict = {row: [] for row in rows}
    end_to_end: dict = {row: [] for row in rows}
    sizes: dict = {}
    Simulate(spec, duration=1.0)  # warm-up: imports, mesh cache, numba
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for row in rows:
                path = Path(tmp) / f"run.{row.split('.')[1]}" if row else None
                kind = row.split(".")[0] if row else None
                start = time.perf_counter()
                result = Simulate(spec, duration=args.duration,
                                  video=path if kind == "video" else None,
                                  logs=path if kind == "logs" else None)
                end_to_end[row].append(result.sim_time_s / (time.perf_counter() - start))
                sim[row].append(result.real_time_factor)
                if row:
                    sizes[row] = path.stat().st_size
    print(f"{Path(args.diagram).stem}, {type(spec.controller).__name__}: {args.duration:.0f} s "
          f"simulated, median of {args.repeats}, interleaved")
    print(f"{'output':>9} {'sim RTF':>8} {'ratio':>6} {'end-to-end':>10} {'ratio':>6} "
          f"{'file MB':>8}")
    base_sim, base_e2e = (statistics.median(sim[None]), statistics.median(end_to_end[None]))
    for row in rows:
        s, e = statistics.median(sim[row]), statistics.median(end_to_end[row])
        size = f"{sizes[row] / 1e6:8.2f}" if row else f"{'-':>8}"
        print(f"{row or 'none':>9} {s:8.2f} {s / base_sim:6.2f} {e:10.2f} {e / base_e2e:6.2f} "
              f"{size}")
    return 0


def _Tag(name: str) -> str:
    from nauts_drake.spec.registry import EntryFromTag

    return EntryFromTag("controller", name).tag


if __name__ == "__main__":
    sys.exit(main())
