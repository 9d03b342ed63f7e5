"""The learned oracle's table written from records: per section type, the learned policy that
does best there alone on `dev` (issue 36: the ceiling of negotiation among the learned parts,
`!OracleLearned`; the file's format is nauts_drake.policies.oracle_table).

`BuildLearnedOracleTable(records, model_set)` reads the records of the five rows
`alone_<policy>` (`alone_<policy>@<set>` for a model set) on the (course, seed) pairs all five
ran, and applies the qualification's rule to them (`Qualification`: per section type the highest
crossing rate, then the lowest median pace); a type none of them entered gets `default`, the
policy with the highest mean score. The records must be of the `dev` suite: the table is frozen
before any `test` row runs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from nauts_drake.evaluation.records import ReadRecords, TrialResult
from nauts_drake.evaluation.sections import Qualification
from nauts_drake.policies.oracle_table import (
    POLICIES,
    TABLE_SUITE,
    LearnedOracleTable,
    OracleTableError,
)
from nauts_drake.spec.demonstrators import ORACLE_STYLES


def BuildLearnedOracleTable(records: str | Path, model_set: str = "",
                            rule: str = "qualification") -> LearnedOracleTable:
    """The table of the `alone_*` rows (of `model_set`, "" for the shipped models) in a
    records folder (see the module docstring), per type by `rule` (`TABLE_RULES`)."""
    folder = Path(records)
    suffix = f"@{model_set}" if model_set else ""
    rows = {f"alone_{p}{suffix}": p for p in POLICIES}
    found, version, pairs = _DevRowsOnSharedPairs(folder, rows, "a learned oracle's table")
    models: dict[str, str] = {}
    for record in found:
        policy = rows[record["method"]]
        digests = sorted(set(record.get("models", {}).values()))
        if len(digests) != 1 or models.setdefault(policy, digests[0]) != digests[0]:
            raise OracleTableError(f"{folder}: the records of {record['method']} name model "
                                   f"files {digests} and {models.get(policy)}: one model per row")
    scores, crossings = _ScoresAndCrossings(found, rows, pairs)
    cells_by_type, best = Qualification(crossings)
    if rule == "score":
        best = ScoreModelChoices(cells_by_type, _Courses(found, pairs), POLICIES)
    default = _BestMeanScore(scores, POLICIES)
    cells = {t: {p: [c.crossed, c.attempts, c.median_pace] for p, c in by_policy.items()}
             for t, by_policy in sorted(cells_by_type.items())}
    return LearnedOracleTable(TABLE_SUITE, version, str(records), model_set, models,
                              dict(sorted(best.items())), default, len(pairs), cells)


TABLE_RULES = ("qualification", "score")
"""How an oracle's table picks a style (or a learned policy) per type: `qualification` (the
highest crossing rate, then the lowest median pace) or `score` (`ScoreModelChoices`)."""


def DemonstratorOracleChoices(records: str | Path, rule: str = "qualification"
                              ) -> tuple[dict[str, str], str, int, int]:
    """The demonstrators' oracle's table (`!OracleSwitch`'s `choices` and `default`) from the
    `demo_<style>` rows of a `dev` records folder: per section type the best of the four styles
    (`ORACLE_STYLES`; NoBias, a random mix, is not one) by `rule` (`TABLE_RULES`) on the pairs
    all four ran, and as the default the style with the highest mean score there.
    Returns (choices, default, generator version, pairs)."""
    folder = Path(records)
    rows = {f"demo_{style}": style for style in ORACLE_STYLES}
    found, version, pairs = _DevRowsOnSharedPairs(folder, rows, "the demonstrators' oracle's table")
    scores, crossings = _ScoresAndCrossings(found, rows, pairs)
    cells, best = Qualification(crossings)
    if rule == "score":
        best = ScoreModelChoices(cells, _Courses(found, pairs), ORACLE_STYLES)
    return dict(sorted(best.items())), _BestMeanScore(scores, ORACLE_STYLES), version, len(pairs)


def _Courses(found: list[dict], pairs: set[tuple[int, int]]
             ) -> list[tuple[float, list[tuple[str, float]]]]:
    """Each pair's course as `ScoreModelChoices` reads it: (OT s, [(section type, length m)]),
    from any of its records (a course's sections are the same in every row)."""
    courses = {(int(r["course"]), int(r["seed"])): TrialResult(r) for r in found
               if (int(r["course"]), int(r["seed"])) in pairs}
    return [(float(result["optimal_time_s"]), [(str(c["type"]), float(c["length_m"]))
                                               for c in result.get("sections", [])])
            for _, result in sorted(courses.items())]


def ScoreModelChoices(cells: dict, courses: list[tuple[float, list[tuple[str, float]]]],
                      styles: tuple[str, ...]) -> dict[str, str]:
    """Per section type the style of the table (one style per type, every table of `styles`
    tried) with the highest modelled mean score over `courses`, each (OT s, [(section type,
    length m), ...]). A course's modelled score is the product of its sections' crossing rates
    (`cells[type][style]`, a `QualificationCell`) times OT over the sum of their lengths times
    the median paces: the score (OT / TT when the goal is reached, else 0) if each section were
    crossed independently at its rate and pace. A cell never crossed models a failure. Ties go
    to the first table in `styles`' order (the first style of the first type varying slowest)."""
    types = sorted(cells)
    n_types, n_styles = len(types), len(styles)
    rate = np.zeros((n_types, n_styles))
    pace = np.zeros((n_types, n_styles))
    for i, section_type in enumerate(types):
        for j, style in enumerate(styles):
            cell = cells[section_type].get(style)
            if cell is not None and cell.crossed:
                rate[i, j], pace[i, j] = cell.rate, cell.median_pace
    length = np.zeros((len(courses), n_types))
    for c, (_, sections) in enumerate(courses):
        for section_type, metres in sections:
            length[c, types.index(section_type)] += metres
    optimal = np.array([ot for ot, _ in courses])
    tables = np.array(np.meshgrid(*[np.arange(n_styles)] * n_types, indexing="ij")
                      ).reshape(n_types, -1).T  # every table: (n_styles^n_types, n_types)
    courses_by_type = (length > 0).T.astype(float)
    means = np.concatenate([_ModelledMeanScores(rate, pace, chunk, courses_by_type, length.T,
                                                optimal)
                            for chunk in np.array_split(tables, -(-len(tables) // 65536))])
    best = tables[int(np.argmax(means))]
    return {section_type: styles[best[i]] for i, section_type in enumerate(types)}


def _ModelledMeanScores(rate: np.ndarray, pace: np.ndarray, tables: np.ndarray,
                        courses_by_type: np.ndarray, length_by_type: np.ndarray,
                        optimal: np.ndarray) -> np.ndarray:
    """`ScoreModelChoices`' mean modelled score of each of `tables` (a block of them, so
    that the (tables, courses) arrays stay small): rate, pace (types, styles); tables
    (tables, types); courses_by_type and length_by_type (types, courses), 1 where a course has
    a type and its length there; optimal (courses,) OT."""
    n_types = rate.shape[0]
    picked_rate = rate[np.arange(n_types), tables]  # (tables, types)
    picked_pace = pace[np.arange(n_types), tables]
    # Products over each course's types as sums of logs, (tables, types) @ (types, courses):
    # a type never crossed zeroes the course.
    never = (picked_rate == 0).astype(float) @ courses_by_type > 0
    log_rate = np.log(np.where(picked_rate > 0, picked_rate, 1.0))
    crossing = np.where(never, 0.0, np.exp(log_rate @ courses_by_type))
    time = picked_pace @ length_by_type  # (tables, courses)
    with np.errstate(divide="ignore", invalid="ignore"):
        modelled = np.where(crossing > 0, crossing * optimal / time, 0.0)
    return modelled.mean(axis=1)


def _ScoresAndCrossings(found: list[dict], rows: dict[str, str], pairs: set[tuple[int, int]]
                        ) -> tuple[dict[str, list[float]], list[dict]]:
    """Per name of `rows` (method -> name) its scores on `pairs`, and all their section
    crossings, each with "method" set to the name (for `Qualification`)."""
    scores: dict[str, list[float]] = {name: [] for name in rows.values()}
    crossings: list[dict] = []
    for record in found:
        if (int(record["course"]), int(record["seed"])) in pairs:
            result = TrialResult(record)
            name = rows[record["method"]]
            scores[name].append(float(result["score"]))
            crossings += [{**crossing, "method": name} for crossing in result.get("sections", [])]
    return scores, crossings


def _BestMeanScore(scores: dict[str, list[float]], names: tuple[str, ...]) -> str:
    """The name with the highest mean score, the first of `names` on a tie."""
    return max(names, key=lambda n: (float(np.mean(scores[n])), -names.index(n)))


def _DevRowsOnSharedPairs(folder: Path, rows: dict[str, str], what: str
                          ) -> tuple[list[dict], int, set[tuple[int, int]]]:
    """The records of `rows` (method -> name) in `folder`, their one generator version and the
    (course, seed) pairs every row ran; refused unless every row is there, all of `dev`."""
    found = [r for r in ReadRecords(folder) if r["method"] in rows]
    missing = sorted(set(rows) - {r["method"] for r in found})
    if missing:
        raise OracleTableError(f"{folder}: no records of {', '.join(missing)} (run `bench run "
                               f"--suite dev --methods {' '.join(missing)}` first)")
    suites = sorted({str(r["suite"]) for r in found})
    if suites != [TABLE_SUITE]:
        raise OracleTableError(f"{folder}: the rows are of suite {', '.join(suites)}; {what} "
                               f"comes from `{TABLE_SUITE}` only (it is frozen before `test` "
                               "runs)")
    versions = sorted({int(r["generator_version"]) for r in found})
    if len(versions) != 1:
        raise OracleTableError(f"{folder}: records of generator versions {versions}")
    pairs = set.intersection(*({(int(r["course"]), int(r["seed"])) for r in found
                                if r["method"] == method} for method in rows))
    if not pairs:
        raise OracleTableError(f"{folder}: the {len(rows)} rows share no (course, seed) pair")
    return found, versions[0], pairs


def FormatLearnedOracleTable(table: LearnedOracleTable) -> str:
    """The table as markdown: per type, each policy's crossed / entered and median pace, the
    choice in bold."""
    lines = [f"Learned oracle's table from `{table.records}` ({table.suite}, generator version "
             f"{table.generator_version}, {table.pairs} pairs per policy, models "
             f"{table.model_set or 'shipped'}); default {table.default}.", "",
             "| type | " + " | ".join(POLICIES) + " | follows |", "|---|" + "---:|" *
             len(POLICIES) + "---|"]
    for section_type, by_policy in table.cells.items():
        cells = []
        for policy in POLICIES:
            crossed, entered, pace = by_policy.get(policy, [0, 0, math.nan])
            text = f"{crossed}/{entered}" + ("" if math.isnan(pace) else f" ({pace:.2f} s/m)")
            cells.append(f"**{text}**" if table.choices.get(section_type) == policy else text)
        lines.append(f"| {section_type} | " + " | ".join(cells)
                     + f" | {table.Choice(section_type)} |")
    return "\n".join(lines)
