"""Real-time factor of the rough_goto diagram: 5 ms vs 10 ms plant steps, recording off vs on.

    python benchmarks/sim_rtf.py [--repeats 3] [--duration 15] [--diagram diagrams/rough_goto.yaml]

Every configuration simulates the same `duration` seconds of the same seeded world with the
same controller, `repeats` times, interleaved (so machine noise spreads evenly); it prints the
median RTF of each and its ratio to the 5 ms / no-recording baseline. Recording includes the
HTML export (written to a temporary folder).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses as dc
import statistics
import sys
import tempfile
import time
from pathlib import Path

from nauts_drake.run import Simulate
from nauts_drake.scenario import DiagramSpec, LoadDiagramSpec


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--diagram", default=str(Path(__file__).parents[1] / "diagrams"
                                                 / "rough_goto.yaml"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=15.0)
    args = parser.parse_args()

    base = LoadDiagramSpec(args.diagram)
    # A long time limit so the goal is the only early stop; duration caps the run.
    base = dc.replace(base, scenario=dc.replace(base.scenario, time_limit=1e3))
    configs = [(step, record) for step in (0.005, 0.010) for record in (False, True)]
    rtf: dict[tuple[float, bool], list[float]] = {c: [] for c in configs}
    sim_rtf: dict[tuple[float, bool], list[float]] = {c: [] for c in configs}
    sizes: dict[tuple[float, bool], int] = {}
    Simulate(_WithStep(base, 0.01), duration=1.0)  # warm-up: imports, mesh cache
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for step, record in configs:
                spec = _WithStep(base, step)
                html = Path(tmp) / "rec.html" if record else None
                start = time.perf_counter()
                result = Simulate(spec, duration=args.duration, record=html)
                wall = time.perf_counter() - start  # build + sim + export
                rtf[(step, record)].append(result.sim_time_s / wall)
                sim_rtf[(step, record)].append(result.real_time_factor)
                if record:
                    sizes[(step, record)] = result.recording_bytes or 0

    print(f"rough_goto real-time factor, {args.duration:.0f} s simulated, median of "
          f"{args.repeats}. 'sim RTF': AdvanceTo only; 'end-to-end': build + sim + export.")
    print(f"{'time step':>10} {'recording':>10} {'sim RTF':>8} {'ratio':>6} {'end-to-end':>11} "
          f"{'html MB':>8}")
    baseline = statistics.median(sim_rtf[(0.005, False)])
    for step, record in configs:
        median = statistics.median(sim_rtf[(step, record)])
        size = f"{sizes[(step, record)] / 1e6:8.1f}" if record else f"{'-':>8}"
        print(f"{step * 1e3:8.0f}ms {'on' if record else 'off':>10} {median:8.2f} "
              f"{median / baseline:6.2f} {statistics.median(rtf[(step, record)]):11.2f} {size}")
    return 0


def _WithStep(spec: DiagramSpec, step: float) -> DiagramSpec:
    plant = copy.deepcopy(spec.plant)  # a Drake config struct, not a dataclass
    plant.time_step = step
    return dc.replace(spec, plant=plant)


if __name__ == "__main__":
    sys.exit(main())
