"""The negotiator LeafSystem: N policies' forecasts -> regrets -> weights -> the blended plan.

Inputs (i = 0 .. N-1, in the order of `policies`; units as `GpPredictor` publishes them):
- `<policy>.predicted_actions` (2 T), `<policy>.predicted_states` (3 T),
  `<policy>.predicted_variance` (3 T), `<policy>.prediction_time` (1);
- `observation` (q: the camera tensor in [0, 1], the o of Eq. 4);
- `relative_goal` (2: the goal in the robot frame, metres; its length is clipped here to
  `goal_reach`, the farthest the fastest policy covers over the horizon, so Eq. 2's angle and
  the progress variant compare forecasts with a goal the horizon can reach);
- `estimated_state` (5: [x, y, yaw, v, omega], world frame; read only with the outcome regret
  on, `OutcomeConfig.weight > 0`).

Every `dt` (the predictors' period) it reads the forecasts made at the previous tick (Drake
updates all discrete state of one instant together, so they are one tick old: the plan's time
says so). If every forecast is finite and made at one time t_p, it computes the regrets (N x T,
`ComputeRegret` with the configured variant; the uncertainty variants use the planar
variance), negotiates the weights when a `negotiation_period` has passed since the last
negotiation (`objectives.NegotiationStep`; the first negotiation happens at the first valid
forecast), and blends the plan of Eq. 5: local_plan = sum_i w_i a^i_{1:T}. A forecast that is not
finite (or of mixed times) leaves the weights, V and the plan as they were.

With the outcome regret on (`nauts_drake.negotiation.outcome`), every tick also checks the plan
made `outcome_steps` ticks before: the progress each policy's forecast promised against the
estimated progress made since, and the running outcome regret O (N) is added to every step of
each policy's regret before the negotiation.

With `outcome_model: linucb` the running average gives way to LinUCB's contextual model of
the shortfall (nauts_drake.negotiation.outcome): each pending check also holds the
observation's features at the plan, each check updates the ridge state (A: N x d x d, b: N x
d), and O is the optimistic bound at the current observation, recomputed at each negotiation.

With a V* prior (`ObjectiveConfig.v_prior_weight` > 0) every negotiation is also pulled toward
the trained V*'s weights for the current observation (`prior_v`, a constant of the system, not
state: training fixed it).

State (discrete, in the Context, warm-started across updates): the weights (N, 1/N at first),
V (N x q, zeros at first, or the trained V* of `initial_v`), the regrets (N x T), the plan
(2 T), the plan's time t_p (-1 before the first) and the last negotiation's time. With the
outcome regret, also O (N), the pending checks (`outcome_steps` slots of [t_f, x, y, yaw, u_x,
u_y, the plan's commanded distance, promised (N), followed (N), commanded (N)], t_f = -1 when
empty) and the pose at the previous tick ([t, x, y, yaw]).
Outputs (all from state): `policy_weights` (N), `regrets` (N T, row-major), `local_plan`
(2 T: [v, omega] for steps 1..T from t_p, row-major) and `plan_time` (1: t_p, seconds).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from nauts_drake.negotiation.objectives import NegotiationStep, ObjectiveConfig
from nauts_drake.negotiation.outcome import (
    FEATURE_BLOCKS,
    OUTCOME_MODELS,
    CommandedDistance,
    FollowedShare,
    LinUcbRegret,
    LinUcbStart,
    LinUcbUpdate,
    MadeProgress,
    OutcomeConfig,
    OutcomeFeatures,
    PromisedProgress,
    ShortfallMetres,
    UpdateOutcomeRegret,
)
from nauts_drake.negotiation.regret import ComputeRegret, RegretConfig
from nauts_drake.signals import (
    ESTIMATED_STATE,
    ESTIMATED_STATE_SIZE,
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


def IsNewForecast(times: np.ndarray, plan_time: float) -> bool:
    """Whether the policies' forecast times (N,) are one new set to plan from: made (not the
    predictors' -1 before their first), all at one time, and later than the plan's."""
    return not (times[0] < 0 or np.ptp(times) > 1e-9 or times[0] <= plan_time)


class Negotiator(LeafSystem):
    def __init__(self, policies: list[str], horizon: int, observation_size: int, dt: float,
                 negotiation_period: float, objective: ObjectiveConfig, regret: RegretConfig,
                 goal_reach: float, outcome: OutcomeConfig | None = None,
                 initial_v: np.ndarray | None = None, prior_v: np.ndarray | None = None):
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
        self.outcome = OutcomeConfig() if outcome is None else outcome
        n, t = len(policies), horizon
        if self.outcome.outcome_weight > 0 and not 1 <= self.outcome.outcome_steps <= t:
            raise ValueError(f"outcome_steps must lie in 1 .. {t}, got "
                             f"{self.outcome.outcome_steps}")
        self._forecasts = [{name: self.DeclareVectorInputPort(f"{p}.{name}", size)
                            for name, size in zip(FORECAST_PORTS, (2 * t, 3 * t, 3 * t, 1),
                                                  strict=True)} for p in policies]
        self._observation = self.DeclareVectorInputPort(OBSERVATION, observation_size)
        self._goal = self.DeclareVectorInputPort(RELATIVE_GOAL, 2)
        self._pose = self.DeclareVectorInputPort(ESTIMATED_STATE, ESTIMATED_STATE_SIZE)
        self._weights = self.DeclareDiscreteState(np.full(n, 1.0 / n))
        if initial_v is not None and np.shape(initial_v) != (n, observation_size):
            raise ValueError(f"initial_v must be ({n}, {observation_size}), got "
                             f"{np.shape(initial_v)}")
        self._v = self.DeclareDiscreteState(np.zeros(n * observation_size) if initial_v is None
                                            else np.asarray(initial_v, float).ravel())
        if objective.v_prior_weight > 0 and np.shape(prior_v) != (n, observation_size):
            raise ValueError(f"v_prior_weight > 0 needs prior_v ({n}, {observation_size}), got "
                             f"{None if prior_v is None else np.shape(prior_v)}")
        self._prior_v = None if prior_v is None else np.asarray(prior_v, np.float64)
        self._regrets = self.DeclareDiscreteState(np.zeros(n * t))
        self._plan = self.DeclareDiscreteState(np.zeros(2 * t))
        self._plan_time = self.DeclareDiscreteState([-1.0])
        self._negotiated = self.DeclareDiscreteState([-np.inf])
        self._checks_on = self.outcome.outcome_weight > 0
        self._linucb = self._checks_on and self.outcome.outcome_model == "linucb"
        if self.outcome.outcome_model not in OUTCOME_MODELS:
            raise ValueError(f"outcome_model must be one of {OUTCOME_MODELS}, got "
                             f"{self.outcome.outcome_model!r}")
        if self._checks_on:
            self._outcome = self.DeclareDiscreteState(np.zeros(n))
            features = 1 + FEATURE_BLOCKS if self._linucb else 0
            slots = np.zeros((self.outcome.outcome_steps, 7 + 3 * n + features))
            slots[:, 0] = -1.0
            if self._linucb:
                a, b = LinUcbStart(n)
                self._ucb_a = self.DeclareDiscreteState(a.ravel())
                self._ucb_b = self.DeclareDiscreteState(b.ravel())
            self._pending = self.DeclareDiscreteState(slots.ravel())
            self._previous_pose = self.DeclareDiscreteState([-1.0, 0.0, 0.0, 0.0])
        self.DeclareStateOutputPort(POLICY_WEIGHTS, self._weights)
        self.DeclareStateOutputPort(REGRETS, self._regrets)
        self.DeclareStateOutputPort(LOCAL_PLAN, self._plan)
        self.DeclareStateOutputPort(PLAN_TIME, self._plan_time)
        self.dt = dt
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._Update)

    def ForecastInput(self, policy: str, name: str):
        return self._forecasts[self.policies.index(policy)][name]

    def _Update(self, context: Context, state: DiscreteValues) -> None:
        if self._checks_on:
            self._CheckOutcomes(context, state)
        self._Negotiate(context, state)
        if self._checks_on:
            pose = self._pose.Eval(context)
            state.set_value(self._previous_pose, [context.get_time(), *pose[:3]])

    def _Negotiate(self, context: Context, state: DiscreteValues) -> None:
        n, t = len(self.policies), self.horizon
        times = np.array([f[PREDICTION_TIME].Eval(context)[0] for f in self._forecasts])
        if not IsNewForecast(times, context.get_discrete_state(self._plan_time).value()[0]):
            return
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
        if self._checks_on:
            if self._linucb:
                outcome = self._LinUcbRegret(state, observation)
                state.set_value(self._outcome, outcome)
            else:
                outcome = state.get_value(self._outcome)
            regrets = regrets + self.outcome.outcome_weight * np.asarray(outcome)[:, None]
        weights = context.get_discrete_state(self._weights).value().copy()
        last = context.get_discrete_state(self._negotiated).value()[0]
        now = context.get_time()
        if now - last >= self.negotiation_period - 1e-9:
            V = context.get_discrete_state(self._v).value().reshape(n, -1)
            new_weights, new_v, ok = NegotiationStep(self.objective, weights, V, observation,
                                                     regrets, self._prior_v)
            if ok:
                weights = new_weights
                state.set_value(self._weights, weights)
                state.set_value(self._v, new_v.ravel())
                state.set_value(self._negotiated, [now])
        if np.all(np.isfinite(regrets)):
            state.set_value(self._regrets, regrets.ravel())
        plan = np.einsum("i,itk->tk", weights, actions)
        state.set_value(self._plan, plan.ravel())
        state.set_value(self._plan_time, [times[0]])
        if self._checks_on:
            self._NoteForecast(context, state, times[0], actions, states, goal, plan,
                               observation)

    def _NoteForecast(self, context: Context, state: DiscreteValues, t_f: float,
                      actions: np.ndarray, states: np.ndarray, goal: np.ndarray,
                      plan: np.ndarray, observation: np.ndarray) -> None:
        """A pending check of the plan made from the forecasts of t_f, from the pose then (the
        previous tick's, when it was at t_f)."""
        then = context.get_discrete_state(self._previous_pose).value()
        h = self.outcome.outcome_steps
        if abs(then[0] - t_f) > 1e-6 or not np.all(np.isfinite(then)):
            return
        promised, u = PromisedProgress(states[:, h - 1, :2], goal)
        followed = FollowedShare(actions[:, :h], plan[:h], self.outcome.outcome_similarity)
        slots = state.get_value(self._pending).reshape(h, -1).copy()
        slot = int(round(t_f / self.dt)) % h
        slots[slot] = [t_f, *then[1:4], *u, CommandedDistance(plan[:h], self.dt), *promised,
                       *followed, *CommandedDistance(actions[:, :h], self.dt),
                       *(OutcomeFeatures(observation) if self._linucb else ())]
        state.set_value(self._pending, slots.ravel())

    def _CheckOutcomes(self, context: Context, state: DiscreteValues) -> None:
        """Every pending check whose H steps have passed: the progress made since, against
        what each forecast promised (`UpdateOutcomeRegret`)."""
        n, h = len(self.policies), self.outcome.outcome_steps
        slots = context.get_discrete_state(self._pending).value().reshape(h, -1).copy()
        now = context.get_time()
        due = (slots[:, 0] >= 0) & (now >= slots[:, 0] + h * self.dt - 1e-9)
        if not np.any(due):
            return
        pose = self._pose.Eval(context)
        outcome = context.get_discrete_state(self._outcome).value().copy()
        reach = self.goal_reach * h / self.horizon
        for k in np.flatnonzero(due)[np.argsort(slots[due, 0])]:
            entry = slots[k]
            made = (MadeProgress(entry[1:4], pose, entry[4:6]) if np.all(np.isfinite(pose[:3]))
                    else np.nan)
            promised, followed, commanded = entry[7:7 + 3 * n].reshape(3, n)
            if self._linucb:
                metres = ShortfallMetres(promised, followed, commanded, entry[6], made, reach)
                if metres is not None:
                    self._LinUcbLearn(context, state, entry[7 + 3 * n:], metres / reach,
                                      followed)
            else:
                outcome = UpdateOutcomeRegret(outcome, promised, followed, commanded, entry[6],
                                              made, reach, self.outcome.outcome_decay)
            slots[k, 0] = -1.0
        state.set_value(self._outcome, outcome)
        state.set_value(self._pending, slots.ravel())

    def _LinUcbLearn(self, context: Context, state: DiscreteValues, features: np.ndarray,
                     shortfall: np.ndarray, followed: np.ndarray) -> None:
        n, d = len(self.policies), 1 + FEATURE_BLOCKS
        a = state.get_value(self._ucb_a).reshape(n, d, d)
        b = state.get_value(self._ucb_b).reshape(n, d)
        a, b = LinUcbUpdate(a, b, features, shortfall, followed)
        state.set_value(self._ucb_a, a.ravel())
        state.set_value(self._ucb_b, b.ravel())

    def _LinUcbRegret(self, state: DiscreteValues, observation: np.ndarray) -> np.ndarray:
        n, d = len(self.policies), 1 + FEATURE_BLOCKS
        a = np.asarray(state.get_value(self._ucb_a)).reshape(n, d, d)
        b = np.asarray(state.get_value(self._ucb_b)).reshape(n, d)
        return LinUcbRegret(a, b, OutcomeFeatures(observation), self.outcome.outcome_alpha)
