"""Which hazard makes speed cost a trial, and above what speed? A sweep for course version 5.

Issue 36 asks for a physical cost of speed, the same for every method: a hazard that a robot
driving fast fails on and a slow one passes. Each candidate here is one hazard across a
straight 20 m run on concrete (so that only the hazard differs from flat ground), and the
robot drives it at fixed speeds with GoToGoal (pure pursuit at `cruise_speed`, the same
blocks for every speed). The judge is the benchmark's: the ride limit (`RIDE_LIMIT`, 1 g) and
the edge rule. The trial runs without the ride limit so that its peak vertical acceleration
is seen (the judge's own estimate, `VerticalAcceleration`, over its 0.05 s samples), and its
log is then replayed through the judge with the limit (`EvaluateTrial`): the trajectory up to
a verdict does not depend on the judge, which only stops the simulation.

Candidates (`TerrainPatch.height_offset`, `TerrainPatch.ripples`):
- `ditch_D`: a ditch D cm deep and 1.2 m wide across the route (wider than the wheelbase and a
  wheel, so that the robot drops in with both axles and climbs out);
- `ledge_H`: a step H cm up onto a 3 m plateau, and down again at its far end;
- `washboard_A_L`: 6 m of transverse ripples of amplitude A cm and wavelength L cm;
- `roots_A_L`: four single periods of such ripples, 1.5 m apart (a rut and a ridge each: a
  root or a half-buried branch across the way, with the ground flat between them), so that a
  wheel meets each one alone and lands on flat ground.

Each drive also reports the largest horizontal acceleration of the chassis, the second
difference of its planar position over the judge's 0.05 s samples (a strike, a wheel stopped
by a ridge); no judge uses it.

The Husky's figures the candidates are sized by (models/husky/README.md, from Clearpath's A200
figures): wheel radius 16.5 cm, chassis 11 cm above flat ground, top speed 1.0 m/s.

    python benchmarks/speed_cost_probe.py [--candidates ...] [--speeds 0.3 0.5 0.7 1.0]
                                          [--seeds 1] [--workers 2]
    python benchmarks/speed_cost_probe.py --candidates washboard_5_40 --ground gravel \
        --demonstrators MaxSpeed MinSteering ObstacleAvoidance AdaptiveManeuvers NoBias
"""

from __future__ import annotations

import argparse
import itertools
from concurrent.futures import ProcessPoolExecutor

CANDIDATES = {
    "ditch_8": dict(height_offset=-0.08, size=[1.2, 14.0]),
    "ditch_12": dict(height_offset=-0.12, size=[1.2, 14.0]),
    "ditch_16": dict(height_offset=-0.16, size=[1.2, 14.0]),
    "ledge_8": dict(height_offset=0.08, size=[3.0, 14.0]),
    "ledge_12": dict(height_offset=0.12, size=[3.0, 14.0]),
    "ledge_16": dict(height_offset=0.16, size=[3.0, 14.0]),
    "washboard_2_40": dict(ripples=[0.02, 0.40], size=[6.0, 14.0]),
    "washboard_4_40": dict(ripples=[0.04, 0.40], size=[6.0, 14.0]),
    "washboard_5_40": dict(ripples=[0.05, 0.40], size=[6.0, 14.0]),
    "washboard_6_40": dict(ripples=[0.06, 0.40], size=[6.0, 14.0]),
    "washboard_3_50": dict(ripples=[0.03, 0.50], size=[6.0, 14.0]),
    "washboard_4_70": dict(ripples=[0.04, 0.70], size=[6.0, 14.0]),
    "washboard_3_30": dict(ripples=[0.03, 0.30], size=[6.0, 14.0]),
    "washboard_4_30": dict(ripples=[0.04, 0.30], size=[6.0, 14.0]),
    "washboard_5_30": dict(ripples=[0.05, 0.30], size=[6.0, 14.0]),
    "washboard_6_30": dict(ripples=[0.06, 0.30], size=[6.0, 14.0]),
    "washboard_6_35": dict(ripples=[0.06, 0.35], size=[6.0, 14.0]),
    "washboard_7_35": dict(ripples=[0.07, 0.35], size=[6.0, 14.0]),
    "roots_4_40": dict(ripples=[0.04, 0.40], size=[0.40, 14.0], count=4, spacing=1.5),
    "roots_5_40": dict(ripples=[0.05, 0.40], size=[0.40, 14.0], count=4, spacing=1.5),
    "roots_6_40": dict(ripples=[0.06, 0.40], size=[0.40, 14.0], count=4, spacing=1.5),
    "roots_8_60": dict(ripples=[0.08, 0.60], size=[0.60, 14.0], count=4, spacing=1.5),
}
HAZARD_START = 6.0
"""Where each hazard begins along the route, metres from the start (the robot is at speed)."""
RESOLUTION = 0.1
"""Ground grid, metres: a wall is one cell wide, and a 40 cm ripple has four cells."""


def Terrain(candidate: str, ground: str = "concrete"):
    from nauts_drake.spec.world import PatchworkTerrain, TerrainPatch

    hazard = dict(CANDIDATES[candidate])
    size = hazard.pop("size")
    count, spacing = hazard.pop("count", 1), hazard.pop("spacing", 0.0)
    # Separate hazards (roots) lie on a stretch of their ground; one hazard is its own patch.
    patches = [] if ground == "concrete" or count == 1 else [
        TerrainPatch(type=ground, center=[HAZARD_START + 4.0, 0.0], size=[10.0, 14.0])]
    patches += [TerrainPatch(type=ground, center=[HAZARD_START + k * spacing + size[0] / 2, 0.0],
                             size=size, **hazard) for k in range(count)]
    return PatchworkTerrain(size_x=30, size_y=14, center=[8, 0], resolution=RESOLUTION,
                            base="concrete", patches=patches, relief=0.0, keep_clear=1.5,
                            flat_radius=2.0)


def Probe(job: tuple[str, float | str, int, str]) -> tuple:
    """One drive: GoToGoal at a speed (m/s), or a demonstrator by its block name, over the
    hazard on `ground`."""
    candidate, driver, seed, ground = job
    import dataclasses as dc

    import numpy as np

    from nauts_drake.evaluation.metrics import EvaluateTrial, VerticalAcceleration
    from nauts_drake.run import Simulate
    from nauts_drake.spec.diagram import LoadDiagramSpec
    from nauts_drake.world.courses import EDGE_MARGIN, RIDE_LIMIT

    controller = (f"!GoToGoal {{cruise_speed: {driver}}}" if isinstance(driver, float)
                  else f"!{driver} {{}}")
    spec = LoadDiagramSpec("diagrams/bench/base.yaml", [f"controller={controller}"])
    scenario = dc.replace(spec.scenario, terrain=Terrain(candidate, ground), start=[0.0, 0.0, 0.0],
                          goal=[20.0, 0.0], goal_radius=1.0, time_limit=120.0, seed=seed)
    unlimited = dc.replace(spec.failure, max_vertical_acceleration=None, edge_margin=EDGE_MARGIN)
    result = Simulate(dc.replace(spec, scenario=scenario, failure=unlimited))
    summary = result.Summary()
    t, pose = result.logs["t"], result.logs["true_pose"]
    # The judge replayed with the ride limit: the trajectory up to its verdict is the same.
    judged = EvaluateTrial(t, pose, np.asarray(scenario.goal), scenario.goal_radius,
                           scenario.time_limit,
                           dc.replace(unlimited, max_vertical_acceleration=RIDE_LIMIT),
                           end_time=float(summary["sim_time_s"]), terrain=scenario.terrain)
    shock_s = judged.time_s if judged.failure == "shock" else None
    peak = max(abs(a) for k in range(1, len(t) - 1) if (a := VerticalAcceleration(
        (t[k - 1], pose[k - 1, 2]), (t[k], pose[k, 2]), (t[k + 1], pose[k + 1, 2]))) is not None)
    end = len(t) if judged.failure is None else int(np.searchsorted(t, judged.time_s)) + 1
    dt = np.diff(t[:end])
    velocity = np.diff(pose[:end, :2], axis=0) / np.maximum(dt, 1e-9)[:, None]
    planar = np.linalg.norm(np.diff(velocity, axis=0), axis=1) / np.maximum(
        0.5 * (dt[1:] + dt[:-1]), 1e-9)
    return (candidate, driver, seed, bool(judged.reached_goal), judged.failure, shock_s,
            float(peak), summary["time_s"], float(planar.max(initial=0.0)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", nargs="+", default=list(CANDIDATES), choices=CANDIDATES)
    parser.add_argument("--speeds", nargs="+", type=float, default=[0.3, 0.5, 0.7, 1.0])
    parser.add_argument("--demonstrators", nargs="+", default=[],
                        help="drive with these demonstrator blocks (e.g. MaxSpeed) instead of "
                             "GoToGoal at --speeds")
    parser.add_argument("--ground", default="concrete",
                        help="terrain type of the hazard's patch (the demonstrators' speed "
                             "may depend on it)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[1])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    drivers = args.demonstrators or args.speeds
    jobs = list(itertools.product(args.candidates, drivers, args.seeds, [args.ground]))
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for row in pool.map(Probe, jobs):
            rows.append(row)
            verdict = "goal" if row[3] else (f"shock at {row[5]:.2f} s" if row[5] is not None
                                             else row[4])
            print(f"{row[0]:15s} {Driver(row[1])} seed {row[2]}: {verdict:16s} peak "
                  f"{row[6]:5.1f} m/s^2, horizontal (to the verdict) {row[8]:5.1f} m/s^2, "
                  f"{row[7]:.1f} s", flush=True)
    print("\n| candidate | " + " | ".join(Driver(d) for d in drivers) + " |")
    print("|---|" + "---:|" * len(drivers))
    for candidate, group in itertools.groupby(rows, key=lambda r: r[0]):
        cells = {}
        for row in group:
            cells.setdefault(row[1], []).append(row)
        print(f"| {candidate} | " + " | ".join(
            f"{sum(r[3] for r in cells[s])}/{len(cells[s])} passed, peak "
            f"{max(r[6] for r in cells[s]):.1f}" for s in drivers) + " |")
    print("\n(cells: trials passed under the ride limit of 9.81 m/s^2, then the largest |vertical "
          "acceleration| the judge would read, m/s^2)")


def Driver(driver: float | str) -> str:
    return f"{driver:.2f} m/s" if isinstance(driver, float) else driver


if __name__ == "__main__":
    main()
