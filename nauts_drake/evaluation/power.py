"""How many courses a suite needs to rank two settings: the power calculation, from paired
scores already measured.

Two methods run on the same (course, seed) pairs give score differences d_i (method minus
reference). With their standard deviation s over the n pairs, a paired two-sided test at level
alpha finds a mean difference delta with probability (power) 1 - beta once

    n >= ((z_{1 - alpha/2} + z_{1 - beta}) * s / delta)^2

(the normal approximation; the bootstrap intervals the reports print behave alike at these
sizes). The smallest difference the pairs measured so far can find is, the other way round,
(z_{1 - alpha/2} + z_{1 - beta}) * s / sqrt(n). The spread s is estimated from the close
settings a suite must rank (NAUTS's variants against its default, say), with a bootstrap
interval, and the needed size is given for the upper end as well: a plan that holds only if s
came out low is no plan.

The suites run one seed per course, so the courses are the unit: a second seed on a course
would share that course's part of the variance and is worth at most a new course, and what it
is worth cannot be measured from one seed per course. Pure Python over result dicts (no
Drake), deterministic.
"""

from __future__ import annotations

import dataclasses as dc
import math
import statistics

import numpy as np

Z_TWO_SIDED_5 = 1.959963984540054
"""z_{0.975}: a two-sided test at the 5 % level."""
Z_POWER_80 = 0.8416212335729143
"""z_{0.80}: 80 % power."""


@dc.dataclass
class PowerRow:
    method: str
    reference: str
    pairs: int
    mean_difference: float
    """Mean of score(method) - score(reference) over the pairs."""
    sd: float
    """Standard deviation of the paired differences (n - 1 in the denominator)."""
    sd_interval: tuple[float, float]
    """Bootstrap 95 % interval of `sd` (resampled pairs)."""
    detectable_now: float
    """The smallest mean difference these pairs find at the level and power asked for."""
    courses_needed: int
    """Pairs (courses) needed to find `effect` at the level and power asked for."""
    courses_needed_upper: int
    """The same at the upper end of `sd_interval`."""


def CoursesNeeded(sd: float, effect: float, z_alpha: float = Z_TWO_SIDED_5,
                  z_power: float = Z_POWER_80) -> int:
    """Pairs a paired two-sided test needs to find a mean difference `effect` (> 0)."""
    if effect <= 0:
        raise ValueError(f"the effect to detect must be positive, got {effect}")
    return max(2, math.ceil(((z_alpha + z_power) * sd / effect) ** 2))


def DetectableDifference(sd: float, pairs: int, z_alpha: float = Z_TWO_SIDED_5,
                         z_power: float = Z_POWER_80) -> float:
    """The smallest mean difference `pairs` pairs with spread `sd` find."""
    return (z_alpha + z_power) * sd / math.sqrt(pairs) if pairs > 0 else math.inf


def PairedDifferences(trials: list[dict], method: str, reference: str) -> np.ndarray:
    """score(method) - score(reference) on every (course, seed) both judged, in key order."""
    scores = {(t["method"], t["course"], t["seed"]): float(t["score"]) for t in trials
              if not t.get("error") and t.get("score") not in (None, "")}
    keys = sorted((c, s) for m, c, s in scores if m == reference and (method, c, s) in scores)
    return np.array([scores[method, c, s] - scores[reference, c, s] for c, s in keys])


def PowerRows(trials: list[dict], methods: list[str], reference: str, effect: float,
              z_alpha: float = Z_TWO_SIDED_5, z_power: float = Z_POWER_80,
              draws: int = 4000) -> list[PowerRow]:
    """One row per method in `methods` (other than `reference`) that shares >= 3 pairs with it."""
    rng = np.random.default_rng(0)
    rows = []
    for method in methods:
        if method == reference:
            continue
        d = PairedDifferences(trials, method, reference)
        if len(d) < 3:
            continue
        sd = float(np.std(d, ddof=1))
        boot = np.std(d[rng.integers(0, len(d), (draws, len(d)))], axis=1, ddof=1)
        low, high = (float(v) for v in np.quantile(boot, [0.025, 0.975]))
        rows.append(PowerRow(method, reference, len(d), float(np.mean(d)), sd, (low, high),
                             DetectableDifference(sd, len(d), z_alpha, z_power),
                             CoursesNeeded(sd, effect, z_alpha, z_power),
                             CoursesNeeded(high, effect, z_alpha, z_power)))
    return rows


def MedianTrialSeconds(trials: list[dict], methods: list[str]) -> float:
    """The median wall time of the judged trials of `methods` (their simulations, not their
    builds), seconds; NaN when none recorded it."""
    walls = [float(t["wall_s"]) for t in trials if t["method"] in methods
             and not t.get("error") and t.get("wall_s") not in (None, "")]
    return statistics.median(walls) if walls else math.nan


def FormatPower(rows: list[PowerRow], effect: float, trial_seconds: float,
                build_seconds: float = 3.0, workers: int = 2) -> str:
    """The table, and what a suite of the needed size costs per row at today's speed."""
    lines = [f"| method | against | pairs | mean difference | SD of the paired differences "
             f"[95 %] | detectable now | courses to find {effect:g} | at the SD's upper end |",
             "|---|---|---:|---:|---|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r.method} | {r.reference} | {r.pairs} | {r.mean_difference:+.3f} | "
                     f"{r.sd:.3f} [{r.sd_interval[0]:.3f}, {r.sd_interval[1]:.3f}] | "
                     f"{r.detectable_now:.3f} | {r.courses_needed} | {r.courses_needed_upper} |")
    if rows and math.isfinite(trial_seconds):
        needed = max(r.courses_needed for r in rows)
        upper = max(r.courses_needed_upper for r in rows)
        per_trial = trial_seconds + build_seconds
        hours = [n * per_trial / 3600 for n in (needed, upper)]
        lines += ["", f"A trial of these rows takes {trial_seconds:.1f} s of simulation (the "
                  f"records' median) plus about {build_seconds:g} s of build: one row on "
                  f"{needed} courses (the largest need above) is {hours[0]:.1f} trial-hours, "
                  f"{hours[0] / workers:.1f} h on {workers} workers; on {upper} (the SDs' "
                  f"upper ends) {hours[1]:.1f} trial-hours, {hours[1] / workers:.1f} h."]
    return "\n".join(lines)
