"""The ConvNet-GP kernel: the covariance of an infinitely wide CNN (Garriga-Alonso, Rasmussen and
Aitchison, "Deep Convolutional Networks as Shallow Gaussian Processes", ICLR 2019).

Architecture (the network whose infinite-width limit this is): `layers` times [k x k
convolution, stride 1, "same" zero padding -> ReLU], then a dense readout of the flattened last
feature map to one output (no pooling). Weights are N(0, sigma_w^2 / fan_in), biases
N(0, sigma_b^2), every layer as wide as wanted (the limit: infinitely wide).

The kernel propagates per-pixel covariance maps, layer by layer, for a pair of inputs (x, y)
-- the cross map xy[p] and the two self maps xx[p], yy[p] -- with this convention (so that it
can be checked against the public cnn-gp code, whose `Conv2d` is the k x k mean and whose
`ReLU` is the arc-cosine expectation without the sqrt(2) factor):

1. input: K0[p] = (1/C) sum_c x_c[p] y_c[p]  (the mean over channels);
2. convolution: K[p] = sigma_b^2 + sigma_w^2 * (1/k^2) sum_{q in the k x k window at p} K'[q]
   (the window mean; taps in the zero padding count as 0, the divisor stays k^2);
3. ReLU (the arc-cosine expectation E[relu(u) relu(v)] for (u, v) jointly Gaussian with
   variances a, b and covariance c): (sqrt(ab - c^2) + (pi - theta) c) / (2 pi),
   theta = arccos(c / sqrt(ab)); on a self map a / 2;
4. readout: K(x, y) = sigma_rb^2 + sigma_rw^2 * (1/(H W)) sum_p K_L[p]  (the mean over pixels:
   a dense layer over H W C features needs only the per-pixel covariances, no pooling).

Hyperparameters (`ConvNetGpParams`, held in log space for training): sigma_w^2 and sigma_b^2
shared by the convolutions, sigma_rw^2 and sigma_rb^2 of the readout.

`ConvNetGpKernel.forward(x, y=None, diag=False)` follows cnn-gp's `NNGPKernel.forward`: x (N1,
C, H, W) and y (N2, C, H, W) give K (N1, N2); y=None gives K(x, x); diag=True gives the (N,)
diagonal for equal-length x and y. Shapes are checked. The k x k window mean is done by
separable shifted adds on a padded map (about 4x faster than `avg_pool2d` on these small maps,
DESIGN.md), and pairs are processed in row chunks so that K(X, Z) of a large X fits in memory.
"""

from __future__ import annotations

import dataclasses as dc
import math

import torch

_EPS = 1e-12


@dc.dataclass(frozen=True)
class ConvNetGpConfig:
    """The architecture (fixed; the variances are learned hyperparameters)."""

    layers: int = 3
    """Convolution + ReLU layers before the dense readout."""
    filter_size: int = 3
    """k of the k x k convolutions (odd)."""
    input_pool: int = 2
    """The observation is averaged over input_pool x input_pool blocks first (24 x 32 -> 12 x
    16 at 2: a 4x cheaper kernel; 1 keeps the full resolution)."""

    def __post_init__(self):
        if self.layers < 1 or self.filter_size < 1 or self.filter_size % 2 == 0:
            raise ValueError(f"ConvNet-GP needs layers >= 1 and an odd filter size, got "
                             f"layers={self.layers}, filter_size={self.filter_size}")
        if self.input_pool < 1:
            raise ValueError(f"input_pool must be >= 1, got {self.input_pool}")


@dc.dataclass
class ConvNetGpParams:
    """The kernel's variances (plain floats; `ConvNetGpKernel` holds their logarithms)."""

    weight_variance: float = 2.0
    bias_variance: float = 0.1
    readout_weight_variance: float = 1.0
    readout_bias_variance: float = 0.01


class ConvNetGpKernel(torch.nn.Module):
    def __init__(self, config: ConvNetGpConfig | None = None,
                 params: ConvNetGpParams | None = None, chunk_pairs: int = 2**22):
        super().__init__()
        config = ConvNetGpConfig() if config is None else config
        params = ConvNetGpParams() if params is None else params
        self.config = config
        self.chunk_pairs = chunk_pairs
        """Most (pair x pixel) map entries computed at once (memory bound)."""
        for name, value in dc.asdict(params).items():
            if not value > 0:
                raise ValueError(f"ConvNet-GP {name} must be positive, got {value}")
            self.register_parameter(f"log_{name}", torch.nn.Parameter(
                torch.tensor(math.log(value), dtype=torch.float64)))

    def Params(self) -> ConvNetGpParams:
        return ConvNetGpParams(**{f.name: float(getattr(self, f"log_{f.name}").detach().exp())
                                  for f in dc.fields(ConvNetGpParams)})

    def Prepare(self, x: torch.Tensor) -> torch.Tensor:
        """Observations (N, C, H, W) as the kernel sees them (after the input pooling)."""
        _CheckImages(x, "x")
        p = self.config.input_pool
        if p > 1:
            x = torch.nn.functional.avg_pool2d(x, p)
        return x

    def forward(self, x: torch.Tensor, y: torch.Tensor | None = None,
                diag: bool = False) -> torch.Tensor:
        same = y is None or y is x
        x = self.Prepare(x)
        y = x if same else self.Prepare(y)
        if x.shape[1:] != y.shape[1:]:
            raise ValueError(f"x and y must have the same C, H, W; got {tuple(x.shape)} and "
                             f"{tuple(y.shape)}")
        if diag and len(x) != len(y):
            raise ValueError(f"diag=True needs len(x) == len(y), got {len(x)} and {len(y)}")
        self_x = self.SelfMaps(x)
        self_y = self_x if same else self.SelfMaps(y)
        # K(x, x) exactly from the self maps (the cross path's arc-cosine at theta = 0 is only
        # accurate to about 1e-4 relative: arccos near 1 loses digits).
        exact_diagonal = self.Readout(self_x[-1].mean(dim=(-2, -1))) if same else None
        if diag:
            if same:
                return exact_diagonal
            return self._Cross(x.unsqueeze(1), y.unsqueeze(1), [m[:, None] for m in self_x],
                               [m[:, None] for m in self_y])[:, 0]
        rows = max(1, self.chunk_pairs // max(1, len(y) * x.shape[2] * x.shape[3]))
        blocks = [self._Cross(x[i:i + rows, None], y[None], [m[i:i + rows, None] for m in self_x],
                              [m[None] for m in self_y]) for i in range(0, len(x), rows)]
        k = torch.cat(blocks, dim=0)
        if same:
            k = k - torch.diag(k.diagonal()) + torch.diag(exact_diagonal)
        return k

    def SelfMaps(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The self-covariance map of each input before each ReLU (layer 1..L) and, last, the
        map the readout averages; each (N, H, W). A model caches those of its inducing inputs."""
        w, b = self.log_weight_variance.exp(), self.log_bias_variance.exp()
        k = (x * x).mean(dim=1)
        maps = []
        for _ in range(self.config.layers):
            k = b + w * _WindowMean(k, self.config.filter_size)
            maps.append(k)
            k = k / 2.0
        maps.append(k)
        return maps

    def Readout(self, mean_map: torch.Tensor) -> torch.Tensor:
        return self.log_readout_bias_variance.exp() + \
            self.log_readout_weight_variance.exp() * mean_map

    def _Cross(self, x, y, self_x, self_y) -> torch.Tensor:
        """K for broadcast pairs: x (A, 1 or B, C, H, W), y (1 or A, B, C, H, W)."""
        w, b = self.log_weight_variance.exp(), self.log_bias_variance.exp()
        k = (x * y).mean(dim=2)  # (A, B, H, W)
        for layer in range(self.config.layers):
            k = b + w * _WindowMean(k, self.config.filter_size)
            k = _ReluExpectation(k, self_x[layer], self_y[layer])
        return self.Readout(k.mean(dim=(-2, -1)))


def _ReluExpectation(c: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """E[relu(u) relu(v)] for variances a, b and covariance c (broadcast)."""
    ab = (a * b).clamp_min(_EPS)
    root = ab.sqrt()
    cos = (c / root).clamp(-1.0, 1.0)
    # sqrt(ab - c^2) = root * sin(theta); clamp keeps the gradient finite at theta = 0.
    sin = (1.0 - cos * cos).clamp_min(_EPS).sqrt()
    return root * (sin + (math.pi - torch.acos(cos.clamp(-1 + 1e-7, 1 - 1e-7))) * cos) / (
        2 * math.pi)


def _WindowMean(maps: torch.Tensor, k: int) -> torch.Tensor:
    """The k x k window mean over the last two axes, zero-padded ("same"), divisor k^2."""
    if k == 1:
        return maps
    r = k // 2
    padded = torch.nn.functional.pad(maps, (r, r, r, r))
    h, w = maps.shape[-2], maps.shape[-1]
    rows = sum(padded[..., i:i + h, :] for i in range(k))
    return sum(rows[..., j:j + w] for j in range(k)) / (k * k)


def _CheckImages(x: torch.Tensor, name: str) -> None:
    if not isinstance(x, torch.Tensor) or x.ndim != 4:
        raise ValueError(f"{name} must be a tensor (N, C, H, W), got "
                         f"{getattr(x, 'shape', type(x))}")
