"""Sparse multi-output GP regression: Titsias' SGPR posterior on inducing inputs (torch).

Why SGPR (the collapsed variational bound of Titsias, 2009): with m inducing inputs Z (a subset
of the training inputs) the optimal q(u) is closed form, so training needs no variational
parameters, one m x m factorization serves every output, and the predictive mean is the
DTC/SoR one while the variance keeps the inducing-point uncertainty. All outputs share the
kernel and one noise variance (the targets are standardized per output), so one Cholesky of
K_ZZ and one of B serve the D outputs as D right-hand sides.

With K_ZZ = L L^T, A = L^-1 K_ZX / sigma (m x n), B = I + A A^T = L_B L_B^T:

    mean(x) = k_x^T alpha,            alpha = L^-T L_B^-T L_B^-1 A Y / sigma      (m x D)
    var(x)  = k(x, x) + k_x^T W k_x,  W = L^-T (B^-1 - I) L^-1                    (m x m)

(`var` is the latent function's; add the noise variance for a target). At control time a
prediction is then one kernel row k_x (1 x m) and two small products: `alpha` and `W` are what a
model file stores. The arithmetic runs in float64; a K_ZZ that is not positive definite gets
jitter, escalated tenfold from 1e-8 of its mean diagonal up to 1e-2; past that a `GpError`
says so.
"""

from __future__ import annotations

import dataclasses as dc

import torch


class GpError(ValueError):
    """A GP computation that cannot be done (an indefinite matrix, wrong shapes)."""


@dc.dataclass
class SgprPosterior:
    alpha: torch.Tensor
    """(m, D) mean weights."""
    w: torch.Tensor
    """(m, m) variance correction (negative semidefinite)."""
    jitter: float
    """The jitter that K_ZZ needed (relative to its mean diagonal)."""


def Cholesky(matrix: torch.Tensor, what: str = "K_ZZ") -> tuple[torch.Tensor, float]:
    """Lower Cholesky factor with escalating jitter; (L, relative jitter used)."""
    scale = float(matrix.diagonal().mean().detach().abs()) or 1.0
    eye = torch.eye(len(matrix), dtype=matrix.dtype)
    for relative in (0.0, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2):
        factor, info = torch.linalg.cholesky_ex(matrix + relative * scale * eye)
        if int(info) == 0:
            return factor, relative
    raise GpError(f"{what} ({len(matrix)} x {len(matrix)}) stays indefinite with jitter up to "
                  "1e-2 of its mean diagonal: duplicate inducing inputs or a degenerate kernel")


def FitSgpr(kzz: torch.Tensor, kzx: torch.Tensor, y: torch.Tensor,
            noise_variance: torch.Tensor | float) -> SgprPosterior:
    """The SGPR posterior from K_ZZ (m, m), K_ZX (m, n) and targets Y (n, D)."""
    m, n = kzx.shape
    if kzz.shape != (m, m) or y.ndim != 2 or len(y) != n:
        raise GpError(f"shapes K_ZZ {tuple(kzz.shape)}, K_ZX {tuple(kzx.shape)}, Y "
                      f"{tuple(y.shape)} do not fit (m, m), (m, n), (n, D)")
    kzz, kzx, y = (t.to(torch.float64) for t in (kzz, kzx, y))
    sigma = torch.as_tensor(noise_variance, dtype=torch.float64).sqrt()
    chol, jitter = Cholesky(kzz)
    a = torch.linalg.solve_triangular(chol, kzx, upper=False) / sigma
    b = torch.eye(m, dtype=torch.float64) + a @ a.T
    chol_b, _ = Cholesky(b, "B = I + A A^T")
    c = torch.linalg.solve_triangular(chol_b, a @ y, upper=False) / sigma
    alpha = torch.linalg.solve_triangular(
        chol.T, torch.linalg.solve_triangular(chol_b.T, c, upper=True), upper=True)
    chol_inv = torch.linalg.solve_triangular(chol, torch.eye(m, dtype=torch.float64),
                                             upper=False)
    b_inv = torch.cholesky_inverse(chol_b)
    w = chol_inv.T @ (b_inv - torch.eye(m, dtype=torch.float64)) @ chol_inv
    return SgprPosterior(alpha=alpha, w=(w + w.T) / 2, jitter=jitter)


def PredictSgpr(posterior: SgprPosterior, kxz: torch.Tensor, kxx_diag: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean (n, D) and latent variance (n,) at inputs with kernel rows K_XZ (n, m) and prior
    variances k(x, x) (n,)."""
    kxz = kxz.to(posterior.alpha.dtype)
    mean = kxz @ posterior.alpha
    var = kxx_diag.to(kxz.dtype) + torch.einsum("nm,mk,nk->n", kxz, posterior.w, kxz)
    return mean, var.clamp_min(1e-12)


def GaussianNlpd(y: torch.Tensor, mean: torch.Tensor, variance: torch.Tensor) -> torch.Tensor:
    """Mean over samples of the negative log density of targets Y (n, D) under independent
    Gaussians N(mean, variance) (variance (n,) shared by the D outputs, or (n, D)), summed
    over the outputs: the cross-entropy term of Eq. 1."""
    if variance.ndim == 1:
        variance = variance[:, None].expand_as(mean)
    return 0.5 * (torch.log(2 * torch.pi * variance) + (y - mean) ** 2 / variance).sum(1).mean()
