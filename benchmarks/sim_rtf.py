"""Real-time factor of the rough_goto diagram: plant step, recording, and sensing, side by side.

    python benchmarks/sim_rtf.py [--repeats 3] [--duration 15] [--diagram diagrams/rough_goto.yaml]
                                 [--contact-approximations]

Rows: the shipped diagram (EKF + camera at 5 Hz) at 5 ms and 10 ms plant steps, each with the
recording off and on; then, at 5 ms without recording, the camera off, and the foundation's
configuration (GroundTruthState, camera off); with --contact-approximations, the shipped
diagram at 5 ms with the lagged contact approximation instead of SAP. Every row simulates the
same `duration` seconds of the same seeded world with the same controller, `repeats` times,
interleaved (so machine noise spreads evenly); it prints the median RTF and its ratio to the
first row. "sim RTF" times `AdvanceTo` alone; "end-to-end" adds building the diagram and the
HTML export.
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
from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.spec.estimation import GroundTruthState


@dc.dataclass(frozen=True)
class Row:
    step: float
    record: bool
    sensing: str  # "shipped", "camera off", "ground truth, camera off"
    contact: str = "sap"  # the plant's discrete_contact_approximation


ROWS = [Row(0.005, False, "shipped"), Row(0.005, True, "shipped"),
        Row(0.010, False, "shipped"), Row(0.010, True, "shipped"),
        Row(0.005, False, "camera off"), Row(0.005, False, "ground truth, camera off")]
LAGGED = Row(0.005, False, "shipped", "lagged")
"""With --contact-approximations: Drake's cheapest convex approximation (SAP's solver, normal
forces lagged a step), the other one the wheels' PD allows."""


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--diagram", default=str(Path(__file__).parents[1] / "diagrams"
                                                 / "rough_goto.yaml"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--contact-approximations", action="store_true",
                        help="add a row with the lagged contact approximation")
    args = parser.parse_args()
    rows = ROWS + ([LAGGED] if args.contact_approximations else [])

    base = LoadDiagramSpec(args.diagram)
    # A long time limit so the goal is the only early stop; duration caps the run.
    base = dc.replace(base, scenario=dc.replace(base.scenario, time_limit=1e3))
    end_to_end: dict[Row, list[float]] = {row: [] for row in rows}
    sim: dict[Row, list[float]] = {row: [] for row in rows}
    sizes: dict[Row, int] = {}
    Simulate(_Spec(base, ROWS[2]), duration=1.0)  # warm-up: imports, mesh cache
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for row in rows:
                html = Path(tmp) / "rec.html" if row.record else None
                start = time.perf_counter()
                result = Simulate(_Spec(base, row), duration=args.duration, record=html)
                end_to_end[row].append(result.sim_time_s / (time.perf_counter() - start))
                sim[row].append(result.real_time_factor)
                if row.record:
                    sizes[row] = result.recording_bytes or 0

    print(f"{Path(args.diagram).stem} real-time factor, {args.duration:.0f} s simulated, "
          f"median of {args.repeats}")
    print(f"{'step':>5} {'recording':>9} {'sensing':>26} {'contact':>7} {'sim RTF':>8} "
          f"{'ratio':>6} {'end-to-end':>10} {'html MB':>8}")
    baseline = statistics.median(sim[ROWS[0]])
    for row in rows:
        median = statistics.median(sim[row])
        size = f"{sizes[row] / 1e6:8.1f}" if row.record else f"{'-':>8}"
        print(f"{row.step * 1e3:3.0f}ms {'on' if row.record else 'off':>9} {row.sensing:>26} "
              f"{row.contact:>7} {median:8.2f} {median / baseline:6.2f} "
              f"{statistics.median(end_to_end[row]):10.2f} {size}")
    return 0


def _Spec(base: DiagramSpec, row: Row) -> DiagramSpec:
    plant = copy.deepcopy(base.plant)  # a Drake config struct, not a dataclass
    plant.time_step = row.step
    plant.discrete_contact_approximation = row.contact
    spec = dc.replace(base, plant=plant)
    if row.sensing != "shipped":
        camera = dc.replace(spec.sensors.camera, enabled=False)
        spec = dc.replace(spec, sensors=dc.replace(spec.sensors, camera=camera))
    if row.sensing.startswith("ground truth"):
        spec = dc.replace(spec, estimator=GroundTruthState())
    return spec


if __name__ == "__main__":
    sys.exit(main())
