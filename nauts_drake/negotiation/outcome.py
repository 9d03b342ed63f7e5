"""The outcome regret: what happened after a plan, held against each policy's forecast.

Eq. 2 judges every forecast by itself: a policy that promises fast straight progress has a low
regret whether or not the ground lets the robot make it. The outcome regret closes that loop,
as the paper's multi-armed-bandit framing implies (an arm pays for what its pull returned).
Settings: `OutcomeConfig`; `!Nauts` carries the same fields.

- At each plan (time t_p) the negotiator notes, per policy i, the progress its forecast
  promises H = `outcome_steps` steps ahead, p_i = u . s^i_H (u: the unit goal direction in
  the robot frame at t_p; s^i_H: the forecast displacement at step H, metres), the distance
  its commands drive over those steps, c_i = dt sum_k v^i_k (m), and how closely the blended
  plan it is about to follow matches the policy's own commands,
  kappa_i = exp(-mean_k |a^i_k - a^plan_k|^2 / outcome_similarity^2) (1: the plan is that
  policy's); and the plan's own commanded distance c.
- H steps later it measures the progress actually made, p = u . R(-yaw_p) (xy_now - xy_p)
  (the estimated poses), so the ground's yield eta = p / c (progress per metre commanded),
  and each policy's shortfall: the progress it promised beyond what its own commands would
  have made at that yield, in units of what the horizon reaches in H steps (`reach`):
  e_i = kappa_i * max(0, p_i - eta c_i) / reach.
  A forecast is contradicted when the ground yields less than it said, not when the blend
  drove slower than the policy would have. Only what the plan executed can be contradicted:
  a policy whose commands were not followed (kappa ~ 0) is not judged, as a bandit learns only
  about the arms it pulls. A plan that commands no motion (c ~ 0) is no evidence.
- The outcome regret is the running average O_i <- decay O_i + (1 - decay) e_i (decay:
  `outcome_decay`); the negotiator adds `outcome_weight` x O_i to every step of policy i's
  regret before it negotiates.

`outcome_model: linucb` (issue 37's contextual bandit over the learned parts) replaces the
running average with what the ground *under this view* yielded before: per policy a ridge
regression of its shortfall s_i = max(0, p_i - eta c_i) / reach on the observation's features
x(o) at the plan's time (`OutcomeFeatures`: a constant and the means of 16 equal blocks of o,
for the default 4 x 24 x 32 camera each channel's image in four bands from far to near),
each check weighted by kappa_i, so only the policies the plan followed learn (LinUCB's
partial feedback, Li et al., WWW 2010; ridge 1, no forgetting within a trial):
A_i <- A_i + kappa_i x x^T, b_i <- b_i + kappa_i s_i x. The outcome regret at the current
observation is LinUCB's optimistic (lower) bound on the shortfall,
O_i = max(0, theta_i^T x - alpha sqrt(x^T A_i^-1 x)), theta_i = A_i^-1 b_i (alpha:
`outcome_alpha`): a policy not yet followed on ground like this is not condemned for what it
did elsewhere, and returning to ground seen before recalls it.

`outcome_weight: 0` (the default) is the paper: regrets from the forecasts alone. A non-finite
pose, goal or forecast leaves O as it was (no outcome is evidence of nothing).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np


@dc.dataclass
class OutcomeConfig:
    outcome_weight: float = 0.0
    """Scale of the outcome regret in Eq. 2's units (0: off, the paper). 40 matches the
    progress variant's weight: a policy that promised a whole reach and made nothing then pays
    what being a whole horizon behind costs there."""
    outcome_steps: int = 5
    """H: a forecast is checked this many predictor steps after it was made (1 .. T)."""
    outcome_decay: float = 0.8
    """Memory of the running average per check (one check per predictor step: 0.8 keeps about
    the last five, a second at 5 Hz)."""
    outcome_similarity: float = 0.3
    """Command distance (m/s, rad/s, root mean square over the H steps) at which a policy's
    commands count as followed by exp(-1)."""
    outcome_model: str = "average"
    """"average" (the running average O, above) or "linucb" (the contextual model of the
    shortfall by the observation, above)."""
    outcome_alpha: float = 1.0
    """linucb: the width of the optimism, in standard errors of the ridge estimate."""


OUTCOME_MODELS = ("average", "linucb")
FEATURE_BLOCKS = 16
"""linucb: x(o) is a constant and the means of this many equal blocks of o."""


def FollowedShare(commands: np.ndarray, plan: np.ndarray, similarity: float) -> np.ndarray:
    """kappa (N,): how closely the plan's first H commands (H, 2) match each policy's (N, H, 2)."""
    commands = np.asarray(commands, np.float64)
    gap = np.mean(np.sum((commands - np.asarray(plan, np.float64)[None]) ** 2, axis=2), axis=1)
    return np.exp(-gap / similarity ** 2)


def CommandedDistance(commands: np.ndarray, dt: float) -> np.ndarray:
    """c (...): the distance (m) the forward speeds of commands (..., H, 2) drive in H steps."""
    return dt * np.sum(np.asarray(commands, np.float64)[..., 0], axis=-1)


def PromisedProgress(displacement: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p (N,), u (2,)): each forecast displacement (N, 2) at step H along the unit goal
    direction u (the goal [x, y] in the robot frame at the plan's time)."""
    goal = np.asarray(goal, np.float64)
    distance = float(np.hypot(*goal))
    u = goal / distance if distance > 0 else np.zeros(2)
    return np.asarray(displacement, np.float64) @ u, u


def MadeProgress(pose_then: np.ndarray, pose_now: np.ndarray, u: np.ndarray) -> float:
    """Progress (m) along u (robot frame at `pose_then` = [x, y, yaw, ...]) from then to now."""
    yaw = float(pose_then[2])
    dx, dy = float(pose_now[0] - pose_then[0]), float(pose_now[1] - pose_then[1])
    c, s = math.cos(yaw), math.sin(yaw)
    return float(u[0] * (c * dx + s * dy) + u[1] * (-s * dx + c * dy))


MIN_COMMANDED = 0.05
"""m: a plan that commands less motion over its H steps is no evidence about the ground."""


def ShortfallMetres(promised: np.ndarray, followed: np.ndarray, commanded: np.ndarray,
                    plan_commanded: float, made: float, reach: float) -> np.ndarray | None:
    """s reach (N,): each policy's shortfall in metres, unweighted by kappa (see the module);
    None when any input is not finite, reach is not positive or the plan commanded less than
    MIN_COMMANDED (no evidence)."""
    promised, followed, commanded = (np.asarray(x, np.float64)
                                     for x in (promised, followed, commanded))
    if not (reach > 0 and math.isfinite(made) and plan_commanded >= MIN_COMMANDED
            and all(np.all(np.isfinite(x)) for x in (promised, followed, commanded))):
        return None
    ground_yield = made / plan_commanded
    return np.maximum(0.0, promised - ground_yield * commanded)


def UpdateOutcomeRegret(outcome: np.ndarray, promised: np.ndarray, followed: np.ndarray,
                        commanded: np.ndarray, plan_commanded: float, made: float,
                        reach: float, decay: float) -> np.ndarray:
    """The running average after one check: O <- decay O + (1 - decay) e, e = kappa s (see the
    module). Unchanged when the check is no evidence (`ShortfallMetres` is None)."""
    outcome = np.asarray(outcome, np.float64)
    metres = ShortfallMetres(promised, followed, commanded, plan_commanded, made, reach)
    if metres is None:
        return outcome
    shortfall = np.asarray(followed, np.float64) * metres / reach  # the order of before
    return decay * outcome + (1.0 - decay) * shortfall


def OutcomeFeatures(observation: np.ndarray) -> np.ndarray:
    """x(o) (1 + FEATURE_BLOCKS,): 1 and the means of FEATURE_BLOCKS equal blocks of o."""
    blocks = np.array_split(np.asarray(observation, np.float64), FEATURE_BLOCKS)
    return np.concatenate([[1.0], [float(np.mean(b)) if b.size else 0.0 for b in blocks]])


def LinUcbStart(policies: int) -> tuple[np.ndarray, np.ndarray]:
    """(A (N, d, d) = I, b (N, d) = 0): the ridge regressions before any check."""
    d = 1 + FEATURE_BLOCKS
    return np.repeat(np.eye(d)[None], policies, axis=0), np.zeros((policies, d))


def LinUcbUpdate(a: np.ndarray, b: np.ndarray, features: np.ndarray, shortfall: np.ndarray,
                 followed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One check: A_i += kappa_i x x^T, b_i += kappa_i s_i x (unchanged where kappa or s is
    not finite)."""
    x = np.asarray(features, np.float64)
    weight = np.asarray(followed, np.float64)
    target = np.asarray(shortfall, np.float64)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(weight))
            and np.all(np.isfinite(target))):
        return a, b
    return (a + weight[:, None, None] * np.outer(x, x)[None],
            b + (weight * target)[:, None] * x[None])


def LinUcbRegret(a: np.ndarray, b: np.ndarray, features: np.ndarray, alpha: float
                 ) -> np.ndarray:
    """O (N,) at features x: max(0, theta_i^T x - alpha sqrt(x^T A_i^-1 x))."""
    x = np.asarray(features, np.float64)
    solved = np.linalg.solve(a, np.stack([b, np.broadcast_to(x, b.shape)], axis=-1))
    estimate = solved[..., 0] @ x
    width = np.sqrt(np.maximum(solved[..., 1] @ x, 0.0))
    return np.maximum(0.0, estimate - alpha * width)
