"""The negotiator LeafSystem: N policies' forecasts -> regrets -> weights -> the blended plan.

Inputs (i = 0 .. N-1, in the order of `policies`; units as `GpPredictor` publishes them):
- `<policy>.predicted_actions` (2 T), `<policy>.predicted_states` (3 T),
  `<policy>.predicted_variance` (3 T), `<policy>.prediction_time` (1);
- `observation` (q: the camera tensor in [0, 1], the o of Eq. 4);
- `relative_goal` (2: the goal in the robot frame, metres; its length is clipped here to
  `goal_reach`, the farthest the fastest policy covers over the horizon, so Eq. 2's angle and
  the progress variant compare forecasts with a goal the horizon can reach).

Every `dt` (the predictors' period) it reads the forecasts made at the previous tick (Drake
updates all discrete state of one instant together, so they are one tick old: the plan's time
says so). If every forecast is finite and made at one time t_p, it computes the regrets (N x T,
`ComputeRegret` with the configured variant; the uncertainty variants use the planar
variance), negotiates the weights when a `negotiation_period` has passed since the last
negotiation (`objectives.NegotiationStep`; the first negotiation happens at the first valid
forecast), and blends the plan of Eq. 5: local_plan = sum_i w_i a^i_{1:T}. A forecast that is not
finite (or of mixed times) leaves the weights, V and the plan as they were.

State (discrete, in the Context, warm-started across updates): the weights (N, 1/N at first),
V (N x q, zeros at first), the regrets (N x T), the plan (2 T), the plan's time t_p (-1 before
the first) and the last negotiation's time. Outputs (all from state): `policy_weights` (N),
`regrets` (N T, row-major), `local_plan` (2 T: [v, omega] for steps 1..T from t_p, row-major)
and `plan_time` (1: t_p, seconds).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from nauts_drake.negotiation.objectives import NegotiationStep, ObjectiveConfig
from nauts_drake.negotiation.regret import ComputeRegret, RegretConfig
from nauts_drake.signals import (
    FORECAST_PORTS,
    LOCAL_PLAN,
    OBSERVATION,
    PLAN_TIME,
    POLICY_WEIGHTS,
    PREDICTED_ACTIONS,
    PREDICTED_STATES,
    PREDICTED_VARIANCE,
    PREDICTION_TIME,
    REGRETS,
    RELATIVE_GOAL,
)


class Negotiator(LeafSystem):
    def __init__(self, policies: list[str], horizon: int, observation_size: int, dt: float,
                 negotiation_period: float, objective: ObjectiveConfig, regret: RegretConfig,
                 goal_reach: float):
        super().__init__()
        if not policies:
            raise ValueError("the negotiator needs at least one policy")
        if len(set(policies)) != len(policies):
            raise ValueError(f"policy names must differ, got {policies}")
        if not (dt > 0 and negotiation_period > 0 and goal_reach > 0):
            raise ValueError(f"dt, negotiation_period and goal_reach must be positive, got "
                             f"{dt}, {negotiation_period}, {goal_reach}")
        self.policies, self.horizon = list(policies), horizon
        self.objective, self.regret_config = objective, regret
        self.negotiation_period, self.goal_reach = negotiation_period, goal_reach
        n, t = len(policies), horizon
        self._forecasts = [{name: self.DeclareVectorInputPort(f"{p}.{name}", size)
                            for name, size in zip(FORECAST_PORTS, (2 * t, 3 * t, 3 * t, 1),
                                                  strict=True)} for p in policies]
        self._observation = self.DeclareVectorInputPort(OBSERVATION, observation_size)
        self._goal = self.DeclareVectorInputPort(RELATIVE_GOAL, 2)
        self._weights = self.DeclareDiscreteState(np.full(n, 1.0 / n))
        self._v = self.DeclareDiscreteState(np.zeros(n * observation_size))
        self._regrets = self.DeclareDiscreteState(np.zeros(n * t))
        self._plan = self.DeclareDiscreteState(np.zeros(2 * t))
        self._plan_time = self.DeclareDiscreteState([-1.0])
        self._negotiated = self.DeclareDiscreteState([-np.inf])
        self.DeclareStateOutputPort(POLICY_WEIGHTS, self._weights)
        self.DeclareStateOutputPort(REGRETS, self._regrets)
        self.DeclareStateOutputPort(LOCAL_PLAN, self._plan)
        self.DeclareStateOutputPort(PLAN_TIME, self._plan_time)
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._Update)

    def ForecastInput(self, policy: str, name: str):
        return self._forecasts[self.policies.index(policy)][name]

    def _Update(self, context: Context, state: DiscreteValues) -> None:
        n, t = len(self.policies), self.horizon
        times = np.array([f[PREDICTION_TIME].Eval(context)[0] for f in self._forecasts])
        if times[0] < 0 or np.ptp(times) > 1e-9 or times[0] <= context.get_discrete_state(
                self._plan_time).value()[0]:
            return  # no forecast yet, mixed times, or nothing new
        actions = np.array([f[PREDICTED_ACTIONS].Eval(context) for f in self._forecasts]
                           ).reshape(n, t, 2)
        states = np.array([f[PREDICTED_STATES].Eval(context) for f in self._forecasts]
                          ).reshape(n, t, 3)
        goal = np.array(self._goal.Eval(context), dtype=np.float64)
        observation = self._observation.Eval(context)
        if not (np.all(np.isfinite(actions)) and np.all(np.isfinite(states))
                and np.all(np.isfinite(goal))):
            return
        distance = float(np.hypot(*goal))
        if distance > self.goal_reach:
            goal *= self.goal_reach / distance
        variance = None
        if "uncertainty" in self.regret_config.variant:
            variance = np.array([f[PREDICTED_VARIANCE].Eval(context) for f in self._forecasts]
                                ).reshape(n, t, 3)
        regrets = ComputeRegret(actions, states, goal, self.regret_config, variance)
        weights = context.get_discrete_state(self._weights).value().copy()
        last = context.get_discrete_state(self._negotiated).value()[0]
        now = context.get_time()
        if now - last >= self.negotiation_period - 1e-9:
            V = context.get_discrete_state(self._v).value().reshape(n, -1)
            new_weights, new_v, ok = NegotiationStep(self.objective, weights, V, observation,
                                                     regrets)
            if ok:
                weights = new_weights
                state.set_value(self._weights, weights)
                state.set_value(self._v, new_v.ravel())
                state.set_value(self._negotiated, [now])
        if np.all(np.isfinite(regrets)):
            state.set_value(self._regrets, regrets.ravel())
        state.set_value(self._plan, np.einsum("i,itk->tk", weights, actions).ravel())
        state.set_value(self._plan_time, [times[0]])
