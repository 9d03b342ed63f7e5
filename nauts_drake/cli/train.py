"""`nauts-drake train`: the policy prediction models (shallow GPs, Eq. 1)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from nauts_drake.cli.common import CommandLine, OptionGroups


def AddParser(commands, groups: OptionGroups) -> None:
    train = commands.add_parser(
        "train", parents=[groups.common],
        help="train the policy prediction models (shallow GPs)",
        description="Train one ConvNet-GP shallow GP per demonstrator policy with Eq. 1 on a "
        "dataset's training episodes, evaluate it on the held-out episodes, and write the "
        "model file and its training log (nauts_drake.prediction, docs/prediction.md). The "
        "dataset needs a split: nauts-drake data split DIR.")
    train.add_argument("--data", required=True, nargs="+", metavar="DIR",
                       help="dataset folder(s), each split (several: their training parts "
                       "together, e.g. demonstrations and DAgger rounds)")
    train.add_argument("--policy", nargs="+", required=True, metavar="P",
                       help="policies by tag (max_speed, ...) or 'all'")
    train.add_argument("--optimizer", choices=("adam", "zo"), default="adam",
                       help="Adam on autograd (default) or the zeroth-order method (paper)")
    train.add_argument("--out", required=True, metavar="DIR",
                       help="where <Policy>.npz and <Policy>.log.json go (e.g. models/policies)")
    train.add_argument("--steps", type=int, default=100, help="optimizer steps (default 100)")
    train.add_argument("--inducing", type=int, default=128,
                       help="inducing inputs m (default 128)")
    train.add_argument("--seed", type=int, default=0, help="seed (batches, inducing choice)")
    train.add_argument("--goal-input", choices=("hindsight", "teacher"), default="hindsight",
                       help="the model's goal input: the displacement reached at T (default, "
                       "the paper's) or the teacher's goal clipped to the policy's reach "
                       "(what the predictor asks at run time)")
    train.add_argument("--features", nargs="+", default=[], metavar="NAME",
                       help="observation features the models compute before their kernel "
                       "(steepness: the slope of the ground the depth channel sees; "
                       "nauts_drake/prediction/features.py); default none")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.add_argument("--threads", type=int, default=None, metavar="N",
                       help="torch threads (default: torch's, one per core); give 1 when other "
                       "jobs share the machine: measured beside a 2-worker benchmark on 2 cores, "
                       "an optimizer step took 45-80 s with torch's default and 2.3 s with 1 "
                       "(docs/performance.md)")
    train.add_argument("--recalibrate", action="store_true",
                       help="do not train: add the per-output noise and fresh held-out metrics "
                       "to the model files already in --out")

    train.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.collect import DEMONSTRATORS
    from nauts_drake.jobs.train import TrainPolicies

    policies = list(DEMONSTRATORS) if args.policy == ["all"] else args.policy
    if args.recalibrate:
        from nauts_drake.jobs.train import RecalibratePolicies

        print(json.dumps(RecalibratePolicies([Path(d) for d in args.data], policies,
                                             Path(args.out))))
        return 0
    report = TrainPolicies([Path(d) for d in args.data], policies, Path(args.out), args.optimizer,
                           args.steps, args.inducing, args.seed, progress=not args.quiet,
                           command=CommandLine(), goal_input=args.goal_input,
                           threads=args.threads, features=args.features)
    print(json.dumps(report))
    return 0
