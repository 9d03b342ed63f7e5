"""`nauts-drake train-negotiation`: V* of Eq. 3 from a dataset, the policy models fixed."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from nauts_drake.cli.common import CommandLine, OptionGroups
from nauts_drake.io import CheckOutputPath


def AddParser(commands, groups: OptionGroups) -> None:
    negotiation = commands.add_parser(
        "train-negotiation", parents=[groups.common],
        help="train NAUTS's negotiation weights V* (Eq. 3)",
        description="Fit V* of Eq. 3 (its V terms, the policy models fixed) on a terrain-"
        "stratified subset of a dataset's training samples: every policy model forecasts on "
        "each sample, Eq. 2 gives the regrets, Alg. 1's reweighting solves for V over all the "
        "samples at once. Writes the negotiation file that `!Nauts v_start: trained` loads "
        "(docs/nauts.md). The dataset needs a split: nauts-drake data split DIR.")
    negotiation.add_argument("--data", required=True, metavar="DIR", help="dataset folder")
    negotiation.add_argument("--models", nargs="+", metavar="NPZ",
                             help="policy model files, in the controller's order (default: "
                             "the shipped models)")
    negotiation.add_argument("--out", required=True, metavar="FILE",
                             help="the negotiation file (.npz)")
    negotiation.add_argument("--samples", type=int, default=400,
                             help="training samples, spread over the terrains (default 400)")
    negotiation.add_argument("--regret", choices=("paper", "progress"), default="paper",
                             help="Eq. 2 as published (default) or with the progress term")
    negotiation.add_argument("--seed", type=int, default=0, help="seed of the sample choice")
    negotiation.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.train_negotiation import TrainNegotiation
    from nauts_drake.shipped import ResolveModelPath
    from nauts_drake.spec.controllers import SHIPPED_POLICY_MODELS

    out = CheckOutputPath(args.out, (".npz",), "--out")
    models = [ResolveModelPath(p) for p in (args.models or SHIPPED_POLICY_MODELS)]
    header = TrainNegotiation(Path(args.data), models, out, samples=args.samples,
                              regret=args.regret, seed=args.seed, command=CommandLine())
    print(json.dumps({k: header[k] for k in ("policies", "samples", "iterations", "converged",
                                              "weights_by_terrain", "weights_by_terrain_on")}))
    return 0
