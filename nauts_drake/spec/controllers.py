"""The controller blocks of this project's own (GoToGoal, NAUTS) and the utility blocks.

Every controller block honours the port contract (`nauts_drake.control.contract`); the YAML names
one by its class, `controller: !Nauts {...}`. The baselines' configs are in
`nauts_drake.spec.baselines`, the privileged demonstrators' in `nauts_drake.spec.demonstrators`.
Each config checks its own ranges (`Problems`); the names NAUTS's `objective` and `regret` accept
come from the negotiation package's own registries.
"""

import dataclasses as dc

from nauts_drake.negotiation.objectives import OBJECTIVES
from nauts_drake.negotiation.outcome import OUTCOME_MODELS
from nauts_drake.negotiation.regret import VARIANTS
from nauts_drake.spec.checks import Problem, Problems
from nauts_drake.spec.registry import RegisterBlock


@RegisterBlock("controller", "nauts_drake.control.go_to_goal:AddGoToGoalController")
@dc.dataclass
class GoToGoal:
    """Heading-proportional pursuit of the goal, using only `estimated_state` and `goal`."""

    period: float = 0.1
    """Control update period, seconds."""
    cruise_speed: float = 0.8
    """Forward speed far from the goal when heading straight at it, m/s."""
    heading_gain: float = 1.5
    """omega = heading_gain * heading error (rad/s per rad), then clipped."""
    max_yaw_rate: float = 1.0
    """Clip on the commanded yaw rate, rad/s."""
    turn_in_place_angle: float = 1.2
    """Above this |heading error| (rad) the block turns in place (v = 0)."""
    slow_radius: float = 2.0
    """Speed ramps down linearly inside this distance to the goal, metres."""
    min_speed: float = 0.2
    """Speed floor while approaching (so the robot does not stall before the goal), m/s."""
    stop_radius: float = 0.3
    """Within this distance of the goal the block commands zero twist, metres."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Positive(self, "cruise_speed", "heading_gain", "max_yaw_rate",
                          "turn_in_place_angle")
        problems.NonNegative(self, "slow_radius", "min_speed", "stop_radius")
        return problems


POLICY_NAMES = ("MaxSpeed", "ObstacleAvoidance", "MinSteering", "AdaptiveManeuvers", "NoBias")
"""The five navigation policies (each a demonstrator's tag and a shipped model's name)."""
SHIPPED_POLICY_MODELS = [f"models/policies/{name}.npz" for name in POLICY_NAMES]


FORECASTS = ("batched", "separate")
V_STARTS = ("zero", "trained")
PRECISIONS = ("float32", "float64")


@RegisterBlock("controller", "nauts_drake.control.nauts:AddNautsController",
               reads_camera=True)
@dc.dataclass
class Nauts:
    """NAUTS: per-policy GP forecasts, negotiated weights, the blended plan followed.

    nauts_drake.control.nauts builds it: one GP predictor per policy model, the negotiator, the
    plan follower. Paper defaults where the paper gives them."""

    policies: list[str] = dc.field(default_factory=lambda: list(SHIPPED_POLICY_MODELS))
    """Policy model files (absolute, or relative: see nauts_drake.shipped.ModelPathResolver)."""
    objective: str = "paper"
    """A name of `nauts_drake.negotiation.objectives.OBJECTIVES` (paper, paper_normalize,
    hedge, uniform (w = 1/N: negotiation off), simplex_qp, terrain_softmax). The default is
    the ablation's best by fewest failures, then time, over both test scenarios, and again
    the best by score on the benchmark's `dev` suite (docs/nauts.md): the paper's own setting.
    `objective: hedge, regret: progress` is the one that adapts to the terrain."""
    regret: str = "paper"
    """Eq. 2 variant, a name of `nauts_drake.negotiation.regret.VARIANTS` (paper, progress,
    uncertainty, progress_uncertainty)."""
    horizon: int = 9
    """T, steps forecast (paper: 9); must match the model files."""
    dt: float = 0.2
    """Forecast step and predictor period, seconds (paper: 5 Hz); must match the models."""
    negotiation_period: float = 0.2
    """Seconds between negotiations of the weights (paper: about 4 s)."""
    period: float = 0.05
    """Plan-follower update period, seconds."""
    lambda3: float = 1.0
    """paper objectives: weight of the regret fit (paper: 1)."""
    lambda4: float = 0.1
    """paper objectives: weight of the exploration norm (paper: 0.1)."""
    discount: float = 0.8
    """Discount of the excess regret over the horizon (hedge, simplex_qp, terrain_softmax)."""
    temperature: float = 0.5
    """hedge: tau as a fraction of the excess-regret spread."""
    uniform_mix: float = 0.05
    """hedge: share spread uniformly after each step."""
    mu: float = 1.0
    """simplex_qp: pull toward uniform weights, a multiple of the excess-regret spread."""
    w_min: float = 0.02
    """simplex_qp: floor of every weight."""
    learning_rate: float = 5.0
    """terrain_softmax: mirror-descent step."""
    angle_cap: float = 10.0
    """Eq. 2: cap of the angle term."""
    progress_weight: float = 40.0
    """Eq. 2 progress variants: weight of the progress shortfall (a fraction of the horizon's
    reach). 40 puts being a whole horizon behind on the scale of Eq. 2's effort term, which
    reaches 36 (m/s)^2 at k = T = 9 for 1 m/s; at 1 the effort term decides alone and the
    slowest policy always wins (docs/nauts.md)."""
    uncertainty_weight: float = 1.0
    """Eq. 2 uncertainty variants: weight of the planar variance, 1/m^2."""
    v_start: str = "zero"
    """The negotiator's V before the first negotiation: "zero" (V = 0, the first negotiation
    starts cold from w = 1/N) or "trained" (V* of Eq. 3 from `v_file`, `nauts-drake
    train-negotiation`). Only the objectives that keep V (paper, paper_normalize) read it."""
    v_file: str = "models/policies/negotiation.npz"
    """The negotiation file of `v_start: trained` (absolute, or relative to the working
    directory or the project); its policies must be `policies`, in that order."""
    v_prior_weight: float = 0.0
    """The V* prior (issue 37; objectives paper and paper_normalize): kappa, the pull of every
    negotiation toward the weights of the trained V* (`v_file`) for the current observation,
    p = V* o / sum(V* o), in units of one policy's regret fit after the regrets are divided by
    their largest (a_i <= T = 9). 0: the paper, bit for bit. It keeps V near V* along the
    observation, which `v_start: trained` alone does not (Alg. 1 reaches the same weights from
    any start, docs/nauts.md)."""
    outcome_weight: float = 0.0
    """The outcome regret (nauts_drake.negotiation.outcome): what the ground yielded after each
    plan, held against the progress each followed forecast promised, added to Eq. 2 at this
    scale (0: off, the paper; 40: the progress variant's scale)."""
    outcome_steps: int = 5
    """Outcome regret: a plan is checked this many forecast steps after it was made (1 .. T)."""
    outcome_decay: float = 0.8
    """Outcome regret: memory of its running average, per check (in [0, 1))."""
    outcome_similarity: float = 0.3
    """Outcome regret: command distance (m/s, rad/s) at which a policy counts as followed by
    exp(-1)."""
    outcome_model: str = "average"
    """Outcome regret: "average" (a running average of the shortfall, as above) or "linucb"
    (issue 37's contextual bandit: per policy a ridge model of the shortfall by the
    observation's features, learned only from the plans that followed that policy, and
    LinUCB's optimistic bound at the current observation; nauts_drake.negotiation.outcome)."""
    outcome_alpha: float = 1.0
    """Outcome regret, linucb: the optimism's width in standard errors."""
    forecasts: str = "batched"
    """"batched": the N policies' forecasts in one evaluation of one system (`nauts.predictors`,
    nauts_drake.prediction.batched; 12x faster than separate in float32); "separate": one
    `GpPredictor` system per policy (`nauts.predictor.<policy>`), the default before issue 18.
    Batched float32 became the default on 50 paired trials against separate float64: failures
    8 against 7 (exact McNemar p = 1.0), paired TT difference -0.01 s [-0.15, 0.10]
    (docs/performance.md#throughput)."""
    precision: str = "float32"
    """Floating point of the forecasts' kernel: "float32" (the readout stays float64; the gap to
    float64 is in nauts_drake.prediction.batched) or "float64" (the training code's
    arithmetic)."""
    fastmath: bool = False
    """Batched forecasts: compile the kernel with numba's fastmath, as before issue 33 (about 8 %
    faster forecasts; the trajectory then depends on the CPU: docs/benchmark.md, "The same
    trajectory on any CPU"). Off: the same bits on any x86-64 CPU."""

    def ModelFields(self) -> list[str]:
        return ["policies", *(["v_file"] if self.ReadsVFile() else [])]

    def ReadsVFile(self) -> bool:
        return self.v_start == "trained" or self.v_prior_weight > 0

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.OneOf(self, "forecasts", FORECASTS)
        problems.OneOf(self, "precision", PRECISIONS)
        problems.OneOf(self, "objective", tuple(OBJECTIVES))
        problems.OneOf(self, "regret", tuple(VARIANTS))
        problems.Need(len(self.policies) >= 1, "policies", "must name at least one model file")
        problems.Positive(self, "dt", "temperature", "mu", "learning_rate", "lambda3")
        problems.Need(self.horizon >= 1, "horizon", f"must be >= 1, got {self.horizon}")
        problems.Need(0 < self.discount <= 1, "discount",
                      f"must lie in (0, 1], got {self.discount}")
        problems.Need(0 <= self.uniform_mix < 1, "uniform_mix",
                      f"must lie in [0, 1), got {self.uniform_mix}")
        problems.OneOf(self, "v_start", V_STARTS)
        problems.Need(self.v_start == "zero" or self.objective in ("paper", "paper_normalize"),
                      "v_start", f"trained needs objective paper or paper_normalize (the ones "
                      f"that keep V), got objective {self.objective}")
        problems.NonNegative(self, "outcome_weight", "v_prior_weight")
        problems.Need(self.v_prior_weight == 0 or self.objective in ("paper", "paper_normalize"),
                      "v_prior_weight", f"> 0 needs objective paper or paper_normalize (the "
                      f"ones that keep V), got objective {self.objective}")
        problems.Positive(self, "outcome_similarity")
        problems.OneOf(self, "outcome_model", OUTCOME_MODELS)
        problems.NonNegative(self, "outcome_alpha")
        problems.Need(1 <= self.outcome_steps <= self.horizon, "outcome_steps",
                      f"must lie in 1 .. horizon = {self.horizon}, got {self.outcome_steps}")
        problems.Need(0 <= self.outcome_decay < 1, "outcome_decay",
                      f"must lie in [0, 1), got {self.outcome_decay}")
        n = len(self.policies)
        problems.Need(0 <= self.w_min < 1 / max(n, 1), "w_min",
                      f"must lie in [0, 1/N) for N = {n} policies, got {self.w_min}")
        return problems


@RegisterBlock("controller", "nauts_drake.control.random_explorer:AddRandomExplorer",
               fixed_speed=True)
@dc.dataclass
class RandomExplorer:
    """Random steering at a fixed speed: BADGR's data-collection policy (not a controller to
    compare; nauts_drake.control.random_explorer)."""

    period: float = 0.1
    """Control update period, seconds."""
    speed: float = 0.8
    """The fixed forward speed, m/s."""
    max_yaw_rate: float = 1.0
    """Random yaw rates are drawn in +-max_yaw_rate, rad/s."""
    segment: list[float] = dc.field(default_factory=lambda: [1.0, 3.0])
    """Each yaw rate is held for a duration drawn in [min, max], seconds."""
    goal_bias: float = 0.3
    """Probability that a draw turns toward the goal instead."""


@dc.dataclass
class TwistSegment:
    """One piece of a scripted twist sequence: hold [v, omega] for `duration` seconds."""

    duration: float = 1.0
    v: float = 0.0
    omega: float = 0.0


@RegisterBlock("controller", "nauts_drake.control.scripted_twist:AddScriptedTwistController")
@dc.dataclass
class ScriptedTwist:
    """A timed sequence of twists (open loop; for tests and demos). Zero twist after the end."""

    period: float = 0.05
    segments: list[TwistSegment] = dc.field(
        default_factory=lambda: [TwistSegment(duration=5.0, v=0.8, omega=0.0)])
