"""The campaign runner: every (diagram, controller, seed) trial, in parallel, resumable, with
the paper's metrics per (scenario, controller) (FR, TT, DT, AT; `nauts_drake.evaluation`).

Trial k of a diagram runs with `scenario.seed = <the diagram's seed> + k` (so trial 0 is the
shipped scenario), the controller swapped in by tag (or the diagram's own), and any `--set`
overrides. Each trial keeps its own folder, `OUT/trials/<diagram>/<controller>/seed<seed>/`:
`result.json` (the run summary of `nauts-drake simulate` plus AT and `fixed_speed`) and
`logs.npz`, or `error.txt` (the traceback) for a trial that raised. Results are written
atomically; `resume` skips trials that have a readable `result.json` (an empty or corrupt one
runs again) and refuses another campaign's settings (`campaign.json`: the diagrams by content,
the controllers, the trial count, the overrides). With `records` (`--records DIR`), each
finished trial also leaves its small record in `DIR/<diagram>/<controller>/seed<seed>.json`
(`nauts_drake.evaluation.records`: the result, the machine, the code version, the trajectory's
digest), and a resume skips the recorded trials, in a fresh clone with no `OUT` too; a record of
another trial (another diagram content, controller, overrides) is refused naming the field.
Each diagram and controller is named once,
and two diagrams may not share a file name (the trial folders are keyed by it). The same judge
as `simulate` decides every trial. At the end `OUT/results.csv` (one row per trial) and
`OUT/results.md` (the metrics table) are written, and `OUT/report.html`: the same page,
self-contained, each trial linked to its files.
"""

from __future__ import annotations

import csv
import dataclasses as dc
import io
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from nauts_drake.evaluation.html_report import WriteHtmlReport
from nauts_drake.evaluation.metrics import METRICS, TrialRun
from nauts_drake.evaluation.records import (
    CAMPAIGN_IDENTITY,
    CampaignRecordPath,
    MakeRecord,
    ModelDigests,
    ReadRecord,
    RecordError,
    TrialResult,
    WriteRecord,
)
from nauts_drake.evaluation.report import (
    PAPER_RESULTS,
    CampaignRow,
    FormatCampaignTable,
    FormatPaperTable,
    ReadTrialResult,
    SummarizeTrials,
)
from nauts_drake.io import AtomicWriteText, FileDigest, RemoveStaleTemps, UserInputError
from nauts_drake.jobs.executors import Executor
from nauts_drake.jobs.folders import OutputFolder
from nauts_drake.jobs.progress import ProgressBar

if TYPE_CHECKING:
    from nauts_drake.run import RunResult
    from nauts_drake.spec.diagram import DiagramSpec


def CsvFields() -> tuple[str, ...]:
    """The columns of results.csv, one row per trial: the verdict, every registered campaign
    metric (as registered when the file is written), the run's bookkeeping."""
    return ("diagram", "controller", "seed", "reached_goal", "failure", "stopped", *METRICS,
            "fixed_speed", "sim_time_s", "wall_s", "privileged", "error")


class CampaignError(UserInputError):
    """Campaign settings that cannot run (the message says why)."""


MAX_TRIALS = 100_000
"""The most trials per (diagram, controller) a campaign plans (planning loads one spec per
pair and keeps a small task per trial: 10,000 trials plan in a second or two)."""


@dc.dataclass(frozen=True)
class TrialPlan:
    diagram: str
    """The diagram spec's path."""
    controller: str | None
    """A controller tag to swap in, or None for the diagram's own."""
    seed: int
    overrides: tuple[str, ...]

    def Folder(self, out: Path, controller_tag: str) -> Path:
        return out / "trials" / Path(self.diagram).stem / controller_tag / f"seed{self.seed}"


def PlanTrials(diagrams: list[str], controllers: list[str | None], trials: int,
               overrides: list[str]) -> list[TrialPlan]:
    from nauts_drake.spec.diagram import LoadDiagramSpec
    from nauts_drake.spec.world import SEED_MAX

    plans = []
    for diagram in diagrams:
        for controller in controllers:
            probe = TrialPlan(diagram, controller, 0, tuple(overrides))
            base = LoadDiagramSpec(diagram, TrialOverrides(probe)[:-1]).scenario.seed
            if base + trials - 1 > SEED_MAX:
                raise CampaignError(f"--trials {trials}: {diagram}'s seed {base} + {trials - 1} "
                                    f"passes the largest seed, {SEED_MAX}")
            plans += [dc.replace(probe, seed=base + k) for k in range(trials)]
    return plans


def TrialOverrides(plan: TrialPlan) -> list[str]:
    """The swapped-in controller first (so `--set controller.x=...` refines it), then the
    campaign's overrides, then the trial's seed."""
    swap = []
    if plan.controller:
        from nauts_drake.spec.registry import EntryFromTag

        swap.append(f"controller=!{EntryFromTag('controller', plan.controller).tag} {{}}")
    return [*swap, *plan.overrides, f"scenario.seed={plan.seed}"]


def RunTrial(task: dict, measure: Callable[[RunResult, dict], dict] | None = None) -> dict:
    """Worker: one trial, its logs and result.json in task["folder"]; returns the result, with
    where it ran (`machine`, `code_version`: task["code_version"]) and its `trajectory` digest
    (`nauts_drake.evaluation.records`). `measure(run, summary)` adds a job's own fields to the
    result (the benchmark's score and section crossings) before it is written."""

    from nauts_drake.evaluation.records import MachineInfo, TrajectoryDigest
    from nauts_drake.run import Simulate
    from nauts_drake.spec.registry import EntryFor

    folder = Path(task["folder"])
    spec = TrialSpec(task)
    result = Simulate(spec, logs=folder / "logs.npz", diagram=task["diagram"])
    summary = result.Summary()
    run = TrialRun(summary, result.logs, result.world.terrain_type_at)
    for metric in METRICS.values():
        summary[metric.name] = metric.compute(run)
    summary["fixed_speed"] = EntryFor(spec.controller).fixed_speed
    summary["code_version"] = task.get("code_version", "unknown")
    summary["machine"] = MachineInfo()
    summary["trajectory"] = TrajectoryDigest(result.logs)
    if measure is not None:
        summary.update(measure(result, summary))
    AtomicWriteText(folder / "result.json", json.dumps(summary, indent=2) + "\n")
    return summary


def Campaign(diagrams: list[str], controllers: list[str | None], trials: int, out: str | Path,
             overrides: list[str] | None = None, workers: int = 1, executor: str = "local",
             address: str | None = None, resume: bool = False, progress: bool = True,
             command: str = "", records: str | Path | None = None) -> list[CampaignRow]:
    """Runs the campaign (see the module docstring); returns the metrics table's rows. With
    `records`, each finished trial leaves its record there and a resume skips the recorded
    trials (in a fresh clone with no OUT too)."""
    with OutputFolder(out, 'campaign', command):
        return _Campaign(diagrams, controllers, trials, out, overrides, workers, executor, address,
                         resume, progress, command, records)


def _Campaign(diagrams: list[str], controllers: list[str | None], trials: int, out: str | Path,
              overrides: list[str] | None = None, workers: int = 1, executor: str = "local",
              address: str | None = None, resume: bool = False, progress: bool = True,
              command: str = "", records: str | Path | None = None) -> list[CampaignRow]:
    """`Campaign` inside its folder's lock."""
    from pydrake.common.yaml import yaml_dump_typed

    from nauts_drake.spec.checks import ModelFiles
    from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
    from nauts_drake.spec.registry import EntryFor

    if not 1 <= trials <= MAX_TRIALS:
        raise CampaignError(f"--trials {trials}: must lie in [1, {MAX_TRIALS:,}] (trials per "
                            "diagram and controller)")
    out = Path(out)
    if (out / "trials").exists() and not resume and any((out / "trials").rglob("result.json")):
        raise CampaignError(f"--out {out}: already holds trial results; pass --resume to "
                            "continue that campaign, or another folder")
    _CheckNames(diagrams, controllers or [None])
    plans = PlanTrials(diagrams, controllers or [None], trials, list(overrides or []))
    settings = {"diagrams": {Path(d).stem: FileDigest(d) for d in diagrams},
                "controllers": [c or "" for c in controllers or [None]], "trials": trials,
                "overrides": list(overrides or [])}
    executor_ = Executor(executor, workers, address)
    _CheckResumedSettings(out, settings, resume)
    records_folder = Path(records) if records is not None else None
    if resume:
        RemoveStaleTemps(out)
    from nauts_drake.jobs.provenance import CodeVersion

    code_version = CodeVersion()
    tasks, records, recorded = [], [], []
    bases: dict[tuple, tuple[DiagramSpec, str, dict]] = {}  # one load, dump and model hash
    for plan in plans:  # per spec, not per trial
        group = (plan.diagram, plan.controller, plan.overrides)
        if group not in bases:
            base = LoadDiagramSpec(plan.diagram, TrialOverrides(plan)[:-1])
            bases[group] = (base, yaml_dump_typed(base, schema=DiagramSpec),
                            ModelDigests(ModelFiles(base)))
        spec, spec_yaml, models = bases[group]
        tag = EntryFor(spec.controller).tag
        folder = plan.Folder(out, tag)
        record = {"diagram": Path(plan.diagram).stem, "controller": tag, "seed": plan.seed,
                  "folder": folder, "identity": _Identity(plan, tag, settings, models)}
        records.append(record)
        if records_folder is not None:
            kept = _ReadKeptRecord(records_folder, record["identity"])
            if kept is not None:
                recorded.append(kept)
                record["result"] = TrialResult(kept)
                continue
        if resume and (folder / "result.json").exists():
            finished = ReadTrialResult(folder / "result.json", plan.seed)
            if finished is not None:
                record["result"] = finished
                continue
        (folder / "error.txt").unlink(missing_ok=True)
        tasks.append({"diagram": plan.diagram, "folder": str(folder), "record": len(records) - 1,
                      "code_version": code_version,
                      "spec_yaml": spec_yaml, "seed": plan.seed})
    if recorded and not resume:
        raise CampaignError(f"--records {records_folder}: holds the records of "
                            f"{len(recorded)} of this campaign's trials; pass --resume to "
                            "continue from them, or another --records folder")
    _ProbeBuilds(executor_, tasks, records)
    out.mkdir(parents=True, exist_ok=True)
    AtomicWriteText(out / "campaign.json", json.dumps({**settings, "command": command},
                                                      indent=2) + "\n")
    bar = ProgressBar(len(records), "trial", progress, initial=len(records) - len(tasks))
    started = time.perf_counter()
    try:
        for k, result in executor_.Map(RunTrial, tasks):
            record = records[tasks[k]["record"]]
            if "error" in result:
                folder = record["folder"]
                folder.mkdir(parents=True, exist_ok=True)
                AtomicWriteText(folder / "error.txt", result["traceback"])
                record["error"] = result["error"]
            else:
                record["result"] = result
                if records_folder is not None:
                    identity = record["identity"]
                    WriteRecord(CampaignRecordPath(records_folder, identity["diagram"],
                                                   identity["controller"], identity["seed"]),
                                MakeRecord(identity, result, command, CAMPAIGN_IDENTITY))
            bar.Advance(f"{record['diagram']} {record['controller']} seed {record['seed']}: "
                     + ("error" if "error" in result else
                        "goal" if result["reached_goal"] else
                        str(result["failure"] or result["stopped"])))
    finally:
        bar.Close()
    rows = SummarizeTrials(records)
    _WriteResults(out, records, rows, command, time.perf_counter() - started)
    return rows


def TrialSpec(task: dict) -> DiagramSpec:
    """A task's `DiagramSpec`: its spec YAML, with the trial's seed when the task carries one
    (a campaign dumps one spec per (diagram, controller) and puts each trial's seed beside it)."""
    from pydrake.common.yaml import yaml_load_typed

    from nauts_drake.spec.diagram import DiagramSpec

    spec = yaml_load_typed(schema=DiagramSpec, data=task["spec_yaml"])
    if "seed" in task:
        spec = dc.replace(spec, scenario=dc.replace(spec.scenario, seed=task["seed"]))
    return spec


def BuildProbe(task: dict) -> dict:
    """Worker: builds one trial's diagram and runs nothing."""
    from nauts_drake.diagram import BuildDiagram

    BuildDiagram(TrialSpec(task))
    return {}


def _ProbeBuilds(executor: Executor, tasks: list[dict], records: list[dict]) -> None:
    """Builds the first pending trial of each (diagram, controller) before the queue: a diagram
    that cannot build is refused, naming it, instead of becoming one error per trial."""
    first: dict[tuple[str, str], dict] = {}
    for task in tasks:
        record = records[task["record"]]
        first.setdefault((record["diagram"], record["controller"]), task)
    probes = list(first.items())
    for k, result in executor.Map(BuildProbe, [task for _, task in probes]):
        if "error" in result:
            (_, controller), task = probes[k]
            raise CampaignError(f"{task['diagram']} with {controller} (seed {task['seed']}): "
                                f"the diagram cannot be built: {result['error']}")


def _Identity(plan: TrialPlan, controller_tag: str, settings: dict, models: dict) -> dict:
    """A campaign trial's record identity (`CAMPAIGN_IDENTITY`); `models` the digests of the
    model files its blocks read (`ModelDigests`)."""
    stem = Path(plan.diagram).stem
    return {"diagram": stem, "diagram_sha256": settings["diagrams"][stem],
            "controller": controller_tag, "overrides": list(plan.overrides), "models": models,
            "seed": plan.seed}


def _ReadKeptRecord(folder: Path, identity: dict) -> dict | None:
    """The trial's record in `folder`, or None; another trial's or a corrupt record raises."""
    path = CampaignRecordPath(folder, identity["diagram"], identity["controller"],
                              identity["seed"])
    if not path.exists():
        return None
    try:
        return ReadRecord(path, identity, CAMPAIGN_IDENTITY)
    except RecordError as e:
        raise CampaignError(str(e)) from e


def _CheckNames(diagrams: list[str], controllers: list[str | None]) -> None:
    """Each diagram and controller named once; two diagrams never share a file stem (the trial
    folders and the table's rows are keyed by it: the second would overwrite the first)."""
    from nauts_drake.spec.registry import EntryFromTag

    seen: dict[str, str] = {}
    for diagram in diagrams:
        stem = Path(diagram).stem
        if stem in seen:
            same = Path(seen[stem]).resolve() == Path(diagram).resolve()
            raise CampaignError(f"--diagram {diagram}: " + (
                "named twice" if same else f"has the same name {stem!r} as {seen[stem]} (trial "
                "folders and table rows are keyed by the file name: rename one)"))
        seen[stem] = diagram
    tags: dict[str, str] = {}
    for controller in controllers:
        if controller is None:
            continue
        tag = EntryFromTag("controller", controller).tag
        if tag in tags:
            raise CampaignError(f"--controller {controller}: names the block {tag} already "
                                f"named by {tags[tag]}")
        tags[tag] = controller


def _CheckResumedSettings(out: Path, settings: dict, resume: bool) -> None:
    """A resumed campaign must be the same campaign: its diagrams (by content), controllers,
    trial count and overrides, as recorded in campaign.json."""
    record = out / "campaign.json"
    if not resume or not record.exists():
        return
    try:
        recorded = json.loads(record.read_text())
    except (OSError, ValueError) as e:
        raise CampaignError(f"--resume {out}: campaign.json unreadable ({e})") from e
    differences = []
    for key, value in settings.items():
        if key in recorded and recorded[key] != value:
            differences.append(f"{key}: {recorded[key]!r} there, {value!r} here")
    if differences:
        raise CampaignError(f"--resume {out}: that campaign ran other settings ("
                            + "; ".join(differences) + "); use another --out")


def _WriteResults(out: Path, records: list[dict], rows: list[CampaignRow], command: str,
                  wall: float) -> None:
    text = io.StringIO()
    fields = CsvFields()
    writer = csv.DictWriter(text, fieldnames=fields)
    writer.writeheader()
    for record in records:
        result = record.get("result", {})
        writer.writerow({"diagram": record["diagram"], "controller": record["controller"],
                         "seed": record["seed"], "error": record.get("error", ""),
                         **{k: result.get(k) for k in fields
                            if k not in ("diagram", "controller", "seed", "error")}})
    AtomicWriteText(out / "results.csv", text.getvalue())
    header = [f"Campaign: `{command}`" if command else "Campaign",
              f"({len(records)} trials; this run's wall time {wall:.0f} s)", ""]
    paper = [f"\n\n{scenario}: the paper's layout, ours (the paper's Table "
             f"{'I' if scenario == 'tall_grass' else 'II'})\n\n" + FormatPaperTable(rows, scenario)
             for scenario in PAPER_RESULTS if any(row.scenario == scenario for row in rows)]
    markdown = "\n".join(header) + FormatCampaignTable(rows) + "".join(paper) + "\n"
    AtomicWriteText(out / "results.md", markdown)
    WriteHtmlReport(markdown, out / "report.html", trials=[_TrialLink(r) for r in records],
                    title="nauts-drake campaign")


def _TrialLink(record: dict) -> dict:
    folder = f"trials/{record['diagram']}/{record['controller']}/seed{record['seed']}"
    result = record.get("result", {})
    verdict = ("error" if "error" in record else "goal" if result.get("reached_goal")
               else result.get("failure") or result.get("stopped"))
    files = ({"error": f"{folder}/error.txt"} if "error" in record else
             {"result": f"{folder}/result.json", "logs": f"{folder}/logs.npz"})
    return {"label": {"diagram": record["diagram"], "controller": record["controller"],
                      "seed": record["seed"], "verdict": verdict,
                      "time (s)": f"{result['time_s']:.1f}" if "time_s" in result else ""},
            "files": files}
