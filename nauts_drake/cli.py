"""The `nauts-drake` command: simulate diagram specs, export their graphs, list the blocks.

    nauts-drake simulate DIAGRAM [--set FIELD=VALUE]... [--seed N] [--controller TAG]
                         [--duration S] [--record HTML] [--logs NPZ] [--graph SVG|PNG|DOT]
    nauts-drake diagram DIAGRAM --graph SVG|PNG|DOT [--set FIELD=VALUE]... [--controller TAG]
    nauts-drake blocks [--kind controller|estimator|terrain]

`simulate` prints progress on stderr and, as its last line of stdout, one JSON object (see
`nauts_drake.run.RunResult.Summary`). Exit status: 0 when the run completed (whatever its
verdict), 2 for bad input (nothing is written), 130 on Ctrl-C and 143 on SIGTERM (temporary
files removed, nothing half-written).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses as dc
import json
import logging
import signal
import sys
from pathlib import Path

from nauts_drake.control.contract import PortContractError
from nauts_drake.io import CheckDistinctPaths, CheckOutputPath, UserInputError
from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.spec.registry import KIND_FIELDS, KINDS, Entries, UnknownBlockError
from nauts_drake.spec.yaml_document import SpecError

GRAPH_SUFFIXES = (".svg", ".png", ".dot")

DESCRIPTION = """\
NAUTS (negotiation between navigation policies for unstructured terrain) as a Drake
systems-diagram controller. A Husky-like robot drives over rough terrain in Drake's contact
simulator; the controller block named in the diagram YAML steers it from an EKF estimate and a
camera observation."""

EPILOG = """\
examples:
  nauts-drake simulate diagrams/rough_goto.yaml --record out/rough_goto.html \\
      --logs out/rough_goto.npz --graph out/rough_goto.dot
  nauts-drake simulate diagrams/tall_grass.yaml --seed 3 --set controller.cruise_speed=0.5
  nauts-drake blocks
  nauts-drake SUBCOMMAND --help   (the options of one subcommand)"""


def BuildParser() -> argparse.ArgumentParser:
    blocks_line = "\n".join(f"  {kind + ':':<12}{', '.join(e.tag for e in Entries(kind))}"
                            for kind in KINDS)
    parser = argparse.ArgumentParser(
        prog="nauts-drake", description=DESCRIPTION,
        epilog=f"swappable blocks by YAML tag (details: nauts-drake blocks):\n{blocks_line}\n\n"
        + EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--verbose", action="store_true",
                        help="show Drake's informational log lines (e.g. the Meshcat URL)")

    spec_args = argparse.ArgumentParser(add_help=False)
    spec_args.add_argument("diagram", help="diagram spec YAML, e.g. diagrams/rough_goto.yaml "
                           "(diagrams/ ships the scenarios)")
    spec_args.add_argument("--set", dest="overrides", action="append", default=[],
                           metavar="FIELD=VALUE",
                           help="override one field of the spec, dotted, with a YAML value, "
                           "checked by the same schema (repeatable), e.g. scenario.goal=[30,5] "
                           "or controller.cruise_speed=0.5 or 'controller=!ScriptedTwist {}'")
    spec_args.add_argument("--controller", metavar="TAG",
                           help="swap the controller block by its YAML tag (case-insensitive, "
                           "e.g. gotogoal) with that block's defaults; see `nauts-drake blocks`")

    sim = commands.add_parser(
        "simulate", parents=[spec_args, common], help="simulate a diagram spec to its verdict",
        description="Build the diagram a spec describes, simulate it until the trial is decided "
        "(goal reached, flipped, stuck, timeout) or --duration runs out, and print a JSON "
        "summary as the last line of stdout. Output files are checked before the run and "
        "written atomically after it.")
    sim.add_argument("--seed", type=int, help="override scenario.seed (it decides terrain, "
                     "obstacles, grass and sensor noise), an integer >= 0")
    sim.add_argument("--duration", type=float, metavar="S",
                     help="stop after S simulated seconds (> 0); a run stopped this way "
                     "reports \"stopped\": \"duration\", not a failure")
    sim.add_argument("--record", metavar="HTML",
                     help="write a self-contained HTML recording (Drake's Meshcat; opens from "
                     "disk with no network)")
    sim.add_argument("--logs", metavar="NPZ",
                     help="write the logged signals as a compressed .npz (see the README)")
    sim.add_argument("--graph", metavar="SVG|PNG|DOT",
                     help="write the diagram's graph: the Graphviz .dot text always (beside an "
                     ".svg/.png), rendered when Graphviz's `dot` is installed")
    sim.add_argument("--quiet", action="store_true", help="no progress lines on stderr")

    graph = commands.add_parser(
        "diagram", parents=[spec_args, common], help="build a diagram and export its graph",
        description="Build the diagram a spec describes (no simulation) and write its graph.")
    graph.add_argument("--graph", required=True, metavar="SVG|PNG|DOT",
                       help="output file: .dot text, or .svg/.png rendered by Graphviz (the "
                       ".dot is written beside it)")

    job = argparse.ArgumentParser(add_help=False)  # what every job of many runs takes
    job.add_argument("--out", required=True, metavar="DIR", help="output folder")
    job.add_argument("--workers", type=int, default=1, metavar="K",
                     help="runs in parallel (processes or Ray tasks), default 1")
    job.add_argument("--executor", choices=("local", "ray"), default="local",
                     help="local worker processes (default) or Ray tasks "
                     "(pip install -e \".[ray]\")")
    job.add_argument("--address", help="Ray cluster address (default: a local Ray)")
    job.add_argument("--resume", action="store_true",
                     help="continue the job already in --out (its finished runs are kept)")
    job.add_argument("--quiet", action="store_true", help="no progress bar")

    collect = commands.add_parser(
        "collect", parents=[job, common], help="collect demonstration shards (training data)",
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

    data = commands.add_parser(
        "data", parents=[common], help="inspect, merge and split demonstration datasets",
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

    campaign = commands.add_parser(
        "campaign", parents=[job, common], help="run trials of diagrams x controllers x seeds and "
        "tabulate the paper's metrics",
        description="Run every (diagram, controller, seed) trial in parallel, keep one result "
        "per trial (resumable), and write results.csv and results.md with FR, TT, DT and AT "
        "per (scenario, controller) (nauts_drake.jobs.campaign, docs/campaigns.md).")
    campaign.add_argument("--diagram", nargs="+", required=True, metavar="D",
                          help="diagram specs, e.g. diagrams/tall_grass.yaml diagrams/forest.yaml")
    campaign.add_argument("--controller", nargs="+", default=None, metavar="TAG",
                          help="controller blocks by tag (default: each diagram's own)")
    campaign.add_argument("--set", dest="overrides", action="append", default=[],
                          metavar="FIELD=VALUE", help="override a field of every trial's spec "
                          "(repeatable), as for simulate")
    campaign.add_argument("--trials", type=int, default=10,
                          help="trials per (diagram, controller): seeds = the diagram's seed "
                          "+ 0..trials-1 (default 10)")

    train = commands.add_parser(
        "train", parents=[common], help="train the policy prediction models (shallow GPs)",
        description="Train one ConvNet-GP shallow GP per demonstrator policy with Eq. 1 on a "
        "dataset's training episodes, evaluate it on the held-out episodes, and write the "
        "model file and its training log (nauts_drake.prediction, docs/prediction.md). The "
        "dataset needs a split: nauts-drake data split DIR.")
    train.add_argument("--data", required=True, metavar="DIR", help="dataset folder")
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
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.add_argument("--recalibrate", action="store_true",
                       help="do not train: add the per-output noise and fresh held-out metrics "
                       "to the model files already in --out")

    baseline = commands.add_parser(
        "train-baseline", parents=[common], help="train a baseline's model (TRAL, BADGR, LaND)",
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

    plot = commands.add_parser(
        "plot", parents=[common], help="figures from a run's logs (weights, path)",
        description="Figures from the logs of `nauts-drake simulate --logs LOGS.npz`: "
        "`weights`, the negotiated policy weights over time with the terrain under the robot "
        "as a band (the paper's Fig. 4c / 5c; NAUTS runs); `path`, the true and estimated "
        "path over a top-down picture of the diagram's map; `paths`, several runs' true "
        "paths over one map (e.g. one seed of each controller of a campaign).",
        epilog="examples:\n  nauts-drake plot weights out/nauts.npz --out out/weights.png\n"
        "  nauts-drake plot path out/nauts.npz --diagram diagrams/nauts_tall_grass.yaml "
        "--out out/path.png\n"
        "  nauts-drake plot paths out/campaign/trials/forest/*/seed21/logs.npz "
        "--diagram diagrams/forest.yaml --set scenario.seed=21 --out out/paths.png",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    plot.add_argument("figure", choices=("weights", "path", "paths"), help="which figure")
    plot.add_argument("logs", nargs="+",
                      help="the run's logs (.npz from simulate --logs); paths: several")
    plot.add_argument("--out", required=True, help="the PNG to write")
    plot.add_argument("--diagram", help="path: the diagram YAML the run used (draws its map)")
    plot.add_argument("--set", dest="overrides", action="append", default=[],
                      metavar="FIELD=VALUE", help="path: overrides the run used, as simulate")

    blocks = commands.add_parser(
        "blocks", parents=[common], help="list the swappable blocks by YAML tag",
        description="List the registered blocks that a diagram spec can name by tag "
        "(controller, estimator, terrain).")
    blocks.add_argument("--kind", choices=KINDS, help="list only this kind of block")
    return parser


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that `finally` blocks and temp-file cleanup run."""


def main(argv: list[str] | None = None) -> int:
    args = BuildParser().parse_args(argv)
    if not args.verbose:
        logging.getLogger("drake").setLevel(logging.WARNING)
    previous = signal.signal(signal.SIGTERM, _RaiseTerminated)
    try:
        if args.command == "blocks":
            return _ListBlocks(args)
        if args.command == "collect":
            return _Collect(args)
        if args.command == "data":
            return _Data(args)
        if args.command == "campaign":
            return _Campaign(args)
        if args.command == "train":
            return _Train(args)
        if args.command == "plot":
            return _Plot(args)
        if args.command == "train-baseline":
            return _TrainBaseline(args)
        spec = _LoadSpec(args)
        outputs = _CheckOutputs(args)
        if args.command == "simulate":
            return _Simulate(spec, args, outputs)
        return _ExportGraph(spec, args)
    except (SpecError, PortContractError, UserInputError, UnknownBlockError) as e:
        print(f"nauts-drake: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nnauts-drake: interrupted (Ctrl-C); no output was written", file=sys.stderr)
        return 130
    except Terminated:
        print("\nnauts-drake: terminated (SIGTERM); no output was written", file=sys.stderr)
        return 143
    finally:
        with contextlib.suppress(ValueError):  # not the main thread (e.g. under a test runner)
            signal.signal(signal.SIGTERM, previous)


def _RaiseTerminated(signum, frame) -> None:
    raise Terminated()


def _LoadSpec(args: argparse.Namespace) -> DiagramSpec:
    # The swapped-in block first, so that `--set controller.x=...` refines it.
    overrides: list[str | tuple[str, str]] = []
    if args.controller:
        from nauts_drake.spec.registry import EntryFromTag, UnknownBlockError

        try:
            tag = EntryFromTag("controller", args.controller).tag
        except UnknownBlockError as e:
            raise SpecError(f"--controller: {e}") from e
        overrides.append((f"--controller {args.controller}", f"controller=!{tag} {{}}"))
    overrides += list(args.overrides)
    if getattr(args, "seed", None) is not None:
        overrides.append((f"--seed {args.seed}", f"scenario.seed={args.seed}"))
    duration = getattr(args, "duration", None)
    if duration is not None and not duration > 0:  # also NaN
        raise SpecError(f"--duration {duration}: must be a positive number of seconds")
    return LoadDiagramSpec(args.diagram, overrides)


def _CheckOutputs(args: argparse.Namespace) -> dict[str, Path]:
    """Every output path, checked before any work; a graph's .dot counts as an output too."""
    wanted = {"--record": (getattr(args, "record", None), (".html",)),
              "--logs": (getattr(args, "logs", None), (".npz",)),
              "--graph": (args.graph, GRAPH_SUFFIXES)}
    outputs: dict[str, Path] = {}
    for argument, (path, suffixes) in wanted.items():
        if path:
            outputs[argument] = CheckOutputPath(path, suffixes, argument)
    if "--graph" in outputs and outputs["--graph"].suffix != ".dot":
        dot = Path(args.graph).with_suffix(".dot")
        outputs["--graph (its .dot)"] = CheckOutputPath(dot, (".dot",), "--graph (its .dot)")
    CheckDistinctPaths(outputs, {"the diagram spec": Path(args.diagram)})
    return outputs


def _Simulate(spec: DiagramSpec, args: argparse.Namespace, outputs: dict[str, Path]) -> int:
    from nauts_drake.run import Simulate

    if not args.quiet:
        print(f"simulating {args.diagram}: controller {type(spec.controller).__name__}, "
              f"estimator {type(spec.estimator).__name__}, seed {spec.scenario.seed}",
              file=sys.stderr)
    result = Simulate(spec, duration=args.duration, record=args.record, logs=args.logs,
                      graph=args.graph, progress=not args.quiet, diagram=args.diagram)
    for label, path in (("recording", args.record), ("logs", args.logs)):
        if path:
            print(f"wrote {label}: {path}", file=sys.stderr)
    _ReportGraph(result.graph_files, result.graph_note)
    print(json.dumps(result.Summary()))
    return 0


def _ExportGraph(spec: DiagramSpec, args: argparse.Namespace) -> int:
    from nauts_drake.diagram import BuildDiagram
    from nauts_drake.recording import WriteDiagramGraph

    written = WriteDiagramGraph(BuildDiagram(spec).diagram, args.graph)
    _ReportGraph(list(written.files), written.note)
    return 0


def _ReportGraph(files: list[Path], note: str | None) -> None:
    for path in files:
        print(f"wrote graph: {path}", file=sys.stderr)
    if note:
        print(f"nauts-drake: note: {note}", file=sys.stderr)


def _Collect(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.collect import DEMONSTRATORS, Collect
    from nauts_drake.world.terrain_types import TRAINING_SCENARIOS

    policies = list(DEMONSTRATORS) if args.policy == ["all"] else args.policy
    report = Collect(policies, args.terrain or list(TRAINING_SCENARIOS), args.samples, args.out,
                     seed=args.seed, workers=args.workers, executor=args.executor,
                     address=args.address, resume=args.resume, dt=args.dt,
                     horizon=args.horizon, progress=not args.quiet,
                     command=" ".join(["nauts-drake", *sys.argv[1:]]))
    for line in report.failed:
        print(f"nauts-drake: failed episode: {line}", file=sys.stderr)
    print(json.dumps(dc.asdict(report)))
    return 0


def _Campaign(args: argparse.Namespace) -> int:
    from nauts_drake.evaluation.report import FormatCampaignTable
    from nauts_drake.jobs.campaign import Campaign

    rows = Campaign(args.diagram, args.controller or [None], args.trials, args.out,
                    overrides=args.overrides, workers=args.workers, executor=args.executor,
                    address=args.address, resume=args.resume, progress=not args.quiet,
                    command=" ".join(["nauts-drake", *sys.argv[1:]]))
    print(FormatCampaignTable(rows))
    print(f"wrote {Path(args.out) / 'results.csv'} and {Path(args.out) / 'results.md'}",
          file=sys.stderr)
    return 0


def _Train(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.collect import DEMONSTRATORS
    from nauts_drake.jobs.train import TrainPolicies

    policies = list(DEMONSTRATORS) if args.policy == ["all"] else args.policy
    if args.recalibrate:
        from nauts_drake.jobs.train import RecalibratePolicies

        print(json.dumps(RecalibratePolicies(Path(args.data), policies, Path(args.out))))
        return 0
    report = TrainPolicies(Path(args.data), policies, Path(args.out), args.optimizer,
                           args.steps, args.inducing, args.seed, progress=not args.quiet,
                           command=" ".join(["nauts-drake", *sys.argv[1:]]))
    print(json.dumps(report))
    return 0


def _TrainBaseline(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.train_baseline import TrainEvents, TrainTral

    out = CheckOutputPath(args.out, (".npz",), "--out")
    command = " ".join(["nauts-drake", *sys.argv[1:]])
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


def _RunLabel(path: Path) -> str:
    """A run's label: a campaign trial (OUT/trials/<diagram>/<controller>/seed<k>/logs.npz) by
    its controller, any other logs file by its name."""
    if path.name == "logs.npz" and path.parent.name.startswith("seed"):
        return path.parent.parent.name
    return path.stem


def _Plot(args: argparse.Namespace) -> int:
    import numpy as np
    from pydrake.math import RigidTransform

    from nauts_drake.evaluation.plots import LoadLogs, PlotPath, PlotPaths, PlotWeights
    from nauts_drake.world.views import WorldViewer

    out = CheckOutputPath(args.out, (".png",), "--out")
    if args.figure != "paths" and len(args.logs) > 1:
        raise UserInputError(f"plot {args.figure}: one LOGS file (plot paths draws several)")
    if args.figure == "weights":
        PlotWeights(LoadLogs(args.logs[0], ("t", "policy_weights")), out,
                    title=f"policy weights: {Path(args.logs[0]).name}")
        print(out)
        return 0
    if not args.diagram:
        raise UserInputError(f"plot {args.figure}: --diagram YAML is needed (the map to draw on)")
    runs = {_RunLabel(Path(path)): LoadLogs(path, ("t", "true_pose", "estimated_state"))
            for path in args.logs}
    spec = LoadDiagramSpec(args.diagram, list(args.overrides))
    if not args.verbose:  # the top camera's far plane exceeds 16-bit depth: not used here
        logging.getLogger("drake").setLevel(logging.ERROR)
    viewer = WorldViewer(spec.scenario, RigidTransform(), 16, 12, top_size=(800, 500))
    start, goal = np.asarray(spec.scenario.start), np.asarray(spec.scenario.goal)
    if args.figure == "path":
        logs = next(iter(runs.values()))
        viewer.PlaceRobot(*logs["true_pose"][-1, [0, 1, 5]])
        PlotPath(logs, viewer.TopImage(), viewer.TopPixel, start, goal, out,
                 title=f"path: {Path(args.logs[0]).name}")
    else:
        viewer.PlaceRobot(*start[:2], start[2])
        PlotPaths({label: logs["true_pose"][:, :2] for label, logs in runs.items()},
                  viewer.TopImage(), viewer.TopPixel, start, goal, out,
                  title=f"paths: {Path(args.diagram).stem}, seed {spec.scenario.seed}")
    print(out)
    return 0


def _Data(args: argparse.Namespace) -> int:
    from nauts_drake.data import dataset

    if args.data_command == "summary":
        print(dataset.FormatSummary(dataset.Summarize([Path(d) for d in args.dirs])))
    elif args.data_command == "merge":
        count = dataset.Merge([Path(d) for d in args.dirs], Path(args.out))
        print(f"merged {count} shards into {args.out}", file=sys.stderr)
    else:
        path = dataset.WriteSplit(Path(args.dir), args.validation, args.seed)
        print(f"wrote split: {path}", file=sys.stderr)
    return 0


def _ListBlocks(args: argparse.Namespace) -> int:
    for kind in (args.kind,) if args.kind else KINDS:
        print(f"{kind} blocks (diagram YAML `{KIND_FIELDS[kind]}: !Tag {{...}}`):")
        for entry in Entries(kind):
            flag = "  [privileged: reads ground truth]" if entry.privileged else ""
            print(f"  {entry.tag:<20} {entry.summary}{flag}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
