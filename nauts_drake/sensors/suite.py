"""AddSensors: the Husky's whole sensor suite, wired to the plant, in one call.

    plant --> ImuSensor       --imu-->            EKF
          --> WheelOdometry   --wheel_odometry--> EKF
          --> GpsSensor       --gps-->            EKF
          --> RgbdSensor --> ObservationEncoder --observation--> controller  (when enabled)

Every field of `SensorsConfig` is one sensor; its config class names its builder
(`@RegisterSensor`, `AddXxx(builder, mount, config, seed)`), so a new sensor needs no line here.
Every noise stream is seeded from the scenario seed and the sensor's name (see
`nauts_drake.sensors.noise`).
"""

from __future__ import annotations

import dataclasses as dc

from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder, System

from nauts_drake.sensors.mount import SensorMount
from nauts_drake.spec.registry import SensorBuilder
from nauts_drake.spec.sensors import ObservationConfig, SensorsConfig


class Sensors(dict):
    """The mounted sensors by their `SensorsConfig` field (`sensors.imu`, `sensors["gps"]`);
    a disabled one (`camera` with `enabled: false`) is None."""

    def __getattr__(self, name: str) -> System | None:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"no sensor {name!r}; sensors: {', '.join(self)}") from None


def AddSensors(builder: DiagramBuilder, plant: MultibodyPlant, scene_graph: SceneGraph,
               husky: ModelInstanceIndex, config: SensorsConfig, observation: ObservationConfig,
               seed: int) -> Sensors:
    """Adds every sensor of `config` (those enabled) to the Husky `husky` of a finalized
    `plant`, on its base_link."""
    mount = SensorMount(plant, scene_graph, husky, plant.GetBodyByName("base_link", husky),
                        observation)
    sensors = Sensors()
    for field in dc.fields(config):
        sensor = getattr(config, field.name)
        sensors[field.name] = (SensorBuilder(sensor)(builder, mount, sensor, seed)
                               if getattr(sensor, "enabled", True) else None)
    return sensors
