"""The additions docs/architecture.md promises in one place each, made here for real.

A new campaign metric is one function and one registration (the CSV, the table and the paper's
layout follow); a new negotiation objective is one function and one registration (the `!Nauts`
check accepts it, the negotiator runs it); a new sensor needs no wiring line (every
`SensorsConfig` field is mounted through its registered builder).
"""

from __future__ import annotations

import csv
import dataclasses as dc

import numpy as np
import pytest

from nauts_drake.evaluation import metrics
from nauts_drake.evaluation.report import FormatCampaignTable, SummarizeTrials
from nauts_drake.jobs.campaign import _WriteResults
from nauts_drake.negotiation import objectives
from nauts_drake.negotiation.objectives import NegotiationStep, ObjectiveConfig, RegisterObjective
from nauts_drake.spec.controllers import Nauts
from nauts_drake.spec.registry import SensorBuilder, UnknownBlockError
from nauts_drake.spec.sensors import SensorsConfig


@pytest.fixture
def peak_speed_metric():
    @metrics.RegisterMetric("peak_speed_mps", "peak v (m/s)", successes_only=False)
    def PeakSpeed(run: metrics.TrialRun) -> float:
        return float(np.max(run.logs["twist_command"][:, 0]))

    yield PeakSpeed
    del metrics.METRICS["peak_speed_mps"]


def _Record(controller: str, seed: int, reached: bool, peak: float) -> dict:
    result = {"reached_goal": reached, "failure": None if reached else "stuck", "stopped": None,
              "time_s": 20.0 + seed, "distance_m": 14.0, "adaptation_time_s": None,
              "peak_speed_mps": peak, "fixed_speed": False, "sim_time_s": 20.0,
              "wall_s": 5.0, "privileged": False}
    return {"diagram": "rough_goto", "controller": controller, "seed": seed, "result": result}


def test_a_new_metric_is_one_function_and_one_registration(peak_speed_metric, tmp_path):
    logs = {"twist_command": np.array([[0.2, 0.0], [0.9, 0.1], [0.5, 0.0]])}
    run = metrics.TrialRun({"time_s": 1.0, "distance_m": 1.0}, logs, lambda x, y: x)
    assert metrics.METRICS["peak_speed_mps"].compute(run) == pytest.approx(0.9)

    records = [_Record("GoToGoal", 0, True, 0.8), _Record("GoToGoal", 1, False, 0.6)]
    rows = SummarizeTrials(records)
    assert rows[0].values["peak_speed_mps"] == [0.8, 0.6]  # every trial, not only successes
    assert rows[0].values["time_s"] == [20.0]               # TT: the successful one only
    table = FormatCampaignTable(rows)
    header = table.splitlines()[0]
    assert "peak v (m/s)" in header and header.index("AT (s)") < header.index("peak v")
    assert "0.70 ± 0.10" in table.splitlines()[2]

    _WriteResults(tmp_path, records, rows, "test", 1.0)
    with (tmp_path / "results.csv").open() as f:
        written = list(csv.DictReader(f))
    assert [float(r["peak_speed_mps"]) for r in written] == [0.8, 0.6]
    assert "peak v (m/s)" in (tmp_path / "results.md").read_text()


def test_a_new_objective_is_one_function_and_one_registration():
    @RegisterObjective("favour_first")
    def FavourFirst(config, w_prev, V, o, r):
        w = np.full(r.shape[0], 0.1 / (r.shape[0] - 1))
        w[0] = 0.9
        return w, V, True

    try:
        assert not [f for f, _ in Nauts(objective="favour_first").Problems()
                    if f == "objective"]
        r = np.array([[1.0, 2.0], [0.1, 0.2], [0.5, 0.5]])
        w, _, ok = NegotiationStep(ObjectiveConfig(name="favour_first"), np.ones(3) / 3,
                                   np.zeros((3, 4)), np.ones(4), r)
        assert ok and w == pytest.approx([0.9, 0.05, 0.05])
        assert not ObjectiveConfig(name="favour_first").uses_v
    finally:
        del objectives.OBJECTIVES["favour_first"]
    assert [f for f, _ in Nauts(objective="favour_first").Problems()] == ["objective"]
    with pytest.raises(ValueError, match="registered twice"):
        RegisterObjective("hedge")(FavourFirst)


def test_every_sensor_field_has_a_registered_builder():
    config = SensorsConfig()
    for field in dc.fields(config):
        assert callable(SensorBuilder(getattr(config, field.name))), field.name
    with pytest.raises(UnknownBlockError, match="not a registered sensor"):
        SensorBuilder(object())
