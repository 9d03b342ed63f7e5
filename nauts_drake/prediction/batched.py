"""The N policies' forecasts in one evaluation: `BatchedPredictorCore` and `BatchedGpPredictor`.

Every NAUTS policy model has the same kernel (layers, filter, pooling, inducing-set size); only
its hyperparameters, standardization and posterior differ. One evaluation therefore stacks the
N models: the observation is standardized and pooled once per policy (numpy, N x C x h x w),
and one compiled kernel (numba) walks all N x m inducing inputs with the per-policy
hyperparameters broadcast. The kernel keeps the inducing axis innermost, so each layer's
window mean and arc-cosine step run on contiguous vectors of m values.

Precision (`dtype`):
- float64: the same arithmetic as `PredictorCore` (exact `acos`); equal to it to rounding.
- float32 (the default of `!Nauts`): the convolutional kernel in float32 with the arc-cosine
  by the minimax polynomial of Abramowitz & Stegun 4.4.46 (|error| <= 2e-8 rad, below float32's
  resolution of [0, pi]); the readout (k_obs, the goal kernel, `alpha`, `W`, the variance) stays
  float64. Against float64 on the shipped models: the forecast means agree to about 1e-5
  (m/s, rad/s, m, rad), the variances to a relative 1e-5 (tests/prediction/test_batched.py;
  `python benchmarks/nauts_step.py` prints the measured gaps).

The first call in a process compiles the kernel (about 2 s) unless numba's cache beside this
file holds it (`cache=True`; it is written on first use where the folder is writable).

The kernels repeat bit for bit on any x86-64 CPU: numba compiles them for the host, and with
`fastmath` LLVM may fuse multiply-adds, reorder sums and use approximate square roots in ways
that depend on the CPU it targets (measured: the same trial with numba's target set to a generic
x86-64 CPU left the host's trajectory at the first forecast). Without it every operation is one
IEEE-754 operation in the order written, and vectorizing the inducing axis does not change a
bit (`KERNEL_FASTMATH`; tests/prediction/test_batched.py runs the kernels compiled for both
targets; docs/benchmark.md, "The same trajectory on any CPU").
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from nauts_drake.io import UserInputError
from nauts_drake.prediction.model_file import ModelFile
from nauts_drake.prediction.predictor import ClipToReach, PredictorCore
from nauts_drake.signals import (
    OBSERVATION,
    PREDICTED_ACTIONS,
    PREDICTED_STATES,
    PREDICTED_VARIANCE,
    PREDICTION_TIME,
    RELATIVE_GOAL,
)

PRECISIONS = {"float32": np.float32, "float64": np.float64}
KERNEL_FASTMATH = False
"""numba's `fastmath` for the kernels: off, so that they round the same on every CPU (see the
module docstring; `python benchmarks/cpu_rounding.py --kernel-cost` times both)."""


class BatchedPredictorCore:
    """The N models' predictions for one observation and N relative goals in one evaluation."""

    def __init__(self, models: Sequence[ModelFile], dtype=np.float32, fastmath: bool = False):
        if not models:
            raise ValueError("a batched predictor needs at least one model")
        self.dtype = np.dtype(dtype)
        self._self_map_roots, self._kernel_means = Kernels(fastmath)
        cores = [PredictorCore(model) for model in models]  # float64: the stacked arrays' source
        first = cores[0]
        for model, core in zip(models, cores, strict=True):
            mine = (core.layers, core.filter_size, core.pool, core.shape, core.horizon,
                    core.z.shape[0], core.features, core.feature_camera)
            theirs = (first.layers, first.filter_size, first.pool, first.shape, first.horizon,
                      first.z.shape[0], first.features, first.feature_camera)
            if mine != theirs:
                raise UserInputError(
                    f"policy {model.header['policy']}: kernel (layers, filter, pool, input shape, "
                    f"horizon, inducing points, observation features, their camera) {mine} "
                    f"differs from {theirs} of policy "
                    f"{models[0].header['policy']}; batched forecasts need one kernel shape "
                    "(set `forecasts: separate`)")
        self.policies = [str(model.header["policy"]) for model in models]
        self.horizon, self.shape = first.horizon, first.shape
        self._featured = first.Featured  # the same features for all (checked above)
        self.layers, self.radius, self.pool = first.layers, first.filter_size // 2, first.pool
        self.output_noise = np.stack([core.output_noise for core in cores])  # (N, 5T)
        self.goal_reach = np.array([core.goal_reach for core in cores])

        def Stack(values, dtype=np.float64):
            return np.ascontiguousarray(np.stack([np.asarray(v, np.float64) for v in values]),
                                        dtype=dtype)

        self.w_var = Stack([c.w_var for c in cores])
        self.b_var = Stack([c.b_var for c in cores])
        self.rw_var = Stack([c.rw_var for c in cores])
        self.rb_var = Stack([c.rb_var for c in cores])
        self.goal_length = Stack([c.goal_length for c in cores])
        self.obs_mean = Stack([c.obs_mean for c in cores])[:, :, None, None]
        self.obs_std = Stack([c.obs_std for c in cores])[:, :, None, None]
        # Inducing axis last: (N, C, h, w, m) and (N, L, h, w, m).
        self.z = Stack([np.moveaxis(c.z, 0, -1) for c in cores], self.dtype)
        self.z_roots = Stack([np.moveaxis(np.stack(c.z_roots, 1), 0, -1) for c in cores],
                             self.dtype)
        self.z_goals = Stack([c.z_goals for c in cores])  # (N, m, 2)
        self.alpha = Stack([c.alpha for c in cores])  # (N, m, 5T)
        self.w = Stack([c.w for c in cores])  # (N, m, m)
        self.out_mean = Stack([c.out_mean for c in cores])
        self.out_std = Stack([c.out_std for c in cores])
        self._kernel_w_var = self.w_var.astype(self.dtype)
        self._kernel_b_var = self.b_var.astype(self.dtype)
        self._polynomial_acos = self.dtype == np.float32
        self._k_mean = np.empty((len(cores), self.z.shape[-1]), self.dtype)

    def __len__(self) -> int:
        return len(self.policies)

    def Predict(self, observation: np.ndarray, goals: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(actions (N, T, 2), states (N, T, 3), latent variances (N,)) for one observation
        (C*H*W or C x H x W, in [0, 1]) and each policy's relative goal (N x 2, metres)."""
        x = self._Prepare(self._featured(np.asarray(observation, np.float64).reshape(
            (1,) + self.shape))[0])
        x_roots, last_mean = self._self_map_roots(x, self.w_var, self.b_var, self.layers,
                                                  self.radius)
        self._kernel_means(x.astype(self.dtype), self.z, x_roots.astype(self.dtype),
                           self.z_roots, self._kernel_w_var, self._kernel_b_var, self.radius,
                           self._polynomial_acos, self._k_mean)
        k_obs = self.rb_var[:, None] + self.rw_var[:, None] * self._k_mean  # float64 (N, m)
        goals = np.asarray(goals, np.float64).reshape(len(self), 2)
        d2 = ((self.z_goals - goals[:, None, :]) ** 2).sum(axis=2)
        row = k_obs * np.exp(-d2 / (2 * self.goal_length[:, None] ** 2))
        prior = self.rb_var + self.rw_var * last_mean
        mean = (row[:, None, :] @ self.alpha)[:, 0] * self.out_std + self.out_mean
        variance = np.maximum(prior + (row[:, None, :] @ self.w @ row[:, :, None])[:, 0, 0],
                              1e-12)
        t = self.horizon
        return (mean[:, :2 * t].reshape(-1, t, 2), mean[:, 2 * t:].reshape(-1, t, 3),
                variance)

    def _Prepare(self, image: np.ndarray) -> np.ndarray:
        """Pooled, then standardized per policy (N, C, h, w), float64: pooling and the per-channel
        affine standardization commute, so the image is pooled once for all N."""
        p = self.pool
        if p > 1:
            c, h, w = image.shape
            image = image[:, :h // p * p, :w // p * p].reshape(c, h // p, p, w // p, p).mean(
                axis=(2, 4))
        return (image[None] - self.obs_mean) / self.obs_std


class BatchedGpPredictor(LeafSystem):
    """All N policies' predictors in one system, updated in one evaluation every `period`.

    `models`: the policies' model files, read (`ReadModelFile`); `names`: their port prefixes.
    Inputs `observation` (C*H*W, in [0, 1]) and `relative_goal` (2: [dx, dy] in the robot frame,
    metres); each policy's goal is clipped to its own `goal_reach` as `GpPredictor` does.
    Outputs, for each policy name n of `names`: `n.predicted_actions` (2T), `n.predicted_states`
    (3T), `n.predicted_variance` (3T) and `n.prediction_time` (1), with the units and layout of
    `GpPredictor`'s ports of the same names (nauts_drake.prediction.predictor), all published
    from discrete state. A non-finite input keeps every previous prediction.
    """

    def __init__(self, models: Sequence[ModelFile], names: Sequence[str], period: float,
                 precision: str = "float32", fastmath: bool = False):
        super().__init__()
        if not period > 0:
            raise ValueError(f"predictor period must be positive, got {period}")
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {sorted(PRECISIONS)}, got {precision!r}")
        self.core = BatchedPredictorCore(models, PRECISIONS[precision], fastmath)
        self.names = list(names)
        t = self.core.horizon
        self._observation = self.DeclareVectorInputPort(OBSERVATION, int(np.prod(self.core.shape)))
        self._goal = self.DeclareVectorInputPort(RELATIVE_GOAL, 2)
        self._state = {}
        for name in self.names:
            for port, size, initial in ((PREDICTED_ACTIONS, 2 * t, None),
                                        (PREDICTED_STATES, 3 * t, None),
                                        (PREDICTED_VARIANCE, 3 * t, None),
                                        (PREDICTION_TIME, 1, -1.0)):
                index = self.DeclareDiscreteState(size) if initial is None else \
                    self.DeclareDiscreteState([initial])
                self._state[name, port] = index
                self.DeclareStateOutputPort(f"{name}.{port}", index)
        self._state_scale = self.core.out_std[:, 2 * t:] ** 2
        self._noise = self.core.output_noise[:, 2 * t:]
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Update)

    def ForecastOutput(self, name: str, port: str):
        """The output port of policy `name`'s forecast `port` (one of FORECAST_PORTS)."""
        return self.GetOutputPort(f"{name}.{port}")

    def _Update(self, context: Context, state: DiscreteValues) -> None:
        observation = self._observation.Eval(context)
        goal = np.asarray(self._goal.Eval(context), np.float64)
        if not (np.all(np.isfinite(observation)) and np.all(np.isfinite(goal))):
            return  # keep the previous predictions
        actions, states, variance = self.core.Predict(
            observation, ClipToReach(goal, self.core.goal_reach))
        now = [context.get_time()]
        for n, name in enumerate(self.names):
            state.set_value(self._state[name, PREDICTED_ACTIONS], actions[n].ravel())
            state.set_value(self._state[name, PREDICTED_STATES], states[n].ravel())
            state.set_value(self._state[name, PREDICTED_VARIANCE],
                            (variance[n] + self._noise[n]) * self._state_scale[n])
            state.set_value(self._state[name, PREDICTION_TIME], now)


@numba.njit(cache=True, fastmath=KERNEL_FASTMATH, error_model="numpy")
def _SelfMapRoots(x, w_var, b_var, layers, radius):
    """The observation's own covariance maps as each policy sees it, float64 (as
    `PredictorCore._SelfMaps`, the hyperparameters per policy): (sqrt of the maps of layers
    1..L (N, L, h, w), the spatial mean of the last map halved (N,): the prior's term)."""
    n_policies, channels, h, w = x.shape
    r = radius
    width = 2 * r + 1
    padded = np.zeros((h + 2 * r, w + 2 * r))
    window = np.empty((h, w))  # every entry written before it is read
    roots = np.empty((n_policies, layers, h, w))
    last = np.empty(n_policies)
    for n in range(n_policies):
        for i in range(h):
            for j in range(w):
                s = 0.0
                for c in range(channels):
                    s += x[n, c, i, j] * x[n, c, i, j]
                padded[i + r, j + r] = s / channels
        total = padded[r:r + h, r:r + w].sum()
        for layer in range(layers):
            for i in range(h):
                for j in range(w):
                    s = 0.0
                    for di in range(width):
                        for dj in range(width):
                            s += padded[i + di, j + dj]
                    window[i, j] = b_var[n] + w_var[n] * (s / (width * width))
            total = 0.0
            for i in range(h):
                for j in range(w):
                    roots[n, layer, i, j] = math.sqrt(window[i, j])
                    padded[i + r, j + r] = window[i, j] / 2.0
                    total += window[i, j] / 2.0
        last[n] = total / (h * w)
    return roots, last


def Kernels(fastmath: bool = False):
    """(self-map kernel, kernel means) compiled without fastmath (the shipped kernels, the same
    bits on any CPU), or with `fastmath` on the means kernel as before issue 33 (about 8 %
    faster there; rounds by the CPU numba targets). The fastmath pair is compiled on first use
    in each process, not cached: numba's cache would not tell it from the shipped pair."""
    global _FASTMATH_KERNELS
    if not fastmath:
        return _SelfMapRoots, _KernelMeans
    if _FASTMATH_KERNELS is None:
        _FASTMATH_KERNELS = (_SelfMapRoots, numba.njit(fastmath=True, error_model="numpy")(
            _KernelMeans.py_func))
    return _FASTMATH_KERNELS


_FASTMATH_KERNELS = None


# Abramowitz & Stegun 4.4.46: acos(a) = sqrt(1 - a) (A0 + A1 a + ... + A7 a^7), 0 <= a <= 1.
_A0, _A1, _A2, _A3 = 1.5707963050, -0.2145988016, 0.0889789874, -0.0501743046
_A4, _A5, _A6, _A7 = 0.0308918810, -0.0170881256, 0.0066700901, -0.0012624911


@numba.njit(inline="always", fastmath=KERNEL_FASTMATH, error_model="numpy")
def _RootAndCos(window_sum, scale, shift, x_root, z_root, floor, lo, hi):
    """One entry of a layer: sqrt(k_xx k_zz) (floored) and the clamped cosine of the windowed,
    scaled covariance against it. Inlined into the kernel's loops."""
    root = x_root * z_root
    root = root if root > floor else floor
    cos = (window_sum * scale + shift) / root
    cos = cos if cos < hi else hi
    cos = cos if cos > lo else lo
    return root, cos


@numba.njit(cache=True, fastmath=KERNEL_FASTMATH, error_model="numpy")
def _KernelMeans(x, z, x_roots, z_roots, w_var, b_var, radius, polynomial_acos, out):
    """out[n, j] = the spatial mean of the last layer's covariance map between the observation
    (as policy n standardizes it) and policy n's inducing input j.

    x (N, C, h, w); z (N, C, h, w, m); x_roots, z_roots: sqrt of the self-covariance maps per
    layer, (N, L, h, w) and (N, L, h, w, m); w_var, b_var (N,); out (N, m). One dtype for all.
    Clamps are written as conditional expressions, not min/max: those keep LLVM from
    vectorizing the inner loops.
    """
    n_policies, channels, h, w, m = z.shape
    layers = x_roots.shape[1]
    r = radius
    width = 2 * r + 1
    dtype = z.dtype
    padded = np.zeros((h + 2 * r, w + 2 * r, m), dtype)  # the border stays zero
    rows = np.empty((h, w + 2 * r, m), dtype)
    acc = np.empty(m, dtype)
    one = dtype.type(1.0)
    lo, hi, floor = dtype.type(-1 + 1e-7), dtype.type(1 - 1e-7), dtype.type(1e-6)
    pi, inv_2pi = dtype.type(math.pi), dtype.type(1.0 / (2.0 * math.pi))
    a0, a1, a2, a3 = dtype.type(_A0), dtype.type(_A1), dtype.type(_A2), dtype.type(_A3)
    a4, a5, a6, a7 = dtype.type(_A4), dtype.type(_A5), dtype.type(_A6), dtype.type(_A7)
    inv_channels = dtype.type(1.0 / channels)
    inv_window = dtype.type(1.0 / (width * width))
    inv_area = dtype.type(1.0 / (h * w))
    for n in range(n_policies):
        for i in range(h):
            for j in range(w):
                xv = x[n, 0, i, j]
                for k in range(m):
                    acc[k] = xv * z[n, 0, i, j, k]
                for c in range(1, channels):
                    xv = x[n, c, i, j]
                    for k in range(m):
                        acc[k] += xv * z[n, c, i, j, k]
                for k in range(m):
                    padded[i + r, j + r, k] = acc[k] * inv_channels
        scale, shift = w_var[n] * inv_window, b_var[n]
        for layer in range(layers):
            for i in range(h):  # window sums down the rows, then across
                for j in range(w + 2 * r):
                    for k in range(m):
                        rows[i, j, k] = padded[i, j, k]
                    for d in range(1, width):
                        for k in range(m):
                            rows[i, j, k] += padded[i + d, j, k]
            for i in range(h):
                for j in range(w):
                    for k in range(m):
                        acc[k] = rows[i, j, k]
                    for d in range(1, width):
                        for k in range(m):
                            acc[k] += rows[i, j + d, k]
                    x_root = x_roots[n, layer, i, j]
                    if polynomial_acos:  # two loops: a branch inside one stops vectorizing
                        for k in range(m):
                            root, cos = _RootAndCos(acc[k], scale, shift, x_root,
                                                    z_roots[n, layer, i, j, k], floor, lo, hi)
                            a = abs(cos)
                            poly = ((((((a7 * a + a6) * a + a5) * a + a4) * a + a3) * a + a2)
                                    * a + a1) * a + a0
                            half = math.sqrt(one - a) * poly
                            theta = half if cos >= 0 else pi - half
                            padded[i + r, j + r, k] = root * inv_2pi * (
                                math.sqrt(one - cos * cos) + (pi - theta) * cos)
                    else:
                        for k in range(m):
                            root, cos = _RootAndCos(acc[k], scale, shift, x_root,
                                                    z_roots[n, layer, i, j, k], floor, lo, hi)
                            padded[i + r, j + r, k] = root * inv_2pi * (
                                math.sqrt(one - cos * cos) + (pi - math.acos(cos)) * cos)
        for k in range(m):
            acc[k] = 0
        for i in range(h):
            for j in range(w):
                for k in range(m):
                    acc[k] += padded[i + r, j + r, k]
        for k in range(m):
            out[n, k] = acc[k] * inv_area
