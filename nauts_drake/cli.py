"""The `nauts-drake` command.

    nauts-drake simulate DIAGRAM [--seed N] [--controller TAG] [--duration S]
                                 [--record HTML] [--logs NPZ] [--graph SVG] [--quiet]
    nauts-drake diagram DIAGRAM --graph out.svg

`simulate` prints progress on stderr and, as its last line of stdout, one JSON object:
reached_goal, failure, time_s, distance_m, sim_time_s, wall_s, real_time_factor.
Exit status: 0 when the run completed (whatever its verdict), 2 for bad input.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import json
import sys

from nauts_drake.control.contract import PortContractError
from nauts_drake.scenario import ControllerConfigFromTag, DiagramSpec, LoadDiagramSpec
from nauts_drake.schema_check import SpecError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="nauts-drake", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)

    sim = commands.add_parser("simulate", help="simulate a diagram spec to its verdict")
    sim.add_argument("diagram", help="diagram YAML, e.g. diagrams/rough_goto.yaml")
    sim.add_argument("--seed", type=int, help="override scenario.seed")
    sim.add_argument("--controller", help="swap the controller block by its YAML tag "
                     "(case-insensitive, e.g. gotogoal); uses that block's defaults")
    sim.add_argument("--duration", type=float, help="stop after this many sim seconds")
    sim.add_argument("--record", metavar="HTML", help="write a self-contained HTML recording")
    sim.add_argument("--logs", metavar="NPZ", help="write the logged signals")
    sim.add_argument("--graph", metavar="SVG", help="write the diagram graph (.svg/.png/.dot)")
    sim.add_argument("--quiet", action="store_true", help="no progress on stderr")

    graph = commands.add_parser("diagram", help="build a diagram and export its graph")
    graph.add_argument("diagram")
    graph.add_argument("--graph", required=True, metavar="SVG")
    args = parser.parse_args(argv)

    try:
        spec = _LoadSpec(args)
        if args.command == "simulate":
            return _Simulate(spec, args)
        return _ExportGraph(spec, args)
    except (SpecError, PortContractError, FileNotFoundError) as e:
        print(f"nauts-drake: error: {e}", file=sys.stderr)
        return 2


def _LoadSpec(args: argparse.Namespace) -> DiagramSpec:
    spec = LoadDiagramSpec(args.diagram)
    if getattr(args, "seed", None) is not None:
        spec = dc.replace(spec, scenario=dc.replace(spec.scenario, seed=args.seed))
    if getattr(args, "controller", None):
        spec = dc.replace(spec, controller=ControllerConfigFromTag(args.controller))
    return spec


def _Simulate(spec: DiagramSpec, args: argparse.Namespace) -> int:
    from nauts_drake.run import Simulate

    if not args.quiet:
        print(f"simulating {args.diagram}: controller {type(spec.controller).__name__}, "
              f"estimator {type(spec.estimator).__name__}, seed {spec.scenario.seed}",
              file=sys.stderr)
    result = Simulate(spec, duration=args.duration, record=args.record, logs=args.logs,
                      graph=args.graph, progress=not args.quiet)
    for label, path in (("recording", args.record), ("logs", args.logs), ("graph", args.graph)):
        if path:
            print(f"wrote {label}: {path}", file=sys.stderr)
    print(json.dumps(result.Summary()))
    return 0


def _ExportGraph(spec: DiagramSpec, args: argparse.Namespace) -> int:
    from nauts_drake.diagram import build_diagram
    from nauts_drake.recording import WriteDiagramGraph

    WriteDiagramGraph(build_diagram(spec).diagram, args.graph)
    print(f"wrote graph: {args.graph}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
