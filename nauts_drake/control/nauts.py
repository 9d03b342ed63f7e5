"""The NAUTS controller: a sub-diagram of policy predictors, a negotiator and a plan follower.

    estimated_state, goal --> nauts.relative_goal --relative_goal--+--> nauts.predictors
    observation -------------------------------------------------+-+  (all N policies' forecasts)
                                                                   |  --> nauts.negotiator
                                  forecasts (actions, states, variance, time) ---^
    nauts.negotiator --local_plan, plan_time--> nauts.plan_follower --> twist_command

Built like Drake's station idiom (manipulation's `MakeHardwareStation`): its own
DiagramBuilder, the contract's inputs exported with `ExportInput` (`estimated_state`,
`observation`, `goal`), the outputs with `ExportOutput` (`twist_command`, `policy_weights`,
`local_plan`, `regrets`). Inner systems carry dotted names (`nauts.relative_goal`,
`nauts.predictors`, `nauts.negotiator`, `nauts.plan_follower`).

- `RelativeGoal`: the goal in the robot frame ([dx, dy], metres) from `estimated_state` and
  `goal` (world frame). Not clipped: each predictor clips it to its policy's reach, the
  negotiator to the horizon's.
- `BatchedGpPredictor` (nauts_drake.prediction.batched): every `dt`, the forecasts of all the
  model files in one evaluation, on ports `<policy>.predicted_actions`, ... (`forecasts:
  batched`, the default); or, with `forecasts: separate`, one `GpPredictor`
  (nauts_drake.prediction.predictor) per model file, `nauts.predictor.<policy>`.
- `Negotiator` (nauts_drake.control.negotiator): regrets, weights, the blended plan (it also
  reads `estimated_state`, for the outcome regret when that is on).
- `PlanFollower`: every `period`, the blended plan's command for the current time (step
  floor((t - t_p) / dt) + 1 of the plan made from forecasts at t_p), clipped to the Husky limits;
  zero before the first plan, for a non-finite plan, or for a plan older than the horizon. It is
  the final guard (a Diagram does not inherit `ControllerBlock`'s): its command is held in
  discrete state, so the driver's reads call no Python, and is always finite and within limits.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, DiscreteValues, LeafSystem

from nauts_drake.control.contract import ClipTwist, ControllerSetup
from nauts_drake.control.negotiator import Negotiator
from nauts_drake.io import UserInputError
from nauts_drake.negotiation.objectives import ObjectiveConfig
from nauts_drake.negotiation.outcome import OutcomeConfig
from nauts_drake.negotiation.regret import RegretConfig
from nauts_drake.prediction.batched import PRECISIONS, BatchedGpPredictor
from nauts_drake.prediction.model_file import ModelFile, ReadModelFile
from nauts_drake.prediction.predictor import GpPredictor
from nauts_drake.shipped import ResolveModelPath
from nauts_drake.signals import (
    ESTIMATED_STATE,
    ESTIMATED_STATE_SIZE,
    FORECAST_PORTS,
    GOAL,
    GOAL_SIZE,
    LOCAL_PLAN,
    OBSERVATION,
    PLAN_TIME,
    POLICY_WEIGHTS,
    REGRETS,
    RELATIVE_GOAL,
    TWIST_COMMAND,
    TWIST_SIZE,
)
from nauts_drake.spec.controllers import Nauts


class RelativeGoal(LeafSystem):
    """Input `estimated_state` ([x, y, yaw, v, omega], world); input `goal` ([x, y], world, m);
    output `relative_goal` ([dx, dy] in the robot frame, m; NaN in gives NaN out, which every
    consumer skips)."""

    def __init__(self):
        super().__init__()
        self._state = self.DeclareVectorInputPort(ESTIMATED_STATE, ESTIMATED_STATE_SIZE)
        self._goal = self.DeclareVectorInputPort(GOAL, GOAL_SIZE)
        self.DeclareVectorOutputPort(RELATIVE_GOAL, 2, self._Calc)

    def _Calc(self, context: Context, output) -> None:
        x, y, yaw = self._state.Eval(context)[:3]
        gx, gy = self._goal.Eval(context)
        dx, dy = gx - x, gy - y
        c, s = math.cos(yaw), math.sin(yaw)
        output.SetFromVector([c * dx + s * dy, -s * dx + c * dy])


class PlanFollower(LeafSystem):
    """Inputs `local_plan` (2 T) and `plan_time` (1); output `twist_command` (see the module
    docstring)."""

    def __init__(self, horizon: int, dt: float, period: float):
        super().__init__()
        if not (dt > 0 and period > 0):
            raise ValueError(f"plan follower needs dt > 0 and period > 0, got {dt}, {period}")
        self.horizon, self.dt = horizon, dt
        self._plan = self.DeclareVectorInputPort(LOCAL_PLAN, 2 * horizon)
        self._plan_time = self.DeclareVectorInputPort(PLAN_TIME, 1)
        self._twist = self.DeclareDiscreteState(TWIST_SIZE)
        self.DeclareStateOutputPort(TWIST_COMMAND, self._twist)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Update)

    def _Update(self, context: Context, state: DiscreteValues) -> None:
        t_p = float(self._plan_time.Eval(context)[0])
        step = math.floor((context.get_time() - t_p) / self.dt + 1e-9)
        if t_p < 0 or not math.isfinite(t_p) or step >= self.horizon:
            state.set_value(self._twist, np.zeros(TWIST_SIZE))
            return
        plan = self._plan.Eval(context).reshape(self.horizon, 2)
        state.set_value(self._twist, ClipTwist(plan[max(step, 0)]))


def _SameNamedFields(settings: type, config: Nauts, **fixed):
    """`settings` (a negotiation objective's or the regret's config) with every field that the
    `!Nauts` config has by the same name: a new parameter of an objective is its field there and
    one field of `!Nauts`, no copy to write here."""
    shared = {f.name for f in dc.fields(settings)} & {f.name for f in dc.fields(config)}
    return settings(**fixed, **{name: getattr(config, name) for name in shared - set(fixed)})


def CheckObservationSize(predictor: LeafSystem, path, setup: ControllerSetup) -> None:
    if predictor.GetInputPort(OBSERVATION).size() != setup.observation_size:
        raise UserInputError(f"{path}: the model sees observations of size "
                             f"{predictor.GetInputPort(OBSERVATION).size()}, the diagram's "
                             f"camera gives {setup.observation_size}")


def SnakeCase(name: str) -> str:
    return "".join(f"_{c.lower()}" if c.isupper() and i else c.lower()
                   for i, c in enumerate(name))


def ReadPolicyModels(policies: list[str], horizon: int, dt: float, block: str = "NAUTS"
                     ) -> tuple[list, list[ModelFile], list[str]]:
    """(paths, model files, port names) of a controller's policy models, refused (naming the
    file) when one's horizon or dt is not the controller's, or when two are the same policy."""
    paths = [ResolveModelPath(p) for p in policies]
    models = [ReadModelFile(p) for p in paths]
    names = []
    for path, model in zip(paths, models, strict=True):
        if model.horizon != horizon or not math.isclose(model.header["dt"], dt):
            raise UserInputError(f"{path}: model horizon T = {model.horizon}, dt = "
                                 f"{model.header['dt']} does not match the {block} controller's "
                                 f"horizon = {horizon}, dt = {dt}")
        names.append(SnakeCase(str(model.header["policy"])))
    if len(set(names)) != len(names):
        raise UserInputError(f"{block} policies must be different policies, got {names} from "
                             f"{[str(p) for p in paths]}")
    return paths, models, names


def AddNautsController(builder: DiagramBuilder, config: Nauts, setup: ControllerSetup
                       ) -> Diagram:
    paths, models, names = ReadPolicyModels(config.policies, config.horizon, config.dt)

    inner = DiagramBuilder()
    relative_goal = inner.AddNamedSystem("nauts.relative_goal", RelativeGoal())
    objective = _SameNamedFields(ObjectiveConfig, config, name=config.objective)
    regret = _SameNamedFields(RegretConfig, config, variant=config.regret)
    outcome = _SameNamedFields(OutcomeConfig, config)
    reach = max(float(m.header["goal_reach"]) for m in models)
    trained_v = None
    if config.ReadsVFile():
        from nauts_drake.negotiation.training import ReadNegotiationFile

        _, trained_v = ReadNegotiationFile(ResolveModelPath(config.v_file), names,
                                           setup.observation_size)
    negotiator = inner.AddNamedSystem("nauts.negotiator", Negotiator(
        names, config.horizon, setup.observation_size, config.dt, config.negotiation_period,
        objective, regret, reach, outcome,
        initial_v=trained_v if config.v_start == "trained" else None,
        prior_v=trained_v if config.v_prior_weight > 0 else None))
    follower = inner.AddNamedSystem("nauts.plan_follower",
                                    PlanFollower(config.horizon, config.dt, config.period))

    estimated_state = inner.ExportInput(relative_goal.GetInputPort(ESTIMATED_STATE),
                                        ESTIMATED_STATE)
    inner.ConnectInput(estimated_state, negotiator.GetInputPort(ESTIMATED_STATE))
    inner.ExportInput(relative_goal.GetInputPort(GOAL), GOAL)
    observation = inner.ExportInput(negotiator.GetInputPort(OBSERVATION), OBSERVATION)
    inner.Connect(relative_goal.GetOutputPort(RELATIVE_GOAL),
                  negotiator.GetInputPort(RELATIVE_GOAL))
    if config.forecasts == "batched":
        predictors = inner.AddNamedSystem("nauts.predictors", BatchedGpPredictor(
            models, names, period=config.dt, precision=config.precision,
            fastmath=config.fastmath))
        CheckObservationSize(predictors, paths[0], setup)
        inner.ConnectInput(observation, predictors.GetInputPort(OBSERVATION))
        inner.Connect(relative_goal.GetOutputPort(RELATIVE_GOAL),
                      predictors.GetInputPort(RELATIVE_GOAL))
        for name in names:
            for port in FORECAST_PORTS:
                inner.Connect(predictors.ForecastOutput(name, port),
                              negotiator.ForecastInput(name, port))
    else:
        for name, path in zip(names, paths, strict=True):
            predictor = inner.AddNamedSystem(f"nauts.predictor.{name}", GpPredictor(
                path, period=config.dt, dtype=PRECISIONS[config.precision]))
            CheckObservationSize(predictor, path, setup)
            inner.ConnectInput(observation, predictor.GetInputPort(OBSERVATION))
            inner.Connect(relative_goal.GetOutputPort(RELATIVE_GOAL),
                          predictor.GetInputPort(RELATIVE_GOAL))
            for port in FORECAST_PORTS:
                inner.Connect(predictor.GetOutputPort(port), negotiator.ForecastInput(name, port))
    inner.Connect(negotiator.GetOutputPort(LOCAL_PLAN), follower.GetInputPort(LOCAL_PLAN))
    inner.Connect(negotiator.GetOutputPort(PLAN_TIME), follower.GetInputPort(PLAN_TIME))
    inner.ExportOutput(follower.GetOutputPort(TWIST_COMMAND), TWIST_COMMAND)
    inner.ExportOutput(negotiator.GetOutputPort(POLICY_WEIGHTS), POLICY_WEIGHTS)
    inner.ExportOutput(negotiator.GetOutputPort(LOCAL_PLAN), LOCAL_PLAN)
    inner.ExportOutput(negotiator.GetOutputPort(REGRETS), REGRETS)
    diagram = inner.Build()
    diagram.set_name("nauts")
    return builder.AddSystem(diagram)
