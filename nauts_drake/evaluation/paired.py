"""Two campaigns on the same (diagram, seed) pairs, compared as DESIGN.md's evidence rules ask.

`ComparePaired(a, b)` pairs the trials of two campaign folders (their `results.csv`, or a
records folder of `campaign --records`: `ReadCampaign`) by
(diagram, controller, seed) and, per (diagram, controller) and per controller over all its
diagrams, reports:
- FR: failures of each with a Wilson 95 % interval; the discordant pairs (a failed and b did
  not, and the reverse) and the exact McNemar p-value on them (two-sided binomial test);
- TT: the mean time of each over its successful trials with a bootstrap 95 % interval, and the
  mean paired difference b - a over the pairs where both succeeded with its bootstrap interval;
- what the pair count can see: the smallest failure-rate difference a two-sided test at 5 %
  finds with 80 % power at the pooled failure rate (normal approximation).

Errors (a trial that raised) are left out of both sides of its pair. Deterministic: the
bootstrap draws from `np.random.default_rng(seed)`.
"""

from __future__ import annotations

import csv
import dataclasses as dc
import math
from pathlib import Path

import numpy as np

from nauts_drake.io import UserInputError

Z95 = 1.959963984540054
Z80 = 0.8416212335729143


@dc.dataclass
class Trial:
    reached_goal: bool
    time_s: float


@dc.dataclass
class PairedRow:
    """One (diagram, controller) or, with diagram "all", one controller over its diagrams."""

    diagram: str
    controller: str
    pairs: int
    failures_a: int
    failures_b: int
    fr_a: tuple[float, float]
    """Wilson 95 % interval of a's failure rate."""
    fr_b: tuple[float, float]
    only_a_failed: int
    only_b_failed: int
    mcnemar_p: float
    tt_a: tuple[float, float, float]
    """Mean TT over a's successes and its bootstrap 95 % interval (NaN without successes)."""
    tt_b: tuple[float, float, float]
    tt_difference: tuple[float, float, float]
    """Mean of TT(b) - TT(a) over the pairs both completed, with its bootstrap 95 % interval."""
    both_succeeded: int
    detectable_fr_difference: float


def Wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion (0 trials: (0, 1))."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def ExactMcNemar(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value: a binomial(only_a + only_b, 1/2) test."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    k = min(only_a, only_b)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def BootstrapMean(values, rng: np.random.Generator, draws: int = 10000
                  ) -> tuple[float, float, float]:
    """(mean, 2.5 %, 97.5 %) of the bootstrap distribution of the mean; NaNs when empty."""
    values = np.asarray(values, float)
    if values.size == 0:
        return math.nan, math.nan, math.nan
    means = values[rng.integers(0, values.size, (draws, values.size))].mean(axis=1)
    return float(values.mean()), float(np.quantile(means, 0.025)), float(np.quantile(means, 0.975))


def DetectableDifference(pairs: int, failure_rate: float) -> float:
    """Smallest failure-rate difference seen by a two-sided 5 % test with 80 % power at this
    pooled rate (two proportions of `pairs` trials each, normal approximation)."""
    if pairs == 0:
        return math.nan
    p = min(max(failure_rate, 1.0 / (2 * pairs)), 1 - 1.0 / (2 * pairs))
    return (Z95 + Z80) * math.sqrt(2 * p * (1 - p) / pairs)


def ReadCampaign(folder: str | Path) -> dict[tuple[str, str, int], Trial]:
    """(diagram, controller, seed) -> trial, from a campaign folder's results.csv (trials that
    raised are left out), or from a campaign's records folder
    (`DIR/<diagram>/<controller>/seed<seed>.json`, `nauts_drake.evaluation.records`), so that
    a run whose folder is gone is still compared."""
    path = Path(folder) / "results.csv"
    records = [] if path.is_file() else sorted(Path(folder).glob("*/*/seed*.json"))
    if records:
        from nauts_drake.evaluation.records import CAMPAIGN_IDENTITY, ReadRecord

        trials = {}
        for record_path in records:
            record = ReadRecord(record_path, fields=CAMPAIGN_IDENTITY)
            result = record["result"]
            trials[record["diagram"], record["controller"], int(record["seed"])] = Trial(
                bool(result["reached_goal"]), float(result["time_s"]))
        return trials
    if not path.is_file():
        raise UserInputError(f"{path}: no results.csv (run `nauts-drake campaign --out "
                             f"{folder}` first)")
    trials = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row.get("error"):
                continue
            try:
                trials[row["diagram"], row["controller"], int(row["seed"])] = Trial(
                    row["reached_goal"] == "True", float(row["time_s"]))
            except (KeyError, ValueError) as e:
                raise UserInputError(f"{path}: unreadable row {row}: {e}") from e
    return trials


def ComparePaired(a: dict, b: dict, seed: int = 0) -> list[PairedRow]:
    """The paired comparison of two campaigns (see the module docstring); rows per (diagram,
    controller), then one per controller over all its diagrams."""
    rng = np.random.default_rng(seed)
    common = sorted(set(a) & set(b))
    groups: dict[tuple[str, str], list] = {}
    for key in common:
        groups.setdefault((key[0], key[1]), []).append(key)
        groups.setdefault(("all", key[1]), []).append(key)
    rows = []
    for (diagram, controller), keys in sorted(groups.items(), key=lambda g: (g[0][0] == "all",
                                                                             g[0])):
        pa = [a[k] for k in keys]
        pb = [b[k] for k in keys]
        fa = sum(not t.reached_goal for t in pa)
        fb = sum(not t.reached_goal for t in pb)
        only_a = sum((not x.reached_goal) and y.reached_goal for x, y in zip(pa, pb, strict=True))
        only_b = sum(x.reached_goal and not y.reached_goal for x, y in zip(pa, pb, strict=True))
        both = [(x.time_s, y.time_s) for x, y in zip(pa, pb, strict=True)
                if x.reached_goal and y.reached_goal]
        n = len(keys)
        rows.append(PairedRow(
            diagram, controller, n, fa, fb, Wilson(fa, n), Wilson(fb, n), only_a, only_b,
            ExactMcNemar(only_a, only_b),
            BootstrapMean([t.time_s for t in pa if t.reached_goal], rng),
            BootstrapMean([t.time_s for t in pb if t.reached_goal], rng),
            BootstrapMean([y - x for x, y in both], rng), len(both),
            DetectableDifference(n, (fa + fb) / (2 * n))))
    return rows


def FormatPaired(rows: list[PairedRow], label_a: str = "a", label_b: str = "b") -> str:
    """The comparison as a Markdown table."""
    def Interval(t: tuple[float, float, float]) -> str:
        return "—" if math.isnan(t[0]) else f"{t[0]:.2f} [{t[1]:.2f}, {t[2]:.2f}]"

    lines = [f"| diagram | controller | pairs | FR {label_a} | FR {label_b} | discordant "
             f"({label_a} only / {label_b} only) | McNemar p | TT {label_a} (s) | TT {label_b} "
             f"(s) | TT {label_b} − {label_a}, paired (s) | detectable ΔFR |",
             "|---|---|---:|---|---|---|---:|---|---|---|---:|"]
    for r in rows:
        lines.append(
            f"| {r.diagram} | {r.controller} | {r.pairs} | {r.failures_a} "
            f"[{r.fr_a[0]:.0%}, {r.fr_a[1]:.0%}] | {r.failures_b} [{r.fr_b[0]:.0%}, "
            f"{r.fr_b[1]:.0%}] | {r.only_a_failed} / {r.only_b_failed} | {r.mcnemar_p:.2f} | "
            f"{Interval(r.tt_a)} | {Interval(r.tt_b)} | {Interval(r.tt_difference)} "
            f"(n={r.both_succeeded}) | {r.detectable_fr_difference:.0%} |")
    return "\n".join(lines)
