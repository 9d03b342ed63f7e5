"""`nauts-drake compare`: two campaigns on the same seeds, paired (FR, TT, intervals)."""

from __future__ import annotations

import argparse

from nauts_drake.cli.common import OptionGroups


def AddParser(commands, groups: OptionGroups) -> None:
    compare = commands.add_parser(
        "compare", parents=[groups.common],
        help="compare two campaigns trial by trial on their common (diagram, seed) pairs",
        description="Pair the trials of two campaign folders by (diagram, controller, seed) and "
        "print failures with Wilson 95%% intervals, the exact McNemar test on the discordant "
        "pairs, TT with bootstrap intervals and the paired TT difference "
        "(nauts_drake.evaluation.paired, docs/campaigns.md).")
    compare.add_argument("a", help="campaign folder (its results.csv), the reference")
    compare.add_argument("b", help="campaign folder compared with it")
    compare.add_argument("--labels", nargs=2, default=None, metavar=("A", "B"),
                         help="column labels (default: the folders' names)")
    compare.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from nauts_drake.evaluation.paired import ComparePaired, FormatPaired, ReadCampaign

    labels = args.labels or [Path(args.a).name, Path(args.b).name]
    rows = ComparePaired(ReadCampaign(args.a), ReadCampaign(args.b))
    print(FormatPaired(rows, *labels))
    return 0
