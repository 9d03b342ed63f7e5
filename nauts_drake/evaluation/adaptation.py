"""Do the weights follow the terrain? The leading policy against the section type under the robot.

NAUTS's premise is that different ground wants different policies, so a negotiation that adapts
puts a different policy in the lead on different ground. Measured on a benchmark run
(docs/nauts.md):

- per logged sample of a NAUTS trial: the *leader* L (the policy of the largest weight in
  `policy_weights`; "tie" when the two largest are within `TIE` of each other, as with the
  uniform blend), its *margin* (the largest weight less the second) and the *section* S (the
  type of the course section at the robot's true station along the route, `Course.SectionAt`);
- `LeaderSequence` keeps both every `SEQUENCE_STRIDE`-th sample (2 Hz at the 20 Hz log) in the
  trial's result, so a report needs no logs;
- the statistic is Theil's uncertainty coefficient U(L | S) = I(L; S) / H(L), pooled over a
  method's trials: the share of the leader's entropy the section type explains (0: the ground
  says nothing about who leads, or one policy always leads; 1: the ground decides the leader);
- its interval: a bootstrap over trials; its chance level: a null that shifts each trial's
  leader sequence circularly by a random offset (it keeps each sequence's own persistence and
  the mix of sections, and breaks only their alignment), `NULL_DRAWS` times.

A method *adapts* when U exceeds the null's 95th percentile, U is at least `MIN_ADAPTATION` (a
tenth of the leader's entropy, so that a statistically visible but negligible dependence does
not count) and the median margin is at least `MIN_LEAD` (a leader by a hair does not change the
plan: the paper's own setting led by a median 0.011 on version 2's `dev`). Fixed before any run
on generator version 3.
"""

from __future__ import annotations

import dataclasses as dc
import math
from collections import Counter

import numpy as np

SEQUENCE_STRIDE = 10
"""Keep every tenth logged sample (the log runs at 20 Hz)."""
TIE = 1e-6
"""Weights closer than this have no leader."""
MIN_ADAPTATION = 0.1
"""U at or above which a dependence counts as adaptation (with the null beaten too)."""
MIN_LEAD = 0.1
"""The median margin of the leader at or above which leading changes the plan."""
NULL_DRAWS = 1000
BOOTSTRAP_DRAWS = 2000


def LeaderSequence(course, t: np.ndarray, xy: np.ndarray, weights: np.ndarray,
                   policy_names: list[str]) -> dict[str, list]:
    """{"leader": [...], "margin": [...], "section": [...]}: the leading policy's name (or
    "tie"), its margin and the section type, every SEQUENCE_STRIDE-th sample with finite
    weights (xy: (K, 2) true positions; weights: (K, N))."""
    weights = np.asarray(weights, float)
    keep = np.flatnonzero(np.all(np.isfinite(weights), axis=1))[::SEQUENCE_STRIDE]
    stations = course.Station(np.asarray(xy, float)[keep, :2])
    ordered = np.sort(weights[keep], axis=1)
    margins = (ordered[:, -1] - ordered[:, -2] if weights.shape[1] > 1
               else np.ones(len(keep)))
    leaders = np.argmax(weights[keep], axis=1)
    return {"leader": [str(policy_names[k]) if m > TIE else "tie"
                       for k, m in zip(leaders, margins, strict=True)],
            "margin": [round(float(m), 4) for m in margins],
            "section": [course.sections[course.SectionAt(float(s))].type for s in stations]}


def UncertaintyCoefficient(pairs: Counter) -> float:
    """U(L | S) = I(L; S) / H(L) of a Counter of (section, leader) pairs (0 when H(L) = 0)."""
    total = sum(pairs.values())
    if total == 0:
        return 0.0
    leaders, sections = Counter(), Counter()
    for (section, leader), count in pairs.items():
        leaders[leader] += count
        sections[section] += count
    entropy = -sum(c / total * math.log(c / total) for c in leaders.values())
    if entropy <= 1e-12:
        return 0.0
    information = sum(c / total * math.log(c * total / (sections[s] * leaders[leader]))
                      for (s, leader), c in pairs.items())
    return max(0.0, information / entropy)


@dc.dataclass
class AdaptationRow:
    method: str
    trials: int
    samples: int
    u: float
    interval: tuple[float, float]
    """Bootstrap 95 % interval over trials."""
    null_95: float
    """The 95th percentile of U under circular shifts of the leader sequences."""
    leaders: dict[str, dict[str, float]]
    """Per section type, the share of samples each policy leads."""
    median_margin: float
    """The median lead (largest weight less the second) over all samples."""

    @property
    def adapts(self) -> bool:
        return (self.u > self.null_95 and self.u >= MIN_ADAPTATION
                and self.median_margin >= MIN_LEAD)


def Adaptation(method: str, sequences: list[dict[str, list[str]]], seed: int = 0
               ) -> AdaptationRow:
    """The adaptation row of one method from its trials' `LeaderSequence`s."""
    sequences = [s for s in sequences if s and s["leader"]]
    per_trial = [Counter(zip(s["section"], s["leader"], strict=True)) for s in sequences]
    pooled = sum(per_trial, Counter())
    u = UncertaintyCoefficient(pooled)
    rng = np.random.default_rng(seed)
    if per_trial:
        picks = rng.integers(0, len(per_trial), size=(BOOTSTRAP_DRAWS, len(per_trial)))
        draws = [UncertaintyCoefficient(sum((per_trial[k] for k in row), Counter()))
                 for row in picks]
        interval = (float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5)))
    else:
        interval = (math.nan, math.nan)
    null = []
    for _ in range(NULL_DRAWS if per_trial else 0):
        shifted = Counter()
        for s in sequences:
            k = int(rng.integers(0, len(s["leader"])))
            shifted.update(zip(s["section"], s["leader"][k:] + s["leader"][:k], strict=True))
        null.append(UncertaintyCoefficient(shifted))
    by_section: dict[str, Counter] = {}
    for (section, leader), count in pooled.items():
        by_section.setdefault(section, Counter())[leader] += count
    leaders = {section: {p: c / sum(counts.values()) for p, c in sorted(counts.items())}
               for section, counts in sorted(by_section.items())}
    margins = [m for s in sequences for m in s.get("margin", [])]
    return AdaptationRow(method, len(sequences), sum(pooled.values()), u, interval,
                         float(np.percentile(null, 95)) if null else math.nan, leaders,
                         float(np.median(margins)) if margins else math.nan)


def FormatAdaptation(rows: list[AdaptationRow]) -> str:
    """The markdown table of the adaptation rows."""
    lines = ["| method | trials | U(leader given section) [95 % CI] | chance (95th pct) | adapts "
             "| median lead | leader by section (share of time) |",
             "|---|---:|---|---:|---|---:|---|"]
    for row in rows:
        lead = "; ".join(f"{section}: {max(shares, key=shares.get)} "
                         f"{max(shares.values()):.0%}" for section, shares in row.leaders.items())
        lines.append(f"| {row.method} | {row.trials} | {row.u:.3f} [{row.interval[0]:.3f}, "
                     f"{row.interval[1]:.3f}] | {row.null_95:.3f} | "
                     f"{'yes' if row.adapts else 'no'} | {row.median_margin:.3f} | {lead} |")
    return "\n".join(lines)
