"""How a trial went through each section of a benchmark course, and which demonstrator does best
on each section type (the benchmark's qualification, docs/benchmark.md).

`SectionCrossings(course, t, xy, verdict)` follows the robot's station s along the route (its
true position projected on the start-goal line, `Course.Station`):
- a section is *entered* at the first time s reaches its start (the first section at t = 0);
- it is *crossed* at the first time after that when s reaches its end (the last section: when
  the goal is reached);
- an entered section not crossed is where the trial ended: *failed* there when the verdict is a
  failure; a section never entered (the trial failed before) is not counted.
Its *pace* is its crossing time over its length (s/m): a detour is paid for in time, as the
robot pays it.

`Qualification(rows)` tabulates, per section type and demonstrator, crossings / attempts and
the median pace, and names the best by the rule written down before the run: the highest
crossing rate, then the lowest median pace.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

from nauts_drake.world.courses import Course


@dc.dataclass(frozen=True)
class SectionCrossing:
    index: int
    type: str
    length_m: float
    entered: bool
    crossed: bool
    failed: bool
    """Entered, not crossed, and the trial's verdict was a failure."""
    time_s: float | None
    """Crossing time, seconds (None unless crossed)."""

    @property
    def pace_s_per_m(self) -> float | None:
        return None if self.time_s is None else self.time_s / self.length_m


def SectionCrossings(course: Course, t: np.ndarray, xy: np.ndarray, reached_goal: bool,
                     failure: str | None) -> list[SectionCrossing]:
    """The crossings of one trial (t: (K,) s, xy: (K, 2) true planar positions, world frame)."""
    station = course.Station(np.asarray(xy, float)[:, :2])
    t = np.asarray(t, float)
    out = []
    last = len(course.sections) - 1
    for k, section in enumerate(course.sections):
        start = 0 if k == 0 else _FirstAtLeast(station, section.start_m, 0)
        if start is None:
            out.append(SectionCrossing(k, section.type, section.length_m, False, False, False,
                                       None))
            continue
        if k == last:
            end = len(t) - 1 if reached_goal else None
        else:
            end = _FirstAtLeast(station, section.end_m, start)
        crossed = end is not None
        out.append(SectionCrossing(
            k, section.type, section.length_m, True, crossed,
            failed=not crossed and failure is not None,
            time_s=float(t[end] - t[start]) if crossed else None))
    return out


@dc.dataclass
class QualificationCell:
    attempts: int
    crossed: int
    median_pace: float
    """Median pace over the crossed sections, s/m (NaN without any)."""

    @property
    def rate(self) -> float:
        return self.crossed / self.attempts if self.attempts else math.nan


def Qualification(crossings: list[dict]) -> tuple[dict[str, dict[str, QualificationCell]],
                                                  dict[str, str]]:
    """Per section type and method: the cell; and per type the best method (see the module
    docstring). `crossings`: dicts with "method", "type", "entered", "crossed", "time_s",
    "length_m" (rows of sections.csv)."""
    groups: dict[str, dict[str, list[dict]]] = {}
    for row in crossings:
        if IsTrue(row["entered"]):
            groups.setdefault(row["type"], {}).setdefault(row["method"], []).append(row)
    table: dict[str, dict[str, QualificationCell]] = {}
    best: dict[str, str] = {}
    for section_type, by_method in groups.items():
        cells = {}
        for method, rows in by_method.items():
            paces = [float(r["time_s"]) / float(r["length_m"]) for r in rows
                     if IsTrue(r["crossed"])]
            cells[method] = QualificationCell(len(rows), len(paces),
                                              float(np.median(paces)) if paces else math.nan)
        table[section_type] = cells
        best[section_type] = min(cells, key=lambda m: (-cells[m].rate, _NanLast(
            cells[m].median_pace), m))
    return table, best


QUALIFICATION_MARGIN = 1 / 3
"""Issue 36's goal beyond the rule: no demonstrator best on more than a third of the section
types (3 of 9)."""


def QualificationVerdict(best: dict[str, str]) -> tuple[str, int, bool]:
    """(the method best on the most types, on how many, whether the suite qualifies: no method
    best on more than half of the types). `best`: section type -> best method (`Qualification`);
    a tie goes to the first method by name."""
    counts = {m: sum(b == m for b in best.values()) for m in sorted(set(best.values()))}
    leader = max(counts, key=counts.get)
    return leader, counts[leader], counts[leader] <= len(best) / 2


def _FirstAtLeast(values: np.ndarray, threshold: float, begin: int) -> int | None:
    hits = np.flatnonzero(values[begin:] >= threshold)
    return int(begin + hits[0]) if len(hits) else None


def IsTrue(value) -> bool:
    """A flag read from a result (True) or from a CSV row ("True")."""
    return value is True or str(value) == "True"


def _NanLast(value: float) -> float:
    return math.inf if math.isnan(value) else value
