"""The EKF's arithmetic and robustness, without the closed loop.

- The model's Jacobian matches finite differences; the gate thresholds match scipy's chi-square.
- An independent check: on a measurement sequence recorded from a simulated drive (with a GPS
  outage, a 20 m jump and injected NaN/Inf), `EkfCore` and filterpy's textbook
  `ExtendedKalmanFilter` (model, gate and noise written out again here) agree to 1e-9.
- The LeafSystem does exactly what `EkfCore.Step` does, tick by tick.
- NaN/Inf measurements leave the estimate finite and P symmetric positive definite (also as a
  hypothesis property over random garbage); the gate rejects a 20 m jump and re-locks onto a
  persistent offset after `gate_reacquire_time`.
- On data drawn from the filter's own model, position NEES averages 2 (a consistent filter).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.analysis import Simulator
from scipy.stats import chi2

from nauts_drake.diagram import BuildDiagram
from nauts_drake.estimation.consistency import Chi2Band
from nauts_drake.estimation.course import LapSpec
from nauts_drake.estimation.ekf import (
    ACCEPTED,
    GPS_ACCEPTED,
    GPS_REJECTED,
    GPS_STATUS,
    NONFINITE_SKIPPED,
    REACQUIRED,
    REJECTED,
    EkfCore,
    EkfEstimator,
    FilterState,
    GateThreshold,
)
from nauts_drake.signals import WrapAngle
from nauts_drake.spec.estimation import Ekf
from nauts_drake.spec.sensors import GpsDropout, GpsOutlier

CONFIG = Ekf()


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


# --- The model ----------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_motion_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    x = np.array([*rng.normal(size=2), rng.uniform(-3, 3), rng.uniform(-1, 1),
                  rng.uniform(-1, 1), 0.01 * rng.normal()])
    dt, h = 0.05, 1e-6
    F = EkfCore.MotionJacobian(x, dt)
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        diff = EkfCore.Motion(x + e, dt) - EkfCore.Motion(x - e, dt)
        diff[2] = _wrap(diff[2])
        np.testing.assert_allclose(diff / (2 * h), F[:, j], atol=1e-7)


def test_gate_thresholds_and_bands_are_chi_square_quantiles():
    for p in (0.9, 0.99, 0.999):
        for dof in (1, 2):
            assert GateThreshold(p, dof) == pytest.approx(chi2.ppf(p, dof), rel=1e-10)
    lo, hi = Chi2Band(2)
    assert (lo, hi) == pytest.approx((chi2.ppf(0.025, 2), chi2.ppf(0.975, 2)), rel=1e-10)


# --- A recorded sequence ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def recorded():
    """20 s of the estimation lap with an outage (5-9 s) and a 20 m jump (14-15 s): at each EKF
    tick, the inputs it read and the filter state it produced."""
    spec = LapSpec()
    gps = dc.replace(spec.sensors.gps, dropouts=[GpsDropout(start=5.0, duration=4.0)],
                     outliers=[GpsOutlier(start=14.0, duration=1.0, offset=[20.0, 0.0])])
    spec = dc.replace(spec, sensors=dc.replace(spec.sensors, gps=gps))
    built = BuildDiagram(spec)
    ekf: EkfEstimator = built.estimator
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.SetInitialState(context)
    simulator.Initialize()
    ekf_context = ekf.GetMyContextFromRoot(context)
    period = ekf.period
    ticks, inputs, states = [], [], []
    for k in range(1000):
        # Between ticks k and k+1: the state is what tick k produced; the inputs are what tick
        # k+1 will read.
        simulator.AdvanceTo(k * period + 0.45 * period)
        ticks.append((k + 1) * period)
        inputs.append(tuple(ekf.get_input_port(i).Eval(ekf_context).copy() for i in range(3)))
        states.append(ekf.GetFilterState(ekf_context))
    return ekf, ticks, inputs, states


def test_the_leaf_system_is_the_core_tick_by_tick(recorded):
    ekf, ticks, inputs, states = recorded
    for k in range(len(ticks) - 1):
        expected = ekf.core.Step(states[k], ticks[k], *inputs[k])
        np.testing.assert_allclose(states[k + 1].mean, expected.mean, rtol=0, atol=1e-12)
        np.testing.assert_allclose(states[k + 1].covariance, expected.covariance, atol=1e-12)
        np.testing.assert_array_equal(states[k + 1].diagnostics, expected.diagnostics)
    final = states[-1].diagnostics
    assert final[GPS_REJECTED] >= 5  # the jump's fixes
    assert final[NONFINITE_SKIPPED] == 0  # the outage is "no fix", not garbage
    assert final[REACQUIRED] == 0  # (the textbook replay below has no re-lock rule)


def _corrupt(inputs):
    """The recorded inputs with NaN / Inf injected into every sensor now and then."""
    out = []
    for k, (imu, odometry, gps) in enumerate(inputs):
        imu, odometry, gps = imu.copy(), odometry.copy(), gps.copy()
        if k % 37 == 5:
            imu[2] = np.nan
        if k % 41 == 7:
            odometry[0] = np.inf
        if k % 53 == 11 and gps[2] == 1.0:
            gps[1] = -np.inf
        if k % 97 == 13:
            gps[2] = np.nan  # a corrupt validity flag
        out.append((imu, odometry, gps))
    return out


class _TextbookEkf(ExtendedKalmanFilter):
    """filterpy's EKF with the planar unicycle model written out independently of EkfCore."""

    def __init__(self, config: Ekf, x0: np.ndarray, P0: np.ndarray):
        super().__init__(dim_x=6, dim_z=2)
        self.x = x0.reshape(6, 1).copy()
        self.P = P0.copy()
        self.c = config
        self.dt = 0.0

    def predict_x(self, u=0):
        px, py, yaw, v, w, b = self.x[:, 0]
        dt = self.dt
        self.x = np.array([[px + v * math.cos(yaw) * dt], [py + v * math.sin(yaw) * dt],
                           [_wrap(yaw + w * dt)], [v], [w], [b]])

    def propagate(self, dt: float) -> None:
        _, _, yaw, v, _, _ = self.x[:, 0]
        self.F = np.array([
            [1, 0, -v * math.sin(yaw) * dt, math.cos(yaw) * dt, 0, 0],
            [0, 1, v * math.cos(yaw) * dt, math.sin(yaw) * dt, 0, 0],
            [0, 0, 1, 0, dt, 0],
            [0, 0, 0, 1, 0, 0],
            [0, 0, 0, 0, 1, 0],
            [0, 0, 0, 0, 0, 1.0]])
        c = self.c
        sp = c.position_noise + c.position_noise_per_speed * abs(v)
        self.Q = np.diag([sp ** 2, sp ** 2, c.yaw_noise ** 2, c.speed_noise ** 2,
                          c.yaw_rate_noise ** 2, c.gyro_bias_noise ** 2]) * dt
        self.dt = dt
        self.predict()


def _textbook_replay(config, state0, ticks, inputs):
    """Replays the inputs through filterpy: same rules (use each stamp once; skip NaN/Inf and
    invalid fixes; chi-square gate with re-acquire), textbook arithmetic."""
    f = _TextbookEkf(config, state0.mean, state0.covariance)
    t_filter = state0.t
    last = {"gyro": -np.inf, "odometry": -np.inf, "gps": -np.inf}
    since = {"gyro": np.nan, "odometry": np.nan, "gps": np.nan}
    H_gyro = np.array([[0, 0, 0, 0, 1, 1.0]])
    H_odo = np.array([[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0.0]])
    H_gps = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0.0]])

    def update(sensor, stamp, z, H, R):
        if not np.all(np.isfinite(z)):
            return
        y = z.reshape(-1, 1) - H @ f.x
        S = H @ f.P @ H.T + R
        d2 = (y.T @ np.linalg.inv(S) @ y).item()
        if d2 > chi2.ppf(config.gate_probability, len(z)):
            if np.isnan(since[sensor]):
                since[sensor] = stamp
            if stamp - since[sensor] < config.gate_reacquire_time:
                return
        else:
            since[sensor] = np.nan
        f.update(z.reshape(-1, 1), HJacobian=lambda x: H, Hx=lambda x: H @ x, R=R)
        f.x[2, 0] = _wrap(f.x[2, 0])

    means, covariances = [], []
    for t, (imu, odometry, gps) in zip(ticks, inputs, strict=True):
        if np.isfinite(imu[6]) and imu[6] > last["gyro"]:
            last["gyro"] = imu[6]
            update("gyro", imu[6], imu[2:3], H_gyro, np.array([[config.gyro_std ** 2]]))
        if np.isfinite(odometry[2]) and odometry[2] > last["odometry"]:
            last["odometry"] = odometry[2]
            v, w = odometry[:2]
            if np.isfinite(v) and np.isfinite(w):
                s_v = (config.odometry_speed_std + config.odometry_speed_slip * abs(v)
                       + config.odometry_speed_turn_slip * abs(w))
                s_w = (config.odometry_yaw_rate_std + config.odometry_yaw_rate_slip * abs(w)
                       + config.odometry_yaw_rate_speed_slip * abs(v))
                update("odometry", odometry[2], odometry[:2], H_odo, np.diag([s_v ** 2,
                                                                             s_w ** 2]))
        if np.isfinite(gps[3]) and gps[3] > last["gps"]:
            last["gps"] = gps[3]
            if gps[2] == 1.0:
                update("gps", gps[3], gps[:2], H_gps, np.eye(2) * config.gps_std ** 2)
        if t > t_filter:
            f.propagate(t - t_filter)
            t_filter = t
        means.append(f.x[:, 0].copy())
        covariances.append(f.P.copy())
    return np.array(means), np.array(covariances)


def test_core_matches_filterpy_on_a_recorded_sequence(recorded):
    ekf, ticks, inputs, states = recorded
    corrupted = _corrupt(inputs)
    state = states[0]
    ours_mean, ours_cov = [], []
    for t, measurement in zip(ticks, corrupted, strict=True):
        state = ekf.core.Step(state, t, *measurement)
        ours_mean.append(state.mean)
        ours_cov.append(state.covariance)
    ours_mean, ours_cov = np.array(ours_mean), np.array(ours_cov)
    theirs_mean, theirs_cov = _textbook_replay(ekf.core.config, states[0], ticks, corrupted)
    difference = ours_mean - theirs_mean
    difference[:, 2] = _wrap(difference[:, 2])
    assert np.max(np.abs(difference)) < 1e-9
    assert np.max(np.abs(ours_cov - theirs_cov)) < 1e-9 * np.max(np.abs(theirs_cov))
    assert np.all(np.isfinite(ours_mean))
    assert state.diagnostics[NONFINITE_SKIPPED] > 20  # the injected garbage was seen, skipped
    assert state.diagnostics[GPS_REJECTED] >= 4  # the jump (one of its fixes made garbage)
    assert state.diagnostics[GPS_ACCEPTED] > 60
    # And the sequence exercised what it should: a real drive, with yaw past +-pi or not.
    assert np.ptp(ours_mean[:, 0]) > 8.0


# --- Robustness ---------------------------------------------------------------------------------


def _imu(gyro_z, t):
    return np.array([0.0, 0.0, gyro_z, 0.0, 0.0, 9.81, t])


def _odometry(v, w, t):
    return np.array([v, w, t])


def _gps(x, y, t, valid=1.0):
    return np.array([x, y, valid, t])


def _straight_run(core: EkfCore, seconds: float, rng, speed=1.0, gps_offset=(0.0, 0.0),
                  state: FilterState | None = None, t0: float = 0.0):
    """Synthetic straight drive along +x at `speed`; GPS every 10th tick (5 Hz)."""
    state = state or core.InitialState([0.0, 0.0, 0.0])
    dt = 0.02
    statuses = []
    for k in range(int(round(seconds / dt))):
        t = t0 + k * dt
        x_true = speed * t
        gps = (_gps(x_true + gps_offset[0] + 0.5 * rng.normal(),
                    gps_offset[1] + 0.5 * rng.normal(), t) if k % 10 == 0 else
               _gps(np.nan, np.nan, -np.inf, 0.0))
        state = core.Step(state, t + dt, _imu(0.03 * rng.normal(), t),
                          _odometry(speed + 0.02 * rng.normal(), 0.0, t), gps)
        if k % 10 == 0:
            statuses.append(state.diagnostics[GPS_STATUS])
    return state, statuses


def test_gate_rejects_a_20_m_jump_and_relocks_onto_a_persistent_offset():
    core = EkfCore(CONFIG)
    rng = np.random.default_rng(0)
    state, _ = _straight_run(core, 20.0, rng)
    assert abs(state.mean[0] - 20.0) < 0.5 and abs(state.mean[1]) < 0.5
    # A 1 s burst of fixes 20 m off: every one is rejected, the estimate does not move.
    jumped, statuses = _straight_run(core, 1.0, rng, gps_offset=(0.0, 20.0), state=state,
                                     t0=20.0)
    assert statuses == [REJECTED] * 5
    assert abs(jumped.mean[1]) < 0.5
    assert jumped.diagnostics[GPS_REJECTED] == state.diagnostics[GPS_REJECTED] + 5
    # If the offset persists beyond gate_reacquire_time, the filter trusts GPS again.
    moved, statuses = _straight_run(core, 5.0, rng, gps_offset=(0.0, 20.0), state=jumped,
                                    t0=21.0)
    assert moved.diagnostics[REACQUIRED] == 1  # one reset, then gated updates again
    assert statuses[5:] == [ACCEPTED] * len(statuses[5:])
    assert abs(moved.mean[1] - 20.0) < 0.5
    assert abs(moved.mean[2]) < 0.1  # the jump moved the position, not the heading


def test_nan_and_inf_measurements_leave_the_leaf_system_finite():
    ekf = EkfEstimator(CONFIG, 0.02, [1.0, 2.0, 0.5])
    context = ekf.CreateDefaultContext()
    bad = [np.nan, np.inf, -np.inf, 1e308]
    for k in range(200):
        t = 0.02 * k
        garbage = bad[k % 4]
        context.SetTime(t + 0.02)
        ekf.get_input_port(0).FixValue(context, _imu(garbage, t))
        ekf.get_input_port(1).FixValue(context, _odometry(garbage, 0.0, t))
        ekf.get_input_port(2).FixValue(context, _gps(garbage, 1.0, t))
        context.SetDiscreteState(ekf.EvalUniquePeriodicDiscreteUpdate(context))
    for port in ("estimated_state", "covariance", "covariance_diagonal"):
        assert np.all(np.isfinite(ekf.GetOutputPort(port).Eval(context))), port
    state = ekf.GetFilterState(context)
    np.testing.assert_allclose(state.mean[:3], [1.0, 2.0, 0.5], atol=0.5)  # nothing dragged it
    assert state.diagnostics[NONFINITE_SKIPPED] >= 3 * 150
    np.linalg.cholesky(state.covariance)


_value = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.floats(-5.0, 5.0))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(_value, _value, _value, _value, _value,
                          st.sampled_from([0.0, 1.0, np.nan, 2.0])), min_size=1, max_size=40))
def test_property_any_measurements_keep_the_state_finite_and_p_spd(rows):
    core = EkfCore(CONFIG)
    state = core.InitialState([0.0, 0.0, 3.1])
    for k, (g, v, w, x, y, valid) in enumerate(rows):
        t = 0.02 * k
        state = core.Step(state, t + 0.02, _imu(g, t), _odometry(v, w, t), _gps(x, y, t, valid))
        assert np.all(np.isfinite(state.mean))
        assert -np.pi <= state.mean[2] < np.pi
        P = state.covariance
        np.testing.assert_array_equal(P, P.T)
        assert np.all(np.linalg.eigvalsh(P) > 0)


def test_wrap_angle():
    assert WrapAngle(np.pi) == pytest.approx(-np.pi)
    assert WrapAngle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert WrapAngle(-0.1) == pytest.approx(-0.1)


# --- Consistency on its own model ---------------------------------------------------------------


def test_position_nees_averages_two_on_data_from_the_model():
    """Truth and sensors drawn from exactly the filter's model: the filter must be consistent."""
    c = dc.replace(CONFIG, odometry_speed_slip=0.0, odometry_speed_turn_slip=0.0,
                   odometry_yaw_rate_slip=0.0, odometry_yaw_rate_speed_slip=0.0,
                   odometry_yaw_rate_std=0.5, position_noise_per_speed=0.0,
                   position_noise=0.05, speed_noise=0.3, yaw_rate_noise=0.3)
    core = EkfCore(c)
    rng = np.random.default_rng(4)
    dt = 0.02
    truth = np.array([0.0, 0.0, 0.0, 0.5, 0.0, 0.004])
    state = core.InitialState([0.0, 0.0, 0.0])
    state = dc.replace(state, mean=truth + rng.multivariate_normal(np.zeros(6),
                                                                   state.covariance))
    nees = []
    for k in range(6000):
        t = k * dt
        gps = (_gps(*(truth[:2] + c.gps_std * rng.normal(size=2)), t) if k % 10 == 0
               else _gps(np.nan, np.nan, -np.inf, 0.0))
        state = core.Step(state, t + dt,
                          _imu(truth[4] + truth[5] + c.gyro_std * rng.normal(), t),
                          _odometry(truth[3] + c.odometry_speed_std * rng.normal(),
                                    truth[4] + c.odometry_yaw_rate_std * rng.normal(), t), gps)
        q = np.diag(core.ProcessNoise(truth, dt))
        truth = EkfCore.Motion(truth, dt) + np.sqrt(q) * rng.normal(size=6)
        truth[2] = WrapAngle(truth[2])
        e = state.mean[:2] - truth[:2]
        nees.append(e @ np.linalg.solve(state.covariance[:2, :2], e))
    nees = np.array(nees[500:])
    assert 1.6 < nees.mean() < 2.4
    lo, hi = Chi2Band(2)
    assert np.mean((nees > lo) & (nees < hi)) > 0.9
