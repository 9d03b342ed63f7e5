"""`nauts-drake bench generate|run|report|competence|power|oracle-table|diff|rejudge|ship`: the
benchmark of generated courses (docs/benchmark.md)."""

from __future__ import annotations

import argparse
import sys

from nauts_drake.cli.common import CommandLine, OptionGroups

RECORDS_ROOT = "results/bench"
"""The default root of the trial records, relative to where the command runs (the repository's
root in a checkout)."""


def AddParser(commands, groups: OptionGroups) -> None:
    from nauts_drake.evaluation.oracle_table import TABLE_RULES
    from nauts_drake.jobs.bench import METHODS, SUITE_NAMES, VARIANTS
    from nauts_drake.world.courses import GENERATOR_VERSION, VERSIONS

    bench = commands.add_parser(
        "bench", parents=[groups.common], help="the benchmark: generated courses, fixed dev "
        "and test suites, every method on the same pairs",
        description="Generate the benchmark's courses, run methods on a suite (resumable), and "
        "report success with Wilson intervals, scores with bootstrap intervals, paired tests "
        "against the NAUTS default and the demonstrators by section type "
        "(nauts_drake.jobs.bench, docs/benchmark.md).")
    actions = bench.add_subparsers(dest="action", required=True, metavar="ACTION")
    generate = actions.add_parser(
        "generate", parents=[groups.common], help="write a suite's course diagrams, their "
        "difficulty metrics (courses.csv) and a picture of a few")
    generate.add_argument("--suite", choices=SUITE_NAMES, required=True)
    generate.add_argument("--generator", type=int, choices=VERSIONS, default=GENERATOR_VERSION,
                          help="the course generator's version, whose suites file gives the "
                          f"courses (default {GENERATOR_VERSION})")
    generate.add_argument("--out", required=True, metavar="DIR")
    generate.add_argument("--courses", type=int, default=None, metavar="K",
                          help="only the suite's first K courses")
    generate.add_argument("--figure", default=None, metavar="PNG",
                          help="top views of six courses that show the most section types")
    generate.add_argument("--hazards", default=None, metavar="PNG",
                          help="the hazards' relief (the height minus version 4's) on the two "
                          "courses with the most hazard sections (version 5 on)")
    generate.set_defaults(run=RunGenerate)

    run = actions.add_parser(
        "run", parents=[groups.job, groups.common], help="run methods on a suite",
        epilog="methods: " + ", ".join(METHODS) + "; any of them, and competence, with a "
        "suffix: " + ", ".join(f"+{v}" for v in VARIANTS) + " (e.g. alone_MaxSpeed+recovery: "
        "with the stall recovery)")
    run.add_argument("--suite", choices=SUITE_NAMES, required=True)
    run.add_argument("--generator", type=int, choices=VERSIONS, default=GENERATOR_VERSION,
                     help="the course generator's version: its suites and courses, its records "
                     f"folder <suite>-v<version> (default {GENERATOR_VERSION})")
    run.add_argument("--methods", nargs="+", required=True, metavar="M",
                     help="rows to run (see below)")
    run.add_argument("--courses", type=int, default=None, metavar="K",
                     help="only the suite's first K courses")
    run.add_argument("--records", default=RECORDS_ROOT, metavar="DIR",
                     help="where each trial's small record goes, in <DIR>/<suite>-v<version>/ "
                     f"(default {RECORDS_ROOT}, tracked in the repository); --resume continues "
                     "from them, in a fresh clone too")
    run.add_argument("--no-records", dest="records", action="store_const", const=None,
                     help="keep no records (the trial folders under --out only)")
    run.set_defaults(run=RunRun)

    report = actions.add_parser("report", parents=[groups.common],
                                help="rebuild results.csv, sections.csv, results.md and the "
                                "figures of a run folder, or of a records folder",
                                description="DIR is a `bench run --out` folder (its report is "
                                "rebuilt there, from its records when it kept them) or a "
                                "records folder such as results/bench/test-v4 (every record in "
                                "it; the report goes to --out).")
    report.add_argument("folder", metavar="DIR")
    report.add_argument("--reference", default=None, metavar="METHOD",
                        help="the method every other is paired against (default nauts); one "
                        "of the folder's methods")
    report.add_argument("--out", default=None, metavar="DIR",
                        help="where a records folder's report goes (default "
                        "out/bench/report-<records folder's name>)")
    report.set_defaults(run=RunReport)

    competence = actions.add_parser(
        "competence", parents=[groups.common],
        help="each learned policy alone against its own demonstrator (the competence ratio)",
        description="From a records folder (e.g. results/bench/dev-v4, after `bench run "
        "--methods competence` or `competence@SET`): per policy, the learned row alone and its "
        "demonstrator on the pairs both ran -- success with Wilson intervals, the competence "
        "ratio (learned / demonstrator successes), discordant pairs and McNemar p, scores, "
        "falls off the edge, other failures, median pace, section crossings by type.")
    competence.add_argument("records", metavar="RECORDS")
    competence.add_argument("--models", nargs="+", default=[""], metavar="SET",
                            help="model sets (models/policies/<SET>/) whose alone rows to "
                            "judge; '' or 'shipped' for the shipped models (default); "
                            "SET+VARIANT for that variant's rows (shipped+recovery)")
    competence.add_argument("--teacher-variant", default="", metavar="VARIANT",
                            help="judge against the demonstrators' rows with this variant "
                            "(recovery: demo_<tag>+recovery); default the plain rows")
    competence.add_argument("--against", default=None, metavar="SET",
                            help="also pair each --models set's learned rows with this set's "
                            "('shipped' for the shipped models): discordant pairs, McNemar p, "
                            "score difference")
    competence.set_defaults(run=RunCompetence)

    diff = actions.add_parser(
        "diff", parents=[groups.common], help="do two records folders repeat each other?",
        description="Per method, the trials two records folders share (e.g. a row run again on "
        "another machine): how many repeat the same trajectory (equal digests), how many "
        "reach another verdict, and which machines made each side.")
    diff.add_argument("first", metavar="RECORDS")
    diff.add_argument("second", metavar="RECORDS")
    diff.add_argument("--labels", nargs=2, default=("first", "second"), metavar=("A", "B"))
    diff.set_defaults(run=RunDiff)

    power = actions.add_parser(
        "power", parents=[groups.common],
        help="how many courses a suite needs to rank two settings (from paired scores)",
        description="From a records folder: for each METHOD paired with --reference, the spread "
        "of their paired score differences (with a bootstrap interval), the smallest difference "
        "these pairs can find, the courses a paired two-sided test needs to find --effect at "
        "--alpha with --power (nauts_drake.evaluation.power), and what that costs in "
        "trial-hours at the records' own speed.")
    power.add_argument("records", metavar="RECORDS")
    power.add_argument("--methods", nargs="+", required=True, metavar="METHOD")
    power.add_argument("--reference", default="nauts", metavar="METHOD")
    power.add_argument("--effect", type=float, default=0.1,
                       help="the score difference to find (default 0.1)")
    power.add_argument("--alpha", type=float, default=0.05, help="two-sided level (0.05)")
    power.add_argument("--power", type=float, default=0.8, help="power (0.8)")
    power.add_argument("--workers", type=int, default=2, metavar="K",
                       help="workers the hours are divided by (default 2)")
    power.set_defaults(run=RunPower)

    oracle_table = actions.add_parser(
        "oracle-table", parents=[groups.common],
        help="write the learned oracle's table from the dev rows of the five policies alone",
        description="From a records folder of the `dev` suite (a `test` folder is refused): per "
        "section type, the learned policy alone with the highest crossing rate, then the lowest "
        "median pace, on the pairs all five ran (the qualification's rule); a type none entered "
        "gets the policy with the best mean score. `!OracleLearned` (bench method "
        "`oracle_learned`) follows it (nauts_drake.evaluation.oracle_table).")
    oracle_table.add_argument("records", metavar="RECORDS")
    oracle_table.add_argument("--models", default="", metavar="SET",
                              help="the model set whose rows alone_<policy>@SET to read ('' or "
                              "'shipped': the shipped models' rows alone_<policy>)")
    oracle_table.add_argument("--out", metavar="NPZ",
                              help="the table file (e.g. models/policies/oracle_learned.npz)")
    oracle_table.add_argument("--demonstrators", action="store_true",
                              help="print instead the demonstrators' oracle's table (the best of "
                              "the four styles per type on the rows demo_<style>, and the best "
                              "mean score as the default) as `!OracleSwitch` settings")
    oracle_table.add_argument("--rule", choices=TABLE_RULES, default=TABLE_RULES[0],
                              help="how a style (or a learned policy) is picked per type: the "
                              "qualification's rule (default), or the table with the best "
                              "modelled mean score on the suite's courses (each section crossed "
                              "at its style's rate and median pace)")
    oracle_table.set_defaults(run=RunOracleTable)

    rejudge = actions.add_parser(
        "rejudge", parents=[groups.common],
        help="judge a run of an older generator version by this version's failure rules",
        description="Replay every logged trial of a finished run through this generator "
        "version's judge, when the two versions differ only in their failure rules (every "
        "course diagram is checked): a trial the new rules end earlier is cut there and "
        "rescored, the others are copied. Writes a new run folder and its report.")
    rejudge.add_argument("source", metavar="DIR", help="the finished run")
    rejudge.add_argument("--out", required=True, metavar="DIR", help="the rejudged run")
    rejudge.add_argument("--records", default=RECORDS_ROOT, metavar="DIR",
                         help=f"where the rejudged trials' records go (default {RECORDS_ROOT})")
    rejudge.add_argument("--no-records", dest="records", action="store_const", const=None,
                         help="keep no records")
    rejudge.set_defaults(run=RunRejudge)

    ship = actions.add_parser(
        "ship", parents=[groups.common],
        help="make a model set the shipped default, and move the default rows' records with it",
        description="Copies models/policies/SET/*.npz over the shipped policy files (the "
        "replaced ones stay a set, with the V* they ran with), retires every default row's "
        "records made with the replaced files to RECORDS/retired/<previous set>/, and copies "
        "each <row>@SET's records into the default row (nauts_drake.jobs.ship). V* and the "
        "model card are left to train-negotiation and examples/policy_model_card.py.")
    ship.add_argument("set", metavar="SET", help="the model set (a folder of models/policies)")
    ship.add_argument("--records", default=RECORDS_ROOT, metavar="DIR",
                      help=f"the records root (default {RECORDS_ROOT})")
    ship.add_argument("--dry-run", action="store_true", help="print the plan, change nothing")
    ship.set_defaults(run=RunShip)


def RunGenerate(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.bench import Generate

    rows = Generate(args.suite, args.out, args.courses, args.figure, args.generator,
                    args.hazards)
    print(f"wrote {len(rows)} course diagrams under {args.out}/courses and {args.out}/courses.csv",
          file=sys.stderr)
    return 0


def RunRun(args: argparse.Namespace) -> int:
    from nauts_drake.jobs.bench import RunBench

    path = RunBench(args.suite, args.methods, args.out, workers=args.workers,
                    executor=args.executor, address=args.address, resume=args.resume,
                    courses=args.courses, progress=not args.quiet, command=CommandLine(),
                    records=args.records, version=args.generator)
    print(path.read_text())
    return 0


def RunReport(args: argparse.Namespace) -> int:
    from pathlib import Path

    from nauts_drake.evaluation.benchmark import Report, ReportRecords
    from nauts_drake.evaluation.records import HasRecords
    from nauts_drake.evaluation.report import ReadTrialResult
    from nauts_drake.jobs.bench import BenchError
    from nauts_drake.jobs.folders import CheckFolderKind, OutputFolder

    folder = Path(args.folder)
    CheckFolderKind(folder, "bench", "bench report")
    if (folder / "trials").is_dir() or (folder / "bench.json").is_file():
        if args.out is not None:
            raise BenchError(f"--out {args.out}: a run folder's report is rebuilt in the run "
                             "folder; --out is for a records folder")
        unreadable = [p for p in sorted((folder / "trials").glob("*/*/*/result.json"))
                      if ReadTrialResult(p) is None]
        if unreadable:
            raise BenchError(f"bench report {folder}: {len(unreadable)} trial results cannot be "
                             f"read ({', '.join(str(p) for p in unreadable[:3])}"
                             f"{', ...' if len(unreadable) > 3 else ''}); the report was not "
                             "rewritten (`bench run --resume` runs those trials again)")
        methods = {p.name for p in (folder / "trials").glob("*") if p.is_dir()}
        reference = _Reference(args.reference, methods, folder)
        with OutputFolder(folder, "bench", CommandLine(), "bench report"):
            print(Report(folder, reference=reference).read_text())
        return 0
    if HasRecords(folder):
        out = Path(args.out) if args.out else Path("out/bench") / f"report-{folder.name}"
        methods = {p.name for p in folder.glob("*") if p.is_dir()}
        print(ReportRecords(folder, out, reference=_Reference(args.reference, methods, folder)
                            ).read_text())
        print(f"wrote the report of {folder} under {out}", file=sys.stderr)
        return 0
    raise BenchError(f"{args.folder}: neither a `bench run --out` folder (no trials folder, "
                     "no bench.json) nor a records folder (no <method>/c<course>_s<seed>.json)")


def _Reference(reference: str | None, methods: set[str], folder) -> str:
    """The method to pair against: the one named (it must be among the folder's), else nauts."""
    from nauts_drake.jobs.bench import BenchError

    if reference is None:
        return "nauts"
    if reference not in methods:
        raise BenchError(f"--reference {reference}: {folder} has no such method (it has "
                         f"{', '.join(sorted(methods)) or 'none'})")
    return reference


def RunCompetence(args: argparse.Namespace) -> int:
    from pathlib import Path

    from nauts_drake.evaluation.benchmark import ReadTrials
    from nauts_drake.evaluation.competence import (
        CompareSets,
        CompetenceRows,
        FormatCompetence,
        FormatSetComparison,
    )
    from nauts_drake.evaluation.records import HasRecords
    from nauts_drake.jobs.bench import BenchError

    folder = Path(args.records)
    if not HasRecords(folder):
        raise BenchError(f"{folder}: not a records folder (no <method>/c<course>_s<seed>.json)")
    trials, sections = ReadTrials(None, folder)
    for model_set in args.models:
        model_set = "" if model_set == "shipped" else model_set
        rows = CompetenceRows(trials, sections, model_set, args.teacher_variant)
        if not rows:
            suffix = f"@{model_set}" if model_set else ""
            raise BenchError(f"{folder}: no learned row alone_*{suffix} shares a pair with its "
                             f"demonstrator (run `bench run --methods competence{suffix}` first)")
        print(f"## {model_set or 'shipped'} models, {folder}\n")
        print(FormatCompetence(rows) + "\n")
        if args.against is not None:
            against = "" if args.against == "shipped" else args.against
            if against != model_set:
                print(f"### {model_set or 'shipped'} against {args.against}, paired\n")
                print(FormatSetComparison(CompareSets(trials, against, model_set)) + "\n")
    return 0


def RunPower(args: argparse.Namespace) -> int:
    from pathlib import Path
    from statistics import NormalDist

    from nauts_drake.evaluation.benchmark import ReadTrials
    from nauts_drake.evaluation.power import FormatPower, MedianTrialSeconds, PowerRows
    from nauts_drake.evaluation.records import HasRecords
    from nauts_drake.jobs.bench import BenchError

    folder = Path(args.records)
    if not HasRecords(folder):
        raise BenchError(f"{folder}: not a records folder (no <method>/c<course>_s<seed>.json)")
    if not (0 < args.alpha < 1 and 0 < args.power < 1 and args.effect > 0 and args.workers > 0):
        raise BenchError(f"--alpha and --power must lie in (0, 1), --effect and --workers be "
                         f"positive, got {args.alpha}, {args.power}, {args.effect}, "
                         f"{args.workers}")
    trials, _ = ReadTrials(None, folder)
    known = {t["method"] for t in trials}
    for method in [args.reference, *args.methods]:
        if method not in known:
            raise BenchError(f"{folder}: no records of {method!r} (it has "
                             f"{', '.join(sorted(known))})")
    normal = NormalDist()
    rows = PowerRows(trials, args.methods, args.reference, args.effect,
                     normal.inv_cdf(1 - args.alpha / 2), normal.inv_cdf(args.power))
    if not rows:
        raise BenchError(f"{folder}: none of {', '.join(args.methods)} shares 3 pairs with "
                         f"{args.reference}")
    print(f"## Paired score differences against {args.reference}, {folder} (two-sided "
          f"{args.alpha:g}, power {args.power:g})\n")
    print(FormatPower(rows, args.effect,
                      MedianTrialSeconds(trials, [args.reference, *args.methods]),
                      workers=args.workers))
    return 0


def RunOracleTable(args: argparse.Namespace) -> int:
    from nauts_drake.evaluation.oracle_table import (
        BuildLearnedOracleTable,
        DemonstratorOracleChoices,
        FormatLearnedOracleTable,
    )
    from nauts_drake.io import CheckOutputPath
    from nauts_drake.jobs.bench import BenchError
    from nauts_drake.policies.oracle_table import WriteLearnedOracleTable

    if args.demonstrators:
        choices, default, version, pairs = DemonstratorOracleChoices(args.records, args.rule)
        print(f"# the demonstrators' oracle's table from {args.records} (dev, generator version "
              f"{version}, {pairs} pairs per style, rule {args.rule})")
        print("choices:")
        for section_type, style in choices.items():
            print(f"  - {{type: {section_type}, demonstrator: {style}}}")
        print(f"default: {default}")
        return 0
    if not args.out:
        raise BenchError("--out: the learned oracle's table needs a file to write")
    out = CheckOutputPath(args.out, (".npz",), "--out")
    table = BuildLearnedOracleTable(args.records, "" if args.models == "shipped" else args.models,
                                    args.rule)
    WriteLearnedOracleTable(out, table)
    print(FormatLearnedOracleTable(table))
    print(f"wrote {out}", file=sys.stderr)
    return 0


def RunRejudge(args: argparse.Namespace) -> int:
    from pathlib import Path

    from nauts_drake.jobs.bench import BenchError, Rejudge

    if not (Path(args.source) / "bench.json").is_file():
        raise BenchError(f"{args.source}: no bench.json (not a `bench run --out` folder)")
    print(Rejudge(args.source, args.out, records=args.records).read_text())
    return 0


def RunDiff(args: argparse.Namespace) -> int:
    from pathlib import Path

    from nauts_drake.evaluation.records import DiffRecords, FormatDiff, HasRecords
    from nauts_drake.jobs.bench import BenchError

    for folder in (args.first, args.second):
        if not HasRecords(folder):
            raise BenchError(f"{folder}: not a records folder (no <method>/c<course>_s<seed>.json)")
    rows = DiffRecords(Path(args.first), Path(args.second))
    if not rows:
        raise BenchError(f"{args.first} and {args.second} share no trial")
    print(FormatDiff(rows, tuple(args.labels)))
    return 0


def RunShip(args: argparse.Namespace) -> int:
    import json

    from nauts_drake.jobs.ship import ShipModelSet

    print(json.dumps(ShipModelSet(args.set, args.records, dry_run=args.dry_run), indent=1))
    return 0
