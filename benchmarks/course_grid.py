"""Does version 5's ground grid resolve its washboards, and what does a finer grid cost?

Version 5 ripples some section types (`RIPPLES`: gravel, 5 cm / 40 cm). The courses' ground is a
heightfield on a `RESOLUTION` grid (0.2 m, axis-aligned) and the route runs in any direction,
so a 40 cm ripple is sampled about twice per wavelength, at a phase and a slant that depend on
the course: what the wheels meet is an aliased pattern whose amplitude and wavelength differ
from course to course. This script measures both halves of the question side by side:

1. **Fidelity** (no simulation): for every course of a suite with a rippled section, the
   ripples' part of the ground (version 5's heights minus version 4's) along the two wheel
   tracks, at each grid: the effective amplitude (sqrt(2) x its standard deviation, m; a pure
   5 cm sinusoid gives 0.05 less the blending at the section's ends), the share of tracks whose
   dominant wavelength is the design's, and v* = (lambda / 2 pi) sqrt(g / A) from the effective
   figures (the speed above which the wheel leaves the crests, docs/benchmark.md).
2. **Cost** (simulation): a few of those courses driven by one method at each grid, interleaved
   in one process, each run twice: wall time of the build (to the first step) and of the
   simulation, and their ratios to the first grid's.

A grid is `R` (the ground and the hazards on R metres) or `R/H` (the ground on R, the hazards
on H: `PatchworkTerrain.hazard_resolution`, version 5's `0.2/0.1`).

    python benchmarks/course_grid.py [--suite dev] [--grids 0.2 0.1 0.2/0.1] [--cost-courses 2]
                                     [--controller "!MaxSpeed {}"]
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import math
import statistics
import time

import numpy as np

TRACK_OFFSETS = (-0.28, 0.28)
"""The Husky's wheel tracks, metres left of its centre line (half its track width)."""


def Grid(terrain, grid: str):
    """`terrain` on a grid named as `--grids` names it."""
    resolution, _, hazards = grid.partition("/")
    return dc.replace(terrain, resolution=float(resolution),
                      hazard_resolution=float(hazards) if hazards else 0.0)


def Fidelity(course_seed: int, trial_seed: int, grid: str) -> list[tuple[float, float]]:
    """(effective amplitude m, dominant wavelength m) of the ripples along each wheel track of
    each rippled section of one course, on a grid named as `--grids` names it."""
    from nauts_drake.world.courses import RIPPLES, GenerateCourse
    from nauts_drake.world.patchwork import MakeTerrainMap

    rippled, plain = GenerateCourse(course_seed, 5), GenerateCourse(course_seed, 4)
    sections = [s for s in rippled.sections if s.type in RIPPLES]
    if not sections:
        return []
    maps = [MakeTerrainMap(Grid(c.Scenario(trial_seed).terrain, grid), trial_seed)
            for c in (rippled, plain)]
    d = rippled.direction
    normal = np.array([-d[1], d[0]])
    out = []
    for section in sections:
        station = np.linspace(section.start_m + 1.0, section.end_m - 1.0, 800)
        for offset in TRACK_OFFSETS:
            xy = station[:, None] * d + offset * normal
            ripple = (maps[0].field.height(xy[:, 0], xy[:, 1])
                      - maps[1].field.height(xy[:, 0], xy[:, 1]))
            spectrum = np.abs(np.fft.rfft(ripple - ripple.mean()))
            frequency = np.fft.rfftfreq(len(ripple), station[1] - station[0])
            out.append((math.sqrt(2.0) * float(ripple.std()),
                        1.0 / float(frequency[1 + int(np.argmax(spectrum[1:]))])))
    return out


def Drive(course_seed: int, trial_seed: int, grid: str, controller: str) -> tuple[float, float,
                                                                                  float]:
    """(build wall s, simulation wall s, simulated s) of one course trial on a grid (the build:
    everything but the simulator's own loop)."""
    from nauts_drake.run import Simulate
    from nauts_drake.spec.diagram import LoadDiagramSpec
    from nauts_drake.world.courses import GenerateCourse

    course = GenerateCourse(course_seed, 5)
    spec = LoadDiagramSpec("diagrams/bench/base.yaml", [f"controller={controller}"])
    scenario = course.Scenario(trial_seed)
    spec = dc.replace(spec, scenario=dc.replace(scenario, terrain=Grid(scenario.terrain, grid)),
                      failure=course.Failure())
    start = time.perf_counter()
    summary = Simulate(spec).Summary()
    total = time.perf_counter() - start
    return total - summary["wall_s"], summary["wall_s"], float(summary["sim_time_s"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="dev")
    parser.add_argument("--grids", nargs="+", default=["0.2", "0.1", "0.2/0.1"])
    parser.add_argument("--cost-courses", type=int, default=2,
                        help="how many rippled courses to drive per grid (0: fidelity only)")
    parser.add_argument("--controller", default="!MaxSpeed {}")
    args = parser.parse_args()
    from nauts_drake.jobs.bench import SuiteTrials
    from nauts_drake.world.courses import RIPPLES, GenerateCourse

    trials = [(c, s) for c, s in SuiteTrials(args.suite, version=5)
              if any(x.type in RIPPLES for x in GenerateCourse(c, 5).sections)]
    (amplitude, wavelength), = RIPPLES.values()
    print(f"suite {args.suite} (version 5): {len(trials)} courses with a rippled section; "
          f"design {amplitude * 100:.0f} cm / {wavelength * 100:.0f} cm, v* "
          f"{wavelength / (2 * math.pi) * math.sqrt(9.81 / amplitude):.2f} m/s\n")
    print("| grid (m) | tracks | effective amplitude (m): median [min, max] | dominant "
          "wavelength within 5 % of the design | v* from the effective figures (m/s): median "
          "[min, max] |")
    print("|---:|---:|---|---:|---|")
    for grid in args.grids:
        rows = [row for c, s in trials for row in Fidelity(c, s, grid)]
        amp = np.array([r[0] for r in rows])
        lam = np.array([r[1] for r in rows])
        vstar = lam / (2 * math.pi) * np.sqrt(9.81 / np.maximum(amp, 1e-4))
        print(f"| {grid} | {len(rows)} | {np.median(amp):.3f} [{amp.min():.3f}, "
              f"{amp.max():.3f}] | {np.mean(np.abs(lam - wavelength) <= 0.05 * wavelength):.0%} "
              f"| {np.median(vstar):.2f} [{vstar.min():.2f}, {vstar.max():.2f}] |", flush=True)
    if args.cost_courses <= 0:
        return
    chosen = trials[:args.cost_courses]
    times: dict[str, list[tuple[float, float, float]]] = {g: [] for g in args.grids}
    for _ in range(2):  # interleaved: each grid sees the same machine load
        for course, seed in chosen:
            for grid in args.grids:
                times[grid].append(Drive(course, seed, grid, args.controller))
                b, w, sim = times[grid][-1]
                print(f"c{course} grid {grid}: build {b:.2f} s, simulation {w:.1f} s for "
                      f"{sim:.1f} s simulated", flush=True)
    reference = args.grids[0]
    print(f"\n{args.controller} on {len(chosen)} courses x 2 runs; ratios to grid {reference}")
    print("| grid (m) | build (s), median | build ratio | simulation wall per simulated s, "
          "median | simulation ratio |")
    print("|---:|---:|---:|---:|---:|")
    base_build = statistics.median(b for b, _, _ in times[reference])
    base_rate = statistics.median(w / max(s, 1e-9) for _, w, s in times[reference])
    for grid in args.grids:
        build = statistics.median(b for b, _, _ in times[grid])
        rate = statistics.median(w / max(s, 1e-9) for _, w, s in times[grid])
        print(f"| {grid} | {build:.2f} | {build / base_build:.2f} | {rate:.3f} | "
              f"{rate / base_rate:.2f} |")


if __name__ == "__main__":
    main()
