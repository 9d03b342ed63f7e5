"""The negotiation objective (Eq. 4 of Siva et al., IROS 2022), exactly as published, and its parts.

Shapes and names (used by the whole ``nauts_drake.negotiation`` package):
    * ``o``: (q,) the observation at negotiation time (flattened, normalized camera tensor).
    * ``V``: (N, q); **row i is** ``v^i``, the weight vector of policy ``i``.
    * ``w = V @ o``: (N,) the policy weights, ``w_i = o^T v^i``.
    * ``r``: (N, T) regrets (Eq. 2), ``r[i, k]``; ``r*_k = min_i r[i, k]``.

Eq. 4::

    J(V) = lambda3 * sum_i sum_k (r*_k - w_i r[i, k])^2 + lambda4 * ||V||_E,   s.t.  sum_i w_i = 1
    ||V||_E = sum_i ||V||_F / ||v^i||_2                                    (the exploration norm)

Facts used throughout (checked numerically in tests/negotiation/test_eq4.py):
    * ``||V||_E`` is scale invariant (degree 0) and not convex; it is infinite when a row is 0.
    * ``||V||_E >= N^(3/2)`` (root-mean-square >= harmonic mean of the row norms), with equality
      exactly when all row norms are equal.
    * For ``q >= 2`` any weights ``w`` are realized by a V with equal row norms (add a component
      orthogonal to ``o``; ``EqualNormRealization``), so ``min_V J = lambda3 * min_w fit(w) +
      lambda4 * N^(3/2)``: the exact minimizer's weights are the constrained least-squares fit
      ``ConstrainedLeastSquaresWeights``. For ``q = 1`` (and for any V whose rows are all
      multiples of ``o``, which is what Alg. 1 produces) ``||V||_E`` depends on ``w`` alone,
      ``||w||_2 * sum_i 1 / |w_i|`` (``ExplorationNormOfWeights``).
"""

from __future__ import annotations

import math

import numpy as np


def NegotiationObjective(
    V: np.ndarray, o: np.ndarray, r: np.ndarray, lambda3: float = 1.0, lambda4: float = 0.1
) -> float:
    """Exact Eq. 4 value ``lambda3 * fit(V o) + lambda4 * ||V||_E`` (``inf`` if a row is 0).

    The constraint is not part of the value; see ``ConstraintResidual``.
    """
    w = np.asarray(V, dtype=np.float64) @ np.asarray(o, dtype=np.float64)
    return lambda3 * FitTerm(w, r) + lambda4 * ExplorationNorm(V)


def FitTerm(w: np.ndarray, r: np.ndarray) -> float:
    """``sum_i sum_k (r*_k - w_i r[i, k])^2`` for weights ``w`` (N,) and regrets ``r`` (N, T)."""
    r = np.asarray(r, dtype=np.float64)
    r_star = r.min(axis=0)
    residual = r_star[None, :] - np.asarray(w, dtype=np.float64)[:, None] * r
    return float(np.sum(residual * residual))


def ExplorationNorm(V: np.ndarray) -> float:
    """``||V||_E = sum_i ||V||_F / ||v^i||_2`` for V (N, q) with rows ``v^i``; ``inf`` if a row
    is zero, NaN if V is not finite."""
    V = np.asarray(V, dtype=np.float64)
    row_sq = np.einsum("ij,ij->i", V, V).tolist()  # plain floats: N is small
    if not all(math.isfinite(x) for x in row_sq):
        return float("nan")
    if min(row_sq) == 0.0:
        return float("inf")
    return math.sqrt(math.fsum(row_sq)) * math.fsum(1.0 / math.sqrt(x) for x in row_sq)


def ExplorationNormOfWeights(w: np.ndarray) -> float:
    """``||V||_E`` of any V whose rows are multiples of one vector ``o`` and ``V o = w``:
    ``||w||_2 * sum_i 1 / |w_i|`` (``o`` cancels); ``inf`` if a weight is 0."""
    w_abs = [abs(x) for x in np.asarray(w, dtype=np.float64).tolist()]  # plain floats: N small
    if min(w_abs) == 0.0:
        return float("inf")
    return math.sqrt(math.fsum(x * x for x in w_abs)) * math.fsum(1.0 / x for x in w_abs)


def ExplorationNormLowerBound(n: int) -> float:
    """``N^(3/2)``, the minimum of ``||V||_E`` over all V with N nonzero rows."""
    return float(n) ** 1.5


def ConstraintResidual(V: np.ndarray, o: np.ndarray) -> float:
    """``sum_i o^T v^i - 1`` (0 when the Eq. 4 constraint holds)."""
    return float(np.sum(np.asarray(V, dtype=np.float64) @ np.asarray(o, dtype=np.float64)) - 1.0)


def RegretMoments(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``(a, b, c)`` with ``a_i = sum_k r[i,k]^2``, ``b_i = sum_k r*_k r[i,k]``, ``c = |r*|^2``:
    ``fit(w) = sum_i (a_i w_i^2 - 2 b_i w_i + c)``."""
    r = np.asarray(r, dtype=np.float64)
    r_star = r.min(axis=0)
    return np.einsum("ik,ik->i", r, r), r @ r_star, float(r_star @ r_star)


def ConstrainedLeastSquaresWeights(r: np.ndarray) -> np.ndarray:
    """The weights minimizing ``fit(w)`` subject to ``sum_i w_i = 1`` (closed form).

    ``w_i = (b_i + m) / a_i`` with ``m = (1 - sum_i b_i / a_i) / sum_i 1 / a_i``. For ``q >= 2``
    these are the weights of the exact minimizer of Eq. 4. Requires every ``a_i > 0`` (no policy
    with zero regret at every step).
    """
    a, b, _ = RegretMoments(r)
    if np.any(a <= 0.0):
        raise ValueError("every policy needs a nonzero regret somewhere for a unique fit")
    m = (1.0 - np.sum(b / a)) / np.sum(1.0 / a)
    return (b + m) / a


def EqualNormRealization(w: np.ndarray, o: np.ndarray) -> np.ndarray:
    """A V (N, q) with ``V o = w`` and all row norms equal, so ``||V||_E = N^(3/2)``.

    Row i is ``w_i o / |o|^2 + h_i e`` with one unit vector ``e`` orthogonal to ``o`` and
    ``h_i >= 0`` chosen so every row has the norm ``max_i |w_i| / |o|`` (the smallest possible).
    Requires ``q >= 2`` and ``o != 0``.
    """
    w = np.asarray(w, dtype=np.float64)
    o = np.asarray(o, dtype=np.float64)
    if o.ndim != 1 or o.size < 2:
        raise ValueError("an equal-norm realization needs q >= 2")
    o_sq = float(o @ o)
    if o_sq == 0.0:
        raise ValueError("o must be nonzero")
    # e: the coordinate axis least aligned with o, made orthogonal to o and normalized.
    e = np.zeros_like(o)
    e[int(np.argmin(np.abs(o)))] = 1.0
    e -= (e @ o) / o_sq * o
    e /= np.linalg.norm(e)
    target_sq = float(np.max(w * w)) / o_sq
    h = np.sqrt(np.maximum(target_sq - w * w / o_sq, 0.0))
    if target_sq == 0.0:
        h = np.ones_like(w)  # all weights 0: any equal-norm rows orthogonal to o
    return np.outer(w / o_sq, o) + np.outer(h, e)
