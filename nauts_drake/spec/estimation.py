"""The estimator blocks: the EKF (`nauts_drake.estimation`) and the debug ground-truth block."""

import dataclasses as dc

from nauts_drake.spec.registry import RegisterBlock


@RegisterBlock("estimator", "nauts_drake.estimation.estimators:AddEkf")
@dc.dataclass
class Ekf:
    """Extended Kalman filter over IMU, wheel odometry and GPS (nauts_drake.estimation.ekf).

    State [x, y, yaw, v, omega, gyro_bias]; predicts at the IMU rate with a constant-speed,
    constant-turn-rate model; updates with the gyro, the odometry and GPS, each gated by its
    Mahalanobis distance. The prior mean is the scenario's start pose at rest. Defaults are
    matched to the sensor defaults (see docs/estimation.md).
    """

    initial_position_std: float = 0.3
    """Prior std of x and y about the scenario's start, metres."""
    initial_yaw_std: float = 0.05
    """Prior std of yaw about the scenario's start yaw, radians."""
    initial_speed_std: float = 0.1
    """Prior std of v (the robot starts at rest), m/s."""
    initial_yaw_rate_std: float = 0.1
    """Prior std of omega, rad/s."""
    initial_gyro_bias_std: float = 0.01
    """Prior std of the gyro bias, rad/s."""
    position_noise: float = 0.02
    """Process noise of x and y at rest, m/sqrt(s)."""
    position_noise_per_speed: float = 0.1
    """Extra process noise of x and y per unit speed (slip, terrain tilt), sqrt(s):
    the std per sqrt(s) is position_noise + position_noise_per_speed * |v|."""
    yaw_noise: float = 0.01
    """Process noise of yaw, rad/sqrt(s)."""
    speed_noise: float = 1.0
    """Random walk of v (unmodelled acceleration), m/s/sqrt(s)."""
    yaw_rate_noise: float = 2.0
    """Random walk of omega, rad/s/sqrt(s)."""
    gyro_bias_noise: float = 3e-4
    """Random walk of the gyro bias, rad/s/sqrt(s)."""
    gps_std: float = 0.5
    """Assumed GPS noise per horizontal axis, metres."""
    gyro_std: float = 0.03
    """Assumed per-sample gyro noise (z axis), rad/s."""
    odometry_speed_std: float = 0.03
    """Assumed odometry speed noise at rest, m/s."""
    odometry_speed_slip: float = 0.1
    """Extra odometry speed std per unit reported speed (slip), dimensionless."""
    odometry_speed_turn_slip: float = 1.0
    """Extra odometry speed std per unit reported yaw rate (skid-steer wheels slip most in
    turns), m/s per rad/s."""
    odometry_yaw_rate_std: float = 0.05
    """Assumed odometry yaw-rate noise when driving straight, rad/s."""
    odometry_yaw_rate_slip: float = 1.5
    """Extra odometry yaw-rate std per unit reported yaw rate (turning slip), dimensionless."""
    odometry_yaw_rate_speed_slip: float = 1.0
    """Extra odometry yaw-rate std per unit reported speed, rad/m. While the robot moves, the
    wheel-speed difference says more about the driver's yaw-rate loop fighting the terrain than
    about turning, so by default the odometry's yaw rate counts only near standstill (a
    zero-rotation update that observes the gyro bias) and GPS heading observes the bias in
    motion."""
    gate_probability: float = 0.999
    """A measurement whose Mahalanobis distance lies beyond this chi-square quantile is
    rejected as an outlier."""
    gate_reacquire_time: float = 2.0
    """A sensor whose every measurement has been rejected for this long is trusted again: the
    states it observes are reset to it (a diverged filter re-locks instead of ignoring its
    sensors forever), seconds."""


@RegisterBlock("estimator", "nauts_drake.estimation.estimators:AddGroundTruthEstimator",
               privileged=True)
@dc.dataclass
class GroundTruthState:
    """DEBUG ONLY: publishes the plant's *true* state as `estimated_state`.

    It reads privileged ground truth, so no controller result obtained with it counts; a diagram
    that uses it says so in its summary. The shipped diagrams use `!Ekf`.
    """
