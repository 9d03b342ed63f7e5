"""The room for negotiation among the learned parts, and the share of it each NAUTS row captures
(issue 36; docs/benchmark.md, "The room among the learned parts").

On the (course, seed) pairs that `oracle_learned`, the five `alone_<policy>` rows and a row all
ran:
- the *best part* is the policy alone with the highest mean score on those pairs (chosen on the
  same pairs it is compared on, which favours it: the room is, if anything, understated);
- the *room* is mean(oracle − best part), the oracle `oracle_learned_v5` where it ran, else
  `oracle_learned`, paired, with a bootstrap interval;
- a row's *share* of the room is mean(row − best part) / room, its interval from the same
  bootstrap draws of the pairs (a ratio: wide, and meaningless where the room's own interval
  reaches 0, which the table says).
Rows of another model set (`<row>@<set>`) are judged against that set's parts and oracle
(`oracle_learned@<set>`) when those ran.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

from nauts_drake.spec.controllers import POLICY_NAMES

ORACLES = ("oracle_learned_v5", "oracle_learned")
"""The learned oracle's rows, the first that ran taken: version 5's (its table from version 5's
`dev`, reading the course's sections) before the first one's (version 4's table)."""
NEGOTIATING = ("nauts", "uniform_blend")
"""Row names that negotiate among (or blend) the learned parts: these and `nauts_*`."""


@dc.dataclass
class RoomRow:
    method: str
    pairs: int
    best_part: str
    oracle: str
    room: tuple[float, float, float]
    """mean(oracle - best part) and its 95 % bootstrap interval."""
    gain: tuple[float, float, float]
    """mean(row - best part) and its interval."""
    share: tuple[float, float, float]
    """gain / room and its interval (NaN where the room is 0)."""


def RoomRows(trials: list[dict], draws: int = 10000) -> list[RoomRow]:
    """One row per negotiating method of `trials` (rows of `ReadTrials`) that shares pairs with
    its model set's oracle and five parts."""
    scores: dict[str, dict[tuple[int, int], float]] = {}
    for t in trials:
        if not t.get("error"):
            scores.setdefault(t["method"], {})[(t["course"], t["seed"])] = float(t["score"])
    rows = []
    for method in scores:
        base, _, model_set = method.partition("@")
        if not (base in NEGOTIATING or base.startswith("nauts_")):
            continue
        suffix = f"@{model_set}" if model_set else ""
        parts = [f"alone_{p}{suffix}" for p in POLICY_NAMES]
        oracle = next((o + suffix for o in ORACLES if o + suffix in scores), None)
        if oracle is None or any(p not in scores for p in parts):
            continue
        keys = sorted(set(scores[method]).intersection(scores[oracle], *(scores[p]
                                                                          for p in parts)))
        if len(keys) < 2:
            continue
        best = max(parts, key=lambda p: (np.mean([scores[p][k] for k in keys]), -parts.index(p)))
        base_scores = np.array([scores[best][k] for k in keys])
        room = np.array([scores[oracle][k] for k in keys]) - base_scores
        gain = np.array([scores[method][k] for k in keys]) - base_scores
        rows.append(RoomRow(method, len(keys), best, oracle, *_Intervals(room, gain, draws)))
    return rows


def _Intervals(room: np.ndarray, gain: np.ndarray, draws: int):
    rng = np.random.default_rng(0)
    picks = rng.integers(0, room.size, (draws, room.size))
    room_means, gain_means = room[picks].mean(axis=1), gain[picks].mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        shares = gain_means / room_means
    shares = shares[np.isfinite(shares)]

    def interval(mean: float, draws: np.ndarray) -> tuple[float, float, float]:
        if draws.size == 0:
            return mean, math.nan, math.nan
        return mean, float(np.quantile(draws, 0.025)), float(np.quantile(draws, 0.975))

    share = gain.mean() / room.mean() if room.mean() != 0 else math.nan
    return (interval(float(room.mean()), room_means), interval(float(gain.mean()), gain_means),
            interval(float(share), shares))


def FormatRoom(rows: list[RoomRow]) -> str:
    lines = ["| method | pairs | best part | room (oracle − best part) | row − best part "
             "| share of the room |", "|---|---:|---|---|---|---|"]
    for row in rows:
        # A share of a room whose interval reaches 0 (or lies below it) means nothing.
        share = _Text(row.share) if row.room[1] > 0 else "— (no room: its interval reaches 0)"
        lines.append(f"| {row.method} | {row.pairs} | {row.best_part} | {row.oracle}: "
                     f"{_Text(row.room)} | "
                     f"{_Text(row.gain)} | {share} |")
    return "\n".join(lines)


def _Text(t: tuple[float, float, float]) -> str:
    mean, low, high = t
    if math.isnan(low):
        return f"{mean:+.3f}"
    return f"{mean:+.3f} [{low:+.3f}, {high:+.3f}]"
