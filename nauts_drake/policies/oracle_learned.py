"""The learned oracle (`!OracleLearned`, PRIVILEGED): the learned policy best on the ground ahead.

    estimated_state, goal --> oracle_learned.relative_goal --relative_goal--+
    observation ------------------------------------------------------------+--> nauts.predictors
    (all N policies' forecasts) --> oracle_learned.switch --local_plan, plan_time-->
    nauts.plan_follower --> twist_command

The forecasts and the plan follower are NAUTS's own (nauts_drake.control.nauts); in place of the
negotiator, `LearnedSwitch` reads the privileged map: every `dt` it takes the ground type
`preview` m ahead of the estimated pose (toward the goal, or along the yaw), looks up in the
table written from `dev` (nauts_drake.policies.oracle_table) which learned policy did best
alone on that section type, and makes that policy's forecast the plan. It bounds what switching
among the *learned* parts can reach (issue 36), as `!OracleSwitch` does among the demonstrators.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, DiscreteValues, LeafSystem

from nauts_drake.control.contract import ControllerSetup
from nauts_drake.control.nauts import (
    CheckObservationSize,
    PlanFollower,
    ReadPolicyModels,
    RelativeGoal,
)
from nauts_drake.control.negotiator import IsNewForecast
from nauts_drake.io import FileDigest
from nauts_drake.policies.demonstrators import (
    CheckGroundReading,
    GroundAt,
    PointAhead,
    SectionsReached,
)
from nauts_drake.policies.oracle_table import (
    LearnedOracleTable,
    OracleTableError,
    ReadLearnedOracleTable,
)
from nauts_drake.prediction.batched import BatchedGpPredictor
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
    PREDICTED_ACTIONS,
    PREDICTED_STATES,
    PREDICTION_TIME,
    RELATIVE_GOAL,
    TWIST_COMMAND,
)
from nauts_drake.spec.demonstrators import OracleLearned
from nauts_drake.world.world import World

SWITCH = "oracle_learned.switch"


class LearnedSwitch(LeafSystem):
    """Inputs, for each policy i (in `policies`' order) `<policy>.predicted_actions` (2 T: [v,
    omega] per step, m/s, rad/s) and `<policy>.predicted_states` (3 T), the same
    `<policy>.prediction_time` (1, s); `relative_goal` ([dx, dy], robot frame, m);
    `estimated_state` ([x, y, yaw, v, omega], world); `goal` ([x, y], world, m).

    Every `dt` it reads the forecasts made at the previous tick (as the negotiator does): when
    they are new, of one time, and the chosen policy's actions and states and the relative goal
    are finite, the chosen policy's actions become the plan. The choice is `choose(ground type)`
    for the ground `preview` m ahead of the estimated pose (along `preview_direction`); with a
    non-finite estimate the last choice stands. `read` names that ground as `!OracleSwitch`'s
    does (the map's type, or the course section's). Outputs (from state): `policy_weights` (N: 1 for
    the policy followed, 0 else; 1/N before the first plan), `local_plan` (2 T), `plan_time` (1:
    the forecasts' time, -1 before the first)."""

    def __init__(self, policies: list[str], horizon: int, dt: float, world: World,
                 choose: dict[str, int], default: int, preview: float, preview_direction: str,
                 read: str = "map"):
        super().__init__()
        CheckGroundReading(world, read, "OracleLearned")
        n, t = len(policies), horizon
        self.policies, self.horizon = list(policies), horizon
        self._world, self._choose, self._default = world, dict(choose), int(default)
        self.preview, self.preview_direction, self.read = float(preview), preview_direction, read
        self._forecasts = [{name: self.DeclareVectorInputPort(f"{p}.{name}", size)
                            for name, size in ((PREDICTED_ACTIONS, 2 * t),
                                               (PREDICTED_STATES, 3 * t), (PREDICTION_TIME, 1))}
                           for p in policies]
        self._relative_goal = self.DeclareVectorInputPort(RELATIVE_GOAL, 2)
        self._state = self.DeclareVectorInputPort(ESTIMATED_STATE, ESTIMATED_STATE_SIZE)
        self._goal = self.DeclareVectorInputPort(GOAL, GOAL_SIZE)
        self._weights = self.DeclareDiscreteState(np.full(n, 1.0 / n))
        self._choice = self.DeclareDiscreteState([float(default)])
        self._plan = self.DeclareDiscreteState(np.zeros(2 * t))
        self._plan_time = self.DeclareDiscreteState([-1.0])
        self._reached = self.DeclareDiscreteState([-math.inf])  # read: sections
        self.DeclareStateOutputPort(POLICY_WEIGHTS, self._weights)
        self.DeclareStateOutputPort(LOCAL_PLAN, self._plan)
        self.DeclareStateOutputPort(PLAN_TIME, self._plan_time)
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._Update)

    def ForecastInput(self, policy: str, name: str):
        return self._forecasts[self.policies.index(policy)][name]

    def Choice(self, state: np.ndarray, goal: np.ndarray, reached: float = -math.inf
               ) -> int | None:
        """The index of the policy for the ground ahead of `state` (None if not finite);
        `reached`: the furthest station reached, with `read: sections` (`SectionsReached`)."""
        ahead = PointAhead(state, goal, self.preview, self.preview_direction)
        if not all(math.isfinite(v) for v in ahead):
            return None
        return self._choose.get(GroundAt(self._world, self.read, *ahead, reached),
                                self._default)

    def _Update(self, context: Context, state: DiscreteValues) -> None:
        times = np.array([f[PREDICTION_TIME].Eval(context)[0] for f in self._forecasts])
        if not IsNewForecast(times, context.get_discrete_state(self._plan_time).value()[0]):
            return
        estimate = self._state.Eval(context)
        reached = context.get_discrete_state(self._reached).value()[0]
        if self.read == "sections" and np.all(np.isfinite(estimate[:2])):
            reached = SectionsReached(self._world, estimate, reached)
            state.set_value(self._reached, [reached])
        choice = self.Choice(estimate, self._goal.Eval(context), reached)
        if choice is None:
            choice = int(context.get_discrete_state(self._choice).value()[0])
        forecast = self._forecasts[choice]
        actions = forecast[PREDICTED_ACTIONS].Eval(context)
        if not (np.all(np.isfinite(actions))
                and np.all(np.isfinite(forecast[PREDICTED_STATES].Eval(context)))
                and np.all(np.isfinite(self._relative_goal.Eval(context)))):
            return
        weights = np.zeros(len(self.policies))
        weights[choice] = 1.0
        state.set_value(self._weights, weights)
        state.set_value(self._choice, [float(choice)])
        state.set_value(self._plan, np.asarray(actions, float))
        state.set_value(self._plan_time, [times[0]])


def AddOracleLearned(builder: DiagramBuilder, config: OracleLearned, setup: ControllerSetup
                     ) -> Diagram:
    """The learned oracle's diagram (see the module docstring), added to `builder`."""
    if setup.world is None:
        raise ValueError("the OracleLearned block reads the world (privileged) but was built "
                         "without one; build it through nauts_drake.diagram.build_diagram")
    paths, models, names = ReadPolicyModels(config.policies, config.horizon, config.dt,
                                            "OracleLearned")
    table_path = ResolveModelPath(config.table)
    table = ReadLearnedOracleTable(table_path)
    index = _PolicyIndex(table, table_path, paths, [str(m.header["policy"]) for m in models])

    inner = DiagramBuilder()
    relative_goal = inner.AddNamedSystem("oracle_learned.relative_goal", RelativeGoal())
    predictors = inner.AddNamedSystem("nauts.predictors", BatchedGpPredictor(
        models, names, period=config.dt, precision=config.precision))
    CheckObservationSize(predictors, paths[0], setup)
    switch = inner.AddNamedSystem(SWITCH, LearnedSwitch(
        names, config.horizon, config.dt, setup.world,
        {section_type: index[policy] for section_type, policy in table.choices.items()},
        index[table.default], config.preview, config.preview_direction, config.read))
    follower = inner.AddNamedSystem("nauts.plan_follower",
                                    PlanFollower(config.horizon, config.dt, config.period))

    estimated_state = inner.ExportInput(relative_goal.GetInputPort(ESTIMATED_STATE),
                                        ESTIMATED_STATE)
    inner.ConnectInput(estimated_state, switch.GetInputPort(ESTIMATED_STATE))
    goal = inner.ExportInput(relative_goal.GetInputPort(GOAL), GOAL)
    inner.ConnectInput(goal, switch.GetInputPort(GOAL))
    inner.ExportInput(predictors.GetInputPort(OBSERVATION), OBSERVATION)
    for port in (predictors.GetInputPort(RELATIVE_GOAL), switch.GetInputPort(RELATIVE_GOAL)):
        inner.Connect(relative_goal.GetOutputPort(RELATIVE_GOAL), port)
    for name in names:
        for port in FORECAST_PORTS:
            if port in (PREDICTED_ACTIONS, PREDICTED_STATES, PREDICTION_TIME):
                inner.Connect(predictors.ForecastOutput(name, port),
                              switch.ForecastInput(name, port))
    inner.Connect(switch.GetOutputPort(LOCAL_PLAN), follower.GetInputPort(LOCAL_PLAN))
    inner.Connect(switch.GetOutputPort(PLAN_TIME), follower.GetInputPort(PLAN_TIME))
    inner.ExportOutput(follower.GetOutputPort(TWIST_COMMAND), TWIST_COMMAND)
    inner.ExportOutput(switch.GetOutputPort(POLICY_WEIGHTS), POLICY_WEIGHTS)
    inner.ExportOutput(switch.GetOutputPort(LOCAL_PLAN), LOCAL_PLAN)
    diagram = inner.Build()
    diagram.set_name("oracle_learned")
    return builder.AddSystem(diagram)


def _PolicyIndex(table: LearnedOracleTable, table_path, paths: list, policies: list[str]
                 ) -> dict[str, int]:
    """Policy name -> its index among the controller's models, for every policy the table
    names; refused when one is missing, or when its model file is not the one the table's
    `dev` rows ran (the table would then describe other policies)."""
    index: dict[str, int] = {}
    for policy in sorted({*table.choices.values(), table.default}):
        if policy not in policies:
            raise OracleTableError(f"{table_path}: the table follows {policy}, which none of "
                                   f"the controller's policies is ({', '.join(policies)})")
        k = policies.index(policy)
        digest, expected = FileDigest(paths[k]), table.models.get(policy)
        if digest != expected:
            raise OracleTableError(f"{table_path}: the table was written from {policy}'s model "
                                   f"{expected}, the controller's {paths[k]} is {digest}; write "
                                   "the table again from these models' `dev` rows (`nauts-drake "
                                   "bench oracle-table`)")
        index[policy] = k
    return index
