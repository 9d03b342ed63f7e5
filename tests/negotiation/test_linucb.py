"""The contextual outcome model (issue 37): LinUCB over the learned parts, by the observation."""

from __future__ import annotations

import numpy as np

from nauts_drake.control.negotiator import Negotiator
from nauts_drake.negotiation.objectives import ObjectiveConfig
from nauts_drake.negotiation.outcome import (
    FEATURE_BLOCKS,
    LinUcbRegret,
    LinUcbStart,
    LinUcbUpdate,
    OutcomeConfig,
    OutcomeFeatures,
    UpdateOutcomeRegret,
)
from nauts_drake.negotiation.regret import RegretConfig

T = 9


def test_the_running_average_is_as_before_bit_for_bit():
    rng = np.random.default_rng(0)
    for _ in range(20):
        outcome, promised, followed, commanded = rng.uniform(0, 1, (4, 5))
        plan_commanded, made, reach, decay = 0.6, rng.uniform(-0.2, 0.6), 1.8, 0.8
        ground_yield = made / plan_commanded  # the formula before the model was a setting
        before = decay * outcome + (1.0 - decay) * (
            followed * np.maximum(0.0, promised - ground_yield * commanded) / reach)
        np.testing.assert_array_equal(UpdateOutcomeRegret(
            outcome, promised, followed, commanded, plan_commanded, made, reach, decay), before)


def test_only_the_followed_policy_learns_and_only_about_ground_like_this():
    far_grass = np.concatenate([np.full(8 * 192, 0.8), np.full(8 * 192, 0.2)])
    rocks = np.concatenate([np.full(8 * 192, 0.1), np.full(8 * 192, 0.9)])
    xa, xb = OutcomeFeatures(far_grass), OutcomeFeatures(rocks)
    assert xa.shape == (1 + FEATURE_BLOCKS,) and xa[0] == 1.0
    a, b = LinUcbStart(2)
    np.testing.assert_array_equal(LinUcbRegret(a, b, xa, 1.0), [0.0, 0.0])  # no evidence yet
    for _ in range(30):  # on the grass the plan follows policy 0, which falls short
        a, b = LinUcbUpdate(a, b, xa, np.array([0.8, 0.8]), np.array([1.0, 0.0]))
    on_grass, on_rocks = LinUcbRegret(a, b, xa, 1.0), LinUcbRegret(a, b, xb, 1.0)
    assert on_grass[0] > 0.6 and on_grass[1] == 0.0  # policy 1 was never pulled
    assert on_rocks[0] < on_grass[0]  # less sure away from what it saw
    assert LinUcbRegret(a, b, xa, 0.0)[0] > on_grass[0]  # the optimism narrows the bound
    same = LinUcbUpdate(a, b, xa, np.array([np.nan, 0.0]), np.array([1.0, 0.0]))
    assert same[0] is a and same[1] is b  # no evidence from a non-finite check


def test_a_stalled_robot_makes_the_followed_fast_policy_pay_under_linucb():
    def Drive(outcome: OutcomeConfig) -> tuple[np.ndarray, np.ndarray]:
        negotiator = Negotiator(["fast", "slow"], T, 6, 0.2, 0.2, ObjectiveConfig(name="hedge"),
                                RegretConfig(variant="progress", progress_weight=40.0), 1.8,
                                outcome)
        context = negotiator.CreateDefaultContext()
        negotiator.GetInputPort("observation").FixValue(context, np.linspace(0, 1, 6))
        negotiator.GetInputPort("relative_goal").FixValue(context, [20.0, 0.0])
        negotiator.GetInputPort("estimated_state").FixValue(context, np.zeros(5))  # stalled
        steps = np.arange(1, T + 1) * 0.2
        for k in range(21):
            for policy, speed in (("fast", 1.0), ("slow", 0.3)):
                for name, value in (
                        ("predicted_actions", np.column_stack([np.full(T, speed), np.zeros(T)])),
                        ("predicted_states", np.column_stack([speed * steps, np.zeros((T, 2))])),
                        ("predicted_variance", np.full(3 * T, 0.01)),
                        ("prediction_time", [0.2 * (k - 1) if k else -1.0])):
                    negotiator.GetInputPort(f"{policy}.{name}").FixValue(context, np.ravel(value))
            context.SetTime(0.2 * k)
            context.SetDiscreteState(negotiator.EvalUniquePeriodicDiscreteUpdate(context))
        regrets = negotiator.GetOutputPort("regrets").Eval(context).reshape(2, T)
        return negotiator.GetOutputPort("policy_weights").Eval(context), regrets[:, 0]

    base_w, base_r = Drive(OutcomeConfig())
    w, r = Drive(OutcomeConfig(outcome_weight=40.0, outcome_model="linucb"))
    assert r[0] - base_r[0] > 10.0 and r[0] - base_r[0] > 2 * (r[1] - base_r[1])
    assert w[0] < base_w[0] - 0.3 and np.all(np.isfinite(w))
