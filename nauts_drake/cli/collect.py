"""`nauts-drake collect`: demonstration (or exploration) shards, resumable."""

from __future__ import annotations

import argparse
import dataclasses as dc
import json
import sys

from nauts_drake.cli.common import CommandLine, OptionGroups


def AddParser(commands, groups: OptionGroups) -> None:
    collect = commands.add_parser(
        "collect", parents=[groups.job, groups.common],
        help="collect demonstration shards (training data)",
        description="Drive the demonstrators on seeded episodes of the training terrains and "
        "write one shard of training samples per episode (nauts_drake.jobs.collect, "
        "docs/data.md). Resumable: a killed run keeps its finished shards.")
    collect.add_argument("--policy", nargs="+", required=True, metavar="P",
                         help="demonstrators by tag (max_speed, obstacle_avoidance, "
                         "min_steering, adaptive_maneuvers, no_bias) or 'all'")
    collect.add_argument("--terrain", nargs="+", default=None, metavar="T",
                         help="training terrains (default: all six: concrete short_grass "
                         "gravel medium_rocks large_rocks forest_train)")
    collect.add_argument("--samples", type=int, required=True, metavar="N",
                         help="samples per policy (at least; whole episodes)")
    collect.add_argument("--seed", type=int, default=0, help="the collection's seed (decides "
                         "every episode's world, start and goal), default 0")
    collect.add_argument("--dt", type=float, default=0.2,
                         help="sample step, seconds (default 0.2: the paper's 5 Hz)")
    collect.add_argument("--horizon", type=int, default=9,
                         help="prediction horizon T in steps (default 9, the paper's)")
    collect.add_argument("--bearing", choices=("full", "narrow"), default="full",
                         help="the goal's bearing from the start: 'full' uniform over the whole "
                         "circle (default), 'narrow' nearly ahead (the draw of the shipped "
                         "behaviour-cloned models' data)")
    collect.add_argument("--learner", default=None, metavar="DIR",
                         help="DAgger: a folder of learned models (<Policy>.npz); the learned "
                         "policy drives, its demonstrator labels every visited state from a "
                         "forked simulation (docs/prediction.md, 'Closed-loop imitation')")
    collect.add_argument("--beta", type=float, default=0.0,
                         help="DAgger: share of 2 s segments the demonstrator drives (default 0)")
    collect.add_argument("--label-every", type=int, default=1, metavar="K",
                         help="DAgger: label every K-th sample time (default 1; each label "
                         "simulates T dt seconds more)")
    collect.add_argument("--teacher-sight", choices=("all", "camera"), default="all",
                         help="what the demonstrators' plans know of the obstacles: 'all' "
                         "(the whole map, default) or 'camera' (only what the robot's camera "
                         "could show now; docs/prediction.md, 'A teacher that sees what the "
                         "learner sees')")
    collect.add_argument("--set", dest="overrides", action="append", default=[],
                         metavar="FIELD=VALUE",
                         help="override one field of every episode's spec (repeatable), e.g. "
                         "plant.time_step=0.01; a resumed collection must pass the same")

    collect.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.collect import DEMONSTRATORS, Collect, DaggerSettings
    from nauts_drake.world.terrain_types import TRAINING_SCENARIOS

    policies = list(DEMONSTRATORS) if args.policy == ["all"] else args.policy
    report = Collect(policies, args.terrain or list(TRAINING_SCENARIOS), args.samples, args.out,
                     seed=args.seed, workers=args.workers, executor=args.executor,
                     address=args.address, resume=args.resume, dt=args.dt,
                     horizon=args.horizon, progress=not args.quiet,
                     command=CommandLine(), overrides=tuple(args.overrides),
                     bearing=args.bearing,
                     dagger=DaggerSettings(args.learner, args.beta, args.label_every)
                     if args.learner else None, teacher_sight=args.teacher_sight)
    for line in report.failed:
        print(f"nauts-drake: failed episode: {line}", file=sys.stderr)
    print(json.dumps(dc.asdict(report)))
    return 0
