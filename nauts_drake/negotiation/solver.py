"""Negotiation solvers for Eq. 4: the paper's Alg. 1 (closed form) and an OSQP variant with a floor.

Both solvers run the paper's reweighting loop (Alg. 1, steps 6-9). At each iteration the
exploration norm is replaced by a ridge whose weight comes from the current V::

    rho = lambda4 / (2 ||V||_E)                                     (Alg. 1's Q = I / (2 ||V||_E))
    V  <- argmin_V  lambda3 * sum_i sum_k (r*_k - (o^T v^i) r[i,k])^2 + (rho / 2) ||V||_F^2
          s.t. sum_i o^T v^i = 1                                    (the reweighted subproblem)

The paper's closed form (its Eq. after Alg. 1, with the outer product ``o o^T`` where it prints
``o^T o``) is ``v^i = (rho I + 2 lambda3 a_i o o^T)^-1 2 lambda3 b_i o``; here the constraint it
drops is restored with a Lagrange multiplier ``mu``::

    v^i = (rho I + 2 lambda3 a_i o o^T)^-1 (2 lambda3 b_i + mu) o
        = (2 lambda3 b_i + mu) / (rho + 2 lambda3 a_i |o|^2) * o                (Sherman-Morrison)

with ``a_i = sum_k r[i,k]^2``, ``b_i = sum_k r*_k r[i,k]``. Every row is a multiple of ``o``, so
the solve reduces to one scalar per policy, ``w_i = o^T v^i = (b_i + m) / (a_i + gamma)`` with
``gamma = rho / (2 lambda3 |o|^2)`` and ``m`` fixed by ``sum_i w_i = 1``: O(N) per iteration,
O(N q) once to read ``||V0||_E`` and ``V0 o`` and once to write ``V = w o^T / |o|^2``. No q x q
matrix is formed.

``solver="osqp"`` solves the same subproblem in the weights (the V-space QP has the same
minimizer, since components of ``v^i`` orthogonal to ``o`` only add to ``||V||_F``) with the
exploration floor ``w_min <= w_i``, keeps the OSQP workspace between calls
(``WarmStartedNegotiation``) and updates it instead of rebuilding; OSQP's active set is then
solved exactly in closed form, so the constraint holds to rounding.

``SolveWindow`` runs Alg. 1 on a window of recent (o, r) pairs (``NegotiationConfig.window``)
so V learns terrain-dependent weights; each v^i stays in the window's span (Woodbury).

Convergence test: stop when the ridge weight ``rho`` (equivalently ``||V||_E``, the only thing
an iteration carries to the next) changes by at most ``tolerance`` relative. What the loop
converges to, and that it does *not* decrease the exact Eq. 4 monotonically, is shown in
docs/negotiation.md.

Robustness: non-finite ``o``/``r``/``V0``, an all-zero ``o`` (``V o = 0`` cannot sum to 1),
an infeasible floor (``N w_min > 1``) or a solver failure each return ``V0`` unchanged, the
fallback weights (those passed in, else uniform ``1/N``) and a status saying which case it was;
weights are never NaN. ``N = 1`` gives ``w = [1]``.
"""

import collections
import enum
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from nauts_drake.negotiation.eq4 import ExplorationNorm, ExplorationNormOfWeights

SOLVERS = ("alg1", "osqp")
_TINY = float(np.finfo(np.float64).tiny)  # smallest normal |o|^2 (1 / |o|^2 stays finite)
CONSTRAINTS = ("lagrange", "normalize", "none")


class NegotiationStatus(enum.StrEnum):
    """Outcome of one negotiation. ``ok`` results (the first two) come from the solver."""

    CONVERGED = "converged"
    MAX_ITERATIONS = "max_iterations"
    INVALID_INPUT = "invalid_input"
    DEGENERATE_OBSERVATION = "degenerate_observation"
    INFEASIBLE = "infeasible"
    SOLVER_ERROR = "solver_error"


@dataclass
class NegotiationConfig:
    """Settings of the negotiation (Eq. 4, Alg. 1). Plain fields for ``yaml_load_typed``."""

    solver: str = "alg1"
    """``"alg1"`` (closed form, no bounds) or ``"osqp"`` (QP with the floor ``w_min``)."""

    lambda3: float = 1.0
    """Weight of the regret fit (paper: 1). Must be > 0."""

    lambda4: float = 0.1
    """Weight of the exploration norm (paper: 0.1). Must be >= 0."""

    constraint: str = "lagrange"
    """``alg1`` only: ``"lagrange"`` restores ``sum w = 1`` exactly (default); ``"normalize"``
    takes the paper's unconstrained closed form and rescales V so the weights sum to 1 (keeps
    every weight positive and the lowest-regret policy on top, see docs/negotiation.md);
    ``"none"`` is the closed form as printed (the weights do not sum to 1)."""

    tolerance: float = 1e-9
    """Stop when ``rho`` (i.e. ``||V||_E``) changes by at most this, relative."""

    max_iterations: int = 50
    """Cap on reweighting iterations per call."""

    w_min: float = 0.02
    """``osqp`` only: the exploration floor, every weight ``>= w_min``; needs ``N w_min <= 1``."""

    ridge_floor: float = 1e-12
    """Lower bound on the ridge ``gamma`` in units of the normalized regret moments (``r`` is
    divided by ``max |r|``); keeps the solve defined when a policy has zero regret everywhere."""

    osqp_eps: float = 1e-7
    """``osqp`` only: OSQP's absolute and relative tolerance (the active set is then polished
    exactly)."""

    osqp_max_iter: int = 4000
    """``osqp`` only: OSQP's ADMM iteration cap per subproblem."""

    window: int = 1
    """``WarmStartedNegotiation`` with ``alg1``/``lagrange``: fit V to the last ``window``
    (o, r) pairs (``SolveWindow``) so V maps observations to terrain-dependent weights; 1 is the
    paper."""

    prior: float = 0.0
    """kappa, the pull toward prior weights p (``Solve``'s ``prior_weights``, e.g. the trained
    V* o): the term ``kappa lambda3 max|r|^2 ||w - p||^2`` is added to Eq. 4, i.e. kappa in units
    of one policy's regret fit after the regrets are divided by max|r| (each a_i is at most T).
    0 (the paper) leaves the solve as it was, bit for bit."""


@dataclass
class NegotiationResult:
    """What one call of ``Solve`` returns."""

    V: np.ndarray
    """(N, q) weight matrix, row i is ``v^i`` (``V0`` unchanged unless ``ok``)."""

    weights: np.ndarray
    """(N,) ``w = V o`` when ``ok``; the fallback weights otherwise. Never NaN."""

    status: NegotiationStatus
    iterations: int = 0
    """Reweighting iterations run (0 when the solver did not run or N = 1)."""

    inner_iterations: int = 0
    """``osqp``: OSQP's ADMM iterations summed over the reweighting iterations (0 for alg1)."""

    objective_trace: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Exact Eq. 4 value at ``V0`` and after each iteration (``inf`` where a row of V is 0)."""

    rho: float = float("nan")
    """The final ridge weight ``lambda4 / (2 ||V||_E)`` used in the last subproblem."""

    ExplorationNorm: float = float("nan")
    """``||V||_E`` of the returned V."""

    ConstraintResidual: float = float("nan")
    """``sum_i w_i - 1`` of the returned weights."""

    message: str = ""

    @property
    def ok(self) -> bool:
        """True when the weights come from the solver (converged or at the iteration cap)."""
        return self.status in (NegotiationStatus.CONVERGED, NegotiationStatus.MAX_ITERATIONS)


def Solve(
    o: np.ndarray,
    r: np.ndarray,
    V0: np.ndarray | None = None,
    config: NegotiationConfig | None = None,
    *,
    workspace: "OsqpWorkspace | None" = None,
    fallback_weights: np.ndarray | None = None,
    v0_factors: tuple[np.ndarray, np.ndarray] | None = None,
    prior_weights: np.ndarray | None = None,
) -> NegotiationResult:
    """Negotiate the policy weights for observation ``o`` (q,) and regrets ``r`` (N, T).

    Args:
        o: (q,) observation.
        r: (N, T) regrets (Eq. 2), one row per policy.
        V0: (N, q) start (warm start: the previous V). ``None`` starts cold from equal weights
            ``1/N`` with equal row norms (``||V0||_E = N^(3/2)``).
        config: solver settings; ``NegotiationConfig()`` when omitted.
        workspace: ``osqp`` only: an ``OsqpWorkspace`` to reuse (updated, not rebuilt); a new
            one is built for this call when omitted or when N or ``w_min`` changed.
        fallback_weights: (N,) weights to return when the solver cannot run; uniform if
            omitted or not usable.
        v0_factors: ``(w0, o0)`` with ``V0 == outer(w0, o0) / |o0|^2`` (true of every V this
            module returns; trusted, not checked): reads ``||V0||_E`` and ``V0 o`` in O(N) and
            O(q) instead of O(N q). ``WarmStartedNegotiation`` passes it.
        prior_weights: (N,) finite weights summing to 1 that ``config.prior > 0`` pulls toward
            (a V* prior: ``nauts_drake.negotiation.objectives.PriorWeights``). The pull enters
            every subproblem as ``a_i + kappa`` and ``b_i + kappa p_i``: V's rows stay multiples
            of ``o``, since a prior ``kappa / 2 ||V - V*||_F^2`` in V moves only the components
            of V* along ``o`` into the weights (its other components never reach ``V o``).

    Raises:
        ValueError: on wrong shapes or an invalid config (programming errors); bad *values*
            (NaN, zero observation, infeasible floor) return a status instead.
    """
    config = NegotiationConfig() if config is None else config
    _check_config(config)
    o = np.asarray(o, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    if o.ndim != 1 or o.size == 0:
        raise ValueError(f"o must be a nonempty vector (q,), got shape {o.shape}")
    if r.ndim != 2 or r.shape[0] == 0 or r.shape[1] == 0:
        raise ValueError(f"r must be (N, T) with N, T >= 1, got shape {r.shape}")
    n, q = r.shape[0], o.size
    V0 = _checked_v0(V0, n, q)
    fail = functools.partial(_fallback_result, n, q, V0, fallback_weights)

    # One reduction each doubles as the finiteness check: max|r| and o.o are NaN or Inf
    # exactly when an entry is (or, for o.o, when it overflows).
    kappa = float(np.abs(r).max())
    o_sq = float(o @ o)
    if not math.isfinite(kappa) or math.isnan(o_sq) or (
        o_sq == math.inf and not np.isfinite(o).all()
    ):
        return fail(NegotiationStatus.INVALID_INPUT, "non-finite observation or regret")
    if not _TINY <= o_sq < math.inf:
        return fail(
            NegotiationStatus.DEGENERATE_OBSERVATION,
            "|o|^2 is 0 or subnormal (V o cannot sum to 1), or it overflows",
        )
    if V0 is not None:
        if v0_factors is None:
            e_norm = ExplorationNorm(V0)  # NaN when V0 is not finite
        else:
            e_norm = ExplorationNormOfWeights(v0_factors[0])
        if math.isnan(e_norm):
            return fail(NegotiationStatus.INVALID_INPUT, "non-finite V0")
    if config.solver == "osqp" and n * config.w_min > 1.0 + 1e-12:
        return fail(NegotiationStatus.INFEASIBLE, f"N * w_min = {n * config.w_min} > 1")
    if n == 1:
        return _single_policy_result(o, o_sq, config)

    # Regret moments, normalized by max|r| (the minimizer in w is invariant to it; the ridge is
    # rescaled to match), so huge or tiny regrets neither overflow nor underflow.
    rn = r / kappa if kappa > 0.0 else r  # (not r * (1 / kappa): subnormal kappa)
    r_star = rn.min(axis=0)
    a = np.einsum("ik,ik->i", rn, rn)
    b = rn @ r_star
    c = float(r_star @ r_star)
    fit_scale = config.lambda3 * kappa * kappa  # fit(w) in the caller's units = this * fit_n(w)
    # gamma = rho / (2 lambda3 kappa^2 |o|^2); dividing step by step keeps it from a 0 / 0.
    ridge_per_rho = 1.0 / (2.0 * config.lambda3) / kappa / kappa / o_sq if kappa > 0.0 else 0.0
    n_c = n * c
    if config.prior > 0.0 and prior_weights is not None:
        p = np.asarray(prior_weights, dtype=np.float64)
        if p.shape != (n,):
            raise ValueError(f"prior_weights must be ({n},), got {p.shape}")
        a, b = a + config.prior, b + config.prior * p
        n_c += config.prior * float(p @ p)  # kappa ||w - p||^2 = kappa (|w|^2 - 2 p.w + |p|^2)
    # The loop below runs on plain float lists: with N ~ 5, Python arithmetic beats numpy's
    # per-call overhead (this is what keeps a solve near 40 us).
    a_l, b_l = a.tolist(), b.tolist()

    def objective(w: list[float], e_norm: float) -> float:
        fit = math.fsum(wi * (ai * wi - 2.0 * bi) for ai, bi, wi in zip(a_l, b_l, w, strict=True))
        return fit_scale * (fit + n_c) + config.lambda4 * e_norm

    if V0 is None:
        w = [1.0 / n] * n
        e_norm = n**1.5
    elif v0_factors is None:
        w = (V0 @ o).tolist()
    else:
        w0, o0 = v0_factors
        w = (w0 * (float(o0 @ o) / float(o0 @ o0))).tolist()
    trace = [objective(w, e_norm)]
    rho = config.lambda4 / (2.0 * e_norm)  # 0 when a row of V0 is 0 (||V0||_E = inf)

    if config.solver == "osqp":
        if workspace is None or not workspace.matches(n, config):
            workspace = OsqpWorkspace(n, config)
        sub = workspace.solve_subproblem
    else:
        def sub(alpha: list[float], beta: list[float]) -> tuple[list[float], int, bool]:
            return _alg1_weights(alpha, beta, config.constraint), 0, True

    inner = 0

    def step(rho: float) -> float:
        nonlocal w, inner
        gamma = min(max(rho * ridge_per_rho if rho > 0.0 else 0.0, config.ridge_floor), 1e150)
        try:
            w, n_inner, solved = sub([ai + gamma for ai in a_l], b_l)
        except (ZeroDivisionError, OverflowError):
            w, n_inner, solved = [math.nan] * n, 0, False
        inner += n_inner
        if not solved or not math.isfinite(math.fsum(w)):
            raise _SubproblemError("subproblem solve failed")
        e_norm = ExplorationNormOfWeights(w)
        trace.append(objective(w, e_norm))
        return e_norm

    try:
        status, iterations, rho, e_norm = _reweighting_loop(rho, config, step)
    except _SubproblemError as e:
        return fail(NegotiationStatus.SOLVER_ERROR, str(e))
    weights = np.array(w)
    return _result(np.multiply.outer(weights * (1.0 / o_sq), o), weights, status, iterations,
                   trace, rho, e_norm, inner_iterations=inner)


class WarmStartedNegotiation:
    """Stateful negotiation across time steps: keeps V (warm start), the last good weights
    (fallback) and the OSQP workspace (updated between calls, never rebuilt for the same N)."""

    def __init__(self, config: NegotiationConfig | None = None) -> None:
        self.config = NegotiationConfig() if config is None else config
        _check_config(self.config)
        self.V: np.ndarray | None = None
        self.weights: np.ndarray | None = None
        self._workspace: OsqpWorkspace | None = None
        self._factors: tuple[np.ndarray, np.ndarray] | None = None
        self._history: collections.deque[tuple[np.ndarray, np.ndarray]] = collections.deque(
            maxlen=self.config.window)

    def Solve(self, o: np.ndarray, r: np.ndarray) -> NegotiationResult:
        """Negotiate for ``(o, r)`` warm-started from the previous V; see ``Solve`` (and
        ``SolveWindow`` when ``config.window > 1``)."""
        n = np.shape(r)[0] if np.ndim(r) == 2 else 0
        if self.V is not None and self.V.shape != (n, np.size(o)):
            self.reset()  # the policy library or the observation size changed
        if self.config.window > 1:
            return self._solve_window(o, r)
        if self.config.solver == "osqp" and (
            self._workspace is None or not self._workspace.matches(n, self.config)
        ) and n > 0:
            self._workspace = OsqpWorkspace(n, self.config)
        result = Solve(
            o, r, self.V, self.config, workspace=self._workspace,
            fallback_weights=self.weights, v0_factors=self._factors,
        )
        if result.ok:
            self.V, self.weights = result.V, result.weights
            self._factors = (result.weights, np.array(o, dtype=np.float64))
        return result

    def reset(self) -> None:
        """Forget V, the weights, the window and the workspace (the next call starts cold)."""
        self.V, self.weights, self._workspace, self._factors = None, None, None, None
        self._history.clear()

    def _solve_window(self, o: np.ndarray, r: np.ndarray) -> NegotiationResult:
        o = np.array(o, dtype=np.float64)
        r = np.array(r, dtype=np.float64)
        if o.ndim == 1 and r.ndim == 2 and np.isfinite(o).all() and np.isfinite(r).all():
            self._history.append((o, r))  # only valid pairs enter the window
            pairs = list(self._history)
        else:
            pairs = [*self._history, (o, r)]  # solve_window reports the invalid input
        result = SolveWindow(
            np.array([p[0] for p in pairs]) if o.ndim == 1 else o[None], [p[1] for p in pairs],
            self.V, self.config, fallback_weights=self.weights,
        )
        if result.ok:
            self.V, self.weights = result.V, result.weights
        return result


def SolveWindow(
    observations: np.ndarray,
    regrets: "list[np.ndarray] | np.ndarray",
    V0: np.ndarray | None = None,
    config: NegotiationConfig | None = None,
    *,
    fallback_weights: np.ndarray | None = None,
) -> NegotiationResult:
    """Alg. 1 on a window of the last m (o, r) pairs (the last row is now), so that V learns a
    mapping from observations to weights (``w = V o`` differs by terrain).

    The reweighted subproblem sums the fit over the window; the constraint is the paper's, on
    the current observation ``o_m`` (on every window observation it would be inconsistent for
    near-parallel observations, as consecutive camera frames are)::

        min_V sum_t lambda3 sum_i sum_k (r*_tk - (o_t^T v^i) r_t[i,k])^2 + (rho / 2) ||V||_F^2
        s.t.  sum_i o_m^T v^i = 1

    Per policy ``(rho I + 2 lambda3 sum_t a_ti o_t o_t^T) v^i = O^T (2 lambda3 b_i + mu e_m)``
    with ``O`` (m, q) the observations. Every ``v^i`` lies in the span of the window (push-through
    / Woodbury): with an orthonormal basis ``B`` (r x q, r <= m) of that span from the
    eigen-decomposition of ``G = O O^T`` and coordinates ``Z = O B^T``, ``v^i = B^T y_i`` and
    ``(rho I + 2 lambda3 Z^T diag(a_i) Z) y_i = Z^T (2 lambda3 b_i + mu e_m)``, an r x r solve.
    Cost O(m^2 q) for G, B and V, O(N m^3) per iteration; no q x q matrix.
    ``m = 1`` is ``Solve`` (alg1, lagrange). ``objective_trace`` holds the windowed objective.

    Args:
        observations: (m, q), oldest first, the current one last.
        regrets: m arrays (N, T_t) (or one (m, N, T) array), matching ``observations``.
        V0, config, fallback_weights: as for ``Solve``; needs ``solver="alg1"`` and
            ``constraint="lagrange"``.
    """
    config = NegotiationConfig() if config is None else config
    _check_config(config)
    if config.solver != "alg1" or config.constraint != "lagrange":
        raise ValueError("solve_window supports solver='alg1' with constraint='lagrange'")
    obs = np.asarray(observations, dtype=np.float64)
    regs = [np.asarray(x, dtype=np.float64) for x in regrets]
    if obs.ndim != 2 or obs.shape[0] == 0 or obs.shape[1] == 0 or len(regs) != obs.shape[0]:
        raise ValueError(f"observations must be (m, q) with m = len(regrets); got {obs.shape}")
    n = regs[0].shape[0] if regs[0].ndim == 2 else 0
    if n == 0 or any(x.ndim != 2 or x.shape[0] != n or x.shape[1] == 0 for x in regs):
        raise ValueError("every regret array must be (N, T_t) with the same N >= 1")
    m, q = obs.shape
    V0 = _checked_v0(V0, n, q)
    fail = functools.partial(_fallback_result, n, q, V0, fallback_weights)

    if not (np.isfinite(obs).all() and all(np.isfinite(x).all() for x in regs)):
        return fail(NegotiationStatus.INVALID_INPUT, "non-finite observation or regret")
    if V0 is not None and not np.isfinite(V0).all():
        return fail(NegotiationStatus.INVALID_INPUT, "non-finite V0")
    gram = obs @ obs.T
    if not _TINY <= gram[-1, -1] < math.inf:
        return fail(NegotiationStatus.DEGENERATE_OBSERVATION, "|o|^2 is 0, subnormal or huge")
    if n == 1:
        return _single_policy_result(obs[-1], float(gram[-1, -1]), config)

    kappa = max(float(np.abs(x).max()) for x in regs)
    scaled = [x / kappa for x in regs] if kappa > 0.0 else regs
    stars = [x.min(axis=0) for x in scaled]
    a = np.array([np.einsum("ik,ik->i", x, x) for x in scaled]).T  # (N, m)
    b = np.array([x @ st for x, st in zip(scaled, stars, strict=True)]).T  # (N, m)
    c_total = n * sum(float(st @ st) for st in stars)
    fit_scale = config.lambda3 * kappa * kappa if kappa > 0.0 else config.lambda3
    ridge_per_rho = 1.0 / (2.0 * config.lambda3) / kappa / kappa if kappa > 0.0 else 0.0
    floor = config.ridge_floor * float(np.max(np.diag(gram)))

    # An orthonormal basis B (r, q) of the window's span, from G's eigenvectors; V = Y B, so
    # |v^i| = |y_i| exactly (consecutive frames make G nearly singular: working with G itself
    # would leave ||V||_E at the mercy of cancellation).
    lam, vecs = np.linalg.eigh(gram)
    keep = lam > 1e-12 * lam[-1]
    basis = (vecs[:, keep] / np.sqrt(lam[keep])).T @ obs  # (r, q)
    coords = obs @ basis.T  # (m, r): each observation in that basis
    z_now = coords[-1]
    outer_t = np.einsum("tr,ts->trs", coords, coords)  # (m, r, r)
    rhs_b = b @ coords  # (N, r)
    eye = np.eye(coords.shape[1])

    def objective(w_all: np.ndarray, e_norm: float) -> float:  # w_all (N, m)
        fit = float(np.sum((a * w_all - 2.0 * b) * w_all)) + c_total
        return fit_scale * fit + config.lambda4 * e_norm

    if V0 is None:
        e_norm = n**1.5
        w0 = np.broadcast_to(gram[:, -1] / (n * gram[-1, -1]), (n, m))
    else:
        e_norm = ExplorationNorm(V0)
        w0 = V0 @ obs.T
    trace = [objective(w0, e_norm)]
    rho = config.lambda4 / (2.0 * e_norm)
    y = np.zeros((n, coords.shape[1]))

    def step(rho: float) -> float:
        nonlocal y
        gamma = min(max(rho * ridge_per_rho if rho > 0.0 else 0.0, floor), 1e150)
        systems = gamma * eye + np.tensordot(a, outer_t, axes=(1, 0))  # (N, r, r)
        rhs = np.stack([rhs_b, np.broadcast_to(z_now, rhs_b.shape)], axis=2)
        try:  # columns: H_i^-1 Z^T b_i and H_i^-1 z_m, for all policies at once
            sol = np.linalg.solve(systems, rhs)
        except np.linalg.LinAlgError as e:
            raise _SubproblemError("singular window system") from e
        base, unit = sol[:, :, 0], sol[:, :, 1]
        mu = (1.0 - float(np.sum(base @ z_now))) / float(np.sum(unit @ z_now))
        y = base + mu * unit
        if not np.isfinite(y).all():
            raise _SubproblemError("non-finite window solution")
        row_sq = np.einsum("ir,ir->i", y, y)
        e_norm = (math.inf if row_sq.min() <= 0.0 else
                  math.sqrt(float(row_sq.sum())) * float(np.sum(1.0 / np.sqrt(row_sq))))
        trace.append(objective(y @ coords.T, e_norm))
        return e_norm

    try:
        status, iterations, rho, e_norm = _reweighting_loop(rho, config, step)
    except _SubproblemError as e:
        return fail(NegotiationStatus.SOLVER_ERROR, str(e))
    return _result(y @ basis, y @ z_now, status, iterations, trace, rho, e_norm)


class OsqpWorkspace:
    """An OSQP problem for N weights: ``min sum_i alpha_i w_i^2 - 2 beta_i w_i`` subject to
    ``sum_i w_i = 1`` and ``w_i >= w_min``, set up once and then updated (``Px``, ``q``)."""

    def __init__(self, n: int, config: NegotiationConfig) -> None:
        import osqp  # imported here so alg1 users do not pay for it

        self.n = n
        self.w_min = float(config.w_min)
        self.eps = float(config.osqp_eps)
        self.max_iter = int(config.osqp_max_iter)
        # CSC built directly (scipy's diags/vstack cost more than OSQP's setup itself).
        # P = diag(alpha) (values set per solve); A = [1 ... 1; I]: column j holds rows 0, j+1.
        cols = np.arange(n + 1)
        p = sp.csc_matrix((np.ones(n), np.arange(n), cols), shape=(n, n))
        rows = np.stack([np.zeros(n, dtype=np.int64), np.arange(1, n + 1)], axis=1).ravel()
        a = sp.csc_matrix((np.ones(2 * n), rows, 2 * cols), shape=(n + 1, n))
        lower = np.concatenate(([1.0], np.full(n, self.w_min)))
        upper = np.concatenate(([1.0], np.full(n, np.inf)))
        self._problem = osqp.OSQP()
        self._problem.setup(
            p, np.zeros(n), a, lower, upper, verbose=False, polishing=False,
            warm_starting=True, eps_abs=self.eps, eps_rel=self.eps, max_iter=self.max_iter,
        )
        self._solved_codes = (
            osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
        )

    def matches(self, n: int, config: NegotiationConfig) -> bool:
        """Whether this workspace can serve a problem with ``n`` policies under ``config``."""
        return (n == self.n and config.w_min == self.w_min and config.osqp_eps == self.eps
                and config.osqp_max_iter == self.max_iter)

    def solve_subproblem(
        self, alpha_l: list[float], beta_l: list[float]
    ) -> tuple[list[float], int, bool]:
        """Solve for ``alpha`` (= a + gamma > 0) and ``beta`` (= b); returns (w, ADMM iterations,
        solved). OSQP warm-starts from its previous solution (primal and dual)."""
        alpha, beta = np.array(alpha_l), np.array(beta_l)
        scale = 2.0 / float(alpha.max())  # the minimizer is invariant; OSQP sees P <= 2 I
        self._problem.update(Px=scale * alpha, q=-scale * beta)
        result = self._problem.solve(raise_error=False)
        if result.info.status_val not in self._solved_codes or result.x is None:
            return [math.nan] * self.n, int(result.info.iter), False
        w = _polish_active_set(np.asarray(result.x, dtype=np.float64), alpha, beta, self.w_min)
        return w.tolist(), int(result.info.iter), True


def _alg1_weights(alpha: list[float], beta: list[float], constraint: str) -> list[float]:
    """Alg. 1's per-policy closed form in the weights: ``w_i = (beta_i + m) / alpha_i``, with
    ``m`` from ``sum w = 1`` (``lagrange``), or ``m = 0`` then rescaled (``normalize``), or
    ``m = 0`` (``none``, the paper as printed)."""
    inv = [1.0 / x for x in alpha]
    free = [y * z for y, z in zip(beta, inv, strict=True)]
    if constraint == "none":
        return free
    if constraint == "normalize":
        total = math.fsum(free)
        if not total > 1e-300:
            return [1.0 / len(alpha)] * len(alpha)  # all b = 0: every r* is 0
        return [x / total for x in free]
    m = (1.0 - math.fsum(free)) / math.fsum(inv)
    return [x + m * z for x, z in zip(free, inv, strict=True)]


def _polish_active_set(
    x: np.ndarray, alpha: np.ndarray, beta: np.ndarray, w_min: float
) -> np.ndarray:
    """Exact solution on the active set OSQP found (``x_i`` at the floor), checked by KKT.

    Active-set steps fix a wrong guess (at most N of them); if that fails the OSQP solution is
    clipped to the floor and its sum restored on the free weights."""
    n = x.size
    scale_tol = 1e-6 * max(1.0, abs(w_min))
    active = x <= w_min + scale_tol
    for _ in range(2 * n + 1):
        free = ~active
        if not free.any():
            break
        inv = 1.0 / alpha[free]
        m = (1.0 - w_min * np.count_nonzero(active) - float(np.sum(beta[free] * inv))) / float(
            np.sum(inv))
        w = np.full(n, w_min)
        w[free] = (beta[free] + m) * inv
        below = free & (w < w_min)
        if below.any():
            active |= below
            continue
        # Lower-bound multipliers: (beta + m) / alpha must not exceed w_min where active.
        unconstrained = (beta + m) / alpha
        wrong = active & (unconstrained > w_min + 1e-12 * max(1.0, abs(w_min)))
        if wrong.any():
            active[np.flatnonzero(wrong)[np.argmax(unconstrained[wrong])]] = False
            continue
        return w
    w = np.maximum(x, w_min)
    free = w > w_min
    if free.any():
        w[free] += (1.0 - float(np.sum(w))) / np.count_nonzero(free)
    return w


def _fallback_result(
    n: int,
    q: int,
    V0: np.ndarray | None,
    fallback_weights: np.ndarray | None,
    status: NegotiationStatus,
    message: str,
) -> NegotiationResult:
    """V0 kept (zeros when there was none or it was not finite), fallback or uniform weights."""
    V = V0.copy() if V0 is not None and np.isfinite(V0).all() else np.zeros((n, q))
    w = np.full(n, 1.0 / n)
    if fallback_weights is not None:
        fw = np.asarray(fallback_weights, dtype=np.float64)
        if fw.shape == (n,) and np.isfinite(fw).all() and abs(float(np.sum(fw)) - 1.0) < 1e-6:
            w = fw.copy()
    return NegotiationResult(
        V=V, weights=w, status=status, ConstraintResidual=float(np.sum(w) - 1.0),
        message=message,
    )


def _check_config(config: NegotiationConfig) -> None:
    """Refuse settings no solve could honour (a ValueError, not a status)."""
    if config.solver not in SOLVERS:
        raise ValueError(f"unknown solver {config.solver!r}; expected one of {SOLVERS}")
    if config.constraint not in CONSTRAINTS:
        raise ValueError(f"unknown constraint {config.constraint!r}; expected {CONSTRAINTS}")
    if not config.lambda3 > 0.0 or not config.lambda4 >= 0.0:
        raise ValueError("lambda3 must be > 0 and lambda4 >= 0")
    if not config.tolerance > 0.0 or config.max_iterations < 1:
        raise ValueError("tolerance must be > 0 and max_iterations >= 1")
    if config.solver == "osqp" and config.constraint != "lagrange":
        raise ValueError("the osqp solver always enforces sum w = 1: use constraint='lagrange'")
    if config.window < 1 or (config.window > 1 and (
            config.solver != "alg1" or config.constraint != "lagrange")):
        raise ValueError("window must be >= 1; window > 1 needs alg1 with constraint='lagrange'")
    if not np.isfinite(config.w_min) or not config.ridge_floor > 0.0:
        raise ValueError("w_min must be finite and ridge_floor > 0")
    if not (math.isfinite(config.prior) and config.prior >= 0.0):
        raise ValueError(f"prior must be finite and >= 0, got {config.prior}")


def _checked_v0(V0: np.ndarray | None, n: int, q: int) -> np.ndarray | None:
    """V0 as float64 (N, q), or None; a wrong shape is a programming error."""
    if V0 is None:
        return None
    V0 = np.asarray(V0, dtype=np.float64)
    if V0.shape != (n, q):
        raise ValueError(f"V0 must be ({n}, {q}), got {V0.shape}")
    return V0


class _SubproblemError(Exception):
    """A reweighted subproblem could not be solved (the message says why)."""


def _reweighting_loop(rho: float, config: NegotiationConfig, step: Callable[[float], float]
                      ) -> tuple[NegotiationStatus, int, float, float]:
    """Alg. 1's outer loop, shared by `Solve` and `SolveWindow`: `step(rho)` solves the
    subproblem reweighted by rho and returns ||V||_E of its solution (or raises `_SubproblemError`);
    the loop stops once rho settles or at `max_iterations`. Returns the status, the iterations
    run, the last rho and ||V||_E."""
    status, iterations, e_norm = NegotiationStatus.MAX_ITERATIONS, 0, math.nan
    for iterations in range(1, config.max_iterations + 1):  # noqa: B007 (used after the loop)
        e_norm = step(rho)
        rho, settled = _reweight(rho, e_norm, config)
        if settled:
            status = NegotiationStatus.CONVERGED
            break
    return status, iterations, rho, e_norm


def _single_policy_result(o: np.ndarray, o_sq: float, config: NegotiationConfig
                          ) -> NegotiationResult:
    """N = 1: the one policy takes all the weight (V = o^T / |o|^2, so V o = 1)."""
    return NegotiationResult(
        V=(o * (1.0 / o_sq))[None, :], weights=np.ones(1), status=NegotiationStatus.CONVERGED,
        rho=config.lambda4 / 2.0, ExplorationNorm=1.0, ConstraintResidual=0.0,
        message="single policy",
    )


def _result(V: np.ndarray, weights: np.ndarray, status: NegotiationStatus, iterations: int,
            trace: list[float], rho: float, e_norm: float, inner_iterations: int = 0
            ) -> NegotiationResult:
    return NegotiationResult(
        V=V, weights=weights, status=status, iterations=iterations,
        inner_iterations=inner_iterations, objective_trace=np.asarray(trace), rho=rho,
        ExplorationNorm=e_norm, ConstraintResidual=math.fsum(weights.tolist()) - 1.0,
        message="" if status is NegotiationStatus.CONVERGED else "iteration cap reached",
    )


def _reweight(rho: float, e_norm: float, config: NegotiationConfig) -> tuple[float, bool]:
    """Alg. 1's reweighting rho = lambda4 / (2 ||V||_E), and whether it has settled."""
    rho_new = config.lambda4 / (2.0 * e_norm)
    return rho_new, abs(rho_new - rho) <= config.tolerance * max(rho, rho_new)
