"""Observation features: channels a policy model computes from the camera tensor before its kernel.

A model file whose header names `observation_features` reads the contract's observation (the
camera's C x H x W tensor, `nauts_drake.sensors.camera`) and appends one channel per feature to
it, in training and at run time alike, so the observation port and the datasets stay as they
are and a model without features is unchanged. The features' camera (its mount, field of view
and depth range) is written into the header beside them, since the geometry they compute
depends on it.

- `steepness`: the depth cells back-projected into base_link (`DepthPoints`), and for each cell
  the upward slope angle to the cell `STEEPNESS_ROWS` rows below it in the image (nearer the
  robot), as a share of a right angle: 0 for flat ground, a cell without depth (sky, far
  ground) or the bottom rows, 1 for a vertical face. Ground and its bumps stay near 0 whatever
  the robot's pitch; the faces of rocks and trunks stand out. Quantized to 1/255, the step the
  stored observations have (`data/shards`), so a model reads the same channel from a shard and
  from the camera.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from nauts_drake.io import UserInputError
from nauts_drake.spec.camera_geometry import CHANNEL_NAMES, DepthPoints
from nauts_drake.spec.sensors import CameraConfig, ObservationConfig

FEATURES = ("steepness",)
"""The observation features a model may name (each adds one channel)."""
STEEPNESS_ROWS = 2
"""Rows between the two cells a slope is taken over (one row of 8-bit depth is too noisy)."""
CAMERA_FIELDS = ("fov_y", "position", "pitch", "depth_range", "width", "height")
"""The camera's fields the features' geometry depends on (written into the model header)."""


class FeatureError(UserInputError):
    """An observation feature that cannot be computed (the message names it and why)."""


def CheckFeatures(features: list[str] | tuple[str, ...], channels: int) -> None:
    """Raises FeatureError for an unknown or repeated feature, or one the observation's channels
    cannot give (steepness needs depth)."""
    for name in features:
        if name not in FEATURES:
            raise FeatureError(f"observation feature '{name}': one of {', '.join(FEATURES)}")
        if "depth" not in CHANNEL_NAMES.get(channels, ()):
            raise FeatureError(f"observation feature '{name}' needs the depth channel; the "
                               f"observation has {channels} channel(s) without it")
    if len(set(features)) != len(features):
        raise FeatureError(f"observation features {list(features)}: each at most once")


def ObservationShape(header: dict, kernel_shape: tuple[int, ...]) -> tuple[int, ...]:
    """The observation (C x H x W) a model with this header and inducing inputs of
    `kernel_shape` reads: its kernel's channels less its features'."""
    features = header.get("observation_features", ())
    return (int(kernel_shape[0]) - len(features),) + tuple(int(n) for n in kernel_shape[1:])


def FeatureCamera(camera: CameraConfig | None = None) -> dict:
    """The camera fields the features depend on, as the model header holds them."""
    camera = camera or CameraConfig()
    return {name: getattr(camera, name) for name in CAMERA_FIELDS}


def CameraFromHeader(fields: dict | None) -> CameraConfig:
    """The features' camera from a model header's `feature_camera` (None: the default)."""
    return dc.replace(CameraConfig(), **(fields or {}))


def WithFeatures(images: np.ndarray, features: list[str] | tuple[str, ...],
                 camera: CameraConfig) -> np.ndarray:
    """(N, C, H, W) observations in [0, 1] -> (N, C + len(features), H, W) in [0, 1], each
    feature's channel appended in order (float64); `images` returned as is with no features."""
    images = np.asarray(images, np.float64)
    if not features:
        return images
    n, c, h, w = images.shape
    layout = ObservationConfig(channels=c, height=h, width=w)
    added = [_Steepness(images, camera, layout) for name in features if name == "steepness"]
    return np.concatenate([images, *(a[:, None] for a in added)], axis=1)


def WithFeaturesUint8(images: np.ndarray, features: list[str] | tuple[str, ...],
                      camera: CameraConfig) -> np.ndarray:
    """`WithFeatures` for stored observations ((N, C, H, W) uint8, 0-255): the result uint8."""
    if not features:
        return images
    featured = WithFeatures(np.asarray(images, np.float64) / 255.0, features, camera)
    return np.round(featured * 255.0).astype(np.uint8)


def _Steepness(images: np.ndarray, camera: CameraConfig, layout: ObservationConfig
               ) -> np.ndarray:
    """(N, H, W) steepness in [0, 1], quantized to 1/255 (the module docstring)."""
    k = STEEPNESS_ROWS
    out = np.zeros((len(images), layout.height, layout.width))
    for n, image in enumerate(images):
        points = DepthPoints(image.ravel(), camera, layout)
        rise = points[:-k, :, 2] - points[k:, :, 2]
        run = np.hypot(points[:-k, :, 0] - points[k:, :, 0], points[:-k, :, 1] - points[k:, :, 1])
        with np.errstate(invalid="ignore"):
            angle = np.arctan2(rise, run)
        out[n, :-k] = np.where(np.isfinite(angle), np.clip(angle / (np.pi / 2), 0.0, 1.0), 0.0)
    return np.round(out * 255.0) / 255.0
