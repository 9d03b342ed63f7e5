"""Does driving fast ever cost a trial in this simulator? Candidate section designs, probed.

The benchmark's first course design did not qualify: MaxSpeed, the demonstrator at top speed,
was best on 8 of 9 section types (docs/benchmark.md). This probe asks whether a harder world
would make speed fail while a slower style passes. Each candidate is one ground over a straight
20 m run; each demonstrator drives it on a few seeds. Printed: the verdict, the time and the
largest |roll| or |pitch| of each run, then a row per (candidate, demonstrator).

- `rock_garden`: large-rock ground with rocks of 22-36 cm at 0.8 per m^2 (no way around);
- `dense_forest`: training forest with trunks at 0.14 per m^2 (1.5 m apart) and logs;
- `moguls_15`, `moguls_25`: large-rock ground with its bumps raised to 15 cm (0.8-2 m waves)
  and 25 cm (1-3 m), at a 0.1 m grid (only in this probe's worker processes).

    python benchmarks/speed_penalty_probe.py [--candidates ...] [--seeds 1 2 3]
"""

import argparse
import dataclasses as dc
import itertools
from concurrent.futures import ProcessPoolExecutor

CANDIDATES = ("rock_garden", "dense_forest", "moguls_15", "moguls_25")
DEMONSTRATORS = ("MaxSpeed", "AdaptiveManeuvers", "ObstacleAvoidance", "MinSteering")
MOGULS = {"moguls_15": (0.15, (0.8, 2.0)), "moguls_25": (0.25, (1.0, 3.0))}


def Terrain(candidate: str):
    from nauts_drake.spec.world import LogField, PatchworkTerrain, RockField, TreeField

    if candidate in MOGULS:
        amplitude, wavelengths = MOGULS[candidate]
        from nauts_drake.world import terrain_types

        terrain_types.TERRAIN_TYPES["large_rocks"] = dc.replace(
            terrain_types.TERRAIN_TYPES["large_rocks"], bump_amplitude=amplitude,
            bump_wavelengths=wavelengths)
        return PatchworkTerrain(size_x=26, size_y=14, center=[8, 0], resolution=0.1,
                                base="large_rocks", relief=0.0, keep_clear=1.5, flat_radius=2.0)
    fields = {
        "rock_garden": dict(base="large_rocks", rocks=[RockField(
            ground="large_rocks", density=0.8, diameter=[0.22, 0.36], buried=0.35,
            min_spacing=0.55)]),
        "dense_forest": dict(base="forest", trees=[TreeField(
            ground="forest", density=0.14, trunk_radius=[0.12, 0.22], min_spacing=1.5,
            look="bark_brown")], logs=[LogField(ground="forest", density=0.02,
                                                length=[1.5, 3.0], radius=[0.08, 0.14],
                                                look="log_brown")]),
    }[candidate]
    return PatchworkTerrain(size_x=26, size_y=14, center=[8, 0], resolution=0.2, relief=0.06,
                            keep_clear=1.5, **fields)


def Probe(job: tuple[str, str, int]) -> tuple:
    candidate, demonstrator, seed = job
    import numpy as np

    from nauts_drake.run import Simulate
    from nauts_drake.spec.diagram import LoadDiagramSpec

    spec = LoadDiagramSpec("diagrams/bench/base.yaml", [f"controller=!{demonstrator} {{}}"])
    spec = dc.replace(spec, scenario=dc.replace(
        spec.scenario, terrain=Terrain(candidate), start=[-3.0, 0.0, 0.0], goal=[17.0, 0.0],
        goal_radius=1.0, time_limit=100.0, seed=seed))
    result = Simulate(spec)
    summary = result.Summary()
    tilt = float(np.max(np.abs(result.logs["true_pose"][:, 3:5])))
    return (candidate, demonstrator, seed, summary["reached_goal"], summary["failure"],
            summary["time_s"], tilt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", nargs="+", default=list(CANDIDATES), choices=CANDIDATES)
    parser.add_argument("--demonstrators", nargs="+", default=list(DEMONSTRATORS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs = list(itertools.product(args.candidates, args.demonstrators, args.seeds))
    results = []
    with ProcessPoolExecutor(args.workers) as pool:
        for row in pool.map(Probe, jobs):
            results.append(row)
            print(f"{row[0]:13s} {row[1]:18s} seed {row[2]}: "
                  f"{'goal' if row[3] else row[4]:7s} {row[5]:6.1f} s, max tilt {row[6]:.2f} rad",
                  flush=True)
    print("\n| candidate | demonstrator | reached | mean TT of successes (s) | max tilt (rad) |")
    print("|---|---|---:|---:|---:|")
    for (candidate, demonstrator), rows in itertools.groupby(results, key=lambda r: r[:2]):
        rows = list(rows)
        wins = [r[5] for r in rows if r[3]]
        mean = f"{sum(wins) / len(wins):.1f}" if wins else "—"
        print(f"| {candidate} | {demonstrator} | {len(wins)}/{len(rows)} | {mean} | "
              f"{max(r[6] for r in rows):.2f} |")


if __name__ == "__main__":
    main()
