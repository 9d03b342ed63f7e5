"""IMU: gyroscope and accelerometer of the Husky's base, with bias and white noise.

Drake's `Gyroscope` and `Accelerometer` (pydrake.systems.sensors) compute the *true* angular
velocity and specific force of a frame S fixed on base_link from the plant's body poses,
velocities and accelerations (C++, evaluated only when sampled). `ImuSensor` samples them every
`ImuConfig.period` and adds, per axis,

    measurement = truth + bias + white noise,   bias(k+1) = bias(k) + walk * sqrt(period) * n

with the turn-on bias drawn once from `gyro_bias_std` / `accel_bias_std`, and the per-sample
white-noise std `noise_density / sqrt(period)`. Noise comes from `NoiseStream`s seeded by the
scenario seed and the sensor name; the sample counter and the biases are discrete state.

Output `imu` (size 7, held between samples; a state output port, so reading it calls no Python):
    [gyro_x, gyro_y, gyro_z (rad/s), accel_x, accel_y, accel_z (m/s^2), t_sample (s)]
in the sensor frame S (axes of base_link; the accelerometer reads specific force, +9.81 m/s^2
up at rest). Before the first sample every entry is NaN.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues, LeafSystem
from pydrake.systems.sensors import Accelerometer, Gyroscope

from nauts_drake.sensors.mount import SensorMount
from nauts_drake.sensors.noise import NoiseStream
from nauts_drake.signals import IMU, IMU_SIZE
from nauts_drake.spec.sensors import ImuConfig


class ImuSensor(LeafSystem):
    """Samples true IMU signals and corrupts them (see the module docstring).

    Inputs
    - `angular_velocity` (3): true angular velocity of S in the world, expressed in S, rad/s
      (Drake `Gyroscope` output).
    - `specific_force` (3): true specific force of S, expressed in S, m/s^2 (Drake
      `Accelerometer` output).

    Output `imu` (7): see the module docstring.
    """

    def __init__(self, config: ImuConfig, seed: int, name: str = IMU):
        super().__init__()
        if config.period <= 0:
            raise ValueError(f"IMU period must be positive, got {config.period}")
        self._period = config.period
        self._white_std = np.array(3 * [config.gyro_noise_density]
                                   + 3 * [config.accel_noise_density]) / np.sqrt(config.period)
        self._walk_std = np.array(3 * [config.gyro_bias_walk]
                                  + 3 * [config.accel_bias_walk]) * np.sqrt(config.period)
        self._white = NoiseStream(seed, f"{name}/white", 6)
        self._walk = NoiseStream(seed, f"{name}/bias_walk", 6)
        turn_on = NoiseStream(seed, f"{name}/turn_on_bias", 6).Normal(0)
        bias0 = turn_on * np.array(3 * [config.gyro_bias_std] + 3 * [config.accel_bias_std])

        self.DeclareVectorInputPort("angular_velocity", 3)
        self.DeclareVectorInputPort("specific_force", 3)
        self._counter = self.DeclareDiscreteState(1)
        self._bias = self.DeclareDiscreteState(bias0)
        self._measurement = self.DeclareDiscreteState(np.full(IMU_SIZE, np.nan))
        self.DeclareStateOutputPort(IMU, self._measurement)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._Sample)

    @property
    def period(self) -> float:
        return self._period

    def GetBias(self, context: Context) -> np.ndarray:
        """The current true biases [gyro (3), accel (3)] (for tests and analysis only)."""
        return context.get_discrete_state(self._bias).value().copy()

    def _Sample(self, context: Context, discrete_state: DiscreteValues) -> None:
        k = int(context.get_discrete_state(self._counter).GetAtIndex(0))
        bias = context.get_discrete_state(self._bias).value()
        truth = np.concatenate([self.get_input_port(0).Eval(context),
                                self.get_input_port(1).Eval(context)])
        measurement = truth + bias + self._white_std * self._white.Normal(k)
        discrete_state.set_value(self._measurement, np.append(measurement, context.get_time()))
        discrete_state.set_value(self._bias, bias + self._walk_std * self._walk.Normal(k))
        discrete_state.set_value(self._counter, [k + 1])


def AddImu(builder: DiagramBuilder, mount: SensorMount, config: ImuConfig, seed: int,
           name: str = IMU) -> ImuSensor:
    """Adds Drake's Gyroscope and Accelerometer on `body` at `config.position` (axes of the
    body) wired to `plant`, and the `ImuSensor` that samples them. Returns the `ImuSensor`."""
    plant, body = mount.plant, mount.base
    X_BS = RigidTransform(np.asarray(config.position, float))
    gyroscope = builder.AddNamedSystem(f"{name}_gyroscope", Gyroscope(body, X_BS))
    accelerometer = builder.AddNamedSystem(
        f"{name}_accelerometer",
        Accelerometer(body, X_BS, plant.gravity_field().gravity_vector()))
    for sensor in (gyroscope, accelerometer):
        builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        sensor.GetInputPort("body_spatial_velocities"))
    builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                    accelerometer.GetInputPort("body_spatial_accelerations"))
    imu = builder.AddNamedSystem(name, ImuSensor(config, seed, name))
    builder.Connect(gyroscope.get_output_port(), imu.GetInputPort("angular_velocity"))
    builder.Connect(accelerometer.get_output_port(), imu.GetInputPort("specific_force"))
    return imu
