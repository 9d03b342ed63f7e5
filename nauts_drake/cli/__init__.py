"""The `nauts-drake` command: simulate diagram specs, export their graphs, list the blocks.

    nauts-drake simulate DIAGRAM [--set FIELD=VALUE]... [--seed N] [--controller TAG]
                         [--duration S] [--record HTML] [--logs NPZ] [--graph SVG|PNG|DOT]
    nauts-drake diagram DIAGRAM --graph SVG|PNG|DOT [--set FIELD=VALUE]... [--controller TAG]
    nauts-drake blocks [--kind controller|estimator|terrain]
    nauts-drake collect | dagger | data | campaign | compare | bench | train | train-baseline |
                train-negotiation | plot ...
                (--help each)

`simulate` prints progress on stderr and, as its last line of stdout, one JSON object (see
`nauts_drake.run.RunResult.Summary`). Exit status: 0 when the run completed (whatever its
verdict), 2 for bad input (nothing is written), 130 on Ctrl-C and 143 on SIGTERM (temporary
files removed, nothing half-written).

One small module per subcommand (`AddParser(commands, groups)` and `Run(args) -> int`), listed
in `SUBCOMMANDS` in help order; `main` parses, dispatches and turns bad input into exit 2.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys

from nauts_drake.cli import (
    bench,
    blocks,
    campaign,
    collect,
    compare,
    dagger,
    data,
    diagram,
    diagrams,
    plot,
    simulate,
    train,
    train_baseline,
    train_negotiation,
)
from nauts_drake.cli.common import MakeOptionGroups
from nauts_drake.control.contract import PortContractError
from nauts_drake.io import UserInputError
from nauts_drake.shipped import ResolveDiagram
from nauts_drake.spec.registry import KINDS, Entries, UnknownBlockError
from nauts_drake.spec.yaml_document import SpecError

SUBCOMMANDS = (simulate, diagram, diagrams, collect, dagger, data, campaign, compare, bench,
               train, train_baseline, train_negotiation, plot, blocks)
"""The subcommands' modules, in the order `nauts-drake --help` lists them."""

DESCRIPTION = """\
NAUTS (negotiation between navigation policies for unstructured terrain) as a Drake
systems-diagram controller. A Husky-like robot drives over rough terrain in Drake's contact
simulator; the controller block named in the diagram YAML steers it from an EKF estimate and a
camera observation."""

EPILOG = """\
examples:
  nauts-drake simulate rough_goto --record out/rough_goto.html \\
      --logs out/rough_goto.npz --graph out/rough_goto.dot
  nauts-drake diagrams   (the shipped diagrams, by name)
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
    parser.add_argument("--version", action=_PrintVersion, nargs=0,
                        help="the package's, Drake's and the code's version, and exit")
    commands = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")
    groups = MakeOptionGroups()
    for subcommand in SUBCOMMANDS:
        subcommand.AddParser(commands, groups)
    return parser


_KEPT = ("nothing is left half-written: a run writes no output, a job keeps the runs it "
         "finished before the signal (--resume continues it)")


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that `finally` blocks and temp-file cleanup run."""


def main(argv: list[str] | None = None) -> int:
    args = BuildParser().parse_args(argv)
    if not args.verbose:
        logging.getLogger("drake").setLevel(logging.WARNING)
    previous = signal.signal(signal.SIGTERM, _RaiseTerminated)
    try:
        _FindDiagrams(args)
        return args.run(args)
    except (SpecError, PortContractError, UserInputError, UnknownBlockError) as e:
        print(f"nauts-drake: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # stdout closed early (`nauts-drake diagrams | head`): no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print(f"\nnauts-drake: interrupted (Ctrl-C); {_KEPT}", file=sys.stderr)
        return 130
    except Terminated:
        print(f"\nnauts-drake: terminated (SIGTERM); {_KEPT}", file=sys.stderr)
        return 143
    finally:
        with contextlib.suppress(ValueError):  # not the main thread (e.g. under a test runner)
            signal.signal(signal.SIGTERM, previous)


def VersionLine() -> str:
    """nauts-drake's version, Drake's, and the code version the provenance records carry (the
    checkout's commit, or "unknown" for an installed wheel)."""
    from importlib.metadata import PackageNotFoundError, version

    from nauts_drake import __version__
    from nauts_drake.jobs.provenance import CodeVersion

    try:
        drake = version("drake")
    except PackageNotFoundError:
        drake = "not installed"
    return f"nauts-drake {__version__} (drake {drake}, code {CodeVersion()})"


class _PrintVersion(argparse.Action):
    """`--version`, computed only when asked (the code version runs git)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(VersionLine())
        parser.exit()


def _FindDiagrams(args: argparse.Namespace) -> None:
    """Every diagram argument (`simulate DIAGRAM`, `campaign --diagram D...`, `plot --diagram`)
    as a path: a file where the user stands, else a shipped diagram by name or by its path in
    the repository (nauts_drake.shipped.ResolveDiagram)."""
    diagram = getattr(args, "diagram", None)
    if isinstance(diagram, list):
        args.diagram = [str(ResolveDiagram(d)) for d in diagram]
    elif diagram:
        args.diagram = str(ResolveDiagram(diagram))


def _RaiseTerminated(signum, frame) -> None:
    raise Terminated()
