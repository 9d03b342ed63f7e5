"""`nauts-drake dagger`: closed-loop imitation rounds (DAgger with the demonstrators)."""

from __future__ import annotations

import argparse
import json

from nauts_drake.cli.common import CommandLine, OptionGroups


def AddParser(commands, groups: OptionGroups) -> None:
    dagger = commands.add_parser(
        "dagger", parents=[groups.job, groups.common],
        help="DAgger rounds: the learned policies drive, their demonstrators label, retrain",
        description="Each round: the learned policies drive on the training terrains (every "
        "goal bearing), each one's demonstrator labels the visited states from forked "
        "simulations, the labels join the demonstrations, Eq. 1 retrains into "
        "models/policies/<name>_r<k>/, and the learned rows alone are judged against their "
        "demonstrators on dev (nauts_drake.jobs.dagger, docs/prediction.md). Every stage "
        "resumes; --resume is implied.")
    dagger.add_argument("--policy", nargs="+", required=True, metavar="P",
                        help="demonstrators by tag (max_speed, ...) or 'all'")
    dagger.add_argument("--data", nargs="+", required=True, metavar="DIR",
                        help="the demonstration dataset(s), split")
    dagger.add_argument("--start", required=True, metavar="DIR",
                        help="the round-0 learners: a folder of <Policy>.npz")
    dagger.add_argument("--terrain", nargs="+", metavar="T",
                        help="the training terrains the learners drive on (default all six; "
                        "e.g. large_rocks forest_train for a round on the obstacles)")
    dagger.add_argument("--teacher-sight", choices=("all", "camera"), default="all",
                        help="what the labelling demonstrators' plans know of the obstacles "
                        "(as `collect --teacher-sight`; default all)")
    dagger.add_argument("--rounds", type=int, default=3)
    dagger.add_argument("--samples", type=int, default=2000,
                        help="DAgger samples per policy and round (default 2000)")
    dagger.add_argument("--beta", type=float, default=0.5,
                        help="share of segments the demonstrator drives in round 1 (0.5)")
    dagger.add_argument("--decay", type=float, default=0.5,
                        help="beta's factor per round (default 0.5)")
    dagger.add_argument("--label-every", type=int, default=2, metavar="K",
                        help="label every K-th sample time (default 2)")
    dagger.add_argument("--seed", type=int, default=0)
    dagger.add_argument("--goal-input", choices=("hindsight", "teacher"), default="teacher")
    dagger.add_argument("--steps", type=int, default=100)
    dagger.add_argument("--inducing", type=int, default=128)
    dagger.add_argument("--name", default="dagger",
                        help="model sets are models/policies/<name>_r<k>/ (default dagger)")
    dagger.add_argument("--threads", type=int, default=None, metavar="N",
                        help="torch threads for the rounds' training (default: torch's); 1 "
                        "when other jobs share the machine (docs/performance.md)")
    dagger.add_argument("--no-competence", dest="competence", action="store_false",
                        help="do not judge the rounds on dev")
    dagger.set_defaults(run=Run)


def Run(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.collect import DEMONSTRATORS
    from nauts_drake.jobs.dagger import DaggerConfig, DaggerRounds

    policies = list(DEMONSTRATORS) if args.policy == ["all"] else args.policy
    terrains = {"terrains": args.terrain} if args.terrain else {}
    config = DaggerConfig(
        policies=policies, data=args.data, start=args.start, out=args.out, rounds=args.rounds,
        samples=args.samples, beta=args.beta, decay=args.decay, label_every=args.label_every,
        seed=args.seed, goal_input=args.goal_input, steps=args.steps, inducing=args.inducing,
        name=args.name, competence=args.competence, workers=args.workers,
        executor=args.executor, address=args.address, teacher_sight=args.teacher_sight,
        threads=args.threads, **terrains)
    cards = DaggerRounds(config, progress=not args.quiet, command=CommandLine())
    print(json.dumps(cards))
    return 0
