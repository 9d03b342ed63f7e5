"""Tests of the windowed Alg. 1 (``SolveWindow``): V fitted to recent (o, r) pairs."""

import numpy as np
import pytest

from nauts_drake.negotiation import (
    ConstrainedLeastSquaresWeights,
    ExplorationNorm,
    NegotiationConfig,
    NegotiationStatus,
    RegretMoments,
    Solve,
    SolveWindow,
    WarmStartedNegotiation,
)


@pytest.mark.parametrize("seed", range(3))
def test_window_of_one_is_solve(seed):
    rng = np.random.default_rng(seed)
    o, r = rng.normal(size=12), rng.uniform(0, 4, (5, 9))
    V0 = rng.normal(size=(5, 12))
    for start in (None, V0):
        a, b = Solve(o, r, start), SolveWindow(o[None], [r], start)
        np.testing.assert_allclose(b.weights, a.weights, atol=1e-12)
        np.testing.assert_allclose(b.V, a.V, atol=1e-12 * np.abs(a.V).max())
        np.testing.assert_allclose(b.objective_trace, a.objective_trace, rtol=1e-10)
        assert a.iterations == b.iterations


def test_constraint_holds_on_the_current_observation():
    rng = np.random.default_rng(3)
    for _ in range(30):
        m, q, n = int(rng.integers(2, 6)), int(rng.integers(6, 30)), int(rng.integers(2, 6))
        obs = rng.normal(size=(m, q))
        regs = [rng.uniform(0, 3, (n, int(rng.integers(1, 10)))) for _ in range(m)]
        res = SolveWindow(obs, regs)
        assert res.ok
        assert abs(np.sum(res.V @ obs[-1]) - 1.0) < 1e-9
        np.testing.assert_allclose(res.V @ obs[-1], res.weights, atol=1e-9)


def test_window_closed_form_equals_the_dense_v_space_solve():
    rng = np.random.default_rng(4)
    n, q, m = 3, 5, 3
    obs, regs = rng.normal(size=(m, q)), [rng.uniform(0.1, 2, (n, 4)) for _ in range(m)]
    V0 = rng.normal(size=(n, q))
    cfg = NegotiationConfig(max_iterations=1, lambda4=5.0)
    res = SolveWindow(obs, regs, V0, cfg)
    rho = cfg.lambda4 / (2.0 * ExplorationNorm(V0))
    size = n * q + m
    kkt, rhs = np.zeros((size, size)), np.zeros(size)
    for i in range(n):
        block = slice(i * q, (i + 1) * q)
        kkt[block, block] = rho * np.eye(q)
        for t in range(m):
            a, b, _ = RegretMoments(regs[t])
            kkt[block, block] += 2 * cfg.lambda3 * a[i] * np.outer(obs[t], obs[t])
            rhs[block] += 2 * cfg.lambda3 * b[i] * obs[t]
            kkt[block, n * q + t] = -obs[t]
            kkt[n * q + t, block] = obs[t]
    rhs[n * q:] = 1.0
    kkt, rhs = kkt[: n * q + 1], rhs[: n * q + 1]  # keep only the current observation's
    kkt = np.delete(kkt, np.arange(n * q, n * q + m - 1), axis=1)  # constraint, placed first
    kkt[n * q, : n * q] = np.tile(obs[-1], n)
    kkt[: n * q, n * q] = np.concatenate([-obs[-1]] * n)
    V_dense = np.linalg.solve(kkt, rhs)[: n * q].reshape(n, q)
    np.testing.assert_allclose(res.V, V_dense, rtol=1e-8, atol=1e-12)


def test_window_learns_terrain_dependent_weights():
    """Two terrains with orthogonal observations: after both are in the window, V gives the
    current terrain its least-squares weights and keeps, for the other, the per-policy fit
    b_i / a_i (ranked by regret); a single pair remembers nothing of the other terrain."""
    rng = np.random.default_rng(5)
    q = 16
    o_a = np.zeros(q)
    o_a[:8] = rng.normal(size=8)
    o_b = np.zeros(q)
    o_b[8:] = rng.normal(size=8)
    r_a = np.vstack([np.full(9, 1.0), np.full(9, 6.0), np.full(9, 7.0)])  # policy 0 best
    r_b = np.vstack([np.full(9, 7.0), np.full(9, 6.0), np.full(9, 1.0)])  # policy 2 best
    negotiator = WarmStartedNegotiation(NegotiationConfig(window=4))
    for step in range(6):
        o, r = (o_a, r_a) if step % 2 == 0 else (o_b, r_b)
        res = negotiator.Solve(o * (1 + 1e-3 * step), r)
        assert res.ok
    V = negotiator.V
    # (the older, slightly scaled copy of o_b in the window pulls a little: 1e-3)
    np.testing.assert_allclose(V @ o_b * (1 + 5e-3), ConstrainedLeastSquaresWeights(r_b),
                               atol=1e-3)
    a, b, _ = RegretMoments(r_a)
    np.testing.assert_allclose(V @ o_a, b / a, rtol=1e-2)  # [1, 1/6, 1/7]
    assert int(np.argmax(V @ o_a)) == 0 and int(np.argmax(V @ o_b)) == 2
    single = Solve(o_b, r_b).V
    np.testing.assert_allclose(single @ o_a, 0.0, atol=1e-12)


def test_window_robustness_and_config_errors():
    negotiator = WarmStartedNegotiation(NegotiationConfig(window=3))
    rng = np.random.default_rng(6)
    o, r = rng.normal(size=5), rng.uniform(0, 1, (3, 4))
    good = negotiator.Solve(o, r)
    bad = negotiator.Solve(o, np.full((3, 4), np.nan))
    assert bad.status is NegotiationStatus.INVALID_INPUT
    np.testing.assert_array_equal(bad.weights, good.weights)
    assert len(negotiator._history) == 1  # the invalid pair did not enter the window
    for _ in range(5):
        negotiator.Solve(o + rng.normal(size=5) * 0.1, r)
    assert len(negotiator._history) == 3
    zero = SolveWindow(np.zeros((2, 5)), [r, r])
    assert zero.status is NegotiationStatus.DEGENERATE_OBSERVATION
    same = SolveWindow(np.tile(o, (3, 1)), [r, r, r])  # dependent observations
    assert same.ok and abs(same.weights.sum() - 1) < 1e-9
    with pytest.raises(ValueError):
        WarmStartedNegotiation(NegotiationConfig(window=2, solver="osqp"))
    with pytest.raises(ValueError):
        SolveWindow(np.ones((2, 3)), [r])
