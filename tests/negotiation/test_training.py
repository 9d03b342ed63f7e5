"""V* from training (Eq. 3, the predictors fixed) and its file (negotiation.training)."""

import numpy as np
import pytest

from nauts_drake.io import UserInputError
from nauts_drake.negotiation.eq4 import ConstrainedLeastSquaresWeights
from nauts_drake.negotiation.training import (
    FitTrainingV,
    ReadNegotiationFile,
    WriteNegotiationFile,
)


def _TwoTerrains(q: int = 6, noise: float = 0.0, seed: int = 0):
    """Observations of two terrains (near e1 and near e2) and regrets that favour policy 0 on
    the first and policy 1 on the second; policy 2 is worst on both."""
    rng = np.random.default_rng(seed)
    first, second = np.eye(q)[0], np.eye(q)[1]
    on_first = np.array([[1.0, 1.2, 1.5], [3.0, 3.5, 4.0], [4.0, 4.5, 5.0]])
    on_second = on_first[[1, 0, 2]]
    observations = np.array([first] * 6 + [second] * 6) + noise * rng.normal(size=(12, q))
    regrets = np.array([on_first] * 6 + [on_second] * 6)
    return observations, regrets, (first, on_first), (second, on_second)


def test_trained_v_gives_each_terrain_the_weights_eq4_fits_there():
    observations, regrets, (first, on_first), (second, on_second) = _TwoTerrains()
    fit = FitTrainingV(observations, regrets, lambda4=1e-3)
    assert fit.converged
    # Known answer: with q >= 2 and a terrain's samples all alike, Eq. 3's minimizer gives that
    # terrain the constrained least-squares weights of its regrets (eq4), up to the ridge.
    np.testing.assert_allclose(fit.V @ first, ConstrainedLeastSquaresWeights(on_first),
                               atol=1e-3)
    np.testing.assert_allclose(fit.V @ second, ConstrainedLeastSquaresWeights(on_second),
                               atol=1e-3)
    w_first, w_second = fit.V @ first, fit.V @ second
    assert w_first[0] > w_first[1] and w_second[1] > w_second[0]  # the weights follow the ground
    # The constraint holds on every training observation; the objective went down.
    np.testing.assert_allclose((observations @ fit.V.T).sum(axis=1), 1.0, atol=1e-9)
    assert fit.objective_trace[-1] < fit.objective_trace[0]


def test_noisy_observations_still_separate_the_terrains():
    observations, regrets, (first, _), (second, _) = _TwoTerrains(q=40, noise=0.05)
    fit = FitTrainingV(observations, regrets)
    w_first, w_second = fit.V @ first, fit.V @ second
    assert w_first[0] > w_first[1] and w_second[1] > w_second[0]


def test_bad_training_input_is_refused():
    observations, regrets, *_ = _TwoTerrains()
    with pytest.raises(ValueError, match="finite"):
        FitTrainingV(observations, np.where(regrets > 4, np.nan, regrets))
    with pytest.raises(ValueError, match="all zero"):
        FitTrainingV(np.zeros_like(observations), regrets)
    with pytest.raises(ValueError, match=r"\(M, q\)"):
        FitTrainingV(observations[:3], regrets)


def test_the_negotiation_file_names_itself_and_what_is_wrong(tmp_path):
    path = tmp_path / "negotiation.npz"
    WriteNegotiationFile(path, {"policies": ["fast", "slow"]}, np.ones((2, 4)))
    header, v = ReadNegotiationFile(path, ["fast", "slow"], 4)
    assert header["policies"] == ["fast", "slow"] and v.shape == (2, 4)
    for policies, size, message in ((["slow", "fast"], 4, "trained for policies"),
                                    (["fast", "slow"], 8, "size 4")):
        with pytest.raises(UserInputError, match=message) as caught:
            ReadNegotiationFile(path, policies, size)
        assert str(path) in str(caught.value)
    with pytest.raises(UserInputError, match="no such model file"):
        ReadNegotiationFile(tmp_path / "nope.npz")
    (tmp_path / "torn.npz").write_bytes(path.read_bytes()[:50])
    with pytest.raises(UserInputError, match="torn.npz"):
        ReadNegotiationFile(tmp_path / "torn.npz")
    WriteNegotiationFile(path, {"policies": ["fast", "slow"]}, np.full((2, 4), np.nan))
    with pytest.raises(UserInputError, match="not finite"):
        ReadNegotiationFile(path)
