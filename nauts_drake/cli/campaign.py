"""`nauts-drake campaign`: trials of diagrams x controllers x seeds, the paper's metrics."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nauts_drake.cli.common import CommandLine, OptionGroups


def AddParser(commands, groups: OptionGroups) -> None:
    campaign = commands.add_parser(
        "campaign", parents=[groups.job, groups.common],
        help="run trials of diagrams x controllers x seeds and "
        "tabulate the paper's metrics",
        description="Run every (diagram, controller, seed) trial in parallel, keep one result "
        "per trial (resumable), and write results.csv and results.md with FR, TT, DT and AT "
        "per (scenario, controller) (nauts_drake.jobs.campaign, docs/campaigns.md).")
    campaign.add_argument("--diagram", nargs="+", required=True, metavar="D",
                          help="diagram specs or shipped diagrams' names, e.g. tall_grass "
                          "forest (nauts-drake diagrams)")
    campaign.add_argument("--controller", nargs="+", default=None, metavar="TAG",
                          help="controller blocks by tag (default: each diagram's own)")
    campaign.add_argument("--set", dest="overrides", action="append", default=[],
                          metavar="FIELD=VALUE", help="override a field of every trial's spec "
                          "(repeatable), as for simulate")
    campaign.add_argument("--trials", type=int, default=10,
                          help="trials per (diagram, controller): seeds = the diagram's seed "
                          "+ 0..trials-1 (default 10)")
    campaign.add_argument("--records", default=None, metavar="DIR",
                          help="also keep each trial's small record in DIR (e.g. under results/ "
                          "to track it in git); --resume continues from them, in a fresh clone "
                          "too")
    campaign.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    from nauts_drake.evaluation.report import FormatCampaignTable
    from nauts_drake.jobs.campaign import Campaign

    rows = Campaign(args.diagram, args.controller or [None], args.trials, args.out,
                    overrides=args.overrides, workers=args.workers, executor=args.executor,
                    address=args.address, resume=args.resume, progress=not args.quiet,
                    command=CommandLine(), records=args.records)
    print(FormatCampaignTable(rows))
    print(f"wrote {Path(args.out) / 'results.csv'} and {Path(args.out) / 'results.md'}",
          file=sys.stderr)
    if rows and all(row.errors == row.trials for row in rows):
        print(f"nauts-drake: error: every trial ended in an error (the tracebacks: "
              f"{Path(args.out) / 'trials'}/*/*/*/error.txt)", file=sys.stderr)
        return 1
    return 0
