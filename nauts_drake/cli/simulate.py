"""`nauts-drake simulate`: simulate a diagram spec to its verdict; the JSON summary on stdout."""

from __future__ import annotations

import argparse
import json
import sys

from nauts_drake.cli.common import CheckOutputs, LoadSpec, OptionGroups, ReportGraph


def AddParser(commands, groups: OptionGroups) -> None:
    sim = commands.add_parser(
        "simulate", parents=[groups.spec, groups.common],
        help="simulate a diagram spec to its verdict",
        description="Build the diagram a spec describes, simulate it until the trial is decided "
        "(goal reached, flipped, stuck, timeout) or --duration runs out, and print a JSON "
        "summary as the last line of stdout. Output files are checked before the run and "
        "written atomically after it.")
    sim.add_argument("--seed", type=int, help="override scenario.seed (it decides terrain, "
                     "obstacles, grass and sensor noise), an integer >= 0")
    sim.add_argument("--duration", type=float, metavar="S",
                     help="stop after S simulated seconds (> 0); a run stopped this way "
                     "reports \"stopped\": \"duration\", not a failure")
    sim.add_argument("--record", metavar="HTML",
                     help="write a self-contained HTML recording (Drake's Meshcat; opens from "
                     "disk with no network)")
    sim.add_argument("--video", metavar="MP4|GIF",
                     help="write a chase-camera video with the robot's own view as an inset "
                     "(Drake's VideoWriter; .mp4 needs the viz extra: pip install -e '.[viz]')")
    sim.add_argument("--logs", metavar="NPZ|MCAP",
                     help="write the logged signals as a compressed .npz (see the README), or "
                     "as MCAP for Foxglove, camera frames included (the viz extra)")
    sim.add_argument("--graph", metavar="SVG|PNG|DOT",
                     help="write the diagram's graph: the Graphviz .dot text always (beside an "
                     ".svg/.png), rendered when Graphviz's `dot` is installed")
    sim.add_argument("--quiet", action="store_true", help="no progress lines on stderr")

    sim.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    spec = LoadSpec(args)
    CheckOutputs(args)  # every output path, before any work; Simulate writes them
    from nauts_drake.run import Simulate

    if not args.quiet:
        print(f"simulating {args.diagram}: controller {type(spec.controller).__name__}, "
              f"estimator {type(spec.estimator).__name__}, seed {spec.scenario.seed}",
              file=sys.stderr)
    result = Simulate(spec, duration=args.duration, record=args.record, logs=args.logs,
                      graph=args.graph, progress=not args.quiet, diagram=args.diagram,
                      video=args.video)
    for label, path in (("recording", args.record), ("video", args.video), ("logs", args.logs)):
        if path:
            print(f"wrote {label}: {path}", file=sys.stderr)
    ReportGraph(result.graph_files, result.graph_note)
    print(json.dumps(result.Summary()))
    return 0
