"""The camera's geometry, from its config alone: where it sits on base_link, and the
back-projection of an observation's depth plane into base_link.

Below the camera system itself (`nauts_drake.sensors.camera`, which re-exports these) so that
blocks on lower floors, such as the predictors' observation features
(`nauts_drake.prediction.features`), can read an observation's geometry without the sensor.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from nauts_drake.spec.sensors import CameraConfig, ObservationConfig

CHANNEL_NAMES: dict[int, tuple[str, ...]] = {
    4: ("red", "green", "blue", "depth"),
    3: ("red", "green", "blue"),
    1: ("depth",),
}
"""Channel order of the observation tensor for each supported channel count."""


def ObservationTensor(vector: np.ndarray, observation: ObservationConfig) -> np.ndarray:
    """The flattened `observation` vector as its C x H x W array (a view when possible)."""
    vector = np.asarray(vector)
    if vector.size != observation.size:
        raise ValueError(f"observation vector has {vector.size} values, the config's "
                         f"{observation.channels} x {observation.height} x {observation.width} "
                         f"needs {observation.size}")
    return vector.reshape(observation.channels, observation.height, observation.width)


def DepthPoints(observation: np.ndarray, camera: CameraConfig,
                layout: ObservationConfig) -> np.ndarray:
    """The observation's depth channel back-projected: (H, W, 3) points in base_link (metres),
    one per depth cell, NaN where the cell is at d_max (sky, far ground) or the observation has
    no depth. Each cell is the mean depth of its block of rendered pixels, placed on the block's
    centre ray (a pinhole with the camera's vertical field of view and square pixels; Drake's
    depth is the distance along the optical axis). The inverse of `EncodeObservation`'s depth
    plane, for blocks that read geometry from the camera (MPPI's obstacle map)."""
    channels = CHANNEL_NAMES.get(layout.channels)
    if channels is None or "depth" not in channels:
        return np.full((layout.height, layout.width, 3), np.nan)
    tensor = ObservationTensor(observation, layout)
    d_min, d_max = float(camera.depth_range[0]), float(camera.depth_range[1])
    depth = d_min + tensor[channels.index("depth")] * (d_max - d_min)  # (H, W) metres
    depth = np.where(depth < d_max - 1e-3 * (d_max - d_min), depth, np.nan)
    h, w = camera.height, camera.width
    focal = (h / 2) / np.tan(camera.fov_y / 2)
    rows = (np.arange(layout.height) + 0.5) * (h / layout.height) - h / 2
    cols = (np.arange(layout.width) + 0.5) * (w / layout.width) - w / 2
    v, u = np.meshgrid(rows, cols, indexing="ij")
    p_c = np.stack([u / focal * depth, v / focal * depth, depth], axis=-1)  # camera frame C
    X_BC = CameraPose(camera)
    return p_c @ X_BC.rotation().matrix().T + X_BC.translation()


def CameraPose(camera: CameraConfig) -> RigidTransform:
    """X_BC: the camera's optical frame C in base_link B (Drake's camera convention: +Z out of
    the lens, +X right, +Y down in the image), pitched down by `camera.pitch`."""
    pitch = camera.pitch
    z = np.array([np.cos(pitch), 0.0, -np.sin(pitch)])  # optical axis: forward and down
    x = np.array([0.0, -1.0, 0.0])  # image right = robot's right
    y = np.cross(z, x)  # image down
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])),
                          np.asarray(camera.position, float))
