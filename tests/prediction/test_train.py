"""Eq. 1 training on a synthetic policy: both optimizers lower the loss; the model learns that
the terrain (the image) sets the speed and that the goal sets the final displacement."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from nauts_drake.prediction.convnet_gp import ConvNetGpConfig
from nauts_drake.prediction.train import Train, TrainConfig


def _SyntheticPolicy(n: int, seed: int, horizon: int = 4) -> dict[str, np.ndarray]:
    """Bright ground -> 1.0 m/s, dark ground -> 0.4 m/s; steer toward the goal."""
    rng = np.random.default_rng(seed)
    bright = rng.random(n) > 0.5
    obs = rng.integers(0, 60, (n, 4, 8, 8)) + np.where(bright, 180, 20)[:, None, None, None]
    goal_heading = rng.uniform(-0.6, 0.6, n)
    speed = np.where(bright, 1.0, 0.4)
    omega = 1.5 * goal_heading
    dt = 0.2
    k = np.arange(1, horizon + 1)
    yaw = omega[:, None] * dt * k
    x = np.cumsum(speed[:, None] * dt * np.cos(yaw - omega[:, None] * dt / 2), axis=1)
    y = np.cumsum(speed[:, None] * dt * np.sin(yaw - omega[:, None] * dt / 2), axis=1)
    states = np.stack([x, y, yaw], axis=2)
    actions = np.stack([np.repeat(speed[:, None], horizon, 1),
                        np.repeat(omega[:, None], horizon, 1)], axis=2)
    actions = actions + 0.02 * rng.standard_normal(actions.shape)
    return {"observation": np.clip(obs, 0, 255).astype(np.uint8),
            "goal": states[:, -1, :2].astype(np.float32), "actions": actions.astype(np.float32),
            "states": states.astype(np.float32), "bright": bright}


@pytest.mark.parametrize("optimizer", ["adam", "zo"])
def test_training_lowers_eq1_and_learns_the_policy(optimizer):
    data = _SyntheticPolicy(240, seed=0)
    config = TrainConfig(optimizer=optimizer, steps=24, inducing=32, fit_batch=96,
                         eval_batch=64, learning_rate=0.1, zo_learning_rate=0.02,
                         kernel=ConvNetGpConfig(layers=2, input_pool=2), seed=1)
    model, posterior, log = Train(data, config)
    assert np.mean(log.loss[-4:]) < np.mean(log.loss[:4])
    assert log.evaluations[-1] == (24 if optimizer == "adam" else 24 * 9)
    test = _SyntheticPolicy(80, seed=5)
    with torch.no_grad():
        mean, var = model.Predict(posterior, model.Observations(test["observation"]),
                                  torch.from_numpy(test["goal"].astype(np.float64)))
    flat = mean.numpy() * model.output_scale.std + model.output_scale.mean
    actions, states = model.Split(torch.from_numpy(flat))
    v = actions[:, 0, 0].numpy()
    assert v[test["bright"]].mean() > v[~test["bright"]].mean() + 0.4  # 1.0 vs 0.4 m/s
    final = states[:, -1, :2].numpy()
    assert np.abs(final - test["goal"]).mean() < 0.1  # the goal moves the final displacement
    assert torch.all(var > 0)


def test_model_file_round_trip_and_the_lean_predictor_agree(tmp_path):
    from pydrake.systems.framework import DiagramBuilder  # noqa: F401 (Drake present)

    from nauts_drake.prediction.model_file import ModelFileError, ReadModelFile, WriteModelFile
    from nauts_drake.prediction.predictor import GpPredictor, PredictorCore
    from nauts_drake.prediction.train import ToModelFile

    data = _SyntheticPolicy(160, seed=2)
    config = TrainConfig(steps=4, inducing=24, fit_batch=64, eval_batch=32,
                         kernel=ConvNetGpConfig(layers=2, input_pool=2))
    model, posterior, _ = Train(data, config)
    path = tmp_path / "policy.npz"
    size = WriteModelFile(path, ToModelFile(model, posterior, "Synthetic", 0.2,
                                            {"command": "test"}))
    assert size < 1_000_000
    core = PredictorCore(ReadModelFile(path))
    test = _SyntheticPolicy(6, seed=9)
    with torch.no_grad():
        mean, var = model.Predict(posterior, model.Observations(test["observation"]),
                                  torch.from_numpy(test["goal"].astype(np.float64)))
    flat = mean.numpy() * model.output_scale.std + model.output_scale.mean
    for k in range(6):
        actions, states, variance = core.Predict(test["observation"][k] / 255.0,
                                                 test["goal"][k])
        np.testing.assert_allclose(actions.ravel(), flat[k, :8], rtol=1e-3, atol=1e-4)
        np.testing.assert_allclose(states.ravel(), flat[k, 8:], rtol=1e-3, atol=1e-4)
        assert variance == pytest.approx(float(var[k]), rel=1e-3, abs=1e-6)

    # The Drake system publishes the prediction from its state.
    predictor = GpPredictor(path, period=0.2)
    context = predictor.CreateDefaultContext()
    predictor.GetInputPort("observation").FixValue(context, test["observation"][0].ravel() / 255)
    predictor.GetInputPort("relative_goal").FixValue(context, test["goal"][0])
    state = predictor.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(state)
    np.testing.assert_allclose(predictor.GetOutputPort("predicted_actions").Eval(context),
                               flat[0, :8], rtol=1e-3, atol=1e-4)
    predictor.GetInputPort("relative_goal").FixValue(context, [np.nan, 0.0])
    held = predictor.EvalUniquePeriodicDiscreteUpdate(context)
    np.testing.assert_array_equal(held.get_vector(0).value(), state.get_vector(0).value())
    # A far goal is asked at the policy's own reach (the models learned hindsight goals).
    heading = test["goal"][0] / np.linalg.norm(test["goal"][0])
    assert 0.5 < core.goal_reach < 2.0
    predictor.GetInputPort("relative_goal").FixValue(context, 50.0 * heading)
    far = predictor.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).value()
    at_reach, _, _ = core.Predict(test["observation"][0] / 255.0, core.goal_reach * heading)
    np.testing.assert_allclose(far, at_reach.ravel(), rtol=1e-6, atol=1e-9)

    # Bad files say which and why.
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:500])
    with pytest.raises(ModelFileError, match="truncated.npz: not a model file"):
        ReadModelFile(truncated)
    with pytest.raises(ModelFileError, match="missing.npz: no such model file"):
        ReadModelFile(tmp_path / "missing.npz")
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, header=np.array('{"format": "other"}'))
    with pytest.raises(ModelFileError, match="foreign.npz: not a nauts-drake-policy-model"):
        ReadModelFile(foreign)


def test_per_output_noise_improves_the_held_out_likelihood():
    from nauts_drake.prediction.evaluate import HeldOutMetrics, OutputNoise
    from nauts_drake.prediction.predictor import PredictorCore
    from nauts_drake.prediction.train import ToModelFile

    data = _SyntheticPolicy(240, seed=3)
    config = TrainConfig(steps=6, inducing=32, fit_batch=96, eval_batch=64,
                         kernel=ConvNetGpConfig(layers=2, input_pool=2))
    model, posterior, _ = Train(data, config)
    core = PredictorCore(ToModelFile(model, posterior, "Synthetic", 0.2))
    noise = OutputNoise(core, data)
    assert noise.shape == (5 * 4,) and np.all(noise >= 1e-4)
    held = _SyntheticPolicy(120, seed=4)
    held["estimated_state"] = np.zeros((120, 5))
    mean = model.output_scale.mean
    shared = HeldOutMetrics(core, float(model.log_noise_variance.detach().exp()), held, 0.2, mean)
    per_output = HeldOutMetrics(core, noise, held, 0.2, mean)
    assert per_output["nll"] < shared["nll"]
    assert per_output["rmse"] == shared["rmse"]  # the mean is the same
