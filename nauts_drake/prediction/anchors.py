"""Accuracy anchors for the policy models: what a ConvNet-GP is compared with, on the same data.

- `TrainRbfSvgp`: GPyTorch's SVGP (Hensman et al. 2013) with an RBF kernel on the flattened
  observation (pooled like the ConvNet-GP's input, `input_pool`) times an RBF on the goal -- the
  same product structure as `PolicyModel`, only the image kernel differs. One GP per output
  (45 for T = 9) sharing the kernel and the inducing locations (learned), each with its own
  q(u); a Gaussian likelihood with one noise per output; the ELBO by Adam on minibatches.
- `TrainCnnRegressor`: a small CNN (two 3 x 3 conv + ReLU + 2 x 2 max-pool layers, 16 and 32
  channels, then the goal concatenated, a 64-unit hidden layer, 5 T outputs) with one learned
  log-variance per output, trained by Adam on the Gaussian negative log likelihood (so it
  reports a variance to score calibration with).

Both take the standardized inputs and targets of a `PolicyModel` built from the same training
data (`MakeModel`) and return predictions in standardized units with their total variance
(latent + noise), ready for `evaluate.Score`. GPyTorch is a development dependency (`pip
install -e ".[dev]"`), imported only here.
"""

from __future__ import annotations

import dataclasses as dc
import time

import numpy as np
import torch

from nauts_drake.prediction.policy_model import ChooseInducing, PolicyModel


@dc.dataclass
class AnchorConfig:
    inducing: int = 128
    """SVGP inducing points (initialized at farthest-point training samples, then learned)."""
    epochs: int = 30
    batch: int = 256
    learning_rate: float = 0.01
    seed: int = 0


@dc.dataclass
class AnchorResult:
    predict: object
    """(raw observations uint8 (N, C, H, W), goals (N, 2)) -> (mean (N, D), variance (N, D)),
    standardized output units."""
    seconds: float
    """Training wall time."""


def _Inputs(model: PolicyModel, observations: np.ndarray, pool: int) -> torch.Tensor:
    o = model.Observations(observations, torch.float32)
    return torch.nn.functional.avg_pool2d(o, pool) if pool > 1 else o


def TrainRbfSvgp(model: PolicyModel, train: dict[str, np.ndarray], config: AnchorConfig
                 ) -> AnchorResult:
    try:
        import gpytorch
    except ImportError as error:
        raise RuntimeError("the RBF-SVGP anchor needs GPyTorch: pip install -e '.[dev]'"
                           ) from error
    torch.manual_seed(config.seed)
    pool = model.kernel.config.input_pool
    x_obs = _Inputs(model, train["observation"], pool).flatten(1)
    goals = torch.from_numpy(train["goal"].astype(np.float32))
    x = torch.cat([x_obs, goals], dim=1)
    y = model.Targets(train["actions"], train["states"]).float()
    outputs, features = y.shape[1], x_obs.shape[1]
    chosen = ChooseInducing(train["observation"], train["goal"], config.inducing, config.seed)

    class Svgp(gpytorch.models.ApproximateGP):
        def __init__(self):
            distribution = gpytorch.variational.CholeskyVariationalDistribution(
                len(chosen), batch_shape=torch.Size([outputs]))
            strategy = gpytorch.variational.IndependentMultitaskVariationalStrategy(
                gpytorch.variational.VariationalStrategy(
                    self, x[chosen].clone(), distribution, learn_inducing_locations=True),
                num_tasks=outputs)
            super().__init__(strategy)
            self.mean_module = gpytorch.means.ZeroMean(batch_shape=torch.Size([outputs]))
            image = gpytorch.kernels.RBFKernel(active_dims=torch.arange(features))
            image.lengthscale = float(np.sqrt(features))
            goal = gpytorch.kernels.RBFKernel(active_dims=torch.arange(features, features + 2))
            goal.lengthscale = float(np.median(np.linalg.norm(train["goal"], axis=1))) or 1.0
            self.covar_module = gpytorch.kernels.ScaleKernel(image * goal)

        def forward(self, inputs):
            return gpytorch.distributions.MultivariateNormal(self.mean_module(inputs),
                                                             self.covar_module(inputs))

    gp = Svgp()
    likelihood = gpytorch.likelihoods.MultitaskGaussianLikelihood(num_tasks=outputs, rank=0)
    elbo = gpytorch.mlls.VariationalELBO(likelihood, gp, num_data=len(y))
    optimizer = torch.optim.Adam([*gp.parameters(), *likelihood.parameters()],
                                 lr=config.learning_rate)
    rng = np.random.default_rng(config.seed)
    start = time.perf_counter()
    gp.train()
    likelihood.train()
    for _ in range(config.epochs):
        order = torch.from_numpy(rng.permutation(len(y)))
        for i in range(0, len(y), config.batch):
            rows = order[i:i + config.batch]
            optimizer.zero_grad()
            loss = -elbo(gp(x[rows]), y[rows])
            loss.backward()
            optimizer.step()
    seconds = time.perf_counter() - start
    gp.eval()
    likelihood.eval()

    def predict(observations: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        inputs = torch.cat([_Inputs(model, observations, pool).flatten(1),
                            torch.from_numpy(goal.astype(np.float32))], dim=1)
        means, variances = [], []
        with torch.no_grad(), gpytorch.settings.fast_pred_var():
            for i in range(0, len(inputs), 512):
                predictive = likelihood(gp(inputs[i:i + 512]))
                means.append(predictive.mean)
                variances.append(predictive.variance)
        return torch.cat(means).double().numpy(), torch.cat(variances).double().numpy()

    return AnchorResult(predict, seconds)


class _Cnn(torch.nn.Module):
    def __init__(self, channels: int, outputs: int, height: int, width: int):
        super().__init__()
        self.features = torch.nn.Sequential(
            torch.nn.Conv2d(channels, 16, 3, padding=1), torch.nn.ReLU(), torch.nn.MaxPool2d(2),
            torch.nn.Conv2d(16, 32, 3, padding=1), torch.nn.ReLU(), torch.nn.MaxPool2d(2),
            torch.nn.Flatten())
        flat = 32 * (height // 4) * (width // 4)
        self.head = torch.nn.Sequential(torch.nn.Linear(flat + 2, 64), torch.nn.ReLU(),
                                        torch.nn.Linear(64, outputs))
        self.log_variance = torch.nn.Parameter(torch.zeros(outputs))

    def forward(self, observations: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.features(observations), goals], dim=1))


def TrainCnnRegressor(model: PolicyModel, train: dict[str, np.ndarray], config: AnchorConfig
                      ) -> AnchorResult:
    torch.manual_seed(config.seed)
    o = model.Observations(train["observation"], torch.float32)
    g = torch.from_numpy(train["goal"].astype(np.float32))
    y = model.Targets(train["actions"], train["states"]).float()
    net = _Cnn(o.shape[1], y.shape[1], o.shape[2], o.shape[3])
    optimizer = torch.optim.Adam(net.parameters(), lr=3 * config.learning_rate / 10)
    rng = np.random.default_rng(config.seed)
    start = time.perf_counter()
    for _ in range(config.epochs):
        order = torch.from_numpy(rng.permutation(len(y)))
        for i in range(0, len(y), config.batch):
            rows = order[i:i + config.batch]
            optimizer.zero_grad()
            error = net(o[rows], g[rows]) - y[rows]
            loss = 0.5 * (net.log_variance + error**2 / net.log_variance.exp()).sum(1).mean()
            loss.backward()
            optimizer.step()
    seconds = time.perf_counter() - start
    net.eval()

    def predict(observations: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        with torch.no_grad():
            mean = net(model.Observations(observations, torch.float32),
                       torch.from_numpy(goal.astype(np.float32)))
            variance = net.log_variance.exp().expand_as(mean)
        return mean.double().numpy(), variance.double().numpy()

    return AnchorResult(predict, seconds)
