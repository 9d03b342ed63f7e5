"""The negotiation objectives: each returns simplex weights that favour the lower regrets, and
hedge / simplex_qp solve the problems their docstrings state (checked against scipy)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from nauts_drake.negotiation.objectives import (
    OBJECTIVES,
    ExcessRegret,
    HedgeWeights,
    NegotiationStep,
    ObjectiveConfig,
    SimplexQpWeights,
)


def _Regrets(rng, n=5, t=9):
    return rng.uniform(0.0, 3.0, (n, 1)) + rng.uniform(0.0, 0.3, (n, t))


@pytest.mark.parametrize("name", OBJECTIVES)
def test_every_objective_gives_simplex_weights_and_keeps_state_on_bad_input(name):
    rng = np.random.default_rng(0)
    config = ObjectiveConfig(name=name)
    o = rng.random(48)
    w, V = np.full(5, 0.2), np.zeros((5, 48))
    for _ in range(5):
        w, V, ok = NegotiationStep(config, w, V, o, _Regrets(rng))
        assert ok and np.all(np.isfinite(w)) and w.sum() == pytest.approx(1.0)
    bad = _Regrets(rng)
    bad[2, 3] = np.nan
    w2, V2, ok = NegotiationStep(config, w, V, o, bad)
    assert not ok and w2 is w and V2 is V
    assert NegotiationStep(config, w[:1] * 0 + 1, V[:1], o, bad[:1, :] * 0)[0].tolist() == [1.0]


@pytest.mark.parametrize("name", ["hedge", "simplex_qp", "terrain_softmax"])
def test_lower_regret_weighs_more_and_every_policy_stays_alive(name):
    rng = np.random.default_rng(1)
    config = ObjectiveConfig(name=name)
    r = np.repeat(np.array([[0.5], [1.0], [2.0], [3.0], [4.0]]), 9, axis=1)
    w, V = np.full(5, 0.2), np.zeros((5, 16))
    o = rng.random(16)
    for _ in range(3):
        w, V, _ = NegotiationStep(config, w, V, o, r)
    assert np.all(np.diff(w) <= 1e-12)  # ordered by regret
    assert w[0] > 0.3 and np.all(w > 0)


def test_paper_as_printed_can_drop_the_lowest_regret_policy():
    # docs/negotiation.md: with others' regret < (N - 1) x the best, the fit gives it little.
    r = np.repeat(np.array([[1.0], [2.0], [2.0], [2.0], [2.0]]), 9, axis=1)
    w, _, ok = NegotiationStep(ObjectiveConfig(name="paper"), np.full(5, 0.2),
                               np.zeros((5, 8)), np.ones(8), r)
    assert ok and w[0] == pytest.approx(0.0, abs=1e-6)
    w, _, _ = NegotiationStep(ObjectiveConfig(name="hedge"), np.full(5, 0.2),
                              np.zeros((5, 8)), np.ones(8), r)
    assert w[0] == w.max()


def test_hedge_is_the_kl_proximal_step():
    rng = np.random.default_rng(2)
    w_prev = rng.dirichlet(np.ones(5))
    excess = ExcessRegret(_Regrets(rng), 0.8)
    tau = 0.5 * np.ptp(excess)
    ours = HedgeWeights(w_prev, excess, 0.5, 1e-3, uniform_mix=0.0)

    def objective(z):
        w = np.exp(z) / np.exp(z).sum()
        return w @ excess + tau * np.sum(w * np.log(w / w_prev))

    z = minimize(objective, np.zeros(5), method="BFGS", options={"gtol": 1e-10}).x
    np.testing.assert_allclose(ours, np.exp(z) / np.exp(z).sum(), atol=1e-5)


def test_simplex_qp_matches_a_general_solver():
    rng = np.random.default_rng(3)
    for _ in range(5):
        excess = ExcessRegret(_Regrets(rng), 0.8)
        mu, w_min = 1.0, 0.02
        ours = SimplexQpWeights(excess, mu, w_min)
        scale = mu * np.ptp(excess)
        reference = minimize(lambda w, e=excess, s=scale: w @ e + s / 2 * np.sum((w - 0.2) ** 2),
                             np.full(5, 0.2), method="SLSQP", bounds=[(w_min, 1)] * 5,
                             constraints=[{"type": "eq", "fun": lambda w: w.sum() - 1}],
                             options={"ftol": 1e-14}).x
        np.testing.assert_allclose(ours, reference, atol=1e-6)
        assert ours.min() >= w_min - 1e-12
    with pytest.raises(ValueError, match="infeasible"):
        SimplexQpWeights(np.zeros(5), 1.0, 0.3)


def test_terrain_softmax_learns_weights_per_observation():
    """Two observations, a different policy best on each: V learns both."""
    config = ObjectiveConfig(name="terrain_softmax")
    a, b = np.array([1.0, 0.0, 0.1]), np.array([0.0, 1.0, 0.1])
    r_a = np.repeat(np.array([[0.0], [1.0], [1.0]]), 9, axis=1)
    r_b = np.repeat(np.array([[1.0], [1.0], [0.0]]), 9, axis=1)
    w, V = np.full(3, 1 / 3), np.zeros((3, 3))
    for _ in range(20):
        w, V, _ = NegotiationStep(config, w, V, a, r_a)
        w, V, _ = NegotiationStep(config, w, V, b, r_b)
    from nauts_drake.negotiation.objectives import Softmax
    assert np.argmax(Softmax(V @ a / np.linalg.norm(a))) == 0
    assert np.argmax(Softmax(V @ b / np.linalg.norm(b))) == 2


def test_bad_configs_name_the_field():
    with pytest.raises(ValueError, match="objective must be one of"):
        ObjectiveConfig(name="best")
    with pytest.raises(ValueError, match="temperature"):
        ObjectiveConfig(temperature=0.0)
    with pytest.raises(ValueError, match="discount"):
        ObjectiveConfig(discount=1.5)


def test_the_yaml_check_takes_its_names_from_the_registries():
    """The `!Nauts` config accepts exactly the registered objectives and regret variants (one
    list each: the config derives its allowed values from them)."""
    from nauts_drake.negotiation.regret import VARIANTS
    from nauts_drake.spec.controllers import Nauts

    for name in OBJECTIVES:
        assert not [f for f, _ in Nauts(objective=name).Problems() if f == "objective"]
    for name in VARIANTS:
        assert not [f for f, _ in Nauts(regret=name).Problems() if f == "regret"]
    (field, message), = [p for p in Nauts(objective="best", regret="worst").Problems()
                         if p[0] == "objective"]
    assert all(name in message for name in OBJECTIVES)
    assert [f for f, _ in Nauts(regret="worst").Problems()] == ["regret"]
