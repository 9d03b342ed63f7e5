"""`nauts-drake diagram`: build a diagram (no simulation) and write its graph."""

from __future__ import annotations

import argparse

from nauts_drake.cli.common import CheckOutputs, LoadSpec, OptionGroups, ReportGraph


def AddParser(commands, groups: OptionGroups) -> None:
    graph = commands.add_parser(
        "diagram", parents=[groups.spec, groups.common],
        help="build a diagram and export its graph",
        description="Build the diagram a spec describes (no simulation) and write its graph.")
    graph.add_argument("--graph", required=True, metavar="SVG|PNG|DOT",
                       help="output file: .dot text, or .svg/.png rendered by Graphviz (the "
                       ".dot is written beside it)")

    graph.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    spec = LoadSpec(args)
    CheckOutputs(args)
    from nauts_drake.diagram import BuildDiagram
    from nauts_drake.recording import WriteDiagramGraph

    written = WriteDiagramGraph(BuildDiagram(spec).diagram, args.graph)
    ReportGraph(list(written.files), written.note)
    return 0
