"""Campaign reports: the paper's metrics per (scenario, controller) from trial results.

- FR: failures per 10 trials, split by flipped / stuck / timeout (a trial that raised counts as
  an error, not a failure; a run stopped early by a duration is neither);
- TT, DT: mean and std of time to goal and distance travelled over the successful trials;
- AT: mean adaptation time (`nauts_drake.evaluation.metrics.AdaptationTime`) over the trials
  where it is defined; "—" for a controller registered as fixed-speed (as the paper reports
  for BADGR and LaND) or when no trial has one.

`FormatPaperTable` puts ours beside the paper's own figures (Tables I and II) in its layout.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np


@dc.dataclass
class CampaignRow:
    scenario: str
    controller: str
    trials: int
    successes: int
    failures: dict[str, int]
    """flipped / stuck / timeout -> count."""
    errors: int
    time_s: list[float]
    """TT of each successful trial."""
    distance_m: list[float]
    """DT of each successful trial."""
    adaptation_s: list[float]
    fixed_speed: bool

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
                                               {"flipped": 0, "stuck": 0, "timeout": 0}, 0,
                                               [], [], [], False))
        row.trials += 1
        if "result" not in record:
            row.errors += 1
            continue
        result = record["result"]
        if result["reached_goal"]:
            row.successes += 1
            row.time_s.append(result["time_s"])
            row.distance_m.append(result["distance_m"])
        elif result["failure"] in row.failures:
            row.failures[result["failure"]] += 1
        if result.get("adaptation_time_s") is not None:
            row.adaptation_s.append(result["adaptation_time_s"])
    for row in rows.values():
        row.fixed_speed = _IsFixedSpeed(row.controller)
    return list(rows.values())


def _IsFixedSpeed(tag: str) -> bool:
    """Whether the controller is registered as a fixed-speed one (a tag no longer registered
    counts as not)."""
    from nauts_drake.spec.registry import EntryFromTag, UnknownBlockError

    try:
        return EntryFromTag("controller", tag).fixed_speed
    except UnknownBlockError:
        return False


def _MeanStd(values: list[float]) -> str:
    if not values:
        return "—"
    return f"{np.mean(values):.2f} ± {np.std(values):.2f}"


def FormatCampaignTable(rows: list[CampaignRow]) -> str:
    """The markdown table (the paper's metrics)."""
    lines = ["| scenario | controller | trials | FR (/10) | flipped | stuck | timeout | errors "
             "| TT (s) | DT (m) | AT (s) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for row in rows:
        at = ("—" if row.fixed_speed or not row.adaptation_s
              else f"{np.mean(row.adaptation_s):.2f} (n={len(row.adaptation_s)})")
        f = row.failures
        lines.append(f"| {row.scenario} | {row.controller} | {row.trials} | "
                     f"{row.failure_rate:.1f} | {f['flipped']} | {f['stuck']} | {f['timeout']} "
                     f"| {row.errors} | {_MeanStd(row.time_s)} | {_MeanStd(row.distance_m)} "
                     f"| {at} |")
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
    for metric, label in enumerate(("FR (/10)", "TT (s)", "DT (m)", "AT (s)")):
        lines.append(f"| {label} | " + " | ".join(cell(tag, metric) for tag, _ in columns) + " |")
    return "\n".join(lines)


def _PaperMetric(row: CampaignRow, metric: int) -> str:
    if metric == 0:
        return f"{row.failure_rate:g}"
    values = (row.time_s, row.distance_m, row.adaptation_s)[metric - 1]
    if metric == 3 and row.fixed_speed:
        return "—"
    return f"{np.mean(values):.2f}" if values else "—"

