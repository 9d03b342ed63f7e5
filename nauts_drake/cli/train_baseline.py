"""`nauts-drake train-baseline tral|badgr|land`: a baseline's model from datasets."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from nauts_drake.cli.common import CommandLine, OptionGroups
from nauts_drake.io import CheckOutputPath


def AddParser(commands, groups: OptionGroups) -> None:
    baseline = commands.add_parser(
        "train-baseline", parents=[groups.common],
        help="train a baseline's model (TRAL, BADGR, LaND)",
        description="Train a baseline controller's model on the training episodes of one or "
        "more datasets (demonstrations, exploration), score it on the held-out episodes, and "
        "write the model file (docs/baselines.md). TRAL takes the demonstrators' episodes, "
        "BADGR and LaND every policy's (--policies narrows either). Each dataset needs a "
        "split: nauts-drake data split DIR.")
    baseline.add_argument("baseline", choices=("tral", "badgr", "land"), help="which baseline")
    baseline.add_argument("--data", required=True, nargs="+", metavar="DIR",
                          help="dataset folders (pooled)")
    baseline.add_argument("--policies", nargs="+", metavar="TAG",
                          help="only these policies' episodes (e.g. random_explorer max_speed)")
    baseline.add_argument("--out", required=True, metavar="FILE",
                          help="the model file (.npz), e.g. models/baselines/tral.npz")
    baseline.add_argument("--penalty", type=float, default=0.01,
                          help="TRAL: group-lasso weight (default 0.01)")
    baseline.add_argument("--epochs", type=int, default=8,
                          help="BADGR, LaND: training epochs (default 8)")
    baseline.add_argument("--collision-label", choices=("footprint", "front"),
                          help="BADGR, LaND: the collision event, any contact of the footprint "
                          "or only contacts at its front (what the camera sees coming); "
                          "default: front for BADGR, footprint for LaND")
    baseline.add_argument("--quiet", action="store_true", help="no progress bar")

    baseline.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.train_baseline import TrainEvents, TrainTral

    out = CheckOutputPath(args.out, (".npz",), "--out")
    command = CommandLine()
    datasets = [Path(d) for d in args.data]
    if args.baseline == "tral":
        report = TrainTral(datasets, out, args.penalty, command=command,
                           policies=args.policies)
    else:
        report = TrainEvents(args.baseline, datasets, out, args.epochs, command=command,
                             progress=not args.quiet, policies=args.policies,
                             collision_label=args.collision_label)
    print(json.dumps(report))
    return 0
