"""The V* prior (issue 37): Eq. 4 pulled toward the trained V*'s weights for the observation."""

from __future__ import annotations

import numpy as np
import pytest

from nauts_drake.control.negotiator import Negotiator
from nauts_drake.negotiation.objectives import NegotiationStep, ObjectiveConfig, PriorWeights
from nauts_drake.negotiation.regret import RegretConfig
from nauts_drake.negotiation.solver import NegotiationConfig, Solve
from tests.conftest import REPO

T = 9


def _Problem(seed: int, n: int = 5, q: int = 12):
    rng = np.random.default_rng(seed)
    o = rng.uniform(0, 1, q)
    r = rng.uniform(0.1, 3.0, (n, T))
    prior = rng.dirichlet(np.ones(n))
    return o, r, prior


def test_without_the_pull_the_solve_is_the_paper_bit_for_bit():
    for seed in range(5):
        o, r, prior = _Problem(seed)
        plain = Solve(o, r, config=NegotiationConfig())
        given = Solve(o, r, config=NegotiationConfig(prior=0.0), prior_weights=prior)
        np.testing.assert_array_equal(plain.weights, given.weights)
        np.testing.assert_array_equal(plain.V, given.V)
        np.testing.assert_array_equal(plain.objective_trace, given.objective_trace)


def test_the_pulled_weights_minimize_the_fit_plus_the_pull_on_the_simplex():
    for seed in range(5):
        o, r, prior = _Problem(seed)
        kappa = 0.7
        # lambda4 = 0: no ridge, so the solve is the constrained least squares of the fit and
        # the pull alone; its KKT system, solved directly, must give the same weights.
        solved = Solve(o, r, config=NegotiationConfig(lambda4=0.0, prior=kappa),
                       prior_weights=prior)
        rn = r / np.abs(r).max()
        r_star = rn.min(axis=0)
        a = np.einsum("ik,ik->i", rn, rn) + kappa
        b = rn @ r_star + kappa * prior
        n = len(a)
        kkt = np.block([[np.diag(2 * a), np.ones((n, 1))], [np.ones((1, n)), np.zeros((1, 1))]])
        expected = np.linalg.solve(kkt, np.concatenate([2 * b, [1.0]]))[:n]
        np.testing.assert_allclose(solved.weights, expected, atol=1e-9)
        np.testing.assert_allclose(solved.V @ o, solved.weights, atol=1e-12)
        assert solved.weights.sum() == pytest.approx(1.0)


def test_the_pull_moves_the_weights_toward_the_prior_and_a_strong_one_gives_it():
    o, r, prior = _Problem(7)
    distances = [np.abs(Solve(o, r, config=NegotiationConfig(prior=kappa),
                              prior_weights=prior).weights - prior).sum()
                 for kappa in (0.0, 0.5, 5.0, 1e9)]
    assert distances == sorted(distances, reverse=True) and distances[0] > 0.1
    assert distances[-1] < 1e-6


def test_with_a_prior_the_first_negotiation_gives_the_trained_v_stars_weights():
    from nauts_drake.negotiation.training import ReadNegotiationFile

    _, v_star = ReadNegotiationFile(REPO / "models/policies/negotiation.npz")
    n, q = v_star.shape
    o = np.random.default_rng(0).uniform(0, 1, q)
    prior = PriorWeights(v_star, o)
    assert prior.sum() == pytest.approx(1.0) and np.all(np.isfinite(prior))
    regret = RegretConfig(variant="paper")

    def FirstWeights(v_prior_weight: float) -> np.ndarray:
        negotiator = Negotiator([f"p{i}" for i in range(n)], T, q, 0.2, 0.2,
                                ObjectiveConfig(name="paper", v_prior_weight=v_prior_weight),
                                regret, 1.8, prior_v=v_star if v_prior_weight else None)
        context = negotiator.CreateDefaultContext()
        negotiator.GetInputPort("observation").FixValue(context, o)
        negotiator.GetInputPort("relative_goal").FixValue(context, [5.0, 0.0])
        negotiator.GetInputPort("estimated_state").FixValue(context, np.zeros(5))
        for i in range(n):
            speed = 0.3 + 0.15 * i
            steps = np.arange(1, T + 1) * 0.2
            for name, value in (
                    ("predicted_actions", np.column_stack([np.full(T, speed), np.zeros(T)])),
                    ("predicted_states", np.column_stack([speed * steps, np.zeros((T, 2))])),
                    ("predicted_variance", np.full(3 * T, 0.01)), ("prediction_time", [0.0])):
                negotiator.GetInputPort(f"p{i}.{name}").FixValue(context, np.ravel(value))
        context.SetTime(0.2)
        context.SetDiscreteState(negotiator.EvalUniquePeriodicDiscreteUpdate(context))
        return negotiator.GetOutputPort("policy_weights").Eval(context)

    np.testing.assert_allclose(FirstWeights(1e9), prior, atol=1e-6)
    plain = FirstWeights(0.0)
    assert np.abs(plain - prior).sum() > 0.05  # the regrets alone say something else
    middle = FirstWeights(1.0)
    assert np.abs(middle - prior).sum() < np.abs(plain - prior).sum()
    with pytest.raises(ValueError, match="needs prior_v"):
        Negotiator(["a", "b"], T, q, 0.2, 0.2, ObjectiveConfig(name="paper", v_prior_weight=1.0),
                   regret, 1.8)
    with pytest.raises(ValueError, match="v_prior_weight"):
        ObjectiveConfig(name="hedge", v_prior_weight=1.0)


def test_nauts_with_a_prior_reads_v_star_and_names_it_among_its_models():
    from nauts_drake.spec.controllers import Nauts

    assert "v_file" in Nauts(v_prior_weight=1.0).ModelFields()
    assert "v_file" not in Nauts().ModelFields()
    assert Nauts(objective="hedge", v_prior_weight=1.0).Problems()[0][0] == "v_prior_weight"
    step = NegotiationStep(ObjectiveConfig(name="paper", v_prior_weight=1.0), np.full(2, 0.5),
                           np.zeros((2, 3)), np.ones(3), np.ones((2, T)), np.eye(2, 3))
    assert step[2] and step[0].sum() == pytest.approx(1.0)


def test_every_candidate_of_issue_37_is_a_method_bench_run_lists(capsys):
    from nauts_drake.cli import main

    with pytest.raises(SystemExit):
        main(["bench", "run", "--help"])
    listed = capsys.readouterr().out.replace("\n", " ")
    for method in ("nauts", "nauts_hedge_progress", "nauts_outcome", "nauts_hedge_progress_outcome",
                   "nauts_v_prior", "nauts_v_prior_strong", "nauts_hedge_progress_linucb",
                   "uniform_blend", "oracle_learned"):
        assert f" {method}," in listed or listed.rstrip().endswith(f" {method}"), method
