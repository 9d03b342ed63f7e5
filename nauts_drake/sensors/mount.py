"""Where a sensor is mounted: what every sensor's `AddXxx(builder, mount, config, seed)` gets."""

from __future__ import annotations

import dataclasses as dc

from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, RigidBody

from nauts_drake.spec.sensors import ObservationConfig


@dc.dataclass(frozen=True)
class SensorMount:
    plant: MultibodyPlant
    """The finalized plant."""
    scene_graph: SceneGraph
    robot: ModelInstanceIndex
    """The Husky's model instance."""
    base: RigidBody
    """The body sensors are fixed to (base_link)."""
    observation: ObservationConfig
    """The layout of the controller's `observation` (what the camera is encoded into)."""
