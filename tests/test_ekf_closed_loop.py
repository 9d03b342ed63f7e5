"""The EKF in the loop: 60 s laps over the rough_goto terrain at 1 m/s (nauts_drake.estimation.
course), with the skid-steer driver's yaw-rate loop and the lap's turns closed on the estimate.

Bounds (issue 3): position RMS below 0.5 m with GPS; through a 10 s GPS outage at about 1 m/s
the error stays below 1.5 m and recovers after; the position NEES lies in the two-sided 95%
chi-square(2) band for at least 90% of the logged steps; a 20 m GPS jump is rejected by the
gate. And GoToGoal, driven by the EKF, still reaches rough_goto's goal.
"""

from __future__ import annotations

import numpy as np
import pytest

from nauts_drake.estimation.consistency import PositionErrors, PositionNees, Summarize
from nauts_drake.estimation.course import DROPOUT, JUMP, LapSpec
from nauts_drake.estimation.ekf import DIAGNOSTIC_NAMES
from nauts_drake.run import Simulate
from nauts_drake.spec.estimation import Ekf
from tests.conftest import load

pytestmark = pytest.mark.slow

GPS_REJECTED = DIAGNOSTIC_NAMES.index("gps_rejected")


@pytest.fixture(scope="module")
def jump_lap():
    """The lap with GPS throughout, except one second of fixes shifted 20 m."""
    return Simulate(LapSpec(jump=True))


@pytest.fixture(scope="module")
def dropout_lap():
    """The lap with the standard 10 s outage on the second straight."""
    return Simulate(LapSpec(dropout=True))


def test_the_laps_are_60_s_closed_loop_drives(jump_lap, dropout_lap):
    for run in (jump_lap, dropout_lap):
        assert run.sim_time_s == pytest.approx(60.0, abs=0.06)
        assert run.failure == "timeout"  # the lap never "arrives"; nothing flipped or stuck
        assert run.distance_m > 45.0
        assert isinstance(run.logs, dict)


def test_position_rms_below_half_a_metre_with_gps(jump_lap):
    summary = Summarize(jump_lap.logs)
    assert summary.position_rms < 0.5, summary
    assert summary.yaw_rms < 0.1, summary


def test_a_20_m_gps_jump_is_rejected_by_the_gate(jump_lap):
    logs = jump_lap.logs
    t = logs["t"]
    rejected = logs["ekf_diagnostics"][:, GPS_REJECTED]
    during = (t >= JUMP.start) & (t < JUMP.start + JUMP.duration + 0.25)
    # Every fix of the jump (5 at 5 Hz) was rejected...
    assert rejected[during][-1] - rejected[t < JUMP.start][-1] >= 5
    # ...and the estimate did not follow it.
    error = np.linalg.norm(PositionErrors(logs), axis=1)
    assert error[during].max() < 0.8
    # The GPS fixes really were 20 m off meanwhile (fixes picked by their sample time; a log
    # sample at t holds the fix taken before t).
    stamp = logs["gps"][:, 3]
    jumped = (stamp >= JUMP.start) & (stamp < JUMP.start + JUMP.duration)
    offset = logs["gps"][jumped, :2] - logs["true_pose"][jumped, :2]
    assert np.all(np.linalg.norm(offset, axis=1) > 17.0)


def test_a_10_s_gps_outage_at_1_m_s_stays_within_1_5_m_and_recovers(dropout_lap):
    logs = dropout_lap.logs
    t = logs["t"]
    end = DROPOUT.start + DROPOUT.duration
    outage = (t >= DROPOUT.start) & (t < end)
    stamp = logs["gps"][:, 3]  # a log sample at t holds the fix taken before t
    assert not np.any(logs["gps_valid"][(stamp >= DROPOUT.start) & (stamp < end), 0])
    speed = np.linalg.norm(np.diff(logs["true_pose"][outage, :2], axis=0), axis=1) / np.diff(
        t[outage])
    assert 0.85 < speed.mean() < 1.05  # "at about 1 m/s"
    error = np.linalg.norm(PositionErrors(logs), axis=1)
    window = (t >= DROPOUT.start) & (t < end + 0.5)
    assert error[window].max() < 1.5
    # The covariance grows through the outage and shrinks again after.
    sigma = np.sqrt(logs["ekf_covariance_diagonal"][:, :2].sum(axis=1))
    before = sigma[t < DROPOUT.start][-1]
    assert sigma[outage][-1] > 2 * before
    recovered = t > end + 5.0
    assert np.all(sigma[recovered] < 1.5 * before)
    assert error[recovered].max() < 0.8
    assert np.sqrt(np.mean(error[recovered] ** 2)) < 0.5


@pytest.mark.parametrize("lap", ["jump_lap", "dropout_lap"])
def test_position_nees_is_inside_the_95_percent_band_for_90_percent_of_steps(lap, request):
    logs = request.getfixturevalue(lap).logs
    summary = Summarize(logs)
    assert summary.nees_inside_95 >= 0.9, summary
    nees = PositionNees(logs)
    assert 0.7 < nees.mean() < 4.0  # neither wildly over- nor under-confident
    assert np.all(np.isfinite(nees))


def test_go_to_goal_on_the_ekf_estimate_reaches_rough_goto_goal():
    spec = load("rough_goto")
    assert isinstance(spec.estimator, Ekf)
    result = Simulate(spec)
    assert result.reached_goal, result.Summary()
    error = np.linalg.norm(PositionErrors(result.logs), axis=1)
    assert error.max() < 0.8
