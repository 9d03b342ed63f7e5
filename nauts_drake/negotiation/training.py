"""V* from training (Eq. 3 of Siva et al., IROS 2022, its V terms with the predictors W* fixed).

The paper computes W* and V* in the training phase and only then updates V online. With the
predictors trained (W* fixed) the V terms of Eq. 3 over the M training samples t are

    min_V  lambda3 sum_t sum_i sum_k (r*_tk - (o_t^T v^i) r_t[i, k])^2 + lambda4 ||V||_E
    s.t.   sum_i o_t^T v^i = 1   for every training sample t,

with r_t the Eq. 2 regrets of every policy's forecast on sample t and r*_tk = min_i r_t[i, k].
`FitTrainingV` solves it the way Alg. 1 solves Eq. 4 (nauts_drake.negotiation.solver): the
exploration norm is replaced by the ridge (rho / 2) ||V||_F^2, rho = lambda4 / (2 ||V||_E) from
the current V, and the reweighted problem is solved exactly, until rho settles. Every v^i lies
in the span of the training observations, so with an orthonormal basis B (r x q) of that span
and Z = O B^T (M x r) the solve per iteration is

    y_i = H_i^-1 Z^T (2 lambda3 b_i - mu),   H_i = rho I + 2 lambda3 Z^T diag(a_i) Z
    mu  = K^+ (sum_i Z H_i^-1 Z^T 2 lambda3 b_i - 1),   K = sum_i Z H_i^-1 Z^T

(a_ti = sum_k r_t[i, k]^2, b_ti = sum_k r*_tk r_t[i, k]; K^+ the least-squares solve, since
repeated observations repeat a constraint). Regrets are divided by max |r| first (the minimizer
is invariant; the ridge is rescaled to match). Cost O(M^2 q + N r^3) per iteration.

What it gives: per training observation, weights w_t = V* o_t close to Eq. 4's own fit of that
sample's regrets, smoothed across samples by the shared linear map, so w = V* o is a
terrain-dependent weighting learned before the run. What it does online is an ablation
(docs/nauts.md): Alg. 1 carries only ||V||_E from one negotiation to the next, so the start V
sets the first ridge and little else.

Negotiation file (`.npz`, no pickle; `WriteNegotiationFile`, `ReadNegotiationFile`): a JSON
`header` (format `nauts-drake-negotiation`, version, `policies` in V's row order, and what
trained it) and `V` (N, q) float64. Reading names the file and the problem (missing, foreign,
another version, other policies, a shape that does not fit, not finite).
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
from pathlib import Path

import numpy as np

from nauts_drake.io import AtomicWriteBytes, NpzBytes, ReadModelNpz, UserInputError


@dc.dataclass
class TrainingFit:
    V: np.ndarray
    """(N, q), row i is v^i."""
    objective_trace: list[float]
    """Eq. 3's V terms (fit + exploration norm) after each iteration, in the caller's units."""
    iterations: int
    converged: bool


def FitTrainingV(observations: np.ndarray, regrets: np.ndarray, lambda3: float = 1.0,
                 lambda4: float = 0.1, tolerance: float = 1e-9, max_iterations: int = 100
                 ) -> TrainingFit:
    """V* of Eq. 3 (W fixed) for training observations (M, q) and their regrets (M, N, T)."""
    obs = np.asarray(observations, np.float64)
    reg = np.asarray(regrets, np.float64)
    if obs.ndim != 2 or reg.ndim != 3 or reg.shape[0] != obs.shape[0] or obs.shape[0] == 0:
        raise ValueError(f"need observations (M, q) and regrets (M, N, T), got {obs.shape} "
                         f"and {reg.shape}")
    if not (np.all(np.isfinite(obs)) and np.all(np.isfinite(reg))):
        raise ValueError("training observations and regrets must be finite")
    if not (lambda3 > 0 and lambda4 >= 0):
        raise ValueError(f"need lambda3 > 0 and lambda4 >= 0, got {lambda3}, {lambda4}")
    m, n = reg.shape[:2]
    kappa = float(np.abs(reg).max()) or 1.0
    scaled = reg / kappa
    star = scaled.min(axis=1)  # (M, T)
    a = np.einsum("mik,mik->im", scaled, scaled)  # (N, M)
    b = np.einsum("mik,mk->im", scaled, star)  # (N, M)
    c = float(np.sum(star * star)) * n

    gram = obs @ obs.T
    lam, vecs = np.linalg.eigh(gram)
    if lam[-1] <= 0:
        raise ValueError("the training observations are all zero")
    keep = lam > 1e-10 * lam[-1]
    basis = (vecs[:, keep] / np.sqrt(lam[keep])).T @ obs  # (r, q), orthonormal rows
    z = obs @ basis.T  # (M, r)
    eye = np.eye(z.shape[1])

    def Objective(y: np.ndarray) -> float:
        w = y @ z.T  # (N, M)
        fit = float(np.sum((a * w - 2.0 * b) * w)) + c
        return lambda3 * kappa * kappa * fit + lambda4 * _ExplorationNorm(y)

    # Start: equal weights 1/N on every sample, the least-norm u with O u = 1 split evenly.
    u = np.linalg.lstsq(z, np.ones(m), rcond=None)[0]
    y = np.tile(u / n, (n, 1))
    trace = [Objective(y)]
    rho = lambda4 / (2.0 * _ExplorationNorm(y)) / (kappa * kappa)
    converged, iterations = False, 0
    for _ in range(max_iterations):
        iterations += 1
        ridge = max(rho, 1e-12 * float(np.max(a)) * float(lam[-1]))
        systems = ridge * eye + 2.0 * lambda3 * np.einsum("mr,im,ms->irs", z, a, z)
        free = np.linalg.solve(systems, (2.0 * lambda3 * b @ z)[:, :, None])[:, :, 0]  # (N, r)
        inverse_zt = np.linalg.solve(systems, np.broadcast_to(z.T, (n, *z.T.shape)))  # (N,r,M)
        k_matrix = np.einsum("mr,irn->mn", z, inverse_zt)  # sum_i Z H_i^-1 Z^T
        mu = np.linalg.lstsq(k_matrix, free.sum(axis=0) @ z.T - 1.0, rcond=None)[0]
        y = free - np.einsum("irm,m->ir", inverse_zt, mu)
        trace.append(Objective(y))
        new_rho = lambda4 / (2.0 * _ExplorationNorm(y)) / (kappa * kappa)
        if not math.isfinite(new_rho):
            break
        if abs(new_rho - rho) <= tolerance * max(rho, 1e-300):
            rho, converged = new_rho, True
            break
        rho = new_rho
    return TrainingFit(V=y @ basis, objective_trace=trace, iterations=iterations,
                       converged=converged)


def _ExplorationNorm(y: np.ndarray) -> float:
    """||V||_E of V = Y B (B orthonormal rows, so row norms are those of Y)."""
    rows = np.sqrt(np.einsum("ir,ir->i", y, y))
    if rows.min() <= 0:
        return math.inf
    return float(np.sqrt(np.sum(rows ** 2)) * np.sum(1.0 / rows))


FORMAT = "nauts-drake-negotiation"
VERSION = 1


class NegotiationFileError(UserInputError):
    """A negotiation file that cannot be used (the message names the file and why)."""


def ReadNegotiationFile(path: str | Path, policies: list[str] | None = None,
                        observation_size: int | None = None) -> tuple[dict, np.ndarray]:
    """(header, V (N, q)) of a negotiation file, checked against the policies (their names, in
    V's row order) and observation size the caller needs."""
    header, arrays = ReadModelNpz(path, FORMAT, VERSION, ("V",), NegotiationFileError)
    v = np.asarray(arrays["V"], np.float64)
    names = header.get("policies")
    if v.ndim != 2 or not isinstance(names, list) or len(names) != v.shape[0]:
        raise NegotiationFileError(f"{path}: V has shape {v.shape} for policies {names}")
    if policies is not None and list(policies) != names:
        raise NegotiationFileError(f"{path}: V was trained for policies {names}, the controller "
                                   f"has {list(policies)}")
    if observation_size is not None and v.shape[1] != observation_size:
        raise NegotiationFileError(f"{path}: V sees observations of size {v.shape[1]}, the "
                                   f"diagram's camera gives {observation_size}")
    if not np.all(np.isfinite(v)):
        raise NegotiationFileError(f"{path}: V is not finite")
    return header, v


def WriteNegotiationFile(path: str | Path, header: dict, v: np.ndarray) -> None:
    """Writes V and its header atomically (the format and version are set here)."""
    header = {**header, "format": FORMAT, "version": VERSION}
    AtomicWriteBytes(path, NpzBytes({"header": np.array(json.dumps(header)),
                                     "V": np.asarray(v, np.float64)}))
