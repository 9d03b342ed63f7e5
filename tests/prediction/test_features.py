"""Observation features: the steepness channel sees a wall and not flat ground, reads the same
from a shard and from the camera, and a model trained with it predicts from the contract's
observation (its port unchanged) as its training model does."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from nauts_drake.prediction.convnet_gp import ConvNetGpConfig
from nauts_drake.prediction.features import (
    CheckFeatures,
    FeatureCamera,
    FeatureError,
    WithFeatures,
    WithFeaturesUint8,
)
from nauts_drake.prediction.train import Train, TrainConfig
from nauts_drake.spec.camera_geometry import CameraPose
from nauts_drake.spec.sensors import CameraConfig

GROUND_Z = -0.165
"""The ground in base_link (m): the Husky's base_link rides 0.165 m up."""


def _Depth(camera: CameraConfig, rows: int, cols: int, wall_x: float | None
           ) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) depth channel in [0, 1] of flat ground, with a vertical wall across the
    robot's path at `wall_x` metres ahead of base_link (None: no wall); and the cells whose
    ray ends on the wall."""
    h, w = camera.height, camera.width
    focal = (h / 2) / np.tan(camera.fov_y / 2)
    v, u = np.meshgrid((np.arange(rows) + 0.5) * (h / rows) - h / 2,
                       (np.arange(cols) + 0.5) * (w / cols) - w / 2, indexing="ij")
    pose = CameraPose(camera)
    rays = np.stack([u / focal, v / focal, np.ones_like(u)], -1) @ pose.rotation().matrix().T
    origin = pose.translation()
    with np.errstate(divide="ignore"):
        ground = np.where(rays[..., 2] < 0, (GROUND_Z - origin[2]) / rays[..., 2], np.inf)
        wall = np.where(rays[..., 0] > 0, (wall_x - origin[0]) / rays[..., 0], np.inf) \
            if wall_x is not None else np.inf
    d_min, d_max = camera.depth_range
    return (np.clip((np.minimum(ground, wall) - d_min) / (d_max - d_min), 0.0, 1.0),
            np.broadcast_to(wall < ground, ground.shape))


def _Observation(wall_x: float | None, rows: int = 24, cols: int = 32, seed: int = 0
                 ) -> np.ndarray:
    rng = np.random.default_rng(seed)
    colour = rng.random((3, rows, cols))
    depth, _ = _Depth(CameraConfig(), rows, cols, wall_x)
    return np.round(np.concatenate([colour, depth[None]]) * 255) / 255  # as a shard stores it


def test_steepness_marks_a_wall_and_not_flat_ground():
    camera = CameraConfig()
    flat = WithFeatures(_Observation(None)[None], ["steepness"], camera)[0]
    walled = WithFeatures(_Observation(2.0)[None], ["steepness"], camera)[0]
    assert flat.shape == (5, 24, 32)
    np.testing.assert_array_equal(flat[:4], _Observation(None))  # the recorded channels kept
    # Flat ground, tilted by the camera's pitch, stays flat. In the nearest rows two cells
    # apart can share one 8-bit depth step (4 cm), which reads as a slope of up to 0.2.
    assert np.median(flat[4]) == 0 and flat[4, :20].max() < 0.1 and flat[4].max() < 0.25
    _, on_wall = _Depth(camera, 24, 32, 2.0)
    face = on_wall[:-2] & on_wall[2:]  # the cell and the one two rows below it on the wall
    assert face.sum() > 50
    assert np.median(walled[4, :-2][face]) > 0.75  # a vertical face: near 1 (8-bit depth)
    assert np.median(walled[4][~on_wall]) == 0  # the ground before the wall stays flat
    assert np.all(walled[4, -2:] == 0)  # the bottom rows have no cell below them


def test_the_stored_and_the_run_time_observation_give_the_same_channel():
    camera = CameraConfig()
    float_images = np.stack([_Observation(x, seed=k) for k, x in enumerate([None, 1.5, 3.0])])
    stored = np.round(float_images * 255).astype(np.uint8)
    from_shard = WithFeaturesUint8(stored, ["steepness"], camera)
    from_camera = WithFeatures(float_images, ["steepness"], camera)
    np.testing.assert_array_equal(from_shard, np.round(from_camera * 255).astype(np.uint8))
    assert WithFeaturesUint8(stored, [], camera) is stored


def test_unknown_features_and_a_depthless_observation_are_refused():
    CheckFeatures(["steepness"], 4)
    with pytest.raises(FeatureError, match="'edges': one of steepness"):
        CheckFeatures(["edges"], 4)
    with pytest.raises(FeatureError, match="needs the depth channel"):
        CheckFeatures(["steepness"], 3)
    with pytest.raises(FeatureError, match="at most once"):
        CheckFeatures(["steepness", "steepness"], 4)


def _WallPolicy(n: int, seed: int) -> dict[str, np.ndarray]:
    """Slow (0.3 m/s) with a wall 1-2 m ahead, fast (1.0 m/s) on open ground; 8 x 8 cells."""
    rng = np.random.default_rng(seed)
    wall = rng.random(n) > 0.5
    observations = np.stack([_Observation(rng.uniform(1.0, 2.0) if w else None, 8, 8, seed=k)
                             for k, w in enumerate(wall)])
    speed = np.where(wall, 0.3, 1.0)
    horizon, dt = 4, 0.2
    steps = np.arange(1, horizon + 1)
    states = np.stack([speed[:, None] * dt * steps, np.zeros((n, horizon)),
                       np.zeros((n, horizon))], axis=2)
    actions = np.stack([np.repeat(speed[:, None], horizon, 1), np.zeros((n, horizon))], axis=2)
    actions = actions + 0.02 * rng.standard_normal(actions.shape)
    return {"observation": np.round(observations * 255).astype(np.uint8),
            "goal": states[:, -1, :2].astype(np.float32), "actions": actions.astype(np.float32),
            "states": states.astype(np.float32), "wall": wall}


def test_a_model_with_steepness_reads_the_contract_observation(tmp_path):
    from nauts_drake.io import UserInputError
    from nauts_drake.prediction.batched import BatchedPredictorCore
    from nauts_drake.prediction.model_file import ReadModelFile, WriteModelFile
    from nauts_drake.prediction.predictor import GpPredictor, PredictorCore
    from nauts_drake.prediction.train import ToModelFile

    data = _WallPolicy(160, seed=3)
    camera = CameraConfig()
    featured = {**data, "observation": WithFeaturesUint8(data["observation"], ["steepness"],
                                                         camera)}
    config = TrainConfig(steps=20, inducing=32, fit_batch=64, eval_batch=32, learning_rate=0.1,
                         kernel=ConvNetGpConfig(layers=2, input_pool=2), seed=1)
    model, posterior, _ = Train(featured, config)
    header = {"observation_features": ["steepness"], "feature_camera": FeatureCamera(camera)}
    path = tmp_path / "Walls.npz"
    WriteModelFile(path, ToModelFile(model, posterior, "Walls", 0.2, header))
    core = PredictorCore(ReadModelFile(path))
    assert core.shape == (4, 8, 8) and core.z.shape[1] == 5

    test = _WallPolicy(8, seed=11)
    with torch.no_grad():
        mean, _ = model.Predict(posterior, model.Observations(
            WithFeaturesUint8(test["observation"], ["steepness"], camera)),
            torch.from_numpy(test["goal"].astype(np.float64)))
    flat = mean.numpy() * model.output_scale.std + model.output_scale.mean
    speeds = []
    for k in range(8):
        actions, _, _ = core.Predict(test["observation"][k] / 255.0, test["goal"][k])
        np.testing.assert_allclose(actions.ravel(), flat[k, :8], rtol=1e-3, atol=1e-4)
        speeds.append(actions[0, 0])
    speeds = np.array(speeds)
    assert speeds[test["wall"]].mean() < speeds[~test["wall"]].mean() - 0.3  # it sees the wall

    predictor = GpPredictor(path, period=0.2)  # the port is the observation, not the features
    assert predictor.GetInputPort("observation").size() == 4 * 8 * 8
    batched = BatchedPredictorCore([ReadModelFile(path)], dtype=np.float64)
    b_actions, _, _ = batched.Predict(test["observation"][0] / 255.0, test["goal"][:1])
    np.testing.assert_allclose(b_actions[0], core.Predict(test["observation"][0] / 255.0,
                                                          test["goal"][0])[0], rtol=1e-9)

    plain_model, plain_posterior, _ = Train(data, config)
    plain = tmp_path / "Plain.npz"
    WriteModelFile(plain, ToModelFile(plain_model, plain_posterior, "Plain", 0.2))
    with pytest.raises(UserInputError, match="observation features"):
        BatchedPredictorCore([ReadModelFile(path), ReadModelFile(plain)])
