"""`nauts-drake diagrams`: the shipped diagrams, which every command takes by name."""

from __future__ import annotations

import argparse

from nauts_drake.cli.common import OptionGroups
from nauts_drake.shipped import ShippedDiagramNames, ShippedDiagramSummary, ShippedPath


def AddParser(commands, groups: OptionGroups) -> None:
    diagrams = commands.add_parser(
        "diagrams", parents=[groups.common],
        help="list the shipped diagrams (give one by name: simulate tall_grass)",
        description="List the scenario diagrams shipped with the package. `simulate`, "
        "`diagram`, `campaign --diagram` and `plot --diagram` take one by name from any "
        "folder; a file of that name where you stand wins over the shipped one.")
    diagrams.add_argument("--paths", action="store_true",
                          help="also print where each shipped file lies")
    diagrams.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    names = ShippedDiagramNames()
    width = max(len(n) for n in names)
    for name in names:
        print(f"  {name:<{width}}  {ShippedDiagramSummary(name)}")
        if args.paths:
            print(f"  {'':<{width}}  {ShippedPath(f'diagrams/{name}.yaml')}")
    return 0
