"""Where the demonstrators' oracle switched styles on one benchmark trial, and how often.

Reads a trial a `nauts-drake bench run` kept under its `--out` folder (the course diagram and
the trial's logs.npz), builds the row's `!OracleSwitch` on that course's world, and replays the
style it chooses at every logged estimate (`estimated_state`, what the oracle read; with `read:
sections` the furthest station reached is carried along as the block carries it). Prints each
switch (time, station along the route, offset to its left, the map's type under the robot, the
style after it) and, per section of the course, the number of switches made while the robot was
in it.

    python benchmarks/oracle_switches.py out/bench/dev_v5_oracle_slower --row oracle_v5_slower \
        --course 1064 [--seed 1064] [--quiet]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from nauts_drake.diagram import BuildDiagram
from nauts_drake.jobs.bench import METHODS, CourseDiagramPath
from nauts_drake.policies.demonstrators import OracleSwitchPolicy, SectionsReached
from nauts_drake.spec.diagram import LoadDiagramSpec
from nauts_drake.world.courses import GenerateCourse


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the bench run's --out folder")
    parser.add_argument("--row", required=True, help="an oracle row (e.g. oracle_v5_slower)")
    parser.add_argument("--course", type=int, required=True)
    parser.add_argument("--seed", type=int, help="scenario seed (default: the course's)")
    parser.add_argument("--quiet", action="store_true", help="only the per-section counts")
    args = parser.parse_args()
    seed = args.course if args.seed is None else args.seed
    diagram = CourseDiagramPath(args.out, args.course, seed)
    spec = LoadDiagramSpec(diagram, list(METHODS[args.row].overrides))
    built = BuildDiagram(spec)
    policy, world = built.controller.policy, built.world
    if not isinstance(policy, OracleSwitchPolicy):
        raise SystemExit(f"{args.row} is not an !OracleSwitch row")
    version = int(json.loads((args.out / "bench.json").read_text())["generator_version"])
    logs = np.load(args.out / "trials" / args.row / f"c{args.course}" / f"seed{seed}" / "logs.npz")
    course = GenerateCourse(args.course, version)
    goal = np.asarray(spec.scenario.goal)
    print(f"{args.row} on c{args.course} seed {seed}: "
          + ", ".join(f"{s.type} {s.start_m:.1f}-{s.end_m:.1f} m" for s in course.sections))
    reached, last = -math.inf, None
    switches = [0] * len(course.sections)
    for t, state in zip(logs["t"], logs["estimated_state"], strict=True):
        if not np.all(np.isfinite(state[:2])):
            continue
        if policy.config.read == "sections":
            reached = SectionsReached(world, state, reached)
        style = policy.StyleAt(state, goal, reached)
        station = float(course.Station(state[:2]))
        if last is not None and style != last:
            switches[course.SectionAt(station)] += 1
            if not args.quiet:
                left = float(course.Lateral(state[:2]))
                print(f"  {t:6.2f} s  station {station:6.2f} m  left {left:+5.2f} m  on "
                      f"{world.terrain_type_at(*state[:2])!s:12s} -> {style}")
        last = style
    print("| section | type | switches while in it |\n|---|---|---:|")
    for k, section in enumerate(course.sections):
        print(f"| {k} ({section.start_m:.1f}-{section.end_m:.1f} m) | {section.type} | "
              f"{switches[k]} |")


if __name__ == "__main__":
    main()
