"""Tests of the negotiation solvers (Alg. 1 closed form and OSQP) against the exact Eq. 4.

Several tests pin what is *true* of the published method where it differs from the paper's
claims (see docs/negotiation.md): the exact objective is not monotone over Alg. 1, the exact
minimizer is a least-squares fit that can give the lowest-regret policy zero or negative
weight, and only the OSQP floor keeps every weight away from zero.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import minimize

from nauts_drake.negotiation import (
    ConstrainedLeastSquaresWeights,
    ConstraintResidual,
    EqualNormRealization,
    ExplorationNorm,
    FitTerm,
    NegotiationConfig,
    NegotiationObjective,
    NegotiationStatus,
    OsqpWorkspace,
    RegretMoments,
    Solve,
    WarmStartedNegotiation,
)

ALG1 = NegotiationConfig()
OSQP = NegotiationConfig(solver="osqp")
NORMALIZE = NegotiationConfig(constraint="normalize")


def _random_problem(rng: np.random.Generator, n: int | None = None, q: int | None = None,
                    t: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    n = int(rng.integers(2, 8)) if n is None else n
    q = int(rng.integers(1, 40)) if q is None else q
    t = int(rng.integers(1, 10)) if t is None else t
    r_scale = 10.0 ** rng.uniform(-3, 3)
    o_scale = 10.0 ** rng.uniform(-2, 2)
    return rng.normal(size=q) * o_scale, rng.uniform(0.0, 1.0, (n, t)) * r_scale


def _proportional(n: int, factor: float, t: int = 3) -> np.ndarray:
    """Policy 0 has regret r*; the others ``factor`` times as much at every step."""
    base = np.linspace(1.0, 2.0, t)
    return np.vstack([base] + [factor * base] * (n - 1))


# --- the constraint and the agreement between solvers -------------------------------------------


@pytest.mark.parametrize("config", [ALG1, OSQP, NORMALIZE], ids=["alg1", "osqp", "normalize"])
def test_constraint_holds_to_1e9(config):
    rng = np.random.default_rng(10)
    for _ in range(150):
        o, r = _random_problem(rng)
        res = Solve(o, r, None, config)
        assert res.ok, res.message
        assert abs(ConstraintResidual(res.V, o)) < 1e-9
        assert abs(np.sum(res.weights) - 1.0) < 1e-9
        np.testing.assert_allclose(res.V @ o, res.weights, atol=1e-9)


def test_paper_closed_form_as_printed_does_not_sum_to_one():
    rng = np.random.default_rng(11)
    o, r = _random_problem(rng, n=4)
    res = Solve(o, r, None, NegotiationConfig(constraint="none"))
    assert abs(res.ConstraintResidual) > 0.1  # why the constraint had to be restored


def test_alg1_and_osqp_agree_when_the_floor_is_inactive():
    rng = np.random.default_rng(12)
    compared = 0
    for _ in range(100):
        o, r = _random_problem(rng)
        a = Solve(o, r, None, ALG1)
        if a.weights.min() < OSQP.w_min + 1e-3:
            continue
        b = Solve(o, r, None, OSQP)
        np.testing.assert_allclose(b.weights, a.weights, atol=1e-9)
        np.testing.assert_allclose(b.V, a.V, atol=1e-9 * np.abs(a.V).max())
        compared += 1
    assert compared > 30


def test_closed_form_equals_the_dense_v_space_solve():
    """One iteration of the O(N) closed form equals the literal ridge problem over V, solved
    densely with (rho I + 2 lambda3 a_i o o^T) and a Lagrange multiplier (N q + 1 unknowns)."""
    rng = np.random.default_rng(13)
    n, q = 4, 6
    o, r = rng.normal(size=q), rng.uniform(0.1, 3.0, (n, 5))
    V0 = rng.normal(size=(n, q))
    cfg = NegotiationConfig(max_iterations=1, lambda4=5.0)  # a ridge large enough to matter
    res = Solve(o, r, V0, cfg)
    rho = cfg.lambda4 / (2.0 * ExplorationNorm(V0))
    a, b, _ = RegretMoments(r)
    kkt = np.zeros((n * q + 1, n * q + 1))
    rhs = np.zeros(n * q + 1)
    for i in range(n):
        block = slice(i * q, (i + 1) * q)
        kkt[block, block] = rho * np.eye(q) + 2.0 * cfg.lambda3 * a[i] * np.outer(o, o)
        kkt[block, -1] = -o
        kkt[-1, block] = o
        rhs[block] = 2.0 * cfg.lambda3 * b[i] * o
    rhs[-1] = 1.0
    V_dense = np.linalg.solve(kkt, rhs)[:-1].reshape(n, q)
    np.testing.assert_allclose(res.V, V_dense, rtol=1e-9, atol=1e-12)


def test_reduced_osqp_problem_equals_the_v_space_qp_with_the_floor():
    """The weights-only QP has the minimizer of the QP over all of V (N q variables)."""
    import osqp

    rng = np.random.default_rng(14)
    n, q = 6, 5
    o = rng.normal(size=q)
    r = _proportional(n, 2.5) * rng.uniform(0.95, 1.05, (n, 3))  # the floor is active here
    V0 = rng.normal(size=(n, q))
    cfg = NegotiationConfig(solver="osqp", max_iterations=1, lambda4=5.0, w_min=0.05)
    res = Solve(o, r, V0, cfg)
    assert res.weights.min() == pytest.approx(cfg.w_min, abs=1e-12)  # active
    rho = cfg.lambda4 / (2.0 * ExplorationNorm(V0))
    a, b, _ = RegretMoments(r)
    P = sp.block_diag([rho * np.eye(q) + 2 * cfg.lambda3 * a[i] * np.outer(o, o)
                       for i in range(n)], format="csc")
    qv = np.concatenate([-2 * cfg.lambda3 * b[i] * o for i in range(n)])
    A = sp.vstack([sp.csr_matrix(np.tile(o, n)), sp.block_diag([o[None, :]] * n)], format="csc")
    lower = np.concatenate(([1.0], np.full(n, cfg.w_min)))
    upper = np.concatenate(([1.0], np.full(n, np.inf)))
    prob = osqp.OSQP()
    prob.setup(sp.triu(P, format="csc"), qv, A, lower, upper, verbose=False, eps_abs=1e-10,
               eps_rel=1e-10, max_iter=100000, polishing=True)
    V_full = prob.solve(raise_error=True).x.reshape(n, q)
    np.testing.assert_allclose(res.V, V_full, atol=1e-6 * np.abs(V_full).max())


# --- against a general-purpose minimization of the exact objective ------------------------------


def _scipy_minimum(o: np.ndarray, r: np.ndarray, rng: np.random.Generator, starts: int = 20,
                   lam3: float = 1.0, lam4: float = 0.1) -> tuple[float, np.ndarray]:
    n, q = r.shape[0], o.size

    def fun(x: np.ndarray) -> float:
        return NegotiationObjective(x.reshape(n, q), o, r, lam3, lam4)

    cons = [{"type": "eq", "fun": lambda x: np.sum(x.reshape(n, q) @ o) - 1.0}]
    best = None
    for _ in range(starts):
        res = minimize(fun, rng.normal(size=n * q), method="SLSQP", constraints=cons,
                       options={"ftol": 1e-13, "maxiter": 1000})
        if res.success and np.isfinite(res.fun) and (best is None or res.fun < best.fun):
            best = res
    assert best is not None
    return float(best.fun), best.x.reshape(n, q) @ o


@pytest.mark.parametrize("seed", range(4))
def test_both_solvers_agree_with_scipy_on_the_exact_objective_q3(seed):
    """q >= 2: scipy reaches J* = lambda3 * min fit + lambda4 * N^1.5 at the constrained
    least-squares weights. Both solvers return the ridge-shrunk version of those weights (closer
    to uniform by O(gamma)); realized with equal row norms they come within O(gamma^2) of J*.
    Alg. 1's own V (all rows along o) has ||V||_E > N^1.5, so its exact value is higher."""
    rng = np.random.default_rng(100 + seed)
    n, q = 3, 3
    o, r = rng.normal(size=q), rng.uniform(0.2, 2.0, (n, 4))
    j_scipy, w_scipy = _scipy_minimum(o, r, rng)
    w_ls = ConstrainedLeastSquaresWeights(r)
    j_star = FitTerm(w_ls, r) + 0.1 * n**1.5
    assert j_scipy == pytest.approx(j_star, rel=1e-7)
    np.testing.assert_allclose(w_scipy, w_ls, atol=2e-3)
    for cfg in (ALG1, NegotiationConfig(solver="osqp", w_min=0.0)):
        res = Solve(o, r, None, cfg)
        np.testing.assert_allclose(res.weights, w_ls, atol=1e-4)
        uniform = np.full(n, 1.0 / n)
        assert np.linalg.norm(res.weights - uniform) < np.linalg.norm(w_ls - uniform)  # shrunk
        j_lifted = NegotiationObjective(EqualNormRealization(res.weights, o), o, r)
        assert j_star - 1e-12 <= j_lifted <= j_star * (1 + 1e-8)
        assert NegotiationObjective(res.V, o, r) > j_scipy


def test_q1_alg1_is_not_the_exact_minimizer():
    """q = 1: ||V||_E depends on w (it pulls the weights together) and Alg. 1's fixed point is
    not the minimizer of the exact Eq. 4; scipy finds a strictly lower value."""
    rng = np.random.default_rng(0)
    o, r = rng.normal(size=1), rng.uniform(0.2, 2.0, (3, 4))
    res = Solve(o, r, None, ALG1)
    j_scipy, w_scipy = _scipy_minimum(o, r, rng, starts=30)
    assert j_scipy < res.objective_trace[-1] - 1e-3
    assert np.max(np.abs(w_scipy - res.weights)) > 1e-2
    assert np.ptp(w_scipy) < np.ptp(res.weights)  # the exact minimizer is closer to uniform


# --- convergence ---------------------------------------------------------------------------------


def test_counter_example_exact_objective_increases_over_alg1_iterations():
    """The paper's supplementary proof claims Eq. 4 decreases at every iteration. Pinned
    counter-example: N = 5, four policies with twice the best regret. The Lagrange fit gives
    the best policy weight ~0, so ||V||_E (and Eq. 4) explodes while Alg. 1 'converges'."""
    o = np.ones(4)
    r = _proportional(5, 2.0, t=1)
    res = Solve(o, r, None, ALG1)
    assert res.ok
    trace = res.objective_trace
    assert np.all(np.diff(trace) >= 0.0)  # it only ever goes up here
    assert trace[-1] > 1e6 * trace[0]
    np.testing.assert_allclose(res.weights, [0.0, 0.25, 0.25, 0.25, 0.25], atol=1e-9)


def test_exact_objective_increases_on_many_random_problems_but_the_iteration_converges():
    rng = np.random.default_rng(15)
    increased = 0
    for _ in range(200):
        o, r = _random_problem(rng)
        res = Solve(o, r, None, ALG1)
        assert res.status is NegotiationStatus.CONVERGED
        trace = res.objective_trace
        if np.any(np.diff(trace) > 1e-12 * np.abs(trace[:-1])):
            increased += 1
    assert increased > 50  # not a corner case: a large share of random problems


# --- which policy wins, and whether any weight reaches zero --------------------------------------


def test_lowest_regret_policy_gets_the_largest_weight_with_normalize():
    """Alg. 1 as printed, rescaled to sum to 1: the uniformly lowest-regret policy wins and
    every weight stays positive (for positive regrets)."""
    rng = np.random.default_rng(16)
    for _ in range(200):
        n, t = int(rng.integers(2, 8)), int(rng.integers(1, 10))
        r_star = rng.uniform(0.1, 5.0, t)
        r = r_star + rng.uniform(0.0, 5.0, (n, t))
        best = int(rng.integers(n))
        r[best] = r_star
        res = Solve(rng.normal(size=8), r, None, NORMALIZE)
        assert int(np.argmax(res.weights)) == best
        assert res.weights.min() > 0.0


@pytest.mark.parametrize("n", [3, 5, 8])
def test_lagrange_lowest_regret_wins_only_when_the_others_are_far_enough_behind(n):
    """Exact Eq. 4 weights (Alg. 1 with the restored constraint), regrets ``c`` times the best:
    the best policy has the largest weight iff ``c >= N - 1`` (derived in docs)."""
    o = np.ones(3)
    above = Solve(o, _proportional(n, (n - 1) * 1.05), None, ALG1).weights
    assert int(np.argmax(above)) == 0
    below = Solve(o, _proportional(n, (n - 1) * 0.95), None, ALG1).weights
    assert below[0] < below[1:].min()


def test_lagrange_weights_can_reach_zero_or_go_negative_and_the_osqp_floor_prevents_it():
    o = np.ones(3)
    zero = Solve(o, _proportional(5, 2.0), None, ALG1).weights
    assert abs(zero[0]) < 1e-9  # N = 5, c = 2: exactly zero (up to the tiny ridge)
    negative = Solve(o, _proportional(6, 2.5), None, ALG1).weights
    assert negative[0] < -0.1  # N = 6, c = 2.5: the best policy is pushed below zero
    floored = Solve(o, _proportional(6, 2.5), None, OSQP).weights
    assert floored[0] == pytest.approx(OSQP.w_min, abs=1e-12)
    assert abs(np.sum(floored) - 1.0) < 1e-12


def test_osqp_weights_never_go_below_the_floor():
    rng = np.random.default_rng(17)
    for _ in range(150):
        o, r = _random_problem(rng)
        if rng.random() < 0.5:  # adversarial: near ties make the fit push weights negative
            r = _proportional(r.shape[0], rng.uniform(1.0, 3.0), r.shape[1]) * rng.uniform(
                0.95, 1.05, r.shape)
        res = Solve(o, r, None, OSQP)
        assert res.ok
        assert res.weights.min() >= OSQP.w_min - 1e-12
        assert abs(np.sum(res.weights) - 1.0) < 1e-9


# --- warm start ----------------------------------------------------------------------------------


@pytest.mark.parametrize("config", [ALG1, OSQP], ids=["alg1", "osqp"])
def test_warm_start_reduces_iterations_on_a_drifting_sequence(config):
    rng = np.random.default_rng(18)
    n, t, q = 5, 9, 64
    o0, r0 = rng.normal(size=q), rng.uniform(0.5, 2.0, (n, t))
    do, dr = rng.normal(size=q), rng.normal(size=(n, t))
    negotiator = WarmStartedNegotiation(config)
    cold = warm = 0
    for step in range(30):
        o, r = o0 + 1e-3 * step * do, r0 + 1e-3 * step * dr
        c = Solve(o, r, None, config)
        w = negotiator.Solve(o, r)
        np.testing.assert_allclose(w.weights, c.weights, atol=1e-8)
        if step > 0:  # the first warm call is a cold start too
            count = "inner_iterations" if config.solver == "osqp" else "iterations"
            cold += getattr(c, count)
            warm += getattr(w, count)
    assert warm < 0.8 * cold


def test_negotiator_reuses_its_osqp_workspace():
    negotiator = WarmStartedNegotiation(OSQP)
    rng = np.random.default_rng(19)
    o, r = _random_problem(rng, n=4)
    negotiator.Solve(o, r)
    ws = negotiator._workspace
    assert isinstance(ws, OsqpWorkspace)
    negotiator.Solve(o * 1.01, r * 0.99)
    assert negotiator._workspace is ws  # updated, not rebuilt
    negotiator.Solve(o, r[:3])  # a different N rebuilds
    assert negotiator._workspace is not ws


# --- robustness ----------------------------------------------------------------------------------


@pytest.mark.parametrize("config", [ALG1, OSQP], ids=["alg1", "osqp"])
def test_invalid_inputs_keep_v0_and_return_fallback_weights(config):
    rng = np.random.default_rng(20)
    o, r = rng.normal(size=6), rng.uniform(0, 1, (4, 5))
    V0 = Solve(o, r, None, config).V
    for o_bad, r_bad in [(np.where(np.arange(6) == 2, np.nan, o), r),
                         (np.where(np.arange(6) == 0, np.inf, o), r),
                         (o, np.where(r > 0.5, np.inf, r)),
                         (o, np.full_like(r, np.nan))]:
        res = Solve(o_bad, r_bad, V0, config)
        assert res.status is NegotiationStatus.INVALID_INPUT
        assert not res.ok
        np.testing.assert_array_equal(res.V, V0)
        np.testing.assert_array_equal(res.weights, 0.25)
    V_nan = V0.copy()
    V_nan[1, 1] = np.nan
    res = Solve(o, r, V_nan, config, fallback_weights=np.array([0.7, 0.1, 0.1, 0.1]))
    assert res.status is NegotiationStatus.INVALID_INPUT
    np.testing.assert_array_equal(res.weights, [0.7, 0.1, 0.1, 0.1])
    assert np.isfinite(res.V).all()


@pytest.mark.parametrize("config", [ALG1, OSQP], ids=["alg1", "osqp"])
def test_zero_observation_single_policy_and_identical_regrets(config):
    r = np.random.default_rng(21).uniform(0, 1, (5, 4))
    res = Solve(np.zeros(7), r, None, config)
    assert res.status is NegotiationStatus.DEGENERATE_OBSERVATION
    np.testing.assert_array_equal(res.weights, 0.2)
    one = Solve(np.arange(1.0, 4.0), r[:1], None, config)
    assert one.ok and one.weights.tolist() == [1.0]
    assert ConstraintResidual(one.V, np.arange(1.0, 4.0)) == pytest.approx(0.0, abs=1e-15)
    for same in (np.tile(r[0], (5, 1)), np.zeros((5, 4))):
        res = Solve(np.ones(3), same, None, config)
        assert res.ok
        np.testing.assert_allclose(res.weights, 0.2, atol=1e-12)


def test_infeasible_floor_returns_a_status():
    res = Solve(np.ones(3), np.ones((5, 2)), None, NegotiationConfig(solver="osqp", w_min=0.25))
    assert res.status is NegotiationStatus.INFEASIBLE
    np.testing.assert_array_equal(res.weights, 0.2)


def test_negotiator_keeps_the_last_good_weights_on_bad_input():
    negotiator = WarmStartedNegotiation(ALG1)
    rng = np.random.default_rng(22)
    o, r = rng.normal(size=5), rng.uniform(0, 1, (3, 4))
    good = negotiator.Solve(o, r)
    bad = negotiator.Solve(o, np.full((3, 4), np.nan))
    assert bad.status is NegotiationStatus.INVALID_INPUT
    np.testing.assert_array_equal(bad.weights, good.weights)
    np.testing.assert_array_equal(negotiator.V, good.V)


@pytest.mark.parametrize("config", [ALG1, OSQP], ids=["alg1", "osqp"])
def test_regret_scale_matters_only_through_the_ridge(config):
    """Huge regrets: the ridge vanishes, same weights. Tiny regrets: the ridge (lambda4 side)
    dominates the fit (lambda3 side, ~|r|^2) and the weights go uniform. Neither overflows."""
    rng = np.random.default_rng(23)
    o, r = rng.normal(size=6) * 10, rng.uniform(0.1, 1, (4, 5))
    ref = Solve(o, r, None, config).weights
    huge = Solve(o, r * 1e150, None, config)
    assert huge.ok
    np.testing.assert_allclose(huge.weights, ref, atol=1e-6)
    np.testing.assert_allclose(huge.weights, ConstrainedLeastSquaresWeights(r), atol=1e-9)
    tiny = Solve(o, r * 1e-150, None, config)
    assert tiny.ok
    np.testing.assert_allclose(tiny.weights, 0.25, atol=1e-9)


def test_iteration_cap_still_returns_valid_weights():
    rng = np.random.default_rng(24)
    o, r = rng.normal(size=4), rng.uniform(0.1, 1, (4, 5))
    res = Solve(o, r, None, NegotiationConfig(max_iterations=1, tolerance=1e-300))
    assert res.status is NegotiationStatus.MAX_ITERATIONS and res.ok
    assert res.iterations == 1 and abs(np.sum(res.weights) - 1.0) < 1e-12


def test_programming_errors_raise():
    o, r = np.ones(3), np.ones((2, 4))
    with pytest.raises(ValueError):
        Solve(o, r, np.ones((2, 4)))
    with pytest.raises(ValueError):
        Solve(np.ones((3, 1)), r)
    with pytest.raises(ValueError):
        Solve(o, np.ones(4))
    for bad in (NegotiationConfig(solver="ipopt"), NegotiationConfig(constraint="soft"),
                NegotiationConfig(solver="osqp", constraint="normalize"),
                NegotiationConfig(lambda3=0.0), NegotiationConfig(max_iterations=0)):
        with pytest.raises(ValueError):
            Solve(o, r, None, bad)


def test_config_is_a_plain_yaml_loadable_dataclass():
    for f in dataclasses.fields(NegotiationConfig):
        assert f.type in (str, float, int, bool), f
    yaml = pytest.importorskip("pydrake.common.yaml")
    cfg = yaml.yaml_load_typed(schema=NegotiationConfig, data="solver: osqp\nw_min: 0.05\n")
    assert cfg == NegotiationConfig(solver="osqp", w_min=0.05)


# --- property-based ------------------------------------------------------------------------------

_values = st.one_of(
    st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, np.nan, np.inf, 1e-300]),
)


@settings(max_examples=120, deadline=None)
@given(
    n=st.integers(1, 6), q=st.integers(1, 8), t=st.integers(1, 6), data=st.data(),
    solver=st.sampled_from(["alg1", "osqp"]), warm=st.booleans(),
)
def test_property_shapes_and_invariants(n, q, t, data, solver, warm):
    o = data.draw(arrays(np.float64, (q,), elements=_values))
    r = data.draw(arrays(np.float64, (n, t), elements=_values))
    V0 = data.draw(arrays(np.float64, (n, q), elements=_values)) if warm else None
    res = Solve(o, r, V0, NegotiationConfig(solver=solver, w_min=0.01))
    assert res.V.shape == (n, q) and res.weights.shape == (n,)
    assert np.isfinite(res.weights).all()
    assert isinstance(res.status, NegotiationStatus)
    assert abs(np.sum(res.weights) - 1.0) < 1e-9
    if res.ok:
        np.testing.assert_allclose(res.V @ o, res.weights, atol=1e-9 * max(1, np.abs(o).max()))
        assert np.all(np.diff(res.objective_trace[1:]) == np.diff(res.objective_trace[1:]))
        if solver == "osqp":
            assert res.weights.min() >= 0.01 - 1e-12
    else:
        assert res.status is not NegotiationStatus.CONVERGED


@settings(max_examples=60, deadline=None)
@given(data=st.data(), n=st.integers(2, 6), t=st.integers(1, 6))
def test_property_fit_never_worse_than_uniform(data, n, t):
    """The Lagrange solution minimizes the fit over the constraint, up to its tiny ridge."""
    r = data.draw(arrays(np.float64, (n, t), elements=st.floats(0.0, 100.0)))
    res = Solve(np.ones(4), r, None, ALG1)
    assert FitTerm(res.weights, r) <= FitTerm(np.full(n, 1.0 / n), r) * (1 + 1e-9) + 1e-9
