"""A policy's prediction model f_i(o, g) -> (a_1..T, s_1..T): a shallow GP (Sec. III-A).

Inputs: the observation o (C x H x W in [0, 1], standardized per channel with the training
data's statistics) and the relative goal g ([dx, dy] in the robot frame, metres). Outputs, D =
5 T values: the next T commands [v, omega] then the next T states [dx, dy, dyaw] relative to
now, each standardized with the training data's mean and std.

Kernel: k((o, g), (o', g')) = K_ConvNet-GP(o, o') * exp(-|g - g'|^2 / (2 l^2)). A product,
because what a policy does depends on the terrain *and* the goal jointly: two samples are alike
only when both their observations and their goals are (a sum would call samples with the same
goal alike on any terrain). The ConvNet-GP's readout variance is the output scale; l and the
noise variance are learned beside the layer variances (all in log space).

The GP is an SGPR (`nauts_drake.prediction.sparse_gp`) on m inducing inputs: a subset of the
training samples (chosen spread out in goal space and observation: farthest-point sampling on
the standardized features), fixed during training.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import torch

from nauts_drake.prediction.convnet_gp import ConvNetGpConfig, ConvNetGpKernel, ConvNetGpParams
from nauts_drake.prediction.sparse_gp import FitSgpr, PredictSgpr, SgprPosterior


@dc.dataclass
class Standardizer:
    """x -> (x - mean) / std per feature (std floored so constant features stay finite)."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def Of(cls, values: np.ndarray, axis) -> Standardizer:
        return cls(values.mean(axis=axis), np.maximum(values.std(axis=axis), 1e-6))

    def Apply(self, values):
        return (values - self.mean) / self.std

    def Undo(self, values):
        return values * self.std + self.mean


class PolicyModel(torch.nn.Module):
    def __init__(self, kernel_config: ConvNetGpConfig, horizon: int,
                 inducing_observations: np.ndarray, inducing_goals: np.ndarray,
                 observation_scale: Standardizer, output_scale: Standardizer,
                 params: ConvNetGpParams | None = None, goal_length: float = 1.0,
                 noise_variance: float = 0.1, goal_reach: float = 2.0):
        super().__init__()
        self.horizon = horizon
        self.goal_reach = float(goal_reach)
        """The relative goal's length this policy covers over the horizon (metres; the 95th
        percentile of the training goals): control-time goals are clipped to it."""
        self.kernel = ConvNetGpKernel(kernel_config, params)
        self.log_goal_length = torch.nn.Parameter(torch.tensor(math.log(goal_length),
                                                               dtype=torch.float64))
        self.log_noise_variance = torch.nn.Parameter(torch.tensor(math.log(noise_variance),
                                                                  dtype=torch.float64))
        self.observation_scale = observation_scale
        self.output_scale = output_scale
        self.inducing_observations = np.asarray(inducing_observations)  # uint8 or float, raw
        self.inducing_goals = np.asarray(inducing_goals, np.float64)

    # --- inputs and outputs -----------------------------------------------------------------

    def Observations(self, raw: np.ndarray, dtype: torch.dtype = torch.float64) -> torch.Tensor:
        """Raw observations (N, C, H, W) (uint8 0-255 or floats in [0, 1]) standardized, as
        `dtype` (the kernel's maps then stay in it: float32 halves training memory)."""
        raw = np.asarray(raw)
        values = raw.astype(np.float64) / 255.0 if raw.dtype == np.uint8 else raw.astype(
            np.float64)
        s = self.observation_scale
        return torch.from_numpy((values - s.mean[None, :, None, None])
                                / s.std[None, :, None, None]).to(dtype)

    def Targets(self, actions: np.ndarray, states: np.ndarray) -> torch.Tensor:
        """(N, T, 2) and (N, T, 3) -> standardized (N, 5 T)."""
        flat = np.concatenate([actions.reshape(len(actions), -1),
                               states.reshape(len(states), -1)], axis=1)
        return torch.from_numpy(self.output_scale.Apply(flat.astype(np.float64)))

    def Split(self, flat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """De-standardized (N, 5 T) -> actions (N, T, 2), states (N, T, 3)."""
        t = self.horizon
        return flat[:, :2 * t].reshape(-1, t, 2), flat[:, 2 * t:].reshape(-1, t, 3)

    # --- the GP -------------------------------------------------------------------------------

    def Kernel(self, o1: torch.Tensor, g1: torch.Tensor, o2: torch.Tensor | None = None,
               g2: torch.Tensor | None = None, diag: bool = False) -> torch.Tensor:
        length = self.log_goal_length.exp()
        if o2 is None:
            o2, g2 = o1, g1
        if diag:
            return self.kernel(o1, o2, diag=True) * torch.exp(
                -((g1 - g2) ** 2).sum(1) / (2 * length**2))
        return self.kernel(o1, o2) * torch.exp(-torch.cdist(g1, g2) ** 2 / (2 * length**2))

    def Inducing(self, dtype: torch.dtype = torch.float64) -> tuple[torch.Tensor, torch.Tensor]:
        return (self.Observations(self.inducing_observations, dtype),
                torch.from_numpy(self.inducing_goals))

    def Fit(self, observations: torch.Tensor, goals: torch.Tensor, targets: torch.Tensor
            ) -> SgprPosterior:
        z_o, z_g = self.Inducing(observations.dtype)
        return FitSgpr(self.Kernel(z_o, z_g), self.Kernel(z_o, z_g, observations, goals),
                       targets, self.log_noise_variance.exp())

    def Predict(self, posterior: SgprPosterior, observations: torch.Tensor, goals: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Standardized mean (N, 5 T) and latent variance (N,) (a standardized output unit)."""
        z_o, z_g = self.Inducing(observations.dtype)
        return PredictSgpr(posterior, self.Kernel(observations, goals, z_o, z_g),
                           self.Kernel(observations, goals, observations, goals, diag=True))


def ChooseInducing(observations: np.ndarray, goals: np.ndarray, count: int, seed: int
                   ) -> np.ndarray:
    """Indices of `count` samples spread out: farthest-point sampling on [standardized goal,
    per-channel means of the observation in a 2 x 2 grid] from a seeded first point."""
    n = len(goals)
    if count >= n:
        return np.arange(n)
    c = observations.shape[1]
    h, w = observations.shape[2] // 2, observations.shape[3] // 2
    coarse = observations[:, :, :2 * h, :2 * w].astype(np.float64).reshape(
        n, c, 2, h, 2, w).mean(axis=(3, 5)).reshape(n, -1)
    features = np.concatenate([goals, coarse], axis=1)
    features = (features - features.mean(0)) / np.maximum(features.std(0), 1e-9)
    chosen = [int(np.random.default_rng(seed).integers(n))]
    distance = np.linalg.norm(features - features[chosen[0]], axis=1)
    for _ in range(count - 1):
        nxt = int(np.argmax(distance))
        chosen.append(nxt)
        distance = np.minimum(distance, np.linalg.norm(features - features[nxt], axis=1))
    return np.asarray(sorted(chosen))
