"""Held-out quality of a policy model: RMSE per output, 2-sigma coverage, NLL, and two anchors.

On held-out episodes (`nauts-drake data split`), with the lean predictor (`PredictorCore`):

- RMSE of v and omega (over the T steps) and of dx, dy, dyaw at the horizon's end;
- 2-sigma coverage per output group: the share of targets inside mean +- 2 sqrt(var + noise)
  in standardized units (about 95 % when calibrated);
- NLL: the Gaussian negative log predictive density (standardized outputs, summed over 5 T);
- anchors on the same samples: the *constant-velocity* predictor (the EKF's current v, omega
  held over the horizon, integrated as a unicycle) and the policy's *mean behaviour* (the
  training mean of every output, whatever the input).
"""

from __future__ import annotations

import time

import numpy as np

from nauts_drake.prediction.predictor import PredictorCore


def ConstantVelocity(estimated_state: np.ndarray, horizon: int, dt: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Actions (N, T, 2) and states (N, T, 3) if [v, omega] at t were held."""
    v, omega = estimated_state[:, 3], estimated_state[:, 4]
    k = np.arange(1, horizon + 1)
    yaw = omega[:, None] * dt * k
    mid = yaw - omega[:, None] * dt / 2
    x = np.cumsum(v[:, None] * dt * np.cos(mid), axis=1)
    y = np.cumsum(v[:, None] * dt * np.sin(mid), axis=1)
    actions = np.stack([np.repeat(v[:, None], horizon, 1),
                        np.repeat(omega[:, None], horizon, 1)], axis=2)
    return actions, np.stack([x, y, yaw], axis=2)


def _Errors(actions: np.ndarray, states: np.ndarray, data: dict[str, np.ndarray]) -> dict:
    a, s = data["actions"], data["states"]
    return {"v": float(np.sqrt(np.mean((actions[..., 0] - a[..., 0]) ** 2))),
            "omega": float(np.sqrt(np.mean((actions[..., 1] - a[..., 1]) ** 2))),
            "dx_T": float(np.sqrt(np.mean((states[:, -1, 0] - s[:, -1, 0]) ** 2))),
            "dy_T": float(np.sqrt(np.mean((states[:, -1, 1] - s[:, -1, 1]) ** 2))),
            "dyaw_T": float(np.sqrt(np.mean((states[:, -1, 2] - s[:, -1, 2]) ** 2)))}


def Predictions(core: PredictorCore, data: dict[str, np.ndarray]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lean predictor's actions (N, T, 2), states (N, T, 3) and latent variances (N,)."""
    n, t = len(data["goal"]), core.horizon
    actions, states = np.zeros((n, t, 2)), np.zeros((n, t, 3))
    variance = np.zeros(n)
    for k in range(n):
        actions[k], states[k], variance[k] = core.Predict(data["observation"][k] / 255.0,
                                                          data["goal"][k])
    return actions, states, variance


def OutputNoise(core: PredictorCore, train: dict[str, np.ndarray], samples: int = 2000,
                seed: int = 0) -> np.ndarray:
    """The noise variance of each standardized output (5 T,), from the trained model's
    residuals on up to `samples` training samples: mean squared residual minus the mean latent
    variance, floored at 1e-4. Eq. 1 learns one noise variance for all 5 T outputs (they share
    one factorization); but some outputs are nearly determined by the inputs (the final
    displacement by the hindsight goal) and others are not (omega), so one noise is too wide
    for the first and too narrow for the second. With the kernel and the posterior mean fixed,
    the per-output noise is the likelihood's own maximum-likelihood estimate given the latent
    variance; the predictive variance of output d becomes latent + noise_d."""
    rows = np.random.default_rng(seed).permutation(len(train["goal"]))[:samples]
    subset = {k: v[rows] for k, v in train.items()}
    actions, states, variance = Predictions(core, subset)
    n = len(rows)
    flat = np.concatenate([actions.reshape(n, -1), states.reshape(n, -1)], 1)
    true = np.concatenate([subset["actions"].reshape(n, -1), subset["states"].reshape(n, -1)], 1)
    z = (true - flat) / core.out_std
    return np.maximum((z**2).mean(axis=0) - variance.mean(), 1e-4)


def HeldOutMetrics(core: PredictorCore, noise_variance: float | np.ndarray,
                   data: dict[str, np.ndarray], dt: float, mean_output: np.ndarray) -> dict:
    """Scores a model's lean predictor on held-out samples (plus its latency per prediction);
    `noise_variance` shared by the outputs, or one per standardized output (5 T,)."""
    n = len(data["goal"])
    start = time.perf_counter()
    actions, states, variance = Predictions(core, data)
    latency = (time.perf_counter() - start) / max(n, 1)
    noise = np.broadcast_to(np.asarray(noise_variance, np.float64), (5 * core.horizon,))
    scores = Score(actions, states, variance[:, None] + noise[None], core.out_std, data,
                   dt, mean_output)
    return {**scores, "latency_ms": 1000 * latency}


def Score(actions: np.ndarray, states: np.ndarray, variance: np.ndarray, out_std: np.ndarray,
          data: dict[str, np.ndarray], dt: float, mean_output: np.ndarray) -> dict:
    """The metrics of predictions (N, T, 2) and (N, T, 3) with their predictive variance in
    standardized output units (N, 1) or (N, 5 T), latent + noise (any model: the anchors use
    this too)."""
    n, t = actions.shape[0], actions.shape[1]
    flat_pred = np.concatenate([actions.reshape(n, -1), states.reshape(n, -1)], 1)
    flat_true = np.concatenate([data["actions"].reshape(n, -1),
                                data["states"].reshape(n, -1)], 1)
    z = (flat_true - flat_pred) / out_std
    total = np.broadcast_to(variance, z.shape)
    inside = np.abs(z) <= 2 * np.sqrt(total)
    nll = 0.5 * (np.log(2 * np.pi * total) + z**2 / total).sum(1).mean()
    cv_actions, cv_states = ConstantVelocity(data["estimated_state"], t, dt)
    mean_actions = np.broadcast_to(mean_output[:2 * t].reshape(t, 2), (n, t, 2))
    mean_states = np.broadcast_to(mean_output[2 * t:].reshape(t, 3), (n, t, 3))
    return {"samples": n, "rmse": _Errors(actions, states, data),
            "rmse_constant_velocity": _Errors(cv_actions, cv_states, data),
            "rmse_mean_behaviour": _Errors(mean_actions, mean_states, data),
            "coverage_2sigma": {"actions": float(inside[:, :2 * t].mean()),
                                "states": float(inside[:, 2 * t:].mean())},
            "nll": float(nll)}
