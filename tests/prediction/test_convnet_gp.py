"""The ConvNet-GP kernel against its definition: wide random CNNs, symmetry, PSD, shapes."""

from __future__ import annotations

import math

import pytest
import torch

from nauts_drake.prediction.convnet_gp import ConvNetGpConfig, ConvNetGpKernel, ConvNetGpParams

MC_TOLERANCE = 0.05
"""Relative tolerance of the Monte-Carlo check: 160 networks of width 128 give a sampling error
of about 1 % and a finite-width bias of the same order; 5 % leaves room for both."""


def _WideCnnCovariance(x: torch.Tensor, config: ConvNetGpConfig, params: ConvNetGpParams,
                       networks: int = 160, width: int = 128, seed: int = 0) -> torch.Tensor:
    """The empirical covariance of the readout of many random CNNs of the kernel's architecture
    (the readout's own weights integrated out exactly: given the last features h, the output
    covariance is sigma_rb^2 + sigma_rw^2 * <h(x), h(y)> / (width H W))."""
    g = torch.Generator().manual_seed(seed)
    k = config.filter_size
    h = torch.nn.functional.avg_pool2d(x, config.input_pool) if config.input_pool > 1 else x
    channels = h.shape[1]
    for layer in range(config.layers):
        fan_in = (channels if layer == 0 else width) * k * k
        groups = 1 if layer == 0 else networks
        weight = torch.randn(networks * width, fan_in // (k * k), k, k, generator=g,
                             dtype=torch.float64) * math.sqrt(params.weight_variance / fan_in)
        bias = torch.randn(networks * width, generator=g, dtype=torch.float64) * math.sqrt(
            params.bias_variance)
        h = torch.relu(torch.nn.functional.conv2d(h, weight, bias, padding=k // 2,
                                                  groups=groups))
    features = h.reshape(len(x), networks, -1)  # (images, networks, width * H * W)
    products = torch.einsum("anf,bnf->abn", features, features) / features.shape[-1]
    return params.readout_bias_variance + params.readout_weight_variance * products.mean(-1)


@pytest.mark.parametrize("config", [ConvNetGpConfig(layers=2, filter_size=3, input_pool=1),
                                    ConvNetGpConfig(layers=1, filter_size=5, input_pool=2)],
                         ids=["2 layers 3x3", "1 layer 5x5, pooled input"])
def test_kernel_is_the_limit_of_wide_random_cnns(config):
    g = torch.Generator().manual_seed(1)
    x = torch.rand(4, 4, 8, 10, generator=g, dtype=torch.float64)
    x[3] = x[2] + 0.05 * torch.randn(4, 8, 10, generator=g, dtype=torch.float64)  # near twins
    params = ConvNetGpParams(weight_variance=1.7, bias_variance=0.2,
                             readout_weight_variance=1.3, readout_bias_variance=0.05)
    kernel = ConvNetGpKernel(config, params)
    with torch.no_grad():
        exact = kernel(x)
    empirical = _WideCnnCovariance(x, config, params)
    relative = (empirical - exact).abs() / exact.abs()
    assert relative.max() < MC_TOLERANCE, (exact, empirical)


def test_kernel_matrix_is_symmetric_psd_and_consistent():
    g = torch.Generator().manual_seed(2)
    x = torch.rand(30, 4, 24, 32, generator=g, dtype=torch.float64)
    y = torch.rand(7, 4, 24, 32, generator=g, dtype=torch.float64)
    kernel = ConvNetGpKernel(ConvNetGpConfig(layers=3), chunk_pairs=50_000)  # many chunks
    with torch.no_grad():
        k = kernel(x)
        assert torch.allclose(k, k.T, atol=1e-12)
        assert torch.linalg.eigvalsh(k).min() > -1e-9 * k.diagonal().max()
        assert torch.allclose(kernel(x, diag=True), k.diagonal(), atol=1e-12)
        kxy = kernel(x, y)
        assert kxy.shape == (30, 7)
        assert torch.allclose(kxy, kernel(y, x).T, atol=1e-12)
        assert torch.allclose(kxy[:, 3], kernel(x, y[3:4])[:, 0], atol=1e-12)


def test_kernel_has_gradients_and_checks_shapes():
    kernel = ConvNetGpKernel()
    x = torch.rand(3, 4, 24, 32, dtype=torch.float64)
    kernel(x).sum().backward()
    assert all(torch.isfinite(p.grad) and p.grad != 0 for p in kernel.parameters())
    with pytest.raises(ValueError, match=r"\(N, C, H, W\)"):
        kernel(torch.rand(4, 24, 32))
    with pytest.raises(ValueError, match="same C, H, W"):
        kernel(x, torch.rand(2, 3, 24, 32, dtype=torch.float64))
    with pytest.raises(ValueError, match="diag=True"):
        kernel(x, torch.rand(2, 4, 24, 32, dtype=torch.float64), diag=True)
    with pytest.raises(ValueError, match="odd filter size"):
        ConvNetGpConfig(filter_size=4)
