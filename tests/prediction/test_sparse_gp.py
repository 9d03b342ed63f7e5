"""The SGPR posterior: exactness against a dense GP, calibration, jitter, a clear error."""

from __future__ import annotations

import math

import pytest
import torch

from nauts_drake.prediction.sparse_gp import (
    Cholesky,
    FitSgpr,
    GaussianNlpd,
    GpError,
    PredictSgpr,
)


def _Rbf(a: torch.Tensor, b: torch.Tensor, length: float = 0.7) -> torch.Tensor:
    return torch.exp(-torch.cdist(a, b) ** 2 / (2 * length**2))


def _Data(n: int, seed: int, noise: float = 0.1):
    g = torch.Generator().manual_seed(seed)
    x = torch.rand(n, 2, generator=g, dtype=torch.float64) * 4 - 2
    f = torch.stack([torch.sin(2 * x[:, 0]) * torch.cos(x[:, 1]), x[:, 0] * x[:, 1] / 2], 1)
    return x, f, f + noise * torch.randn(n, 2, generator=g, dtype=torch.float64)


def test_with_every_input_inducing_it_is_the_exact_gp():
    x, _, y = _Data(60, 0)
    xs = torch.rand(15, 2, dtype=torch.float64) * 4 - 2
    noise = 0.01
    posterior = FitSgpr(_Rbf(x, x), _Rbf(x, x), y, noise)
    mean, var = PredictSgpr(posterior, _Rbf(xs, x), torch.ones(15, dtype=torch.float64))
    k = _Rbf(x, x) + noise * torch.eye(60, dtype=torch.float64)
    exact_mean = _Rbf(xs, x) @ torch.linalg.solve(k, y)
    exact_var = 1 - torch.einsum("nm,mn->n", _Rbf(xs, x), torch.linalg.solve(k, _Rbf(x, xs)))
    assert torch.allclose(mean, exact_mean, atol=1e-8)
    assert torch.allclose(var, exact_var, atol=1e-8)


def test_recovers_a_smooth_function_with_calibrated_variance():
    x, _, y = _Data(800, 1)
    z = x[::16]  # 50 inducing inputs
    noise = 0.1**2
    posterior = FitSgpr(_Rbf(z, z), _Rbf(z, x), y, noise)
    xt, ft, yt = _Data(1000, 2)
    mean, var = PredictSgpr(posterior, _Rbf(xt, z), torch.ones(1000, dtype=torch.float64))
    assert (mean - ft).pow(2).mean().sqrt() < 0.05  # recovers f well below the noise
    inside = ((yt - mean).abs() <= 2 * (var + noise).sqrt()[:, None]).double().mean()
    # About 95 % inside the 2-sigma band (95.45 % for exact Gaussians; SGPR's variance keeps
    # the inducing-point uncertainty, so it errs a little on the safe side).
    assert 0.935 <= float(inside) <= 0.985
    assert GaussianNlpd(yt, mean, var + noise) < GaussianNlpd(yt, mean * 0, var + noise)


def test_far_from_the_data_the_variance_returns_to_the_prior():
    x, _, y = _Data(200, 3)
    z = x[::4]
    posterior = FitSgpr(_Rbf(z, z), _Rbf(z, x), y, 0.01)
    far = torch.full((1, 2), 50.0, dtype=torch.float64)
    mean, var = PredictSgpr(posterior, _Rbf(far, z), torch.ones(1, dtype=torch.float64))
    assert float(var) == pytest.approx(1.0, abs=1e-9) and mean.abs().max() < 1e-9


def test_jitter_escalates_and_an_indefinite_matrix_is_a_clear_error():
    x = torch.rand(5, 2, dtype=torch.float64)
    z = torch.cat([x, x])  # duplicates: K_ZZ is singular
    _, jitter = Cholesky(_Rbf(z, z))
    assert jitter > 0
    bad = -torch.eye(4, dtype=torch.float64)
    with pytest.raises(GpError, match="stays indefinite"):
        Cholesky(bad)
    with pytest.raises(GpError, match="do not fit"):
        FitSgpr(torch.eye(3), torch.zeros(3, 5), torch.zeros(4, 2), 0.1)
    assert math.isfinite(float(FitSgpr(_Rbf(z, z), _Rbf(z, x), torch.ones(5, 1), 0.1)
                               .alpha.sum()))


def test_against_gpytorch_sgpr():
    """GPyTorch is the anchor. With every input inducing, ours, GPyTorch's InducingPointKernel
    GP and the exact GP agree (mean and variance). With a subset, ours is Titsias' (DTC)
    predictive mean to rounding; GPyTorch's InducingPointKernel predicts with FITC's diagonal
    correction instead (its mean matches the FITC closed form), so the two differ by design."""
    gpytorch = pytest.importorskip("gpytorch")
    torch.manual_seed(0)
    x = torch.rand(200, 2, dtype=torch.float64) * 4
    y = torch.sin(x[:, 0]) * torch.cos(x[:, 1]) + 0.1 * torch.randn(200, dtype=torch.float64)
    test = torch.rand(30, 2, dtype=torch.float64) * 5
    rbf = gpytorch.kernels.RBFKernel().double()
    rbf.lengthscale = 0.7
    noise = 0.05

    def kernel(a, b):
        return rbf(a, b).to_dense()

    def theirs(z):
        class Model(gpytorch.models.ExactGP):
            def __init__(self, likelihood):
                super().__init__(x, y, likelihood)
                self.covar_module = gpytorch.kernels.InducingPointKernel(rbf, z.clone(),
                                                                         likelihood)

            def forward(self, inputs):
                return gpytorch.distributions.MultivariateNormal(
                    torch.zeros(len(inputs), dtype=torch.float64), self.covar_module(inputs))

        likelihood = gpytorch.likelihoods.GaussianLikelihood().double()
        likelihood.noise = noise
        model = Model(likelihood).double().eval()
        with gpytorch.settings.fast_computations(False, False, False), \
                gpytorch.settings.max_cholesky_size(10**6):
            f = model(test)
            return f.mean, f.variance

    with torch.no_grad():
        for z in (x, x[::10]):
            posterior = FitSgpr(kernel(z, z), kernel(z, x), y[:, None], noise)
            mean, var = PredictSgpr(posterior, kernel(test, z),
                                    torch.ones(len(test), dtype=torch.float64))
            their_mean, their_var = theirs(z)
            kzz, kxz, kzx = kernel(z, z), kernel(test, z), kernel(z, x)
            if len(z) == len(x):
                k = kernel(x, x) + noise * torch.eye(len(x), dtype=torch.float64)
                exact = kernel(test, x) @ torch.linalg.solve(k, y)
                torch.testing.assert_close(mean[:, 0], exact, atol=1e-6, rtol=0)
                torch.testing.assert_close(their_mean, exact, atol=1e-6, rtol=0)
                torch.testing.assert_close(var, their_var, atol=1e-6, rtol=0)
            else:
                dtc = kxz @ torch.linalg.solve(noise * kzz + kzx @ kzx.T, kzx @ y)
                torch.testing.assert_close(mean[:, 0], dtc, atol=1e-9, rtol=0)
                lam = 1 + noise - torch.einsum("mn,mk,kn->n", kzx, torch.linalg.inv(kzz), kzx)
                fitc = kxz @ torch.linalg.solve(kzz + kzx @ (kzx.T / lam[:, None]),
                                                kzx @ (y / lam))
                torch.testing.assert_close(their_mean, fitc, atol=1e-6, rtol=0)
