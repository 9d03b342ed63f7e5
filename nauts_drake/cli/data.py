"""`nauts-drake data summary|merge|split|bearings|export`: dataset tools over shard folders."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nauts_drake.cli.common import OptionGroups


def AddParser(commands, groups: OptionGroups) -> None:
    data = commands.add_parser(
        "data", parents=[groups.common],
        help="inspect, merge and split demonstration datasets",
        description="Dataset tools over shard folders (docs/data.md).")
    data_commands = data.add_subparsers(dest="data_command", required=True,
                                        metavar="ACTION")
    summary = data_commands.add_parser("summary", help="samples per policy x terrain, "
                                       "episodes, hours of driving, size on disk")
    summary.add_argument("dirs", nargs="+", metavar="DIR", help="dataset folders")
    merge = data_commands.add_parser("merge", help="copy the shards of several datasets "
                                     "into one folder")
    merge.add_argument("dirs", nargs="+", metavar="DIR", help="dataset folders to merge")
    merge.add_argument("--out", required=True, metavar="DIR", help="the merged dataset")
    split = data_commands.add_parser("split", help="a train/validation split by episode "
                                     "(never by sample), written as DIR/split.json")
    split.add_argument("dir", metavar="DIR", help="dataset folder")
    split.add_argument("--validation", type=float, default=0.2, metavar="FRACTION",
                       help="share of each policy x terrain's episodes held out (default 0.2)")
    split.add_argument("--seed", type=int, default=0, help="seed of the split (default 0)")

    bearings = data_commands.add_parser("bearings", help="histogram of the goal's bearing "
                                        "from the robot over every sample")
    bearings.add_argument("dirs", nargs="+", metavar="DIR", help="dataset folders")
    bearings.add_argument("--figure", default=None, metavar="PNG",
                          help="also a polar chart per dataset")

    export = data_commands.add_parser("export", help="write a dataset in another tool's "
                                      "layout (LeRobot's, v2.1)")
    export.add_argument("--format", choices=("lerobot",), required=True)
    export.add_argument("dir", metavar="DIR", help="dataset folder")
    export.add_argument("out", metavar="OUT", help="the exported dataset's folder")

    data.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    from nauts_drake.data import dataset

    if args.data_command == "summary":
        print(dataset.FormatSummary(dataset.Summarize([Path(d) for d in args.dirs])))
    elif args.data_command == "merge":
        count = dataset.Merge([Path(d) for d in args.dirs], Path(args.out))
        print(f"merged {count} shards into {args.out}", file=sys.stderr)
    elif args.data_command == "bearings":
        counts = dataset.GoalBearings([Path(d) for d in args.dirs])
        print(dataset.FormatGoalBearings(counts))
        if args.figure:
            dataset.PlotGoalBearings(counts, Path(args.figure))
    elif args.data_command == "export":
        from nauts_drake.data.lerobot_export import ExportLeRobot

        info = ExportLeRobot(Path(args.dir), Path(args.out))
        print(f"wrote {info['total_episodes']} episodes, {info['total_frames']} frames in "
              f"LeRobot's layout ({info['codebase_version']}) under {args.out}",
              file=sys.stderr)
    else:
        path = dataset.WriteSplit(Path(args.dir), args.validation, args.seed)
        print(f"wrote split: {path}", file=sys.stderr)
    return 0
