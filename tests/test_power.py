"""The power calculation that sizes the suites (nauts_drake.evaluation.power, `bench power`)."""

from __future__ import annotations

import numpy as np
import pytest

from nauts_drake.cli import main
from nauts_drake.evaluation.power import (
    CoursesNeeded,
    DetectableDifference,
    FormatPower,
    PowerRows,
)


def _Trials(method: str, scores) -> list[dict]:
    return [{"method": method, "course": 1000 + k, "seed": 1000 + k, "score": s,
             "error": "", "wall_s": 10.0} for k, s in enumerate(scores)]


def test_the_courses_needed_find_the_effect_four_times_in_five():
    """A paired two-sided 5 % test on the needed number of pairs, drawn with the measured spread
    and the effect as their mean, rejects about 80 % of the time; on a quarter of them, far
    less; and with no effect, about 5 %."""
    sd, effect = 0.33, 0.1
    n = CoursesNeeded(sd, effect)
    assert n == 86  # ((1.960 + 0.842) * 0.33 / 0.1)^2 = 85.5
    assert DetectableDifference(sd, n) == pytest.approx(effect, rel=0.01)
    rng = np.random.default_rng(0)

    def Rejects(mean: float, pairs: int) -> float:
        d = rng.normal(mean, sd, (4000, pairs))
        z = d.mean(axis=1) / (d.std(axis=1, ddof=1) / np.sqrt(pairs))
        return float(np.mean(np.abs(z) > 1.96))

    assert Rejects(effect, n) == pytest.approx(0.80, abs=0.03)
    assert Rejects(effect, n // 4) < 0.35
    assert Rejects(0.0, n) == pytest.approx(0.05, abs=0.015)
    with pytest.raises(ValueError, match="positive"):
        CoursesNeeded(sd, 0.0)


def test_power_rows_pair_by_course_and_size_the_suite_from_the_spread():
    rng = np.random.default_rng(1)
    base = rng.uniform(0.2, 0.9, 40)
    close = base + rng.normal(0.02, 0.1, 40)    # a close setting: small spread
    far = base + rng.normal(-0.1, 0.4, 40)      # a noisy one: large spread
    trials = _Trials("nauts", base) + _Trials("close", close) + _Trials("far", far)
    trials.append({"method": "close", "course": 9, "seed": 9, "score": 1.0, "error": "",
                   "wall_s": 10.0})  # no reference trial on course 9: not a pair
    rows = {r.method: r for r in PowerRows(trials, ["close", "far"], "nauts", effect=0.1)}
    assert rows["close"].pairs == 40  # the unpaired trial is left out
    assert rows["close"].sd == pytest.approx(np.std(close - base, ddof=1))
    assert rows["close"].sd_interval[0] < rows["close"].sd < rows["close"].sd_interval[1]
    assert rows["close"].courses_needed < rows["far"].courses_needed
    assert rows["far"].courses_needed <= rows["far"].courses_needed_upper
    table = FormatPower(list(rows.values()), 0.1, trial_seconds=10.0)
    assert "| close | nauts | 40 |" in table and "trial-hours" in table


def test_bench_power_reads_a_records_folder_and_names_a_missing_method(capsys):
    assert main(["bench", "power", "results/bench/dev-v4", "--methods", "uniform_blend"]) == 0
    out = capsys.readouterr().out
    assert "| uniform_blend | nauts | 30 |" in out and "courses to find 0.1" in out
    assert main(["bench", "power", "results/bench/dev-v4", "--methods", "nope"]) != 0
    assert "no records of 'nope'" in capsys.readouterr().err
