"""Regret of each policy's forecast (Eq. 2 of Siva et al., IROS 2022), vectorized.

For policy ``i`` at horizon step ``k`` (``k = 1 .. T``, the first *predicted* step is ``k = 1``)::

    r[i, k] = angle(g, s[i, k]) + sum_{j = 1..k} (k - j) * |a[i, j]|^2

    angle(g, s) = |g| |s| / (g . s) - 1          (= 1 / cos(angle between g and s) - 1)

This is the paper's Eq. 2 with its indices moved onto the forecast horizon: the paper writes the
effort sum as ``sum_{k = t-T}^{t} (t - k) a_k^T a_k`` for the regret at time ``t``; inside a
horizon of ``T`` steps the lower limit ``t - T`` is the first step of the horizon, so at step
``k`` the sum runs over ``j = 1 .. k`` with weight ``k - j`` (the current step's own command has
weight 0, the earliest command the largest). Array index ``k - 1`` holds step ``k``.

Frames and units
    * ``goal`` ``g``: the relative goal, planar ``[x, y]`` in the robot frame at the time of the
      forecast (x forward, y left), metres. Clipping its length to what the horizon can reach is
      the caller's job (see DESIGN.md).
    * ``displacements`` ``s``: predicted displacement from the current pose, robot frame at the
      time of the forecast, metres; ``[dx, dy]`` or ``[dx, dy, dyaw]`` (the yaw is ignored).
    * ``actions`` ``a``: predicted commands ``[v, omega]`` in m/s and rad/s. The effort
      ``|a|^2 = v^2 + omega^2`` adds m^2/s^2 and rad^2/s^2 as the paper does (no unit scaling).
    * regret: dimensionless in the angle term; the effort term carries the paper's mixed units.

The angle term is undefined or negative when ``g . s <= 0`` (heading away or sideways) and
undefined when ``s ~ 0`` (no motion); there, and wherever it exceeds the cap, it takes the value
``RegretConfig.angle_cap``, which makes it continuous in the heading angle (it rises to the cap
as the angle approaches 90 degrees and stays there). When the goal itself is within
``min_goal_distance`` the angle term is 0 (there is no direction left to err in).

Variants (named, never applied silently; ``RegretConfig.variant``):
    * ``"paper"``: Eq. 2 exactly as above (default).
    * ``"progress"``: adds ``progress_weight * max(0, k/T - (g . s_k) / |g|^2)``, the fraction of
      the scheduled progress along the goal direction not achieved by step ``k``. Eq. 2 alone
      rewards slow, small commands (low effort, same angle term); this term counters that.
    * ``"uncertainty"``: adds ``uncertainty_weight * (var_x + var_y)`` at each step, the
      predictive variance of the planar displacement (m^2) from the policy's GP; requires the
      ``variance`` argument.
    * ``"progress_uncertainty"``: both additions.

Non-finite inputs are not hidden: a NaN or Inf in a policy's actions up to step ``k``, in its
displacement at step ``k`` or in the goal makes ``r[i, k]`` NaN; the negotiation solver then
reports ``invalid_input`` instead of producing weights from it.
"""

from dataclasses import dataclass

import numpy as np

VARIANTS = ("paper", "progress", "uncertainty", "progress_uncertainty")


@dataclass
class RegretConfig:
    """Settings of the regret (Eq. 2). Plain fields so ``yaml_load_typed`` can read it."""

    variant: str = "paper"
    """One of ``VARIANTS``; ``"paper"`` is Eq. 2 as published."""

    angle_cap: float = 10.0
    """Maximum of the angle term (dimensionless). 10 is reached at about 84.8 degrees off the
    goal direction; it is also the value when heading away (g . s <= 0) or not moving."""

    min_displacement: float = 1e-3
    """Displacements shorter than this (m) count as "not moving": the angle term is capped."""

    min_goal_distance: float = 1e-3
    """Goals closer than this (m) count as reached: the angle term (and progress term) is 0."""

    progress_weight: float = 1.0
    """Weight of the progress shortfall (variants with ``progress``), dimensionless."""

    uncertainty_weight: float = 1.0
    """Weight of the planar displacement variance (variants with ``uncertainty``), 1/m^2."""


def ComputeRegret(
    actions: np.ndarray,
    displacements: np.ndarray,
    goal: np.ndarray,
    config: RegretConfig | None = None,
    variance: np.ndarray | None = None,
) -> np.ndarray:
    """Regret ``r`` (N x T) of N policies' forecasts over a horizon of T steps.

    Args:
        actions: (N, T, 2) predicted commands ``[v, omega]`` (m/s, rad/s), step k at index k-1.
        displacements: (N, T, 2) or (N, T, 3) predicted displacement from now in the current
            robot frame, ``[dx, dy(, dyaw)]`` (m, m, rad); only ``dx, dy`` are used.
        goal: (2,) relative goal ``[x, y]`` in the current robot frame (m).
        config: the variant and its constants; ``RegretConfig()`` when omitted.
        variance: (N, T) or (N, T, D >= 2) predictive variance of the displacement (m^2; with
            D >= 2 only the first two components, x and y, are summed). Required by the
            ``uncertainty`` variants and refused by the others.

    Returns:
        (N, T) regrets, float64: ``>= 0`` for finite inputs, NaN where an input was not finite.

    Raises:
        ValueError: on a wrong shape, an unknown variant, or ``variance`` given to (or missing
            from) a variant that does not (or does) use it.
    """
    config = RegretConfig() if config is None else config
    if config.variant not in VARIANTS:
        raise ValueError(f"unknown regret variant {config.variant!r}; expected one of {VARIANTS}")
    a = np.asarray(actions, dtype=np.float64)
    s = np.asarray(displacements, dtype=np.float64)
    g = np.asarray(goal, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != 2:
        raise ValueError(f"actions must be (N, T, 2), got {a.shape}")
    n, t = a.shape[:2]
    if s.ndim != 3 or s.shape[:2] != (n, t) or s.shape[2] not in (2, 3):
        raise ValueError(f"displacements must be ({n}, {t}, 2 or 3), got {s.shape}")
    if g.shape != (2,):
        raise ValueError(f"goal must be (2,), got {g.shape}")
    uses_variance = config.variant in ("uncertainty", "progress_uncertainty")
    if uses_variance and variance is None:
        raise ValueError(f"regret variant {config.variant!r} needs the variance argument")
    if not uses_variance and variance is not None:
        raise ValueError(
            f"regret variant {config.variant!r} does not use variance; choose an 'uncertainty' "
            "variant to include it"
        )

    s_xy = s[:, :, :2]
    regret = _angle_term(g, s_xy, config) + _effort_term(a)
    if config.variant in ("progress", "progress_uncertainty"):
        regret = regret + config.progress_weight * _progress_shortfall(g, s_xy, config)
    if uses_variance:
        regret = regret + config.uncertainty_weight * _planar_variance(variance, n, t)

    # Make non-finite inputs visible as NaN (caps and maxima must not swallow them).
    bad_action_so_far = np.cumsum(~np.isfinite(a).all(axis=2), axis=1) > 0
    bad = bad_action_so_far | ~np.isfinite(s_xy).all(axis=2)
    if not np.isfinite(g).all():
        bad[:] = True
    regret[bad] = np.nan
    return regret


def _angle_term(g: np.ndarray, s_xy: np.ndarray, config: RegretConfig) -> np.ndarray:
    """``|g||s| / (g.s) - 1``, capped at ``config.angle_cap``; 0 when the goal is reached."""
    g_norm = float(np.hypot(g[0], g[1]))
    if g_norm < config.min_goal_distance:
        return np.zeros(s_xy.shape[:2])
    dot = s_xy @ g
    s_norm = np.hypot(s_xy[..., 0], s_xy[..., 1])
    valid = (dot > 0.0) & (s_norm >= config.min_displacement)
    with np.errstate(divide="ignore", invalid="ignore"):
        raw = g_norm * s_norm / np.where(valid, dot, 1.0) - 1.0
    # Cauchy-Schwarz keeps raw >= 0; clip the rounding below 0.
    return np.where(valid, np.clip(raw, 0.0, config.angle_cap), config.angle_cap)


def _effort_term(a: np.ndarray) -> np.ndarray:
    """``sum_{j<=k} (k - j) |a_j|^2`` for every k, in O(T) via ``k * C_k - D_k``."""
    effort = np.einsum("ntc,ntc->nt", a, a)
    steps = np.arange(1, a.shape[1] + 1, dtype=np.float64)
    return steps * np.cumsum(effort, axis=1) - np.cumsum(steps * effort, axis=1)


def _progress_shortfall(g: np.ndarray, s_xy: np.ndarray, config: RegretConfig) -> np.ndarray:
    """``max(0, k/T - (g.s_k)/|g|^2)``: scheduled progress fraction not achieved by step k."""
    g_sq = float(g @ g)
    t = s_xy.shape[1]
    if np.sqrt(g_sq) < config.min_goal_distance:
        return np.zeros(s_xy.shape[:2])
    schedule = np.arange(1, t + 1, dtype=np.float64) / t
    return np.maximum(0.0, schedule - (s_xy @ g) / g_sq)


def _planar_variance(variance: np.ndarray | None, n: int, t: int) -> np.ndarray:
    """The x + y displacement variance as an (N, T) array (m^2)."""
    v = np.asarray(variance, dtype=np.float64)
    if v.shape == (n, t):
        return v
    if v.ndim == 3 and v.shape[:2] == (n, t) and v.shape[2] >= 2:
        return v[:, :, 0] + v[:, :, 1]
    raise ValueError(f"variance must be ({n}, {t}) or ({n}, {t}, D>=2), got {v.shape}")
