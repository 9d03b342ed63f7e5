"""Tests of the exact Eq. 4 objective and the facts docs/negotiation.md builds on."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import minimize

from nauts_drake.negotiation import (
    ConstrainedLeastSquaresWeights,
    ConstraintResidual,
    EqualNormRealization,
    ExplorationNorm,
    ExplorationNormLowerBound,
    ExplorationNormOfWeights,
    FitTerm,
    NegotiationObjective,
    RegretMoments,
)


def test_objective_matches_the_formula_written_as_loops():
    rng = np.random.default_rng(0)
    n, t, q = 4, 6, 5
    V, o, r = rng.normal(size=(n, q)), rng.normal(size=q), rng.uniform(0, 3, (n, t))
    r_star = r.min(axis=0)
    fit = sum((r_star[k] - (o @ V[i]) * r[i, k]) ** 2 for i in range(n) for k in range(t))
    frob = np.sqrt(np.sum(V**2))
    e_norm = sum(frob / np.linalg.norm(V[i]) for i in range(n))
    assert NegotiationObjective(V, o, r, 1.0, 0.1) == pytest.approx(fit + 0.1 * e_norm)
    assert NegotiationObjective(V, o, r, 2.0, 0.3) == pytest.approx(2 * fit + 0.3 * e_norm)
    assert ConstraintResidual(V, o) == pytest.approx(np.sum(V @ o) - 1.0)
    a, b, c = RegretMoments(r)
    w = V @ o
    assert FitTerm(w, r) == pytest.approx(np.sum(a * w * w - 2 * b * w + c))


def test_exploration_norm_zero_row_is_infinite_and_nan_is_nan():
    assert ExplorationNorm(np.array([[1.0, 0.0], [0.0, 0.0]])) == np.inf
    assert np.isnan(ExplorationNorm(np.array([[np.nan, 0.0], [1.0, 0.0]])))
    assert ExplorationNormOfWeights(np.array([0.5, 0.0, 0.5])) == np.inf


@settings(max_examples=80, deadline=None)
@given(
    V=arrays(np.float64, st.tuples(st.integers(1, 6), st.integers(1, 5)),
             elements=st.floats(-10, 10, allow_nan=False, allow_infinity=False)),
    scale=st.floats(1e-3, 1e3),
)
def test_property_exploration_norm_bound_and_scale_invariance(V, scale):
    if np.any(np.linalg.norm(V, axis=1) < 1e-6):
        return
    n = V.shape[0]
    e_norm = ExplorationNorm(V)
    assert e_norm >= ExplorationNormLowerBound(n) * (1 - 1e-12)
    assert ExplorationNorm(scale * V) == pytest.approx(e_norm, rel=1e-10)


def test_bound_is_attained_exactly_at_equal_row_norms():
    rng = np.random.default_rng(2)
    V = rng.normal(size=(5, 7))
    V_equal = V / np.linalg.norm(V, axis=1, keepdims=True) * 3.0
    assert ExplorationNorm(V_equal) == pytest.approx(5**1.5, rel=1e-13)
    V_unequal = V_equal.copy()
    V_unequal[0] *= 1.01
    assert ExplorationNorm(V_unequal) > 5**1.5 + 1e-6


def test_exploration_norm_is_not_convex():
    """A midpoint above the chord: ||.||_E is not convex (the paper calls Eq. 4 convex)."""
    A = np.array([[1.0, 0.0], [0.0, 1.0]])
    B = np.array([[1.0, 0.0], [0.0, -1.0]])
    mid = 0.5 * (A + B)  # second row 0 -> infinite
    assert ExplorationNorm(mid) > 0.5 * (ExplorationNorm(A) + ExplorationNorm(B))
    C = np.array([[1.0, 0.0], [0.0, 0.1]])
    D = np.array([[0.1, 0.0], [0.0, 1.0]])
    assert ExplorationNorm(0.5 * (C + D)) < 0.5 * (ExplorationNorm(C) + ExplorationNorm(D))
    # and the finite counter-example to convexity: points whose rows shrink at the midpoint
    E = np.array([[1.0, 1.0], [1.0, 0.0]])
    F = np.array([[1.0, 1.0], [-0.8, 0.2]])
    assert ExplorationNorm(0.5 * (E + F)) > 0.5 * (ExplorationNorm(E) + ExplorationNorm(F))


def test_weights_only_norm_matches_rows_along_o():
    rng = np.random.default_rng(3)
    o, w = rng.normal(size=6), rng.normal(size=4)
    V = np.outer(w / (o @ o), o)
    np.testing.assert_allclose(V @ o, w)
    assert ExplorationNorm(V) == pytest.approx(ExplorationNormOfWeights(w), rel=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_equal_norm_realization_reaches_the_bound_with_any_weights(seed):
    rng = np.random.default_rng(seed)
    n, q = int(rng.integers(2, 7)), int(rng.integers(2, 9))
    o, w = rng.normal(size=q), rng.normal(size=n)
    w[0] = 0.0  # even a zero weight
    V = EqualNormRealization(w, o)
    np.testing.assert_allclose(V @ o, w, atol=1e-12)
    assert ExplorationNorm(V) == pytest.approx(n**1.5, rel=1e-12)
    with pytest.raises(ValueError):
        EqualNormRealization(w, o[:1])


def test_constrained_least_squares_is_the_fit_minimizer():
    rng = np.random.default_rng(4)
    r = rng.uniform(0.1, 2.0, (4, 7))
    w = ConstrainedLeastSquaresWeights(r)
    assert np.sum(w) == pytest.approx(1.0, abs=1e-14)
    res = minimize(lambda x: FitTerm(x, r), np.full(4, 0.25), method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda x: np.sum(x) - 1.0}],
                   options={"ftol": 1e-14, "maxiter": 500})
    np.testing.assert_allclose(res.x, w, atol=1e-6)


def test_exact_minimum_over_v_is_fit_minimum_plus_bound():
    """q >= 2: general-purpose minimization of the exact Eq. 4 over V (many random starts) finds
    lambda3 * min fit + lambda4 * N^(3/2), at the constrained least-squares weights."""
    rng = np.random.default_rng(5)
    n, t, q = 3, 4, 3
    r, o = rng.uniform(0.2, 2.0, (n, t)), rng.normal(size=q)
    lam3, lam4 = 1.0, 0.1
    w_ls = ConstrainedLeastSquaresWeights(r)
    predicted = lam3 * FitTerm(w_ls, r) + lam4 * n**1.5

    def fun(x: np.ndarray) -> float:
        return NegotiationObjective(x.reshape(n, q), o, r, lam3, lam4)

    cons = [{"type": "eq", "fun": lambda x: np.sum(x.reshape(n, q) @ o) - 1.0}]
    best = None
    for _ in range(20):
        res = minimize(fun, rng.normal(size=n * q), method="SLSQP", constraints=cons,
                       options={"ftol": 1e-13, "maxiter": 1000})
        if res.success and (best is None or res.fun < best.fun):
            best = res
    assert best is not None
    assert best.fun == pytest.approx(predicted, rel=1e-6)
    assert best.fun >= predicted - 1e-9
    np.testing.assert_allclose(best.x.reshape(n, q) @ o, w_ls, atol=1e-3)
