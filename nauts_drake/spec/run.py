"""How a diagram runs: the skid-steer driver, when a trial fails, logging and recording."""

import dataclasses as dc


@dc.dataclass
class DriverConfig:
    """Skid-steer driver: twist command -> wheel-rate targets for the plant's implicit PD."""

    period: float = 0.02
    """Driver update period, seconds (the wheel servo itself runs inside the plant step)."""
    wheel_damping_gain: float = 30.0
    """Implicit-PD d gain of each wheel motor, N*m*s/rad (p = 0: a wheel-rate servo)."""
    yaw_rate_kp: float = 1.0
    """Proportional gain of the yaw-rate loop on the estimated yaw rate (dimensionless)."""
    yaw_rate_ki: float = 4.0
    """Integral gain of the yaw-rate loop, 1/s."""
    yaw_rate_integral_limit: float = 3.0
    """Anti-windup bound on the integral term's contribution, rad/s."""
    max_wheel_rate: float = 12.0
    """Clip on each wheel's target rate, rad/s (the SDF's joint velocity limit)."""


@dc.dataclass
class FailureConfig:
    """When a trial counts as failed (paper Sec. IV: failures per 10 trials)."""

    flip_angle: float = 1.0
    """|roll| or |pitch| beyond this (rad, about 57 deg) is "flipped"."""
    stuck_window: float = 10.0
    """Seconds over which progress is measured for "stuck"."""
    stuck_distance: float = 0.3
    """Less planar displacement than this (m) over the window is "stuck"."""


@dc.dataclass
class LoggingConfig:
    period: float = 0.05
    """Sample period of every logged signal, seconds."""
    observation: bool = False
    """Also log the controller's `observation` (C*H*W values per sample; the data collector
    turns it on) and the IMU measurement `imu` (7: gyro xyz rad/s, specific force xyz m/s^2,
    sample time s)."""


@dc.dataclass
class RecordingConfig:
    """Headless Meshcat recording (exported as one self-contained HTML file)."""

    publish_rate: float = 20.0
    """Frames per simulated second in the recording; lower makes smaller files."""
