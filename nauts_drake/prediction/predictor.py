"""Predicting at control time: a policy model file -> the next T commands and states.

`PredictorCore` is the lean inference path (numpy, no autograd; the same arithmetic as the
training code's torch kernel, checked against it in tests): the inducing inputs' pooled,
standardized images and their per-layer self-covariance maps are computed once at load, so one
prediction is one kernel row k(x, Z) (1 x m), `alpha` and `w` products. A model whose header
names `observation_features` appends them to the observation before its kernel
(`nauts_drake.prediction.features`); its input is still the contract's observation.

`GpPredictor` is the Drake system, one per policy:
- input `observation` (C*H*W, the contract's camera tensor in [0, 1]) and `relative_goal` (2:
  [dx, dy] of the goal in the robot frame, metres); the goal's length is clipped to the model's
  `goal_reach` (what this policy covered over the horizon in its training data: the models were
  trained on hindsight goals, so a goal 20 m away is asked as "head that way, at your pace");
- outputs `predicted_actions` (2 T: [v, omega] for steps 1..T, m/s and rad/s, row-major;
  step 1 is the command for [t_p, t_p + dt)), `predicted_states` (3 T: [dx, dy, dyaw] at the end
  of steps 1..T relative to the pose at t_p, robot frame then, m and rad),
  `predicted_variance` (3 T: the predictive variance of each state output, latent + noise, in
  m^2 and rad^2) and `prediction_time` (1: t_p, the time the prediction was made; -1 before
  the first), all published from discrete state updated every `period` (reading them calls no
  Python). A non-finite input keeps the previous prediction (and its time). The predictors of
  NAUTS share no mutable state.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from nauts_drake.prediction.features import (
    CameraFromHeader,
    CheckFeatures,
    ObservationShape,
    WithFeatures,
)
from nauts_drake.prediction.model_file import ModelFile, ReadModelFile
from nauts_drake.signals import (
    OBSERVATION,
    PREDICTED_ACTIONS,
    PREDICTED_STATES,
    PREDICTED_VARIANCE,
    PREDICTION_TIME,
    RELATIVE_GOAL,
)


class PredictorCore:
    """`dtype` float64 (default) or float32 (about 1.5x faster; the variance then loses
    digits to the prior - k^T W k cancellation, so W stays float64)."""

    def __init__(self, model: ModelFile, dtype=np.float64):
        self.dtype = np.dtype(dtype)
        h = model.header
        self.horizon = model.horizon
        self.layers = int(h["kernel"]["layers"])
        self.filter_size = int(h["kernel"]["filter_size"])
        self.pool = int(h["kernel"]["input_pool"])
        p = h["params"]
        self.w_var, self.b_var = p["weight_variance"], p["bias_variance"]
        self.rw_var, self.rb_var = p["readout_weight_variance"], p["readout_bias_variance"]
        self.goal_length = float(h["goal_length"])
        self.goal_reach = float(h["goal_reach"])
        a = model.arrays
        self.obs_mean, self.obs_std = a["observation_mean"], a["observation_std"]
        self.out_mean, self.out_std = a["output_mean"], a["output_std"]
        self.output_noise = np.asarray(a["output_noise"], np.float64) if "output_noise" in a \
            else np.full(5 * model.horizon, float(h["noise_variance"]))
        """Noise variance per standardized output (the shared one when the file has none)."""
        self.alpha, self.w = a["alpha"].astype(self.dtype), a["w"].astype(np.float64)
        self.features = tuple(h.get("observation_features", ()))
        """Channels computed from the observation before the kernel (`features`)."""
        self.feature_camera = CameraFromHeader(h.get("feature_camera"))
        self.shape = ObservationShape(h, a["inducing_observations"].shape[1:])
        """The observation this model reads (C x H x W), before its features."""
        CheckFeatures(self.features, self.shape[0])
        self.z = self._Prepare(a["inducing_observations"].astype(np.float64) / 255.0)
        self.z_goals = a["inducing_goals"].astype(self.dtype)
        self.z_maps = self._SelfMaps(self.z)
        self.z_roots = [np.sqrt(m) for m in self.z_maps[:-1]]

    def Predict(self, observation: np.ndarray, goal: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, float]:
        """(actions (T, 2), states (T, 3), latent variance) for one observation (C*H*W or
        C x H x W, in [0, 1]) and relative goal (2,)."""
        x = self._Prepare(self.Featured(np.asarray(observation, np.float64).reshape(
            (1,) + self.shape)))
        x_maps = self._SelfMaps(x)
        k = np.einsum("nchw,mchw->mhw", x, self.z, optimize=False) / x.shape[1]  # (m, h, w)
        for layer in range(self.layers):
            k = _WindowMean(k, self.filter_size)
            k *= self.w_var
            k += self.b_var
            root = np.sqrt(x_maps[layer]) * self.z_roots[layer]
            k = _Relu(k, root)
        k_obs = self.rb_var + self.rw_var * k.mean(axis=(1, 2))
        d2 = ((self.z_goals - np.asarray(goal, self.dtype)[None, :2]) ** 2).sum(1)
        row = k_obs * np.exp(-d2 / (2 * self.goal_length**2))
        prior = float(self.rb_var + self.rw_var * x_maps[-1].mean())
        mean = row @ self.alpha * self.out_std + self.out_mean
        row64 = row.astype(np.float64)
        variance = max(prior + float(row64 @ self.w @ row64), 1e-12)
        t = self.horizon
        return mean[:2 * t].reshape(t, 2), mean[2 * t:].reshape(t, 3), variance

    def Featured(self, images: np.ndarray) -> np.ndarray:
        """(N, C, H, W) observations in [0, 1] with this model's feature channels appended."""
        return WithFeatures(images, self.features, self.feature_camera)

    def _Prepare(self, images: np.ndarray) -> np.ndarray:
        x = (images - self.obs_mean[None, :, None, None]) / self.obs_std[None, :, None, None]
        p = self.pool
        if p > 1:
            n, c, h, w = x.shape
            x = x[:, :, :h // p * p, :w // p * p].reshape(n, c, h // p, p, w // p, p).mean(
                axis=(3, 5))
        return x.astype(self.dtype)

    def _SelfMaps(self, x: np.ndarray) -> list[np.ndarray]:
        k = (x * x).mean(axis=1)
        maps = []
        for _ in range(self.layers):
            k = self.b_var + self.w_var * _WindowMean(k, self.filter_size)
            maps.append(k)
            k = k / 2.0
        maps.append(k)
        return maps


def _WindowMean(maps: np.ndarray, k: int) -> np.ndarray:
    """k x k window mean over the last two axes, zero padding, divisor k^2 (separable sums
    into one padded buffer: np.pad and Python's sum() cost more than the arithmetic here)."""
    if k == 1:
        return maps.copy()
    r = k // 2
    h, w = maps.shape[-2:]
    padded = np.zeros(maps.shape[:-2] + (h + 2 * r, w + 2 * r), maps.dtype)
    padded[..., r:r + h, r:r + w] = maps
    rows = padded[..., 0:h, :].copy()
    for i in range(1, k):
        rows += padded[..., i:i + h, :]
    out = rows[..., 0:w].copy()
    for j in range(1, k):
        out += rows[..., j:j + w]
    out *= 1.0 / (k * k)
    return out


def _Relu(c: np.ndarray, root: np.ndarray) -> np.ndarray:
    """The arc-cosine expectation for covariance c and sqrt(ab) = root (in place on c)."""
    root = np.maximum(root, 1e-6)
    cos = c / root
    np.minimum(cos, 1 - 1e-7, out=cos)
    np.maximum(cos, -1 + 1e-7, out=cos)
    sin = cos * cos
    np.subtract(1.0, sin, out=sin)
    np.sqrt(sin, out=sin)
    theta = np.arccos(cos)
    np.subtract(math.pi, theta, out=theta)
    theta *= cos
    theta += sin
    theta *= root
    theta *= 1.0 / (2 * math.pi)
    return theta


def ClipToReach(goal: np.ndarray, reach) -> np.ndarray:
    """The relative goal [dx, dy] (m) shortened to `reach` (m) where it is longer: (2,) for one
    reach, (N, 2) for an array of N (each policy's own, as the batched predictor asks)."""
    goal = np.asarray(goal, np.float64)[:2]
    reach = np.asarray(reach, np.float64)
    distance = float(np.hypot(goal[0], goal[1]))
    scale = np.where(distance > reach, reach / max(distance, 1e-300), 1.0)
    return np.multiply.outer(scale, goal)


class GpPredictor(LeafSystem):
    """One policy's predictor (see the module docstring)."""

    def __init__(self, model_path: str | Path, period: float, dtype=np.float64):
        super().__init__()
        if not period > 0:
            raise ValueError(f"predictor period must be positive, got {period}")
        model = ReadModelFile(model_path)
        self.core = PredictorCore(model, dtype)
        self.policy = str(model.header["policy"])
        t = self.core.horizon
        size = int(np.prod(self.core.shape))
        self._observation = self.DeclareVectorInputPort(OBSERVATION, size)
        self._goal = self.DeclareVectorInputPort(RELATIVE_GOAL, 2)
        self._actions = self.DeclareDiscreteState(2 * t)
        self._states = self.DeclareDiscreteState(3 * t)
        self._variance = self.DeclareDiscreteState(3 * t)
        self._time = self.DeclareDiscreteState([-1.0])
        self.DeclareStateOutputPort(PREDICTED_ACTIONS, self._actions)
        self.DeclareStateOutputPort(PREDICTED_STATES, self._states)
        self.DeclareStateOutputPort(PREDICTED_VARIANCE, self._variance)
        self.DeclareStateOutputPort(PREDICTION_TIME, self._time)
        self._state_scale = self.core.out_std[2 * t:].astype(np.float64) ** 2
        self._noise = self.core.output_noise[2 * t:]
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Update)

    def _Update(self, context: Context, state: DiscreteValues) -> None:
        observation = self._observation.Eval(context)
        goal = self._goal.Eval(context)
        if not (np.all(np.isfinite(observation)) and np.all(np.isfinite(goal))):
            return  # keep the previous prediction
        actions, states, variance = self.core.Predict(
            observation, ClipToReach(goal, self.core.goal_reach))
        state.set_value(self._actions, actions.ravel())
        state.set_value(self._states, states.ravel())
        state.set_value(self._variance, (variance + self._noise) * self._state_scale)
        state.set_value(self._time, [context.get_time()])
