"""Each learned policy against its own teacher, closed loop: the competence table.

A learned policy alone (`alone_<Policy>`, or `alone_<Policy>@<set>` on a model set) and its
demonstrator (`demo_<tag>`, the same policy with the privileged map) on the (course, seed)
pairs both ran, from a suite's trial records (`nauts_drake.evaluation.records`):

- success of each, with a Wilson 95 % interval, and the **competence ratio** = learned
  successes / demonstrator successes on the shared pairs (the measure issue 35's imitation
  rounds are judged by; 1 = as good as the teacher);
- the discordant pairs and the exact McNemar p; the mean score of each;
- falls off the terrain's edge (`off_terrain`) and the other failures by kind;
- the median pace (distance / time of every judged trial, m/s);
- per section type, crossings / attempts of the learned policy against its teacher's.

`CompareSets` pairs one model set's learned rows with another's (e.g. the shipped
behaviour-cloned models against retrained ones). Pure Python over result dicts (no Drake),
deterministic.
"""

from __future__ import annotations

import dataclasses as dc
import statistics
from collections import Counter

import numpy as np

from nauts_drake.evaluation.benchmark import SectionRates
from nauts_drake.evaluation.paired import BootstrapMean, ExactMcNemar, Wilson
from nauts_drake.evaluation.sections import IsTrue

TEACHERS = (("MaxSpeed", "max_speed"), ("ObstacleAvoidance", "obstacle_avoidance"),
            ("MinSteering", "min_steering"), ("AdaptiveManeuvers", "adaptive_maneuvers"),
            ("NoBias", "no_bias"))
"""(learned policy's tag, its demonstrator's tag), in the benchmark's order."""
OFF_EDGE = "off_terrain"
"""The failure of a robot that left the terrain (the course's edge rule)."""


@dc.dataclass
class CompetenceRow:
    policy: str
    learned: str
    """The learned row's method name (`alone_<Policy>[@<set>]`)."""
    teacher: str
    pairs: int
    learned_successes: int
    teacher_successes: int
    learned_interval: tuple[float, float]
    teacher_interval: tuple[float, float]
    only_teacher: int
    only_learned: int
    mcnemar_p: float
    learned_score: float
    teacher_score: float
    learned_failures: dict[str, int]
    teacher_failures: dict[str, int]
    learned_pace: float
    teacher_pace: float
    sections: dict[str, tuple[tuple[int, int], tuple[int, int]]]
    """Section type -> ((learned crossed, attempts), (teacher crossed, attempts))."""

    @property
    def ratio(self) -> float:
        """Learned successes / teacher successes (nan when the teacher never succeeded)."""
        return self.learned_successes / self.teacher_successes if self.teacher_successes \
            else float("nan")

    @property
    def off_edge(self) -> int:
        return self.learned_failures.get(OFF_EDGE, 0)


def CompetenceRows(trials: list[dict], sections: list[dict], model_set: str = "",
                   teacher_variant: str = "") -> list[CompetenceRow]:
    """One row per policy whose learned row (on `model_set`, "" for the shipped models; a
    `+<variant>` suffix, e.g. "+recovery" or "dagger_r1+recovery", names that variant's rows)
    and demonstrator row (`demo_<tag>`, or `demo_<tag>+<teacher_variant>`) both have judged
    trials on shared pairs. `trials` and `sections` are
    `nauts_drake.evaluation.benchmark.ReadTrials`' rows."""
    judged = {(t["method"], t["course"], t["seed"]): t for t in trials if not t.get("error")}
    rows = []
    for policy, tag in TEACHERS:
        learned = LearnedRow(policy, model_set)
        teacher = f"demo_{tag}" + (f"+{teacher_variant}" if teacher_variant else "")
        pairs = sorted((c, s) for m, c, s in judged if m == learned
                       and (teacher, c, s) in judged)
        if not pairs:
            continue
        mine = [judged[learned, c, s] for c, s in pairs]
        theirs = [judged[teacher, c, s] for c, s in pairs]
        wins = sum(IsTrue(t["reached_goal"]) for t in mine)
        teacher_wins = sum(IsTrue(t["reached_goal"]) for t in theirs)
        only_teacher = sum(IsTrue(b["reached_goal"]) and not IsTrue(a["reached_goal"])
                           for a, b in zip(mine, theirs, strict=True))
        only_learned = sum(IsTrue(a["reached_goal"]) and not IsTrue(b["reached_goal"])
                           for a, b in zip(mine, theirs, strict=True))
        keys = set(pairs)
        rows.append(CompetenceRow(
            policy, learned, teacher, len(pairs), wins, teacher_wins,
            Wilson(wins, len(pairs)), Wilson(teacher_wins, len(pairs)), only_teacher,
            only_learned, ExactMcNemar(only_teacher, only_learned),
            _Mean(t["score"] for t in mine), _Mean(t["score"] for t in theirs),
            _Failures(mine), _Failures(theirs), _Pace(mine), _Pace(theirs),
            _Sections(sections, learned, teacher, keys)))
    return rows


def FormatCompetence(rows: list[CompetenceRow]) -> str:
    """Markdown: the competence table, then crossings by section type (learned / teacher)."""
    lines = ["| policy | pairs | learned alone | demonstrator | competence ratio | discordant "
             "(teacher only / learned only) | McNemar p | score learned / teacher | off the "
             "edge | other failures (learned) | median pace learned / teacher (m/s) |",
             "|---|---:|---|---|---:|---:|---:|---|---:|---|---|"]
    for r in rows:
        others = ", ".join(f"{k} {v}" for k, v in sorted(r.learned_failures.items())
                           if k != OFF_EDGE) or "-"
        lines.append(
            f"| {r.learned} | {r.pairs} | {_Rate(r.learned_successes, r.pairs, r.learned_interval)}"
            f" | {_Rate(r.teacher_successes, r.pairs, r.teacher_interval)} | {r.ratio:.2f} | "
            f"{r.only_teacher} / {r.only_learned} | {r.mcnemar_p:.3g} | {r.learned_score:.3f} / "
            f"{r.teacher_score:.3f} | {r.off_edge} | {others} | {r.learned_pace:.2f} / "
            f"{r.teacher_pace:.2f} |")
    types = sorted({t for r in rows for t in r.sections})
    if types:
        lines += ["", "Section crossings / attempts, learned alone | demonstrator:", "",
                  "| policy | " + " | ".join(types) + " |", "|---|" + "---|" * len(types)]
        for r in rows:
            cells = []
            for t in types:
                (a, n), (b, m) = r.sections.get(t, ((0, 0), (0, 0)))
                cells.append(f"{a}/{n} \\| {b}/{m}")
            lines.append(f"| {r.policy} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


@dc.dataclass
class SetComparison:
    policy: str
    first: str
    second: str
    pairs: int
    first_successes: int
    second_successes: int
    only_first: int
    only_second: int
    mcnemar_p: float
    score_difference: tuple[float, float, float]
    """Mean of score(second) - score(first) over the pairs, bootstrap 95 % interval."""


def CompareSets(trials: list[dict], first: str, second: str) -> list[SetComparison]:
    """Per policy, its learned row alone on model set `second` against `first` ("" for the
    shipped models) on the pairs both ran: successes, discordant pairs, exact McNemar p, the
    paired bootstrap interval of the score difference (draws from default_rng(0))."""
    rng = np.random.default_rng(0)
    judged = {(t["method"], t["course"], t["seed"]): t for t in trials if not t.get("error")}
    rows = []
    for policy, _ in TEACHERS:
        a, b = (LearnedRow(policy, name) for name in (first, second))
        pairs = sorted((c, s) for m, c, s in judged if m == a and (b, c, s) in judged)
        if not pairs:
            continue
        wins_a = [IsTrue(judged[a, c, s]["reached_goal"]) for c, s in pairs]
        wins_b = [IsTrue(judged[b, c, s]["reached_goal"]) for c, s in pairs]
        only_a = sum(x and not y for x, y in zip(wins_a, wins_b, strict=True))
        only_b = sum(y and not x for x, y in zip(wins_a, wins_b, strict=True))
        rows.append(SetComparison(
            policy, first or "shipped", second or "shipped", len(pairs), sum(wins_a),
            sum(wins_b), only_a, only_b, ExactMcNemar(only_a, only_b),
            BootstrapMean([float(judged[b, c, s]["score"]) - float(judged[a, c, s]["score"])
                           for c, s in pairs], rng)))
    return rows


def FormatSetComparison(rows: list[SetComparison]) -> str:
    lines = ["| policy | pairs | successes first / second | discordant (first only / second "
             "only) | McNemar p | score second - first [95 % CI] |",
             "|---|---:|---|---|---:|---|"]
    for r in rows:
        mean, low, high = r.score_difference
        lines.append(f"| {r.policy} ({r.first} -> {r.second}) | {r.pairs} | "
                     f"{r.first_successes} / {r.second_successes} | {r.only_first} / "
                     f"{r.only_second} | {r.mcnemar_p:.3g} | {mean:+.3f} [{low:+.3f}, "
                     f"{high:+.3f}] |")
    return "\n".join(lines)


def _Rate(successes: int, trials: int, interval: tuple[float, float]) -> str:
    return f"{successes}/{trials} [{interval[0]:.2f}, {interval[1]:.2f}]"


def _Mean(values) -> float:
    values = [float(v) for v in values]
    return sum(values) / len(values) if values else float("nan")


def _Failures(trials: list[dict]) -> dict[str, int]:
    return dict(Counter(str(t["failure"]) for t in trials
                        if not IsTrue(t["reached_goal"]) and t["failure"]))


def _Pace(trials: list[dict]) -> float:
    paces = [float(t["distance_m"]) / float(t["time_s"]) for t in trials
             if t["time_s"] and float(t["time_s"]) > 0]
    return statistics.median(paces) if paces else float("nan")


def _Sections(sections: list[dict], learned: str, teacher: str, keys: set[tuple[int, int]]
              ) -> dict[str, tuple[tuple[int, int], tuple[int, int]]]:
    """Section type -> ((learned crossed, attempts), (teacher crossed, attempts)) on `keys`."""
    rates = SectionRates([row for row in sections if (row["course"], row["seed"]) in keys])
    mine, theirs = rates.get(learned, {}), rates.get(teacher, {})
    return {t: (mine.get(t, (0, 0)), theirs.get(t, (0, 0)))
            for t in sorted(set(mine) | set(theirs))}


def LearnedRow(policy: str, model_set: str) -> str:
    """The method name of `policy` alone on `model_set` ("" or "shipped": the shipped models;
    "SET+VARIANT" or "+VARIANT": that variant's row, e.g. `alone_MaxSpeed@bc+recovery`)."""
    name, plus, variant = model_set.partition("+")
    name = "" if name == "shipped" else name
    return f"alone_{policy}" + (f"@{name}" if name else "") + (f"+{variant}" if plus else "")
