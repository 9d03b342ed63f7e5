"""What the wheel-ground contact costs under each contact setting, and how far it moves the robot.

Issue 34, item 5: the contact step (hydroelastic surfaces and SAP) is the largest share of a
trial (docs/performance.md, "Throughput, second round"). Each row here changes one contact
setting of the shipped diagram and simulates the same `duration` seconds of the same seeded
world with the same controller, `repeats` times, interleaved with the other rows (so the shared
machine's noise spreads evenly). It prints the median real-time factor of `AdvanceTo` and its
ratio to the shipped row; the same for the whole run's CPU time, build included (simulated
seconds per CPU second of this process: steadier than the wall clock when other jobs share the
cores); and, from one run of each row, how far the trajectory moves from the shipped one: the
largest and the final planar distance between the two robots (m), sampled every 0.05 s. Every
row but the shipped one and the control changes the physics, so a row worth having as a
default still needs issue 18's paired rule.

Rows:
- `shipped`: the diagram as it is (wheels: compliant hydroelastic cylinders, modulus 5e6 Pa,
  tetrahedra of `mesh_resolution_hint` 0.1 m; the ground rigid hydroelastic; SAP; polygon
  contact surfaces);
- `triangle surfaces`: `plant.contact_surface_representation: triangle`;
- `wheel mesh 0.2 m` / `wheel mesh 0.05 m`: the tyres' resolution hint (a copy of the Husky's
  SDF with only that number changed);
- `wheel modulus 2e7`: stiffer tyres (a smaller contact patch, so fewer polygons);
- `near-rigid 0`: `plant.sap_near_rigid_threshold: 0` (SAP's near-rigid regularisation off);
- `stiction 1e-3`: `plant.stiction_tolerance` 1e-3 m/s instead of 1e-4. SAP does not read it
  (the trajectory comes back identical), so this row is the control: its ratio is the noise of
  the machine;
- `ground grid 2x`: the terrain's grid twice as coarse (a quarter of the triangles).

    python benchmarks/contact_cost.py [--diagram diagrams/tall_grass.yaml] [--repeats 3]
        [--duration 15] [--controller GoToGoal] [--camera] [--rows ...]
"""

from __future__ import annotations

import argparse
import copy
import dataclasses as dc
import re
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from nauts_drake.run import Simulate
from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.world import husky

ROOT = Path(__file__).parents[1]


def _Plant(spec: DiagramSpec, **fields) -> DiagramSpec:
    plant = copy.deepcopy(spec.plant)  # a Drake config struct, not a dataclass
    for name, value in fields.items():
        setattr(plant, name, value)
    return dc.replace(spec, plant=plant)


def _CoarseGround(spec: DiagramSpec) -> DiagramSpec:
    terrain = spec.scenario.terrain
    return dc.replace(spec, scenario=dc.replace(
        spec.scenario, terrain=dc.replace(terrain, resolution=2 * terrain.resolution)))


ROWS: dict[str, tuple[Callable[[DiagramSpec], DiagramSpec], dict[str, str]]] = {
    "shipped": (lambda s: s, {}),
    "triangle surfaces": (lambda s: _Plant(s, contact_surface_representation="triangle"), {}),
    "wheel mesh 0.2 m": (lambda s: s, {"mesh_resolution_hint": "0.2"}),
    "wheel mesh 0.05 m": (lambda s: s, {"mesh_resolution_hint": "0.05"}),
    "wheel modulus 2e7": (lambda s: s, {"hydroelastic_modulus": "2e7"}),
    "near-rigid 0": (lambda s: _Plant(s, sap_near_rigid_threshold=0.0), {}),
    "stiction 1e-3": (lambda s: _Plant(s, stiction_tolerance=1e-3), {}),
    "ground grid 2x": (_CoarseGround, {}),
}
"""Row name -> (the spec's change, the tyres' SDF properties changed: name -> value)."""


def TyreSdf(properties: dict[str, str], folder: Path) -> Path:
    """A copy of the Husky's SDF whose four tyre collisions carry `properties` (e.g.
    {"mesh_resolution_hint": "0.2"}); everything else byte for byte."""
    text = Path(husky.HUSKY_SDF).read_text()
    blocks = re.split(r"(<collision name=\"tyre_collision\">.*?</collision>)", text, flags=re.S)
    changed = 0
    for k in range(1, len(blocks), 2):
        for name, value in properties.items():
            blocks[k], n = re.subn(rf"(<drake:{name}>)[^<]*(</drake:{name}>)",
                                   rf"\g<1>{value}\g<2>", blocks[k])
            changed += n
    if changed != 4 * len(properties):
        raise RuntimeError(f"{husky.HUSKY_SDF}: expected each of {list(properties)} once per "
                           f"tyre, changed {changed}")
    path = folder / ("husky_" + "_".join(f"{k}{v}" for k, v in properties.items()) + ".sdf")
    path.write_text("".join(blocks))
    return path


def Run(spec: DiagramSpec, sdf: Path | None, duration: float):
    shipped_sdf = husky.HUSKY_SDF
    husky.HUSKY_SDF = sdf or shipped_sdf  # AddHusky reads the module's path at build time
    try:
        return Simulate(spec, duration=duration)
    finally:
        husky.HUSKY_SDF = shipped_sdf


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--diagram", default=str(ROOT / "diagrams" / "tall_grass.yaml"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=15.0)
    parser.add_argument("--controller", default="GoToGoal",
                        help="the controller block, as a YAML tag (the diagram's own: '')")
    parser.add_argument("--camera", action="store_true",
                        help="keep the camera (off by default: the physics alone)")
    parser.add_argument("--rows", nargs="+", default=list(ROWS), choices=ROWS)
    args = parser.parse_args()
    rows = ["shipped"] + [r for r in args.rows if r != "shipped"]

    overrides = [f"controller=!{args.controller} {{}}"] if args.controller else []
    base = LoadDiagramSpec(args.diagram, overrides)
    base = dc.replace(base, scenario=dc.replace(base.scenario, time_limit=1e3))
    if not args.camera:
        camera = dc.replace(base.sensors.camera, enabled=False)
        base = dc.replace(base, sensors=dc.replace(base.sensors, camera=camera))
    rtf: dict[str, list[float]] = {row: [] for row in rows}
    cpu_rtf: dict[str, list[float]] = {row: [] for row in rows}
    poses: dict[str, np.ndarray] = {}
    with tempfile.TemporaryDirectory() as tmp:
        sdfs = {row: TyreSdf(ROWS[row][1], Path(tmp)) if ROWS[row][1] else None for row in rows}
        Run(base, None, 1.0)  # warm-up: imports, mesh cache, compiled kernels
        for _ in range(args.repeats):
            for row in rows:
                spec = ROWS[row][0](base)
                cpu = time.process_time()
                result = Run(spec, sdfs[row], args.duration)
                cpu = time.process_time() - cpu
                rtf[row].append(result.real_time_factor)
                cpu_rtf[row].append(result.sim_time_s / cpu)
                poses.setdefault(row, np.asarray(result.logs["true_pose"])[:, :2])

    print(f"{Path(args.diagram).stem}, {args.controller or 'its own controller'}, camera "
          f"{'on' if args.camera else 'off'}: {args.duration:.0f} s simulated, median of "
          f"{args.repeats}")
    print(f"{'row':>20} {'sim RTF':>8} {'ratio':>6} {'CPU RTF':>8} {'ratio':>6} "
          f"{'max |dxy| (m)':>14} {'final (m)':>10}")
    reference = statistics.median(rtf["shipped"])
    cpu_reference = statistics.median(cpu_rtf["shipped"])
    for row in rows:
        n = min(len(poses[row]), len(poses["shipped"]))
        gap = np.linalg.norm(poses[row][:n] - poses["shipped"][:n], axis=1)
        wall, cpu = statistics.median(rtf[row]), statistics.median(cpu_rtf[row])
        print(f"{row:>20} {wall:8.2f} {wall / reference:6.2f} {cpu:8.2f} "
              f"{cpu / cpu_reference:6.2f} {gap.max():14.3f} {gap[-1]:10.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
