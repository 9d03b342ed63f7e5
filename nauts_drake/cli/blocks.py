"""`nauts-drake blocks`: the swappable blocks by YAML tag."""

from __future__ import annotations

import argparse

from nauts_drake.cli.common import OptionGroups
from nauts_drake.spec.registry import KIND_FIELDS, KINDS, Entries


def AddParser(commands, groups: OptionGroups) -> None:
    blocks = commands.add_parser(
        "blocks", parents=[groups.common],
        help="list the swappable blocks by YAML tag",
        description="List the registered blocks that a diagram spec can name by tag "
        "(controller, estimator, terrain).")
    blocks.add_argument("--kind", choices=KINDS, help="list only this kind of block")
    blocks.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    for kind in (args.kind,) if args.kind else KINDS:
        print(f"{kind} blocks (diagram YAML `{KIND_FIELDS[kind]}: !Tag {{...}}`):")
        for entry in Entries(kind):
            flag = "  [privileged: reads ground truth]" if entry.privileged else ""
            print(f"  {entry.tag:<20} {entry.summary}{flag}")
    return 0
