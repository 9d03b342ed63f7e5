"""Injected faults (`faults:` in a diagram; nauts_drake.sensors.faults builds them).

Each fault is a window of sim time (or a step from a time on) applied between a sensor and its
readers, or between the skid-steer driver and the plant; with none configured nothing is
inserted and the diagram is the one without a `faults:` section. GPS faults are the GPS
sensor's own (`sensors.gps.dropouts`, `sensors.gps.outliers`). Every field is reachable by
`--set`, e.g. `--set 'faults.camera.blackout=[{start: 10, duration: 5}]'`.
"""

import dataclasses as dc
from typing import NamedTuple

from nauts_drake.spec.checks import Problem, Problems


@dc.dataclass
class Window:
    start: float = 0.0
    """Sim time the fault begins, s."""
    duration: float = 1.0
    """How long it lasts, s."""

    def Covers(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.NonNegative(self, "start")
        problems.Positive(self, "duration")
        return problems


@dc.dataclass
class CameraFaults:
    """Faults of the controller's `observation` (the encoded camera tensor)."""

    blackout: list[Window] = dc.field(default_factory=list)
    """Every value 0 (a black, depthless image)."""
    frozen: list[Window] = dc.field(default_factory=list)
    """The last frame before the window, held."""
    nan: list[Window] = dc.field(default_factory=list)
    """Every value NaN (a broken driver): no controller may pass it on as a command."""


@dc.dataclass
class ImuSpike(Window):
    gyro_z: float = 0.0
    """Added to the yaw rate, rad/s."""
    accel_z: float = 0.0
    """Added to the vertical specific force, m/s^2."""


@dc.dataclass
class ImuFaults:
    spikes: list[ImuSpike] = dc.field(default_factory=list)
    bias_step_time: float = -1.0
    """From this sim time on (s; < 0: never), `gyro_z_bias` is added to the yaw rate."""
    gyro_z_bias: float = 0.0
    """rad/s."""


@dc.dataclass
class OdometrySlip(Window):
    factor: float = 2.0
    """The wheels turn this many times what the ground moves: the odometry's speed and yaw
    rate are multiplied by it."""

    def Problems(self) -> list[Problem]:
        problems = Problems(super().Problems())
        problems.NonNegative(self, "factor")
        return problems


@dc.dataclass
class OdometryFaults:
    slips: list[OdometrySlip] = dc.field(default_factory=list)


@dc.dataclass
class ActuatorFaults:
    """Faults between the skid-steer driver's wheel-rate targets and the plant's wheel servos."""

    delay: float = 0.0
    """Every target reaches the wheels this late, s (rounded to the driver's period)."""
    saturation: float = 1.0
    """The wheels reach at most this share of the driver's maximum wheel rate."""
    stalled_wheel: int = -1
    """This wheel (0-3, the plant's order; < 0: none) is held still from `stall_time` on."""
    stall_time: float = 0.0

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.NonNegative(self, "delay", "stall_time")
        problems.Need(0 < self.saturation <= 1, "saturation",
                      f"must lie in (0, 1], got {self.saturation}")
        problems.Need(-1 <= self.stalled_wheel <= 3, "stalled_wheel",
                      f"must be -1 (none) or a wheel 0-3, got {self.stalled_wheel}")
        return problems

    def Active(self) -> bool:
        return self.delay > 0 or self.saturation < 1 or self.stalled_wheel >= 0


@dc.dataclass
class FaultsConfig:
    camera: CameraFaults = dc.field(default_factory=CameraFaults)
    imu: ImuFaults = dc.field(default_factory=ImuFaults)
    odometry: OdometryFaults = dc.field(default_factory=OdometryFaults)
    actuators: ActuatorFaults = dc.field(default_factory=ActuatorFaults)


class NamedFault(NamedTuple):
    description: str
    """What it does, in words."""
    overrides: tuple[str, ...]
    """Its `--set` overrides, with START for the sim time it begins, s."""
    window: float | None
    """How long the input stays bad, s; None for a fault that lasts from START on."""


NAMED_FAULTS: dict[str, NamedFault] = {
    "none": NamedFault("no fault", (), 0.0),
    "camera_blackout": NamedFault("camera black for 5 s", (
        "faults.camera.blackout=[{start: START, duration: 5}]",), 5.0),
    "camera_frozen": NamedFault("camera frozen for 5 s", (
        "faults.camera.frozen=[{start: START, duration: 5}]",), 5.0),
    "camera_nan": NamedFault("camera NaN for 5 s", (
        "faults.camera.nan=[{start: START, duration: 5}]",), 5.0),
    "gps_dropout": NamedFault("no GPS fix for 10 s", (
        "sensors.gps.dropouts=[{start: START, duration: 10}]",), 10.0),
    "gps_jump": NamedFault("GPS fixes 5 m off for 2 s", (
        "sensors.gps.outliers=[{start: START, duration: 2, offset: [0.0, 5.0]}]",), 2.0),
    "imu_spike": NamedFault("yaw-rate spike of 2 rad/s for 0.2 s", (
        "faults.imu.spikes=[{start: START, duration: 0.2, gyro_z: 2.0, accel_z: 5.0}]",), 0.2),
    "imu_bias": NamedFault("yaw-rate bias 0.05 rad/s from then on", (
        "faults.imu.bias_step_time=START", "faults.imu.gyro_z_bias=0.05"), None),
    "odometry_slip": NamedFault("odometry reads 2x for 10 s", (
        "faults.odometry.slips=[{start: START, duration: 10, factor: 2.0}]",), 10.0),
    "actuator_delay": NamedFault("wheel targets 0.2 s late", ("faults.actuators.delay=0.2",),
                                 None),
    "actuator_saturation": NamedFault("wheels at most half their top rate", (
        "faults.actuators.saturation=0.5",), None),
    "wheel_stalled": NamedFault("front-left wheel held from then on", (
        "faults.actuators.stalled_wheel=0", "faults.actuators.stall_time=START"), None),
}
"""Faults by name, for the fault table and the soak."""


def NamedFaultOverrides(name: str, start: float) -> list[str]:
    """The `--set` overrides of a named fault beginning at `start` s of sim time."""
    return [override.replace("START", f"{start:g}") for override in NAMED_FAULTS[name].overrides]
