"""What several subcommands share: the option groups, spec loading and output checks."""

from __future__ import annotations

import argparse
import dataclasses as dc
import sys
from pathlib import Path

from nauts_drake.io import CheckDistinctPaths, CheckOutputPath
from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.spec.yaml_document import SpecError

GRAPH_SUFFIXES = (".svg", ".png", ".dot")


@dc.dataclass
class OptionGroups:
    """Parent parsers a subcommand's parser may take (`parents=[...]`)."""

    common: argparse.ArgumentParser
    """--verbose: every subcommand."""
    spec: argparse.ArgumentParser
    """DIAGRAM, --set, --controller: the subcommands that load one diagram spec."""
    job: argparse.ArgumentParser
    """--out, --workers, --executor, --address, --resume, --quiet: jobs of many runs."""


def MakeOptionGroups() -> OptionGroups:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--verbose", action="store_true",
                        help="show Drake's informational log lines (e.g. the Meshcat URL)")

    spec_args = argparse.ArgumentParser(add_help=False)
    spec_args.add_argument("diagram", help="diagram spec YAML, or a shipped diagram's name "
                           "(e.g. rough_goto; `nauts-drake diagrams` lists them); a file where "
                           "you stand wins over a name")
    spec_args.add_argument("--set", dest="overrides", action="append", default=[],
                           metavar="FIELD=VALUE",
                           help="override one field of the spec, dotted, with a YAML value, "
                           "checked by the same schema (repeatable), e.g. scenario.goal=[30,5] "
                           "or controller.cruise_speed=0.5 or 'controller=!ScriptedTwist {}'")
    spec_args.add_argument("--controller", metavar="TAG",
                           help="swap the controller block by its YAML tag (case-insensitive, "
                           "e.g. gotogoal) with that block's defaults; see `nauts-drake blocks`")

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

    return OptionGroups(common, spec_args, job)


def CommandLine() -> str:
    """The command as typed, for the records a job writes."""
    return " ".join(["nauts-drake", *sys.argv[1:]])


def LoadSpec(args: argparse.Namespace) -> DiagramSpec:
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


def CheckOutputs(args: argparse.Namespace) -> dict[str, Path]:
    """Every output path, checked before any work; a graph's .dot counts as an output too."""
    wanted = {"--record": (getattr(args, "record", None), (".html",)),
              "--logs": (getattr(args, "logs", None), (".npz", ".mcap")),
              "--video": (getattr(args, "video", None), (".mp4", ".gif")),
              "--graph": (args.graph, GRAPH_SUFFIXES)}
    outputs: dict[str, Path] = {}
    for argument, (path, suffixes) in wanted.items():
        if path:
            outputs[argument] = CheckOutputPath(path, suffixes, argument)
    if "--graph" in outputs and outputs["--graph"].suffix != ".dot":
        dot = Path(args.graph).with_suffix(".dot")
        outputs["--graph (its .dot)"] = CheckOutputPath(dot, (".dot",), "--graph (its .dot)")
    CheckDistinctPaths(outputs, {"the diagram spec": Path(args.diagram)})
    if getattr(args, "video", None):
        from nauts_drake.video import CheckVideoPath

        CheckVideoPath(args.video)  # an .mp4 without OpenCV: refused before any work
    if getattr(args, "logs", None) and Path(args.logs).suffix.lower() == ".mcap":
        from nauts_drake.mcap_logs import CheckMcapPath

        CheckMcapPath(args.logs)
    return outputs


def ReportGraph(files: list[Path], note: str | None) -> None:
    for path in files:
        print(f"wrote graph: {path}", file=sys.stderr)
    if note:
        print(f"nauts-drake: note: {note}", file=sys.stderr)
