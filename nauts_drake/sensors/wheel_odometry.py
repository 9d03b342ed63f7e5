"""Wheel odometry: forward speed and yaw rate from the four wheel-joint speeds.

The skid-steer kinematic model, with the radius and track the odometry *assumes*:

    v     = r * (w_fl + w_fr + w_rl + w_rr) / 4
    omega = r * ((w_fr + w_rr) / 2 - (w_fl + w_rl) / 2) / track_effective

r = 0.1651 m * `wheel_radius_multiplier`, track_effective = 0.5708 m *
`wheel_separation_multiplier` (Clearpath's husky_control uses 1.875: a skid-steer robot turns
far less than its wheel-speed difference implies, because the wheels slide sideways). Whenever
the wheels slip -- spinning on a bump, skidding in a turn -- the odometry is wrong, as on the real
robot; the EKF's odometry noise grows with the reported speeds to account for it. Small white
noise (encoder quantization) is added from a seeded `NoiseStream`.

Input `wheel_rates` (4): wheel joint speeds, rad/s, order front_left, front_right, rear_left,
rear_right (positive drives the robot forward).
Output `wheel_odometry` (3, held between samples; a state output port):
    [v (m/s, along base_link x), omega (rad/s, about base_link z), t_sample (s)];
NaN before the first sample.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues, LeafSystem
from pydrake.systems.primitives import MatrixGain

from nauts_drake.sensors.mount import SensorMount
from nauts_drake.sensors.noise import NoiseStream
from nauts_drake.signals import (
    ODOMETRY_SIZE,
    WHEEL_ODOMETRY,
)
from nauts_drake.spec.sensors import WheelOdometryConfig
from nauts_drake.world.husky import HUSKY, WHEEL_NAMES, WHEEL_SIDE


class WheelOdometry(LeafSystem):
    """Ports: see the module docstring."""

    def __init__(self, config: WheelOdometryConfig, seed: int, name: str = WHEEL_ODOMETRY):
        super().__init__()
        if config.period <= 0:
            raise ValueError(f"odometry period must be positive, got {config.period}")
        if config.wheel_radius_multiplier <= 0 or config.wheel_separation_multiplier <= 0:
            raise ValueError("odometry radius and separation multipliers must be positive")
        radius = HUSKY.wheel_radius * config.wheel_radius_multiplier
        track = HUSKY.track * config.wheel_separation_multiplier
        side = np.asarray(WHEEL_SIDE)
        # [v, omega] = M @ wheel_rates.
        self._M = np.vstack([np.full(4, radius / 4),
                             np.where(side > 0, -1.0, 1.0) * radius / (2 * track)])
        self._noise_std = np.array([config.speed_noise_std, config.yaw_rate_noise_std])
        self._noise = NoiseStream(seed, f"{name}/white", 2)
        self._period = config.period

        self.DeclareVectorInputPort("wheel_rates", 4)
        self._counter = self.DeclareDiscreteState(1)
        self._measurement = self.DeclareDiscreteState(np.full(ODOMETRY_SIZE, np.nan))
        self.DeclareStateOutputPort(WHEEL_ODOMETRY, self._measurement)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._Sample)

    @property
    def period(self) -> float:
        return self._period

    def Kinematics(self, wheel_rates: np.ndarray) -> np.ndarray:
        """Noise-free [v, omega] for the four wheel rates (rad/s)."""
        return self._M @ np.asarray(wheel_rates, float)

    def _Sample(self, context: Context, discrete_state: DiscreteValues) -> None:
        k = int(context.get_discrete_state(self._counter).GetAtIndex(0))
        twist = (self.Kinematics(self.get_input_port(0).Eval(context))
                 + self._noise_std * self._noise.Normal(k))
        discrete_state.set_value(self._measurement, np.append(twist, context.get_time()))
        discrete_state.set_value(self._counter, [k + 1])


def WheelRateSelector(plant: MultibodyPlant, instance: ModelInstanceIndex) -> np.ndarray:
    """The 4 x (nq + nv) matrix that picks the wheel speeds, in WHEEL_NAMES order, out of
    `plant.get_state_output_port(instance)`."""
    nq, nv = plant.num_positions(instance), plant.num_velocities(instance)
    # Map each of the instance's velocities to its place in the instance's velocity vector.
    marker = np.full(plant.num_velocities(), -1.0)
    plant.SetVelocitiesInArray(instance, np.arange(nv, dtype=float), marker)
    selector = np.zeros((4, nq + nv))
    for row, name in enumerate(WHEEL_NAMES):
        joint = plant.GetJointByName(f"{name}_wheel_joint", instance)
        selector[row, nq + int(marker[joint.velocity_start()])] = 1.0
    return selector


def AddWheelOdometry(builder: DiagramBuilder, mount: SensorMount, config: WheelOdometryConfig,
                     seed: int, name: str = WHEEL_ODOMETRY) -> WheelOdometry:
    """Adds the wheel-rate selector (a C++ MatrixGain on the instance's state) and the
    `WheelOdometry` that samples it. Returns the `WheelOdometry`."""
    plant, instance = mount.plant, mount.robot
    selector = builder.AddNamedSystem(f"{name}_wheel_rates",
                                      MatrixGain(WheelRateSelector(plant, instance)))
    builder.Connect(plant.get_state_output_port(instance), selector.get_input_port())
    odometry = builder.AddNamedSystem(name, WheelOdometry(config, seed, name))
    builder.Connect(selector.get_output_port(), odometry.GetInputPort("wheel_rates"))
    return odometry
