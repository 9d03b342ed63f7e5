"""Training a policy's prediction model with Eq. 1, by Adam on autograd or zeroth-order steps.

Eq. 1 (the paper's objective, with the gaps DESIGN.md closes):

    L(w) = lambda1 * CE + lambda2 * mean |g - (s_T - s_0)|^2

- CE, the cross-entropy of held-out targets under the predictive distribution: for a GP the
  Gaussian negative log predictive density (`GaussianNlpd`, standardized outputs, summed over
  the 5 T outputs). "Held out": at every step the SGPR posterior is built from one random batch
  of training samples (`fit_batch`) and scored on another (`eval_batch`), never on its own.
- the goal term: the predicted final displacement s_T (de-standardized, metres) against the
  sample's hindsight goal g (s_0 = 0: states are relative to now). With the teacher's goal as
  the model's input (`GOAL_INPUTS`), the term still compares s_T with the hindsight goal
  (`hindsight_goal`): the input then says where the robot was sent, the term where it got.
- w: the log hyperparameters -- the ConvNet-GP's four variances, the goal length scale, the
  noise variance. The inducing inputs are a fixed subset of the training samples.

Optimizers:
- `adam`: torch.optim.Adam on the autograd gradient of L.
- `zo`: the zeroth-order stochastic method of Balasubramanian and Ghadimi (the paper's): the
  gradient estimated from function values along m random Gaussian directions,
  G = (1/m) sum_j [L(w + nu u_j) - L(w)] / nu * u_j, then w <- w - eta G (every evaluation of
  one step on the same batches: common random numbers).

The final model's posterior is built from every training sample.
"""

from __future__ import annotations

import dataclasses as dc
import time
from collections.abc import Callable

import numpy as np
import torch

from nauts_drake.prediction.convnet_gp import ConvNetGpConfig
from nauts_drake.prediction.model_file import ModelFile
from nauts_drake.prediction.policy_model import ChooseInducing, PolicyModel, Standardizer
from nauts_drake.prediction.sparse_gp import GaussianNlpd, SgprPosterior

OPTIMIZERS = ("adam", "zo")
GOAL_INPUTS = ("hindsight", "teacher")
"""What the model's goal input g is in training: `hindsight`, the displacement reached at T (the
paper's reading, the shipped behaviour-cloned models); `teacher`, the goal the demonstrator was
driving to, seen from the robot and clipped to the policy's reach -- exactly what the predictor
asks at run time, for every bearing (docs/prediction.md, "Closed-loop imitation")."""


@dc.dataclass
class TrainConfig:
    optimizer: str = "adam"
    steps: int = 100
    inducing: int = 128
    """m, the inducing inputs (a subset of the training samples)."""
    fit_batch: int = 512
    eval_batch: int = 256
    lambda1: float = 0.1
    """Paper's best."""
    lambda2: float = 10.0
    """Paper's best."""
    learning_rate: float = 0.05
    """Adam's step (log hyperparameters)."""
    zo_directions: int = 8
    zo_smoothing: float = 0.05
    """nu, in log-hyperparameter units."""
    zo_learning_rate: float = 0.05
    seed: int = 0
    float32_maps: bool = True
    """Kernel maps in float32 during training (half the memory, about 2x faster; the GP
    solves stay float64). The final posterior and predictions use float64."""
    kernel: ConvNetGpConfig = dc.field(default_factory=ConvNetGpConfig)

    def __post_init__(self):
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {self.optimizer!r}")


@dc.dataclass
class TrainLog:
    step: list[int] = dc.field(default_factory=list)
    loss: list[float] = dc.field(default_factory=list)
    nlpd: list[float] = dc.field(default_factory=list)
    rmse: list[float] = dc.field(default_factory=list)
    """RMSE of the standardized outputs on the step's evaluation batch."""
    evaluations: list[int] = dc.field(default_factory=list)
    """Cumulative evaluations of L (ZO needs m + 1 per step, Adam one with its gradient)."""
    wall_s: list[float] = dc.field(default_factory=list)


def MakeModel(train: dict[str, np.ndarray], config: TrainConfig) -> PolicyModel:
    """An untrained model: standardizers from the training data, inducing inputs chosen."""
    observations, goals = train["observation"], train["goal"].astype(np.float64)
    horizon = train["actions"].shape[1]
    flat = np.concatenate([train["actions"].reshape(len(goals), -1),
                           train["states"].reshape(len(goals), -1)], axis=1).astype(np.float64)
    scaled = observations.astype(np.float64) / 255.0
    observation_scale = Standardizer.Of(scaled, axis=(0, 2, 3))
    chosen = ChooseInducing(observations, goals, config.inducing, config.seed)
    return PolicyModel(config.kernel, horizon, observations[chosen], goals[chosen],
                       observation_scale, Standardizer.Of(flat, axis=0),
                       goal_length=float(np.median(np.linalg.norm(goals, axis=1))) or 1.0,
                       goal_reach=GoalReach({"goal": train.get("hindsight_goal", goals)}))


class Eq1:
    """L(w) on given batches, and the data prepared once (standardized tensors)."""

    def __init__(self, model: PolicyModel, data: dict[str, np.ndarray], config: TrainConfig):
        self.model, self.config = model, config
        self.o = model.Observations(data["observation"],
                                    torch.float32 if config.float32_maps else torch.float64)
        self.g = torch.from_numpy(data["goal"].astype(np.float64))
        self.reached = torch.from_numpy(data.get("hindsight_goal", data["goal"]).astype(
            np.float64))
        self.y = model.Targets(data["actions"], data["states"])

    def __call__(self, fit: np.ndarray, score: np.ndarray) -> tuple[torch.Tensor, float, float]:
        m = self.model
        posterior = m.Fit(self.o[fit], self.g[fit], self.y[fit])
        mean, var = m.Predict(posterior, self.o[score], self.g[score])
        noise = m.log_noise_variance.exp()
        nlpd = GaussianNlpd(self.y[score], mean, var + noise)
        flat = mean * torch.from_numpy(m.output_scale.std) + torch.from_numpy(
            m.output_scale.mean)
        _, states = m.Split(flat)
        goal_error = ((self.reached[score] - states[:, -1, :2]) ** 2).sum(1).mean()
        loss = self.config.lambda1 * nlpd + self.config.lambda2 * goal_error
        rmse = float((mean.detach() - self.y[score]).pow(2).mean().sqrt())
        return loss, float(nlpd.detach()), rmse


def Train(train: dict[str, np.ndarray], config: TrainConfig,
          progress: Callable[[int, float, float], None] | None = None
          ) -> tuple[PolicyModel, SgprPosterior, TrainLog]:
    """Trains on `train` (LoadPolicySamples arrays; `goal` the model's goal input, and with the
    teacher's goal as input `hindsight_goal` beside it, see `TeacherGoalInput`); returns the
    model, its posterior on every training sample, and the training log."""
    model = MakeModel(train, config)
    objective = Eq1(model, train, config)
    rng = np.random.default_rng(config.seed)
    params = [p for p in model.parameters()]
    log, evaluations, start = TrainLog(), 0, time.perf_counter()
    adam = torch.optim.Adam(params, lr=config.learning_rate) if config.optimizer == "adam" \
        else None
    n = len(objective.g)
    for step in range(1, config.steps + 1):
        order = rng.permutation(n)
        fit = np.sort(order[:min(config.fit_batch, n // 2)])
        score = np.sort(order[min(config.fit_batch, n // 2):][:config.eval_batch])
        if adam is not None:
            adam.zero_grad()
            loss, nlpd, rmse = objective(fit, score)
            loss.backward()
            adam.step()
            evaluations += 1
        else:
            with torch.no_grad():
                loss, nlpd, rmse = objective(fit, score)
                base = float(loss)
                w = torch.cat([p.detach().reshape(-1) for p in params])
                gradient = torch.zeros_like(w)
                for _ in range(config.zo_directions):
                    u = torch.from_numpy(rng.standard_normal(len(w)))
                    _Assign(params, w + config.zo_smoothing * u)
                    shifted, _, _ = objective(fit, score)
                    gradient += (float(shifted) - base) / config.zo_smoothing * u
                _Assign(params, w - config.zo_learning_rate * gradient / config.zo_directions)
            evaluations += config.zo_directions + 1
        log.step.append(step)
        log.loss.append(float(loss.detach()))
        log.nlpd.append(nlpd)
        log.rmse.append(rmse)
        log.evaluations.append(evaluations)
        log.wall_s.append(time.perf_counter() - start)
        if progress is not None:
            progress(step, float(loss.detach()), nlpd)
    with torch.no_grad():
        posterior = model.Fit(model.Observations(train["observation"]), objective.g,
                              objective.y)
    return model, posterior, log


def TeacherGoalInput(data: dict[str, np.ndarray], reach: float) -> dict[str, np.ndarray]:
    """`data` with the teacher's goal (`teacher_goal`, clipped to `reach` as the predictor
    clips at run time) as the goal input, the hindsight goal kept as `hindsight_goal`."""
    teacher = data["teacher_goal"].astype(np.float64)
    length = np.linalg.norm(teacher, axis=1, keepdims=True)
    clipped = teacher * np.minimum(1.0, reach / np.maximum(length, 1e-300))  # as ClipToReach
    return {**data, "goal": clipped, "hindsight_goal": data["goal"]}


def GoalReach(data: dict[str, np.ndarray]) -> float:
    """The policy's reach (m): the 95th percentile of the hindsight goals' length."""
    return float(np.percentile(np.linalg.norm(data["goal"].astype(np.float64), axis=1), 95))


def _Assign(params: list[torch.nn.Parameter], flat: torch.Tensor) -> None:
    k = 0
    for p in params:
        p.data.copy_(flat[k:k + p.numel()].reshape(p.shape))
        k += p.numel()


def ToModelFile(model: PolicyModel, posterior: SgprPosterior, policy: str, dt: float,
                extra: dict | None = None) -> ModelFile:
    """The model file of a trained model (`extra`: training command, data summary, metrics)."""
    header = {"policy": policy, "horizon": model.horizon, "dt": dt,
              "kernel": dc.asdict(model.kernel.config), "params": dc.asdict(model.kernel.Params()),
              "goal_length": float(model.log_goal_length.detach().exp()),
              "goal_reach": model.goal_reach,
              "noise_variance": float(model.log_noise_variance.detach().exp()),
              "jitter": posterior.jitter, **(extra or {})}
    inducing = np.asarray(model.inducing_observations)
    if inducing.dtype != np.uint8:
        inducing = np.clip(np.round(inducing * 255.0), 0, 255).astype(np.uint8)
    arrays = {"inducing_observations": inducing,
              "inducing_goals": model.inducing_goals.astype(np.float32),
              "alpha": posterior.alpha.detach().numpy().astype(np.float32),
              # float64: the variance is prior + k^T W k, a near-cancellation (float32 W was
              # off by 1 % at a variance of 0.01).
              "w": posterior.w.detach().numpy().astype(np.float64),
              "observation_mean": model.observation_scale.mean.astype(np.float32),
              "observation_std": model.observation_scale.std.astype(np.float32),
              "output_mean": model.output_scale.mean.astype(np.float32),
              "output_std": model.output_scale.std.astype(np.float32)}
    return ModelFile(header, arrays)
