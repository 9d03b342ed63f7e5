"""Campaign reports: the paper's metrics per (scenario, controller) from trial results.

- FR: failures per 10 trials, split by flipped / stuck / timeout (a trial that raised counts as
  an error, not a failure; a run stopped early by a duration is neither);
- then a column per registered campaign metric (`nauts_drake.evaluation.metrics.METRICS`, in
  registration order): TT, DT (mean and std over the successful trials), AT (mean over the
  trials where it is defined; "—" for a controller registered as fixed-speed, as the paper
  reports for BADGR and LaND, or when no trial has one).

`FormatPaperTable` puts ours beside the paper's own figures (Tables I and II) in its layout.
"""

from __future__ import annotations

import dataclasses as dc
import json
from pathlib import Path

import numpy as np

from nauts_drake.evaluation.metrics import FAILURES, METRICS


@dc.dataclass
class CampaignRow:
    scenario: str
    controller: str
    trials: int
    successes: int
    failures: dict[str, int]
    """flipped / stuck / timeout -> count."""
    errors: int
    values: dict[str, list[float]]
    """Metric name -> its values over the trials it averages (`CampaignMetric.successes_only`)."""
    fixed_speed: bool
    privileged: bool = False
    """A trial of the row read privileged ground truth (a demonstrator, `!GroundTruthState`):
    a reference, never a result; the table says so."""

    @property
    def failure_rate(self) -> float:
        """Failures per 10 trials (errors excluded from both counts)."""
        judged = self.trials - self.errors
        return 10.0 * sum(self.failures.values()) / judged if judged else float("nan")


def SummarizeTrials(records: list[dict]) -> list[CampaignRow]:
    """One row per (scenario, controller), in first-seen order. A record: diagram, controller,
    and either `result` (a trial summary with adaptation_time_s, fixed_speed) or `error`."""
    rows: dict[tuple[str, str], CampaignRow] = {}
    for record in records:
        key = (record["diagram"], record["controller"])
        row = rows.setdefault(key, CampaignRow(key[0], key[1], 0, 0,
                                               {failure: 0 for failure in FAILURES}, 0,
                                               {name: [] for name in METRICS}, False))
        row.trials += 1
        if "result" not in record:
            row.errors += 1
            continue
        result = record["result"]
        row.privileged = row.privileged or bool(result.get("privileged"))
        if result["reached_goal"]:
            row.successes += 1
        elif result["failure"] in row.failures:
            row.failures[result["failure"]] += 1
        for metric in METRICS.values():
            value = result.get(metric.name)
            if value is not None and (result["reached_goal"] or not metric.successes_only):
                row.values[metric.name].append(value)
    for row in rows.values():
        row.fixed_speed = _IsFixedSpeed(row.controller)
    return list(rows.values())


def ReadTrialResult(path: Path, seed: int | None = None) -> dict | None:
    """A finished trial's result, or None when the file is empty or corrupt, or (with `seed`)
    holds another seed's trial (the trial is run again)."""
    try:
        result = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(result, dict) or "reached_goal" not in result:
        return None
    return None if seed is not None and result.get("seed") != seed else result


def _IsFixedSpeed(tag: str) -> bool:
    """Whether the controller is registered as a fixed-speed one (a tag no longer registered
    counts as not)."""
    from nauts_drake.spec.registry import EntryFromTag, UnknownBlockError

    try:
        return EntryFromTag("controller", tag).fixed_speed
    except UnknownBlockError:
        return False


def FormatCampaignTable(rows: list[CampaignRow]) -> str:
    """The markdown table (the paper's metrics)."""
    lines = ["| scenario | controller | trials | FR (/10) | flipped | stuck | timeout | errors "
             "| " + " | ".join(metric.column for metric in METRICS.values()) + " |",
             "|---|---|---:|---:|---:|---:|---:|---:|" + "---:|" * len(METRICS)]
    for row in rows:
        f = row.failures
        cells = ["—" if metric.fixed_speed_dash and row.fixed_speed
                 else metric.show(row.values[metric.name]) for metric in METRICS.values()]
        name = f"{row.controller} (privileged)" if row.privileged else row.controller
        lines.append(f"| {row.scenario} | {name} | {row.trials} | "
                     f"{row.failure_rate:.1f} | {f['flipped']} | {f['stuck']} | {f['timeout']} "
                     f"| {row.errors} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# --- The paper's tables ----------------------------------------------------------------------

PAPER_METHODS = (("Mppi", "MPPI"), ("Tral", "TRAL"), ("Badgr", "BADGR"), ("Land", "LaND"),
                 ("Nauts", "NAUTS"))
"""The paper's columns: (controller tag, the paper's name)."""
PAPER_RESULTS = {
    "tall_grass": {"Mppi": (3, 88.72, 68.58, 14.23), "Tral": (3, 72.99, 56.69, 10.92),
                   "Badgr": (1, 64.47, 50.29, None), "Land": (5, 90.18, 64.93, None),
                   "Nauts": (1, 58.79, 36.57, 6.24)},
    "forest": {"Mppi": (5, 34.28, 24.68, 10.04), "Tral": (5, 33.95, 23.77, 11.93),
               "Badgr": (4, 26.17, 20.94, None), "Land": (7, 33.98, 26.51, None),
               "Nauts": (2, 24.21, 16.45, 7.32)},
}
"""Siva et al. (IROS 2022) Table I (tall grass) and Table II (forest): FR (/10), TT (s), DT (m),
AT (s; None where the paper prints "--", the fixed-speed methods), 10 trials per method on
their robot in the field."""
PAPER_METRICS = ("time_s", "distance_m", "adaptation_time_s")
"""The campaign metrics of the paper's TT, DT and AT rows, after its FR."""


def FormatPaperTable(rows: list[CampaignRow], scenario: str) -> str:
    """The paper's layout for one scenario: a row per metric, a column per method, each cell
    "ours (paper)"; controllers the paper does not have (GoToGoal, the demonstrators) follow as
    reference columns with ours alone. Means over the successful trials, as the paper's."""
    paper = PAPER_RESULTS.get(scenario, {})
    ours = {row.controller: row for row in rows if row.scenario == scenario}
    columns = [(tag, name) for tag, name in PAPER_METHODS if tag in ours or tag in paper]
    columns += [(tag, tag) for tag in ours if tag not in paper]

    def cell(tag: str, metric: int) -> str:
        row = ours.get(tag)
        mine = "not run" if row is None else _PaperMetric(row, metric)
        if tag not in paper:
            return mine
        theirs = paper[tag][metric]
        return f"{mine} ({'—' if theirs is None else f'{theirs:g}'})"

    lines = ["| Metrics | " + " | ".join(name for _, name in columns) + " |",
             "|---|" + "---:|" * len(columns)]
    labels = ["FR (/10)", *(METRICS[name].column for name in PAPER_METRICS)]
    for metric, label in enumerate(labels):
        lines.append(f"| {label} | " + " | ".join(cell(tag, metric) for tag, _ in columns) + " |")
    return "\n".join(lines)


def _PaperMetric(row: CampaignRow, metric: int) -> str:
    if metric == 0:
        return f"{row.failure_rate:g}"
    definition = METRICS[PAPER_METRICS[metric - 1]]
    values = row.values[definition.name]
    if definition.fixed_speed_dash and row.fixed_speed:
        return "—"
    return f"{np.mean(values):.2f}" if values else "—"
