"""AddSensors: the Husky's whole sensor suite, wired to the plant, in one call.

    plant --> ImuSensor       --imu-->            EKF
          --> WheelOdometry   --wheel_odometry--> EKF
          --> GpsSensor       --gps-->            EKF
          --> RgbdSensor --> ObservationEncoder --observation--> controller  (when enabled)

Every noise stream is seeded from the scenario seed and the sensor's name (see
`nauts_drake.sensors.noise`).
"""

from __future__ import annotations

import dataclasses as dc

from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from nauts_drake.sensors.camera import AddCamera, ObservationEncoder
from nauts_drake.sensors.gps import AddGps, GpsSensor
from nauts_drake.sensors.imu import AddImu, ImuSensor
from nauts_drake.sensors.wheel_odometry import AddWheelOdometry, WheelOdometry
from nauts_drake.spec.sensors import ObservationConfig, SensorsConfig


@dc.dataclass
class Sensors:
    imu: ImuSensor
    gps: GpsSensor
    odometry: WheelOdometry
    camera: ObservationEncoder | None
    """None when `CameraConfig.enabled` is false."""


def AddSensors(builder: DiagramBuilder, plant: MultibodyPlant, scene_graph: SceneGraph,
               husky: ModelInstanceIndex, config: SensorsConfig, observation: ObservationConfig,
               seed: int) -> Sensors:
    """Adds the IMU, GPS, wheel odometry and (if enabled) camera of the Husky `husky` (on its
    base_link) to a finalized `plant`."""
    base = plant.GetBodyByName("base_link", husky)
    camera = (AddCamera(builder, plant, scene_graph, base, config.camera, observation)
              if config.camera.enabled else None)
    return Sensors(imu=AddImu(builder, plant, base, config.imu, seed),
                   gps=AddGps(builder, plant, husky, base, config.gps, seed),
                   odometry=AddWheelOdometry(builder, plant, husky, config.odometry, seed),
                   camera=camera)
