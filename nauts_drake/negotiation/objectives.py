"""Negotiation objectives: from the policies' regrets to their weights, each selectable by name.

The negotiator (`nauts_drake.control.negotiator`) calls `NegotiationStep` once per
negotiation with the state it keeps in its Context -- the previous weights w_prev (N,) and the
paper's V (N, q) -- the observation o (q,) and the regrets r (N, T) of the current forecasts
(Eq. 2 or a variant, `nauts_drake.negotiation.regret`). Objectives (`ObjectiveConfig.name`):

- `paper`: Eq. 4 by Alg. 1 as printed with the constraint sum w = 1 restored (`lagrange`),
  warm-started from V (`nauts_drake.negotiation.solver.Solve`). Faithful; what it does is in
  docs/negotiation.md (the lowest-regret policy can get weight 0).
- `paper_normalize`: the printed closed form, V rescaled so that the weights sum to one.
  Both take a V* prior (`v_prior_weight` > 0, issue 37): Eq. 4 plus kappa lambda3 max|r|^2
  |w - p|^2 with p = V* o normalized (`PriorWeights`; the solver's `prior`), so the weights on
  unseen ground start from what training learned about similar observations and the online
  regrets move them from there (0: the paper, bit for bit).
- `hedge`: exponential weights over the discounted excess regret
  R_i = sum_k beta^(k-1) (r[i, k] - r*_k),  r*_k = min_i r[i, k]:
  w ∝ w_prev * exp(-R / tau), then mixed with the uniform share gamma / N. It is the
  KL-proximal step argmin_w <w, R> + tau KL(w || w_prev) on the simplex (closed form, O(N)):
  every weight stays positive, lower regret always weighs more, and w_prev carries what earlier
  negotiations learned. tau = `temperature` x the spread max R - min R (so the step is
  scale-free: Eq. 2's effort term sets the regret's scale), floored at `min_temperature`.
- `simplex_qp`: argmin_w <w, R> + (mu / 2) |w - 1/N|^2 s.t. sum w = 1, w >= w_min, in closed
  form: w_i = max(w_min, 1/N + (nu - R_i) / mu) with nu found by bisection; mu = `mu` x the
  spread of R. Memoryless (each negotiation from the uniform centre).
- `terrain_softmax`: the paper's idea of V mapping the observation to weights, made convex:
  w = softmax(V o / |o|); after each negotiation one mirror-descent step on <w, R> / spread,
  V <- V - eta * (w * (R - <w, R>)) (o / |o|)^T, so V learns which policies do well on which
  observations.

Every objective returns finite weights on the simplex; a non-finite regret or observation
leaves the state and the weights as they were (the caller keeps its plan finite).
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable

import numpy as np

StepResult = tuple[np.ndarray, np.ndarray, bool]
"""(weights (N,), V (N, q), ok)."""


@dc.dataclass(frozen=True)
class Objective:
    """One registered negotiation objective: `step(config, w_prev, V, o, r) -> StepResult`,
    called with finite inputs and N >= 2 policies."""

    name: str
    step: Callable[..., StepResult]
    uses_v: bool
    """Whether it keeps the paper's V in the negotiator's state (else V stays as it was)."""


OBJECTIVES: dict[str, Objective] = {}
"""The negotiation objectives by name, in registration order: the one list every other place
(the `!Nauts` config's check, the benchmarks) reads."""


def RegisterObjective(name: str, uses_v: bool = False
                      ) -> Callable[[Callable[..., StepResult]], Callable[..., StepResult]]:
    """Function decorator: registers a negotiation step under `name`."""
    def register(step: Callable[..., StepResult]) -> Callable[..., StepResult]:
        if name in OBJECTIVES:
            raise ValueError(f"negotiation objective {name!r} is registered twice")
        OBJECTIVES[name] = Objective(name, step, uses_v)
        return step
    return register


PRIOR_OBJECTIVES = ("paper", "paper_normalize")
"""The objectives that take a V* prior (`v_prior_weight`)."""


@dc.dataclass
class ObjectiveConfig:
    name: str = "hedge"
    """One of OBJECTIVES."""
    discount: float = 0.8
    """beta of the excess regret over the horizon (1 weighs every step alike)."""
    temperature: float = 0.5
    """hedge: tau as a fraction of the excess-regret spread."""
    min_temperature: float = 1e-3
    """hedge: tau's floor (regret units)."""
    uniform_mix: float = 0.05
    """hedge: gamma, the share spread uniformly after each step (keeps every policy alive)."""
    mu: float = 1.0
    """simplex_qp: the pull toward uniform, as a multiple of the excess-regret spread."""
    w_min: float = 0.02
    """simplex_qp: the floor of every weight (needs N w_min <= 1)."""
    learning_rate: float = 5.0
    """terrain_softmax: eta, the mirror-descent step (logits move by at most about eta / N per
    negotiation: the gradient is w (R - <w, R>) / spread)."""
    lambda3: float = 1.0
    """paper: weight of the regret fit (paper: 1)."""
    lambda4: float = 0.1
    """paper: weight of the exploration norm (paper: 0.1)."""
    v_prior_weight: float = 0.0
    """paper, paper_normalize: kappa, the pull toward the trained V*'s weights (the solver's
    `prior`; 0 = off, the paper)."""

    def __post_init__(self):
        if self.name not in OBJECTIVES:
            raise ValueError(f"negotiation objective must be one of {tuple(OBJECTIVES)}, got "
                             f"{self.name!r}")
        for field, low in (("temperature", 0.0), ("min_temperature", 0.0), ("mu", 0.0),
                           ("learning_rate", 0.0), ("lambda3", 0.0)):
            if not getattr(self, field) > low:
                raise ValueError(f"{field} must be > {low}, got {getattr(self, field)}")
        if not (0.0 < self.discount <= 1.0):
            raise ValueError(f"discount must be in (0, 1], got {self.discount}")
        if not (0.0 <= self.uniform_mix < 1.0):
            raise ValueError(f"uniform_mix must be in [0, 1), got {self.uniform_mix}")
        if not self.v_prior_weight >= 0.0 or (self.v_prior_weight > 0.0
                                              and self.name not in PRIOR_OBJECTIVES):
            raise ValueError(f"v_prior_weight must be >= 0, and > 0 only with "
                             f"{' or '.join(PRIOR_OBJECTIVES)}, got {self.v_prior_weight} "
                             f"with {self.name}")
        if not (0.0 <= self.w_min < 1.0) or not self.lambda4 >= 0.0:
            raise ValueError(f"need 0 <= w_min < 1 and lambda4 >= 0, got w_min={self.w_min}, "
                             f"lambda4={self.lambda4}")

    @property
    def uses_v(self) -> bool:
        return OBJECTIVES[self.name].uses_v


def ExcessRegret(r: np.ndarray, discount: float) -> np.ndarray:
    """R (N,): the discounted sum over the horizon of each policy's regret above the best."""
    r = np.asarray(r, np.float64)
    return ((r - r.min(axis=0)) * discount ** np.arange(r.shape[1])).sum(axis=1)


def HedgeWeights(w_prev: np.ndarray, excess: np.ndarray, temperature: float,
                 min_temperature: float, uniform_mix: float) -> np.ndarray:
    n = len(excess)
    tau = max(temperature * float(np.ptp(excess)), min_temperature)
    logits = np.log(np.maximum(w_prev, 1e-300)) - (excess - excess.min()) / tau
    w = np.exp(logits - logits.max())
    w /= w.sum()
    return (1.0 - uniform_mix) * w + uniform_mix / n


def SimplexQpWeights(excess: np.ndarray, mu: float, w_min: float) -> np.ndarray:
    n = len(excess)
    if n * w_min > 1.0:
        raise ValueError(f"simplex_qp: N w_min = {n * w_min:g} > 1 is infeasible")
    scale = mu * max(float(np.ptp(excess)), 1e-12)

    def weights(nu: float) -> np.ndarray:
        return np.maximum(w_min, 1.0 / n + (nu - excess) / scale)

    # sum(weights(nu)) rises monotonically in nu; bracket the root, then bisect.
    low, high = float(excess.min()) - scale, float(excess.max()) + scale
    for _ in range(100):
        mid = 0.5 * (low + high)
        if weights(mid).sum() > 1.0:
            high = mid
        else:
            low = mid
    w = weights(0.5 * (low + high))
    return w / w.sum()


def Softmax(logits: np.ndarray) -> np.ndarray:
    w = np.exp(logits - logits.max())
    return w / w.sum()


def NegotiationStep(config: ObjectiveConfig, w_prev: np.ndarray, V: np.ndarray,
                    o: np.ndarray, r: np.ndarray, prior_v: np.ndarray | None = None
                    ) -> StepResult:
    """One negotiation: (weights (N,), V (N, q), ok). Not ok: a non-finite input or a failed
    solve; then the previous weights and V come back unchanged. `prior_v` (N, q): the trained
    V* that `v_prior_weight` > 0 pulls the weights toward (read only then)."""
    o = np.asarray(o, np.float64)
    r = np.asarray(r, np.float64)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(o))):
        return w_prev, V, False
    if r.shape[0] == 1:
        return np.ones(1), V, True
    if config.v_prior_weight > 0.0:
        if prior_v is None:
            raise ValueError("v_prior_weight > 0 needs the trained V* (prior_v)")
        return OBJECTIVES[config.name].step(config, w_prev, V, o, r,
                                            prior=PriorWeights(prior_v, o))
    return OBJECTIVES[config.name].step(config, w_prev, V, o, r)


def PriorWeights(prior_v: np.ndarray, o: np.ndarray) -> np.ndarray:
    """The prior's weights for observation `o`: p = V* o / sum(V* o) (Eq. 3's V* sums to one on
    its training observations, about one elsewhere); uniform when that sum is not positive or
    not finite."""
    w = np.asarray(prior_v, np.float64) @ np.asarray(o, np.float64)
    total = float(w.sum())
    if not (np.all(np.isfinite(w)) and total > 1e-12):
        return np.full(w.shape[0], 1.0 / w.shape[0])
    return w / total


def _Alg1(config: ObjectiveConfig, w_prev: np.ndarray, V: np.ndarray, o: np.ndarray,
          r: np.ndarray, constraint: str, prior: np.ndarray | None) -> StepResult:
    # Imported here: the objectives' names are read when a spec loads, the solver (scipy,
    # osqp) only when a paper objective negotiates.
    from nauts_drake.negotiation.solver import NegotiationConfig, Solve

    solved = Solve(o, r, V0=V if np.any(V) else None,
                   config=NegotiationConfig(solver="alg1", constraint=constraint,
                                            lambda3=config.lambda3, lambda4=config.lambda4,
                                            prior=config.v_prior_weight),
                   fallback_weights=w_prev, prior_weights=prior)
    return (solved.weights, solved.V, True) if solved.ok else (w_prev, V, False)


@RegisterObjective("paper", uses_v=True)
def PaperStep(config, w_prev, V, o, r, prior=None) -> StepResult:
    """Eq. 4 by Alg. 1 with the constraint restored (`lagrange`), warm-started from V; with
    `prior` (N,) weights, pulled toward them by `v_prior_weight`."""
    return _Alg1(config, w_prev, V, o, r, "lagrange", prior)


@RegisterObjective("paper_normalize", uses_v=True)
def PaperNormalizeStep(config, w_prev, V, o, r, prior=None) -> StepResult:
    """Alg. 1's printed closed form, V rescaled so that the weights sum to one."""
    return _Alg1(config, w_prev, V, o, r, "normalize", prior)


@RegisterObjective("hedge")
def HedgeStep(config, w_prev, V, o, r) -> StepResult:
    excess = ExcessRegret(r, config.discount)
    return HedgeWeights(w_prev, excess, config.temperature, config.min_temperature,
                        config.uniform_mix), V, True


@RegisterObjective("uniform")
def UniformStep(config, w_prev, V, o, r) -> StepResult:
    """Negotiation off: w = 1/N always (the reference row that tells negotiation from
    averaging the forecasts)."""
    return np.full(len(w_prev), 1.0 / len(w_prev)), V, True


@RegisterObjective("simplex_qp")
def SimplexQpStep(config, w_prev, V, o, r) -> StepResult:
    return SimplexQpWeights(ExcessRegret(r, config.discount), config.mu, config.w_min), V, True


@RegisterObjective("terrain_softmax", uses_v=True)
def TerrainSoftmaxStep(config, w_prev, V, o, r) -> StepResult:
    excess = ExcessRegret(r, config.discount)
    norm = float(np.linalg.norm(o))
    unit = o / norm if norm > 0 else o
    w = Softmax(V @ unit)
    spread = max(float(np.ptp(excess)), 1e-12)
    gradient = w * (excess - w @ excess) / spread
    V = V - config.learning_rate * np.outer(gradient, unit)
    return Softmax(V @ unit), V, True
