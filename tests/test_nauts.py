"""The NAUTS controller: its sub-diagram, the negotiator's state and guards, the plan follower,
and (slow) whole runs with the shipped models from the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from nauts_drake.cli import main
from nauts_drake.control.contract import CheckControllerPorts, ControllerSetup
from nauts_drake.control.nauts import AddNautsController, PlanFollower
from nauts_drake.control.negotiator import Negotiator
from nauts_drake.negotiation.objectives import ObjectiveConfig
from nauts_drake.negotiation.outcome import OutcomeConfig
from nauts_drake.negotiation.regret import RegretConfig
from nauts_drake.signals import FORECAST_PORTS
from nauts_drake.spec.controllers import SHIPPED_POLICY_MODELS, Nauts

REPO = Path(__file__).resolve().parents[1]
T = 9


@pytest.mark.parametrize("forecasts", ["batched", "separate"])
@pytest.mark.parametrize("count", [5, 4, 1])
def test_the_sub_diagram_exports_the_contract_and_names_its_blocks(count, forecasts):
    builder = DiagramBuilder()
    nauts = AddNautsController(builder, Nauts(policies=SHIPPED_POLICY_MODELS[:count],
                                              forecasts=forecasts),
                               ControllerSetup(observation_size=4 * 24 * 32))
    CheckControllerPorts(nauts, 4 * 24 * 32)
    assert nauts.get_name() == "nauts"
    names = {s.get_name() for s in nauts.GetSystems()}
    assert {"nauts.relative_goal", "nauts.negotiator", "nauts.plan_follower"} <= names
    policies = ("max_speed", "obstacle_avoidance", "min_steering", "adaptive_maneuvers",
                "no_bias")[:count]
    if forecasts == "separate":
        assert {n for n in names if n.startswith("nauts.predictor")} == {
            "nauts.predictor." + p for p in policies}
    else:
        assert {n for n in names if n.startswith("nauts.predictor")} == {"nauts.predictors"}
        predictors = nauts.GetSubsystemByName("nauts.predictors")
        assert {predictors.get_output_port(i).get_name()
                for i in range(predictors.num_output_ports())} == {
            f"{p}.{port}" for p in policies for port in FORECAST_PORTS}
    for port in ("twist_command", "policy_weights", "local_plan", "regrets"):
        assert nauts.HasOutputPort(port)
    assert nauts.GetOutputPort("policy_weights").size() == count


def test_a_trained_start_loads_the_shipped_v_star_and_refuses_one_that_does_not_fit(tmp_path):
    from nauts_drake.io import UserInputError
    from nauts_drake.negotiation.training import ReadNegotiationFile, WriteNegotiationFile

    size = 4 * 24 * 32
    nauts = AddNautsController(DiagramBuilder(), Nauts(v_start="trained"),
                               ControllerSetup(observation_size=size))
    negotiator = nauts.GetSubsystemByName("nauts.negotiator")
    _, v_star = ReadNegotiationFile(REPO / "models/policies/negotiation.npz")
    context = negotiator.CreateDefaultContext()
    np.testing.assert_array_equal(context.get_discrete_state(1).value(), v_star.ravel())
    # Four policies against a file trained for five: refused, naming the file.
    with pytest.raises(UserInputError, match="negotiation.npz.*trained for policies"):
        AddNautsController(DiagramBuilder(), Nauts(policies=SHIPPED_POLICY_MODELS[:4],
                                                   v_start="trained"),
                           ControllerSetup(observation_size=size))
    other = tmp_path / "small.npz"
    WriteNegotiationFile(other, {"policies": ["max_speed", "obstacle_avoidance", "min_steering",
                                              "adaptive_maneuvers", "no_bias"]}, v_star[:, :8])
    with pytest.raises(UserInputError, match="small.npz.*size 8"):
        AddNautsController(DiagramBuilder(), Nauts(v_start="trained", v_file=str(other)),
                           ControllerSetup(observation_size=size))
    assert Nauts(v_start="trained", objective="hedge").Problems()[0][0] == "v_start"


def test_model_files_that_do_not_fit_are_refused_with_their_name(tmp_path):
    from nauts_drake.io import UserInputError

    with pytest.raises(UserInputError, match="horizon"):
        AddNautsController(DiagramBuilder(), Nauts(horizon=8),
                           ControllerSetup(observation_size=4 * 24 * 32))
    with pytest.raises(UserInputError, match="different policies"):
        AddNautsController(DiagramBuilder(), Nauts(policies=SHIPPED_POLICY_MODELS[:1] * 2),
                           ControllerSetup(observation_size=4 * 24 * 32))
    with pytest.raises(UserInputError, match="nope.npz"):
        AddNautsController(DiagramBuilder(), Nauts(policies=[str(tmp_path / "nope.npz")]),
                           ControllerSetup(observation_size=4 * 24 * 32))


def _Negotiator(objective: str = "hedge", outcome: OutcomeConfig | None = None
                ) -> tuple[Negotiator, object]:
    negotiator = Negotiator(["fast", "slow"], T, 6, 0.2, 0.2, ObjectiveConfig(name=objective),
                            RegretConfig(variant="progress", progress_weight=40.0), 1.8,
                            outcome)
    context = negotiator.CreateDefaultContext()
    negotiator.GetInputPort("observation").FixValue(context, np.ones(6))
    negotiator.GetInputPort("relative_goal").FixValue(context, [20.0, 0.0])
    return negotiator, context


def _Forecast(negotiator, context, policy: str, speed: float, time: float) -> None:
    steps = np.arange(1, T + 1) * 0.2
    actions = np.column_stack([np.full(T, speed), np.zeros(T)])
    states = np.column_stack([speed * steps, np.zeros(T), np.zeros(T)])
    for name, value in (("predicted_actions", actions), ("predicted_states", states),
                        ("predicted_variance", np.full(3 * T, 0.01)),
                        ("prediction_time", [time])):
        negotiator.GetInputPort(f"{policy}.{name}").FixValue(context, np.ravel(value))


def _Step(negotiator, context, time: float) -> None:
    context.SetTime(time)
    context.SetDiscreteState(negotiator.EvalUniquePeriodicDiscreteUpdate(context))


def test_negotiator_weighs_by_regret_blends_the_plan_and_holds_on_nan():
    negotiator, context = _Negotiator()
    weights = negotiator.GetOutputPort("policy_weights")
    np.testing.assert_allclose(weights.Eval(context), [0.5, 0.5])
    _Forecast(negotiator, context, "fast", 1.0, -1.0)  # the predictors' state at first
    _Forecast(negotiator, context, "slow", 0.3, -1.0)
    _Step(negotiator, context, 0.0)  # no forecast yet: nothing changes
    assert negotiator.GetOutputPort("plan_time").Eval(context)[0] == -1.0
    for k in range(1, 4):
        _Forecast(negotiator, context, "fast", 1.0, 0.2 * (k - 1))
        _Forecast(negotiator, context, "slow", 0.3, 0.2 * (k - 1))
        _Step(negotiator, context, 0.2 * k)
    w = weights.Eval(context)
    assert w[0] > 0.9 and w.sum() == pytest.approx(1.0)  # on open ground, progress wins
    plan = negotiator.GetOutputPort("local_plan").Eval(context).reshape(T, 2)
    np.testing.assert_allclose(plan[:, 0], w[0] * 1.0 + w[1] * 0.3)
    assert negotiator.GetOutputPort("plan_time").Eval(context)[0] == pytest.approx(0.4)

    # A NaN forecast leaves weights and plan as they were (and finite).
    _Forecast(negotiator, context, "fast", np.nan, 0.6)
    _Forecast(negotiator, context, "slow", 0.3, 0.6)
    _Step(negotiator, context, 0.8)
    np.testing.assert_array_equal(weights.Eval(context), w)
    np.testing.assert_array_equal(negotiator.GetOutputPort("local_plan").Eval(context),
                                  plan.ravel())


def _DriveWithOutcomes(moves: bool, outcome_weight: float = 40.0, nan_after: float = np.inf,
                      ticks: int = 21) -> tuple[np.ndarray, np.ndarray]:
    """Forecasts of a fast (1 m/s) and a slow (0.3 m/s) policy for 4 s; the estimated robot
    moves as the plan says (`moves`) or stays put (stalled in grass). Returns (weights, the
    regrets' first step) at the end."""
    negotiator, context = _Negotiator(outcome=OutcomeConfig(outcome_weight=outcome_weight))
    pose, x = negotiator.GetInputPort("estimated_state"), 0.0
    for k in range(ticks):
        t = 0.2 * k
        pose.FixValue(context, [np.nan if t > nan_after else x, 0.0, 0.0, 0.0, 0.0])
        _Forecast(negotiator, context, "fast", 1.0, t - 0.2 if k else -1.0)
        _Forecast(negotiator, context, "slow", 0.3, t - 0.2 if k else -1.0)
        _Step(negotiator, context, t)
        if moves:
            x += 0.2 * negotiator.GetOutputPort("local_plan").Eval(context)[0]
    regrets = negotiator.GetOutputPort("regrets").Eval(context).reshape(2, T)
    return negotiator.GetOutputPort("policy_weights").Eval(context), regrets[:, 0]


def test_the_outcome_regret_makes_a_contradicted_forecast_pay():
    base_w, base_r = _DriveWithOutcomes(moves=False, outcome_weight=0.0)
    # The robot goes as the plan says: no forecast was contradicted, nothing changes.
    w, r = _DriveWithOutcomes(moves=True)
    np.testing.assert_allclose(r, base_r, atol=0.5)
    assert w[0] > 0.9
    # Stalled: the fast policy, whose plan was followed and which promised 1 m/s, pays; the
    # weights move to the slow one, which pays less (it promised less, and it is judged only
    # once the plan follows it).
    w, r = _DriveWithOutcomes(moves=False)
    assert r[0] - base_r[0] > 10.0 and r[0] - base_r[0] > 2 * (r[1] - base_r[1])
    assert w[0] < base_w[0] - 0.3
    # A NaN pose is no outcome: the outcome regret stays where it was before the NaNs.
    w_nan, r_nan = _DriveWithOutcomes(moves=False, nan_after=2.0)
    _, r_then = _DriveWithOutcomes(moves=False, ticks=11)  # the last finite pose: t = 2.0 s
    assert np.all(np.isfinite(w_nan)) and r_nan[0] > base_r[0] + 5.0
    np.testing.assert_allclose(r_nan, r_then, rtol=1e-12)


def test_plan_follower_steps_through_the_plan_and_stops_on_a_stale_one():
    follower = PlanFollower(T, 0.2, 0.05)
    context = follower.CreateDefaultContext()
    plan = np.column_stack([np.linspace(0.1, 0.9, T), np.linspace(-1, 1, T)])
    follower.GetInputPort("local_plan").FixValue(context, plan.ravel())
    twist = follower.GetOutputPort("twist_command")

    def at(time: float, plan_time: float) -> np.ndarray:
        follower.GetInputPort("plan_time").FixValue(context, [plan_time])
        context.SetTime(time)
        context.SetDiscreteState(follower.EvalUniquePeriodicDiscreteUpdate(context))
        return twist.Eval(context)

    np.testing.assert_allclose(at(1.0, -1.0), [0, 0])  # no plan yet
    np.testing.assert_allclose(at(1.25, 1.0), plan[1])  # step 2 of a plan made at 1.0
    np.testing.assert_allclose(at(1.0 + 0.2 * T, 1.0), [0, 0])  # older than the horizon
    plan[2] = [np.nan, 5.0]
    follower.GetInputPort("local_plan").FixValue(context, plan.ravel())
    np.testing.assert_allclose(at(1.45, 1.0), [0.0, 2.0])  # NaN -> 0, clipped to the limits


@pytest.mark.slow
def test_nauts_reaches_the_goal_on_rough_goto_from_the_cli(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["simulate", str(REPO / "diagrams" / "rough_goto.yaml"), "--controller",
                 "nauts", "--record", str(out / "nauts.html"), "--logs", str(out / "nauts.npz"),
                 "--graph", str(out / "nauts.dot")])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0 and summary["reached_goal"], summary
    assert summary["controller"] == "Nauts" and not summary["privileged"]
    dot = (out / "nauts.dot").read_text()
    for name in ("nauts.negotiator", "nauts.plan_follower", "nauts.predictors"):
        assert f"name={name}" in dot
    assert (out / "nauts.html").stat().st_size > 1_000_000
    logs = np.load(out / "nauts.npz")
    weights = logs["policy_weights"]
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-9)
    assert weights.shape[1] == 5 and np.all(np.isfinite(logs["twist_command"]))
    assert main(["plot", "weights", str(out / "nauts.npz"), "--out",
                 str(out / "weights.png")]) == 0
    assert (out / "weights.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
@pytest.mark.parametrize("diagram, seed", [("tall_grass", None), ("medium_rocks", None)])
def test_nauts_reaches_the_goal_on_the_test_and_a_training_terrain(diagram, seed, capsys):
    """The README's main job (tall_grass at its own seed, 11: with the shipped DAgger models
    NAUTS reaches the goal on 19 of tall grass's 25 seeds 11-35, docs/results.md) and a
    training terrain's shipped scenario."""
    code = main(["simulate", str(REPO / "diagrams" / f"{diagram}.yaml"), "--controller",
                 "nauts", *(["--seed", str(seed)] if seed is not None else [])])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0 and summary["reached_goal"], summary


@pytest.mark.slow
def test_train_negotiation_from_collected_demonstrations_to_a_trained_start(tmp_path, capsys):
    """collect -> data split -> train-negotiation -> a NAUTS diagram that starts from V*."""
    from nauts_drake.jobs.collect import Collect
    from nauts_drake.negotiation.training import ReadNegotiationFile

    Collect(["max_speed"], ["concrete", "gravel"], samples=60, out=tmp_path / "data", seed=1,
            progress=False)
    assert main(["data", "split", str(tmp_path / "data"), "--validation", "0.5"]) == 0
    out = tmp_path / "negotiation.npz"
    assert main(["train-negotiation", "--data", str(tmp_path / "data"), "--out", str(out),
                 "--samples", "20"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["converged"] and set(printed["weights_by_terrain"]) <= {
        "concrete", "gravel"}
    header, v = ReadNegotiationFile(out, observation_size=4 * 24 * 32)
    assert header["samples"] == 20 and header["data_policies"] == ["MaxSpeed"]
    result = main(["simulate", str(REPO / "diagrams/flat_goto.yaml"), "--controller", "nauts",
                   "--set", "controller.v_start=trained", "--set",
                   f"controller.v_file={out}", "--duration", "2"])
    assert result == 0
