"""Paired comparison of two campaigns (nauts_drake.evaluation.paired, `nauts-drake compare`)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from nauts_drake.cli import main
from nauts_drake.evaluation.paired import (
    BootstrapMean,
    ComparePaired,
    DetectableDifference,
    ExactMcNemar,
    ReadCampaign,
    Wilson,
)

FIELDS = ("diagram", "controller", "seed", "reached_goal", "failure", "time_s", "error")


def _Campaign(folder, trials):
    folder.mkdir()
    with open(folder / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        for diagram, controller, seed, goal, time_s, *error in trials:
            writer.writerow({"diagram": diagram, "controller": controller, "seed": seed,
                             "reached_goal": goal, "failure": "" if goal else "stuck",
                             "time_s": time_s, "error": error[0] if error else ""})
    return folder


def test_wilson_and_mcnemar_give_the_textbook_values():
    assert Wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert Wilson(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert Wilson(0, 0) == (0.0, 1.0)
    assert ExactMcNemar(0, 6) == pytest.approx(2 / 64)
    assert ExactMcNemar(3, 3) == 1.0 and ExactMcNemar(0, 0) == 1.0
    assert ExactMcNemar(1, 9) == pytest.approx(2 * 11 / 1024)
    # 50 pairs at a 20 % failure rate see a difference of about a quarter, not 10 points.
    assert 0.2 < DetectableDifference(50, 0.2) < 0.3
    mean, lo, hi = BootstrapMean([1.0, 2.0, 3.0, 4.0], np.random.default_rng(0))
    assert mean == 2.5 and 1.0 <= lo < mean < hi <= 4.0


def test_campaigns_are_paired_by_diagram_controller_and_seed(tmp_path):
    a = _Campaign(tmp_path / "a", [("grass", "Nauts", s, s != 3, 50.0 + s) for s in range(6)]
                  + [("forest", "Nauts", 8, True, 20.0), ("grass", "Nauts", 99, True, 1.0)])
    b = _Campaign(tmp_path / "b", [("grass", "Nauts", s, s not in (4, 5), 48.0 + s)
                                   for s in range(6)]
                  + [("forest", "Nauts", 8, True, 21.0, "RuntimeError: x")])
    rows = ComparePaired(ReadCampaign(a), ReadCampaign(b))
    grass = next(r for r in rows if r.diagram == "grass")
    assert grass.pairs == 6  # seed 99 has no partner, forest seed 8 raised in b
    assert (grass.failures_a, grass.failures_b) == (1, 2)
    assert (grass.only_a_failed, grass.only_b_failed) == (1, 2)
    assert grass.both_succeeded == 3 and grass.tt_difference[0] == pytest.approx(-2.0)
    assert [r.diagram for r in rows] == ["grass", "all"]


def test_compare_prints_the_table_and_names_a_missing_campaign(tmp_path, capsys):
    a = _Campaign(tmp_path / "a", [("grass", "Nauts", s, True, 50.0) for s in range(4)])
    b = _Campaign(tmp_path / "b", [("grass", "Nauts", s, s > 0, 51.0) for s in range(4)])
    assert main(["compare", str(a), str(b), "--labels", "old", "new"]) == 0
    table = capsys.readouterr().out
    assert "FR old" in table and "| grass | Nauts | 4 | 0 [0%, 49%] | 1 [5%, 70%] |" in table
    assert main(["compare", str(a), str(tmp_path / "nope")]) == 2
    assert "nope/results.csv" in capsys.readouterr().err


def test_compare_reads_campaign_records_when_the_run_folder_is_gone(capsys):
    """The fastmath campaigns' committed records (docs/benchmark.md, "The same trajectory on
    any CPU"): 10 failures with fastmath, 13 without, discordant 0 / 3, from records alone."""
    from nauts_drake.evaluation.paired import ComparePaired, ReadCampaign
    from tests.conftest import REPO

    on, off = (REPO / "results" / "campaign" / "fastmath" / side for side in ("on", "off"))
    (total,) = [r for r in ComparePaired(ReadCampaign(on), ReadCampaign(off))
                if r.diagram == "all"]
    assert (total.pairs, total.failures_a, total.failures_b) == (50, 10, 13)
    assert (total.only_a_failed, total.only_b_failed) == (0, 3)
    assert main(["compare", str(on), str(off), "--labels", "on", "off"]) == 0
    assert "| all | Nauts | 50 | 10 " in capsys.readouterr().out
