"""The EKF: planar state of the Husky from IMU, wheel odometry and GPS.

State (6): `[x, y, yaw, v, omega, gyro_bias]` -- planar position of base_link in the world (m),
yaw (rad, wrapped to [-pi, pi)), forward speed along base_link x (m/s), yaw rate (rad/s) and the
z-gyro's bias (rad/s).

Model (predicted every IMU period dt, constant speed and turn rate):

    x' = x + v cos(yaw) dt     y' = y + v sin(yaw) dt     yaw' = yaw + omega dt
    v' = v                     omega' = omega             b' = b

with process noise Q = diag(s_p^2, s_p^2, s_yaw^2, s_v^2, s_omega^2, s_b^2) dt, where the position
noise grows with speed (slip, terrain tilt): s_p = position_noise + position_noise_per_speed |v|.

Measurements (all linear in the state; each one gated, see below):

- gyro z (every IMU sample): z = omega + b, std `gyro_std`;
- wheel odometry [v, omega]: z = [v, omega], std `odometry_speed_std + odometry_speed_slip |v_z|`
  and `odometry_yaw_rate_std + odometry_yaw_rate_slip |omega_z|` (slip grows with the speeds);
- GPS [x, y] when the fix is valid: z = [x, y], std `gps_std`.

The accelerometer is not fused: on this terrain the gravity component along the body's x axis
(g sin(pitch), several m/s^2 on the bumps) dwarfs the robot's own acceleration, and without an
attitude state it would corrupt v; the odometry observes v directly at 50 Hz.

**Timing.** A tick at t_k first applies every measurement sampled since the last tick (the
sensors sample at t_{k-1} or earlier, when the filter's estimate was at t_{k-1}), then predicts to
t_k. Measurements are used once (by their sample time stamps).

**Robustness.** A measurement with a NaN/Inf entry (or one beyond `MAX_MEASUREMENT`), a GPS
fix with `valid = 0` (or a corrupt flag), or one whose innovation covariance is singular is
skipped, never propagated. Each update is gated: if the squared Mahalanobis distance of the
innovation exceeds the chi-square quantile `gate_probability` for its dimension, the
measurement is rejected as an outlier -- unless every measurement of that sensor has been
rejected for `gate_reacquire_time`: then the filter, not the sensor, is taken to be wrong, and
it re-locks (`Reset`: the states the sensor observes are decorrelated from the others and their
variance inflated by the innovation, then the measurement is applied). Covariance
updates use the Joseph form and are symmetrized, so P stays symmetric positive definite; an
update that would make the state or P non-finite is discarded.

`EkfCore` holds the arithmetic (pure numpy, used by the LeafSystem and by the tests that compare
it against filterpy); `EkfEstimator` is the Drake system.
"""

from __future__ import annotations

import dataclasses as dc
import math
from statistics import NormalDist

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues, LeafSystem

from nauts_drake.signals import (
    COVARIANCE,
    COVARIANCE_DIAGONAL,
    DIAGNOSTICS,
    ESTIMATED_STATE,
    ESTIMATED_STATE_SIZE,
    GPS,
    GPS_POSITION,
    GPS_SIZE,
    GPS_STAMP,
    GPS_VALID_INDEX,
    IMU,
    IMU_GYRO_Z,
    IMU_SIZE,
    IMU_STAMP,
    ODOMETRY_SIZE,
    ODOMETRY_STAMP,
    WHEEL_ODOMETRY,
    WrapAngle,
)
from nauts_drake.spec.estimation import Ekf

STATE_NAMES = ("x", "y", "yaw", "v", "omega", "gyro_bias")
STATE_SIZE = 6
X, Y, YAW, V, OMEGA, BIAS = range(STATE_SIZE)


DIAGNOSTIC_NAMES = ("gps_nis", "gps_status", "gps_accepted", "gps_rejected",
                    "odometry_rejected", "gyro_rejected", "nonfinite_skipped", "reacquired")
"""Layout of the `diagnostics` output. gps_status of the latest fix: 1 accepted, 0 no fix,
-1 rejected by the gate, -2 skipped as non-finite. The others are running counts (gps_nis is
the latest fix's squared Mahalanobis distance)."""
GPS_NIS, GPS_STATUS, GPS_ACCEPTED, GPS_REJECTED, ODOMETRY_REJECTED, GYRO_REJECTED, \
    NONFINITE_SKIPPED, REACQUIRED = range(len(DIAGNOSTIC_NAMES))

ACCEPTED, NO_FIX, REJECTED, NONFINITE = 1.0, 0.0, -1.0, -2.0

_H_GYRO = np.array([[0.0, 0, 0, 0, 1, 1]])
_H_ODOMETRY = np.array([[0.0, 0, 0, 1, 0, 0], [0.0, 0, 0, 0, 1, 0]])
_H_GPS = np.array([[1.0, 0, 0, 0, 0, 0], [0.0, 1, 0, 0, 0, 0]])
_SENSORS = ("gyro", "odometry", "gps")


def GateThreshold(probability: float, dimension: int) -> float:
    """The chi-square quantile `probability` for 1 or 2 degrees of freedom (closed forms)."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"gate probability must lie in (0, 1), got {probability}")
    if dimension == 1:
        return NormalDist().inv_cdf(0.5 + probability / 2) ** 2
    if dimension == 2:
        return -2.0 * math.log(1.0 - probability)
    raise ValueError(f"no closed-form gate for dimension {dimension}")


@dc.dataclass
class FilterState:
    """Everything the filter carries from tick to tick (the LeafSystem's discrete state)."""

    mean: np.ndarray
    """(6,) state estimate at time `t`."""
    covariance: np.ndarray
    """(6, 6) its covariance."""
    t: float
    """Time the estimate refers to, seconds."""
    last_stamp: dict[str, float]
    """Sample time of the last measurement used, per sensor (gyro, odometry, gps)."""
    rejecting_since: dict[str, float]
    """Stamp of the first of an unbroken run of gate rejections, per sensor (NaN: none)."""
    diagnostics: np.ndarray
    """(len(DIAGNOSTIC_NAMES),) see DIAGNOSTIC_NAMES."""


class EkfCore:
    """The filter's arithmetic for one `Ekf` config (no Drake). See the module docstring."""

    def __init__(self, config: Ekf):
        self.config = config
        self._gate = {1: GateThreshold(config.gate_probability, 1),
                      2: GateThreshold(config.gate_probability, 2)}
        self._q_fixed = np.array([0.0, 0.0, config.yaw_noise ** 2, config.speed_noise ** 2,
                                  config.yaw_rate_noise ** 2, config.gyro_bias_noise ** 2])

    # --- The model ---------------------------------------------------------------------------

    def InitialState(self, start: list[float] | np.ndarray, t: float = 0.0) -> FilterState:
        """The prior: at `start` = [x, y, yaw], at rest, unbiased, with the config's stds."""
        c = self.config
        x0, y0, yaw0 = (float(v) for v in start)
        std = np.array([c.initial_position_std, c.initial_position_std, c.initial_yaw_std,
                        c.initial_speed_std, c.initial_yaw_rate_std, c.initial_gyro_bias_std])
        return FilterState(
            mean=np.array([x0, y0, WrapAngle(yaw0), 0.0, 0.0, 0.0]),
            covariance=np.diag(std ** 2), t=float(t),
            last_stamp={s: -math.inf for s in _SENSORS},
            rejecting_since={s: math.nan for s in _SENSORS},
            diagnostics=np.array([math.nan] + [0.0] * (len(DIAGNOSTIC_NAMES) - 1)))

    @staticmethod
    def Motion(x: np.ndarray, dt: float) -> np.ndarray:
        """f(x, dt): the state propagated by dt (yaw wrapped)."""
        out = x.copy()
        c, s = math.cos(x[YAW]), math.sin(x[YAW])
        out[X] += x[V] * c * dt
        out[Y] += x[V] * s * dt
        out[YAW] = WrapAngle(x[YAW] + x[OMEGA] * dt)
        return out

    @staticmethod
    def MotionJacobian(x: np.ndarray, dt: float) -> np.ndarray:
        """F = df/dx at x."""
        F = _IDENTITY.copy()
        c, s = math.cos(x[YAW]), math.sin(x[YAW])
        F[X, YAW] = -x[V] * s * dt
        F[X, V] = c * dt
        F[Y, YAW] = x[V] * c * dt
        F[Y, V] = s * dt
        F[YAW, OMEGA] = dt
        return F

    def ProcessNoise(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Q(x, dt) (diagonal; the position part grows with |v|)."""
        c = self.config
        q = self._q_fixed.copy()
        q[X] = q[Y] = (c.position_noise + c.position_noise_per_speed * abs(x[V])) ** 2
        return np.diag(q * dt)

    def GyroModel(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, R) of the z-gyro: z = omega + b."""
        return _H_GYRO, np.array([[self.config.gyro_std ** 2]])

    def OdometryModel(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(H, R) of the wheel odometry z = [v, omega]; R grows with the reported speeds."""
        c = self.config
        s_v = (c.odometry_speed_std + c.odometry_speed_slip * abs(z[0])
               + c.odometry_speed_turn_slip * abs(z[1]))
        s_w = (c.odometry_yaw_rate_std + c.odometry_yaw_rate_slip * abs(z[1])
               + c.odometry_yaw_rate_speed_slip * abs(z[0]))
        return _H_ODOMETRY, np.diag([s_v ** 2, s_w ** 2])

    def GpsModel(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, R) of a GPS fix z = [x, y]."""
        return _H_GPS, np.eye(2) * self.config.gps_std ** 2

    # --- Kalman arithmetic -------------------------------------------------------------------

    def Predict(self, x: np.ndarray, P: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """x' = f(x, dt), P' = F P F^T + Q."""
        F = self.MotionJacobian(x, dt)
        P = F @ P @ F.T + self.ProcessNoise(x, dt)
        return self.Motion(x, dt), 0.5 * (P + P.T)

    @staticmethod
    def Innovation(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray,
                   R: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(nu, S, d2): innovation z - Hx, its covariance H P H^T + R and nu^T S^-1 nu."""
        nu = z - H @ x
        S = H @ P @ H.T + R
        S_inv = _Inverse(S)
        d2 = float(nu @ S_inv @ nu) if S_inv is not None else math.nan
        return nu, S, d2

    @staticmethod
    def Correct(x: np.ndarray, P: np.ndarray, nu: np.ndarray, S: np.ndarray, H: np.ndarray,
                R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Kalman correction with the Joseph-form covariance update (symmetrized)."""
        K = P @ H.T @ _Inverse(S)
        x = x + K @ nu
        x[YAW] = WrapAngle(x[YAW])
        I_KH = _IDENTITY - K @ H
        P = I_KH @ P @ I_KH.T + K @ R @ K.T
        return x, 0.5 * (P + P.T)

    # --- One tick ----------------------------------------------------------------------------

    def Step(self, state: FilterState, t: float, imu: np.ndarray, odometry: np.ndarray,
             gps: np.ndarray) -> FilterState:
        """Applies the new measurements (by stamp) to `state`, then predicts to time t.

        `imu`, `odometry`, `gps` are the sensors' output vectors (see nauts_drake.sensors).
        Returns a new FilterState; `state` is not modified.
        """
        s = dc.replace(state, mean=state.mean.copy(), covariance=state.covariance.copy(),
                       last_stamp=dict(state.last_stamp),
                       rejecting_since=dict(state.rejecting_since),
                       diagnostics=state.diagnostics.copy())
        stamp = _NewStamp(s, "gyro", imu[IMU_STAMP])
        if stamp is not None:
            H, R = self.GyroModel()
            self._Update(s, "gyro", stamp, imu[IMU_GYRO_Z:IMU_GYRO_Z + 1], H, R)
        stamp = _NewStamp(s, "odometry", odometry[ODOMETRY_STAMP])
        if stamp is not None:
            z = odometry[:ODOMETRY_STAMP]  # [v, omega]
            if _Usable(z):
                H, R = self.OdometryModel(z)
                self._Update(s, "odometry", stamp, z, H, R)
            else:
                s.diagnostics[NONFINITE_SKIPPED] += 1
        stamp = _NewStamp(s, "gps", gps[GPS_STAMP])
        if stamp is not None:
            valid = gps[GPS_VALID_INDEX]
            if valid == 1.0:
                H, R = self.GpsModel()
                s.diagnostics[GPS_STATUS] = self._Update(s, "gps", stamp, gps[GPS_POSITION],
                                                         H, R)
            elif valid == 0.0:
                s.diagnostics[GPS_STATUS] = NO_FIX
            else:  # a corrupt flag is as good as no fix
                s.diagnostics[GPS_STATUS] = NONFINITE
                s.diagnostics[NONFINITE_SKIPPED] += 1
        dt = t - s.t
        if math.isfinite(dt) and dt > 0.0:
            mean, P = self.Predict(s.mean, s.covariance, dt)
            if _AllFinite(mean) and _AllFinite(P):
                s.mean, s.covariance = mean, P
            s.t = float(t)
        return s

    def _Update(self, s: FilterState, sensor: str, stamp: float, z: np.ndarray, H: np.ndarray,
                R: np.ndarray) -> float:
        """One gated update of `s` in place; returns ACCEPTED, REJECTED or NONFINITE."""
        if not _Usable(z):
            s.diagnostics[NONFINITE_SKIPPED] += 1
            return NONFINITE
        nu, S, d2 = self.Innovation(s.mean, s.covariance, z, H, R)
        if sensor == "gps":
            s.diagnostics[GPS_NIS] = d2
        if not math.isfinite(d2):
            s.diagnostics[NONFINITE_SKIPPED] += 1
            return NONFINITE
        P = s.covariance
        if d2 > self._gate[len(z)]:
            since = s.rejecting_since[sensor]
            if math.isnan(since):
                since = s.rejecting_since[sensor] = stamp
            if stamp - since < self.config.gate_reacquire_time:
                s.diagnostics[_REJECTED_COUNTER[sensor]] += 1
                return REJECTED
            # Rejected for too long: the filter, not the sensor, is off. Re-lock by resetting
            # the observed states (decorrelated, variance inflated by the innovation), so the
            # measurement moves them instead of being explained through the other states.
            s.diagnostics[REACQUIRED] += 1
            P = Reset(P, H, float(nu @ nu) + float(np.trace(R)) / len(z))
            nu, S, _ = self.Innovation(s.mean, P, z, H, R)
        s.rejecting_since[sensor] = math.nan
        mean, P = self.Correct(s.mean, P, nu, S, H, R)
        if not (_AllFinite(mean) and _AllFinite(P) and P.diagonal().min() > 0.0):
            s.diagnostics[NONFINITE_SKIPPED] += 1
            return NONFINITE
        s.mean, s.covariance = mean, P
        if sensor == "gps":
            s.diagnostics[GPS_ACCEPTED] += 1
        return ACCEPTED


_REJECTED_COUNTER = {"gyro": GYRO_REJECTED, "odometry": ODOMETRY_REJECTED, "gps": GPS_REJECTED}
_IDENTITY = np.eye(STATE_SIZE)


MAX_MEASUREMENT = 1e6
"""Measurements beyond this magnitude (1000 km, 10^6 m/s, rad/s) are treated as corrupt."""


def Reset(P: np.ndarray, H: np.ndarray, variance: float) -> np.ndarray:
    """P with the states that H observes decorrelated from the rest and their variances
    increased by `variance` (the re-lock of a diverged filter)."""
    observed = np.flatnonzero(np.any(H != 0.0, axis=0))
    out = P.copy()
    diagonal = P.diagonal()[observed] + variance
    out[observed, :] = 0.0
    out[:, observed] = 0.0
    out[observed, observed] = diagonal
    return out


def _AllFinite(a: np.ndarray) -> bool:
    """Whether every entry is finite (a NaN or Inf anywhere makes the sum non-finite; an
    overflowing sum counts as not finite too: such values are as unusable)."""
    return math.isfinite(a.sum())


def _Usable(z: np.ndarray) -> bool:
    """Whether a measurement is finite and of a sane magnitude (see MAX_MEASUREMENT)."""
    return _AllFinite(z) and float(np.abs(z).max()) < MAX_MEASUREMENT


def _Inverse(S: np.ndarray) -> np.ndarray | None:
    """Inverse of a 1 x 1 or 2 x 2 innovation covariance in closed form (None if singular)."""
    if S.shape == (1, 1):
        return np.array([[1.0 / S[0, 0]]]) if S[0, 0] > 0.0 else None
    if S.shape == (2, 2):
        det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
        if not det > 0.0 or S[0, 0] <= 0.0:  # S must be positive definite
            return None
        return np.array([[S[1, 1], -S[0, 1]], [-S[1, 0], S[0, 0]]]) / det
    try:
        return np.linalg.inv(S)
    except np.linalg.LinAlgError:
        return None


def _NewStamp(s: FilterState, sensor: str, stamp: float) -> float | None:
    """The sample's stamp if it is a sample not yet used (NaN: the sensor has not sampled)."""
    stamp = float(stamp)
    if not math.isfinite(stamp) or stamp <= s.last_stamp[sensor]:
        return None
    s.last_stamp[sensor] = stamp
    return stamp


# --- The Drake system ----------------------------------------------------------------------------


class EkfEstimator(LeafSystem):
    """The EKF as a LeafSystem: one periodic discrete update every `period` (the IMU period).

    Inputs (the sensors' outputs, see nauts_drake.sensors)
    - `imu` (7): [gyro (3) rad/s, accel (3) m/s^2, t_sample]; only gyro z is used.
    - `wheel_odometry` (3): [v m/s, omega rad/s, t_sample].
    - `gps` (4): [x m, y m, valid, t_sample], world frame.

    Outputs (all state output ports: reading them calls no Python)
    - `estimated_state` (5): [x, y, yaw, v, omega] -- the port contract's estimate (world frame;
      omega with the gyro bias removed).
    - `covariance` (36): the 6 x 6 covariance of [x, y, yaw, v, omega, gyro_bias], row-major.
    - `covariance_diagonal` (6): its diagonal (m^2, m^2, rad^2, (m/s)^2, (rad/s)^2, (rad/s)^2).
    - `diagnostics` (8): gate and skip counters, see DIAGNOSTIC_NAMES.

    The prior mean is `start` = [x, y, yaw] (the scenario's start pose), at rest.
    """

    def __init__(self, config: Ekf, period: float, start: list[float]):
        super().__init__()
        if period <= 0:
            raise ValueError(f"EKF period must be positive, got {period}")
        if len(start) != 3:
            raise ValueError(f"EKF start must be [x, y, yaw], got {start}")
        self._core = EkfCore(config)
        self._period = period
        initial = self._core.InitialState(start)

        self.DeclareVectorInputPort(IMU, IMU_SIZE)
        self.DeclareVectorInputPort(WHEEL_ODOMETRY, ODOMETRY_SIZE)
        self.DeclareVectorInputPort(GPS, GPS_SIZE)
        self._mean = self.DeclareDiscreteState(initial.mean)
        self._covariance = self.DeclareDiscreteState(initial.covariance.ravel())
        self._estimate = self.DeclareDiscreteState(initial.mean[:ESTIMATED_STATE_SIZE])
        self._diagonal = self.DeclareDiscreteState(np.diag(initial.covariance))
        self._diagnostics = self.DeclareDiscreteState(initial.diagnostics)
        self._book = self.DeclareDiscreteState(_PackBook(initial))
        self.DeclareStateOutputPort(ESTIMATED_STATE, self._estimate)
        self.DeclareStateOutputPort(COVARIANCE, self._covariance)
        self.DeclareStateOutputPort(COVARIANCE_DIAGONAL, self._diagonal)
        self.DeclareStateOutputPort(DIAGNOSTICS, self._diagnostics)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Tick)

    @property
    def core(self) -> EkfCore:
        return self._core

    @property
    def period(self) -> float:
        return self._period

    def GetFilterState(self, context: Context) -> FilterState:
        """The filter's state held in `context` (this system's context)."""
        book = context.get_discrete_state(self._book).value()
        return _UnpackBook(book, context.get_discrete_state(self._mean).value().copy(),
                           context.get_discrete_state(self._covariance).value().reshape(6, 6),
                           context.get_discrete_state(self._diagnostics).value().copy())

    def _Tick(self, context: Context, discrete_state: DiscreteValues) -> None:
        state = self.GetFilterState(context)
        new = self._core.Step(state, context.get_time(), self.get_input_port(0).Eval(context),
                              self.get_input_port(1).Eval(context),
                              self.get_input_port(2).Eval(context))
        discrete_state.set_value(self._mean, new.mean)
        discrete_state.set_value(self._covariance, new.covariance.ravel())
        discrete_state.set_value(self._estimate, new.mean[:ESTIMATED_STATE_SIZE])
        discrete_state.set_value(self._diagonal, np.diag(new.covariance))
        discrete_state.set_value(self._diagnostics, new.diagnostics)
        discrete_state.set_value(self._book, _PackBook(new))


def _PackBook(s: FilterState) -> np.ndarray:
    return np.array([s.t, *(s.last_stamp[k] for k in _SENSORS),
                     *(s.rejecting_since[k] for k in _SENSORS)])


def _UnpackBook(book: np.ndarray, mean: np.ndarray, covariance: np.ndarray,
                diagnostics: np.ndarray) -> FilterState:
    n = len(_SENSORS)
    return FilterState(mean=mean, covariance=covariance.copy(), t=float(book[0]),
                       last_stamp=dict(zip(_SENSORS, map(float, book[1:1 + n]), strict=True)),
                       rejecting_since=dict(zip(_SENSORS, map(float, book[1 + n:1 + 2 * n]),
                                                strict=True)),
                       diagnostics=diagnostics)


def AddEkfEstimator(builder: DiagramBuilder, config: Ekf, period: float, start: list[float],
                    name: str = "ekf") -> EkfEstimator:
    """Adds an `EkfEstimator` (its inputs still to be connected to the sensors)."""
    return builder.AddNamedSystem(name, EkfEstimator(config, period, start))
