"""How a diagram runs: the skid-steer driver, when a trial fails, logging and recording."""

import dataclasses as dc

from nauts_drake.spec.checks import Problem, Problems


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
class RecoveryConfig:
    """The stall recovery between the controller and the driver
    (nauts_drake.control.stall_recovery): off by default, so every controller drives as it
    did; on, a robot that the GPS shows standing still while the controller commands it
    forward is backed up, turned in place and stepped out along the new heading, then handed
    back."""

    enabled: bool = False
    """Whether the block is in the diagram (false: the controller's command goes to the driver)."""
    window: float = 6.0
    """Seconds of GPS fixes the ground speed is fitted over (6 s of 5 Hz fixes with 0.5 m noise
    give a speed std of about 0.05 m/s per axis)."""
    min_command: float = 0.2
    """The commanded forward speed must have been at least this at every fix of the window
    (m/s): a robot that turns on the spot, starts or slows down is not judged stalled."""
    stall_speed: float = 0.15
    """Fitted ground speed (m/s) below which, with the command above, the robot is stalled."""
    stall_ratio: float = 0.35
    """... and below this fraction of the mean commanded forward speed (so a slow policy that
    moves is not judged stalled by the noise)."""
    back_speed: float = 0.4
    """Reverse speed while backing out, m/s."""
    back_time: float = 1.0
    """Seconds of backing out (short: backing far returns the robot to where it was before the
    stall, which the judge's stuck window then reads as no progress)."""
    turn_rate: float = 1.0
    """Yaw rate of the turn in place after backing out, rad/s."""
    turn_time: float = 1.2
    """Seconds of turning (the first turn toward the goal's side, then alternating sides)."""
    step_speed: float = 0.4
    """Forward speed of the step out along the new heading, m/s (so that the controller, handed
    the wheel back, starts beside the obstacle, not in front of it again)."""
    step_time: float = 2.5
    """Seconds of the step out (0: none)."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Positive(self, "window", "stall_speed", "stall_ratio", "back_speed",
                          "back_time", "turn_rate", "turn_time")
        problems.NonNegative(self, "min_command", "step_speed", "step_time")
        return problems


@dc.dataclass
class FailureConfig:
    """When a trial counts as failed (paper Sec. IV: failures per 10 trials)."""

    flip_angle: float = 1.0
    """|roll| or |pitch| beyond this (rad, about 57 deg) is "flipped"."""
    stuck_window: float = 10.0
    """Seconds over which progress is measured for "stuck"."""
    stuck_distance: float = 0.3
    """Less planar displacement than this (m) over the window is "stuck"."""
    max_vertical_acceleration: float | None = None
    """The ride limit, m/s^2 (None: no limit, as in the paper's scenarios). "shock" is a
    chassis whose vertical acceleration exceeds it in size: the second difference of the true
    chassis height over the judge's samples (every 0.05 s), so the mean over about 0.1 s, as
    a ride accelerometer would read it. The benchmark's courses set g: a chassis in free fall
    (the wheels left the ground) or pushed up at twice its weight (a hard landing, a strike)."""

    edge_margin: float | None = None
    """The edge rule, m (None: no such rule, as in the paper's scenarios, whose terrain reaches
    well past every route). "off_terrain" is the chassis centre within this distance of the
    terrain's edge, or past it: the robot is driving off the simulated world, where it would
    otherwise fall and end "flipped". The benchmark's courses set it."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Positive(self, "flip_angle", "stuck_window")
        problems.NonNegative(self, "stuck_distance")
        if self.max_vertical_acceleration is not None:
            problems.Positive(self, "max_vertical_acceleration")
        if self.edge_margin is not None:
            problems.NonNegative(self, "edge_margin")
        return problems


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


@dc.dataclass
class VideoConfig:
    """The chase-camera video of `simulate --video` (nauts_drake.video)."""

    fps: float = 10.0
    """Frames per simulated second."""
    width: int = 480
    height: int = 272
    fov_y: float = 0.9
    """Vertical field of view, rad."""
    behind: float = 3.5
    """The camera sits this far behind base_link (m, along the robot's heading) ..."""
    above: float = 1.8
    """... and this far above it (m) ..."""
    look_ahead: float = 2.0
    """... looking at the point this far ahead of it (m)."""
    inset: bool = True
    """The robot's own camera image in the top-right corner."""
    inset_scale: float = 0.3
    """The inset's width as a share of the frame's."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Positive(self, "fps", "width", "height", "fov_y", "behind", "inset_scale")
        problems.NonNegative(self, "above")
        problems.Need(self.inset_scale < 0.9, "inset_scale",
                      f"must be below 0.9, got {self.inset_scale}")
        return problems

