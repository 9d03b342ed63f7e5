"""TRAL: the group-lasso fit, the model file, and the shipped model's behaviour (it slows on
large rocks; it reaches the goal on rough_goto)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nauts_drake.baselines.tral.model import (
    PredictBehaviour,
    ReadTralModel,
    TerrainFeatures,
    WriteTralModel,
)
from nauts_drake.baselines.tral.training import FitGroupLasso
from nauts_drake.io import UserInputError

from .conftest import DIAGRAMS, REPO

MODEL = REPO / "models" / "baselines" / "tral.npz"


def test_group_lasso_is_least_squares_without_penalty_and_drops_irrelevant_groups():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((400, 9))
    groups = np.repeat([0, 1, 2], 3)
    truth = np.array([1.0, -2.0, 0.5, 0, 0, 0, 0, 0, 0])
    y = x @ truth + 0.3 + 0.05 * rng.standard_normal(400)
    w, b = FitGroupLasso(x, y, groups, penalty=0.0, iterations=3000)
    design = np.column_stack([x, np.ones(400)])
    reference = np.linalg.lstsq(design, y, rcond=None)[0]
    np.testing.assert_allclose(np.append(w, b), reference, atol=1e-6)
    w, _ = FitGroupLasso(x, y, groups, penalty=0.05)
    assert np.all(w[3:] == 0.0) and np.linalg.norm(w[:3] - truth[:3]) < 0.3


def test_features_are_grouped_by_channel_and_the_model_file_checks_itself(tmp_path):
    observations = np.random.default_rng(1).random((5, 4, 24, 32))
    assert TerrainFeatures(observations).shape == (5, 60)
    header, arrays = ReadTralModel(MODEL)
    path = tmp_path / "tral.npz"
    WriteTralModel(path, arrays, header)
    _, again = ReadTralModel(path)
    np.testing.assert_array_equal(PredictBehaviour(again, observations)[0],
                                  PredictBehaviour(arrays, observations)[0])
    with pytest.raises(UserInputError, match="no such model file"):
        ReadTralModel(tmp_path / "missing.npz")
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(UserInputError, match="truncated"):
        ReadTralModel(path)
    np.savez(tmp_path / "foreign.npz", x=np.zeros(3))
    with pytest.raises(UserInputError, match="no header"):
        ReadTralModel(tmp_path / "foreign.npz")


def test_shipped_model_beats_the_mean_speed_and_is_slower_on_large_rocks():
    header, _ = ReadTralModel(MODEL)
    held = header["held_out"]
    assert held["rmse_v"] < held["rmse_v_mean_behaviour"]
    terrains = held["per_terrain"]
    assert terrains["large_rocks"]["predicted_v"] < terrains["concrete"]["predicted_v"] - 0.05


@pytest.mark.slow
def test_tral_slows_on_large_rocks_in_closed_loop_and_reaches_the_goal(capsys):
    from nauts_drake.cli import main
    from nauts_drake.run import Simulate
    from nauts_drake.spec.diagram import LoadDiagramSpec

    speeds = {}
    for terrain in ("concrete", "large_rocks"):
        spec = LoadDiagramSpec(DIAGRAMS / f"{terrain}.yaml", ["controller=!Tral {}"])
        logs = Simulate(spec, duration=8.0).logs
        speeds[terrain] = float(logs["twist_command"][logs["t"] > 2.0, 0].mean())
    assert speeds["large_rocks"] < speeds["concrete"] - 0.05, speeds
    assert main(["simulate", str(DIAGRAMS / "rough_goto.yaml"), "--controller", "tral"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["reached_goal"]
