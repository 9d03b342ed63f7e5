"""The robot's sensors and the observation tensor (`nauts_drake.sensors` builds them).

Every noise stream is seeded from `scenario.seed` and the sensor's name, so a scenario seed
decides the sensor noise as it decides the terrain. Each config checks its own ranges.
"""

import dataclasses as dc
import math

from nauts_drake.spec.checks import Problem, Problems
from nauts_drake.spec.registry import RegisterSensor


@RegisterSensor("nauts_drake.sensors.imu:AddImu")
@dc.dataclass
class ImuConfig:
    """Gyroscope and accelerometer on base_link: truth + turn-on bias + bias random walk + white
    noise, sampled every `period`. Measured in the sensor frame (axes of base_link)."""

    period: float = 0.02
    """Sample period, seconds (50 Hz); the EKF predicts at this rate."""
    position: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.1])
    """Sensor origin in base_link [x, y, z], metres (axes aligned with base_link)."""
    gyro_noise_density: float = 0.003
    """Gyro white noise, rad/s/sqrt(Hz) (per-sample std = density / sqrt(period))."""
    gyro_bias_std: float = 0.003
    """Std of each gyro axis's turn-on bias (what a start-up calibration leaves), rad/s."""
    gyro_bias_walk: float = 1e-4
    """Gyro bias random walk, rad/s/sqrt(s)."""
    accel_noise_density: float = 0.02
    """Accelerometer white noise, m/s^2/sqrt(Hz)."""
    accel_bias_std: float = 0.05
    """Std of each accelerometer axis's turn-on bias, m/s^2."""
    accel_bias_walk: float = 1e-3
    """Accelerometer bias random walk, m/s^2/sqrt(s)."""


@dc.dataclass
class GpsDropout:
    """A window with no fix: the receiver reports `valid = 0` and NaN position."""

    start: float = 0.0
    """Simulation time the outage begins, seconds."""
    duration: float = 10.0
    """Length of the outage, seconds."""


@dc.dataclass
class GpsOutlier:
    """A window of corrupted fixes (multipath, a bad solution): each valid fix is shifted by
    `offset`. For fault-injection tests of the EKF's gate."""

    start: float = 0.0
    duration: float = 1.0
    offset: list[float] = dc.field(default_factory=lambda: [20.0, 0.0])
    """Added to the fix [dx, dy] in the world frame, metres."""


@RegisterSensor("nauts_drake.sensors.gps:AddGps")
@dc.dataclass
class GpsConfig:
    """Horizontal position fix of the antenna (at base_link's origin) in the world frame."""

    period: float = 0.2
    """Fix period, seconds (5 Hz)."""
    noise_std: float = 0.5
    """White noise std of each horizontal axis, metres."""
    dropout_probability: float = 0.0
    """Chance that any one fix is lost (independently of the others)."""
    dropouts: list[GpsDropout] = dc.field(default_factory=list)
    """Scheduled outages."""
    outliers: list[GpsOutlier] = dc.field(default_factory=list)
    """Scheduled corrupted fixes."""


@RegisterSensor("nauts_drake.sensors.wheel_odometry:AddWheelOdometry")
@dc.dataclass
class WheelOdometryConfig:
    """Forward speed and yaw rate from the four wheel-joint speeds with the skid-steer kinematic
    model -- wrong whenever the wheels slip, as on the real robot."""

    period: float = 0.02
    """Sample period, seconds (50 Hz)."""
    wheel_radius_multiplier: float = 1.0
    """Wheel radius the odometry assumes, as a multiple of the true 0.1651 m."""
    wheel_separation_multiplier: float = 1.875
    """Effective track as a multiple of the geometric 0.5708 m (skid-steer wheels slip sideways
    when turning; 1.875 is Clearpath's husky_control value)."""
    speed_noise_std: float = 0.01
    """White noise on the reported forward speed, m/s."""
    yaw_rate_noise_std: float = 0.01
    """White noise on the reported yaw rate, rad/s."""


POSE_UPDATES = ("per_frame", "per_step")
"""`CameraConfig.pose_updates` values."""


@RegisterSensor("nauts_drake.sensors.camera:AddCamera")
@dc.dataclass
class CameraConfig:
    """RGB-D camera (Drake `RgbdSensor`, `RenderEngineVtk`) at the front of base_link, pitched
    down; its frames are encoded into the contract's `observation` (see `ObservationConfig`)."""

    enabled: bool = True
    """Off: no renderer, and `observation` is a constant zero vector (faster simulations for
    controller blocks that do not read it)."""
    period: float = 0.2
    """Frame period, seconds (5 Hz); each frame is rendered, encoded and held."""
    width: int = 64
    """Rendered width, pixels: an integer multiple of `observation.width`."""
    height: int = 48
    """Rendered height, pixels: an integer multiple of `observation.height`."""
    fov_y: float = 0.9
    """Vertical field of view, radians (about 52 degrees)."""
    position: list[float] = dc.field(default_factory=lambda: [0.45, 0.0, 0.40])
    """Camera origin in base_link [x, y, z], metres (a short mast at the front)."""
    pitch: float = 0.5
    """Downward pitch of the optical axis below base_link's x axis, radians."""
    depth_range: list[float] = dc.field(default_factory=lambda: [0.1, 10.0])
    """[min, max] valid depth, metres; the depth channel is normalized over this range."""
    backend: str = ""
    """`RenderEngineVtkParams.backend`: "" (Drake's default) or "EGL" (headless)."""
    render_robot: bool = False
    """Whether the robot's own geometry is rendered. From the default mount none of it is in
    view. Turn it on for a mount that sees the robot."""
    pose_updates: str = "per_frame"
    """When the renderer's geometry poses are updated. "per_frame": the camera renders a copy
    of the world's perception geometry in its own SceneGraph, posed only when it renders
    (`nauts_drake.sensors.render_scene`). "per_step": the renderer sits in the plant's
    SceneGraph, which re-poses every movable perception geometry at every plant step (Drake's
    usual wiring; the project's default until issue 18: the same images, a third slower on
    tall_grass)."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.OneOf(self, "pose_updates", POSE_UPDATES)
        problems.Need(0 < self.fov_y < math.pi, "fov_y",
                      f"must lie in (0, pi) radians, got {self.fov_y}")
        problems.Need(len(self.depth_range) == 2
                      and 0 < self.depth_range[0] < self.depth_range[-1], "depth_range",
                      f"must be [min, max] with 0 < min < max, got {self.depth_range}")
        return problems


@dc.dataclass
class SensorsConfig:
    """The robot's sensors, one field each (a `@RegisterSensor` config: a new sensor is its
    config here, a field below, and its module). The controller sees the world only through
    these (via the EKF and the camera observation)."""

    imu: ImuConfig = dc.field(default_factory=ImuConfig)
    gps: GpsConfig = dc.field(default_factory=GpsConfig)
    odometry: WheelOdometryConfig = dc.field(default_factory=WheelOdometryConfig)
    camera: CameraConfig = dc.field(default_factory=CameraConfig)


@dc.dataclass
class ObservationConfig:
    """Shape of the `observation` vector: a channels x height x width tensor, flattened C-order.

    The camera's `ObservationEncoder` fills it (`nauts_drake.sensors.camera`); with the
    camera disabled it is a zero vector of this size.
    """

    channels: int = 4
    height: int = 24
    width: int = 32

    @property
    def size(self) -> int:
        return self.channels * self.height * self.width

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Need(self.channels in (1, 3, 4), "channels",
                      f"must be 4 (RGB-D), 3 (RGB) or 1 (depth), got {self.channels}")
        problems.Positive(self, "height", "width")
        return problems

    def CameraProblems(self, camera: CameraConfig) -> list[Problem]:
        """The camera's rendered size must be a whole multiple of this tensor's (block means)."""
        problems = Problems()
        for name in ("width", "height"):
            rendered, encoded = getattr(camera, name), getattr(self, name)
            problems.Need(rendered > 0 and encoded > 0 and rendered % encoded == 0, name,
                          f"must be a positive multiple of observation.{name} ({encoded}), got "
                          f"{rendered}")
        return problems
