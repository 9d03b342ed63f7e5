"""End-to-end drives in the real contact simulation (hydroelastic terrain, SAP, implicit PD).

Documented bounds (see docs/driving.md): on flat ground a straight 0.8 m/s drive drifts less
than 5 cm sideways over 6 m; on the rough_goto terrain less than 0.4 m. A commanded 1 rad/s
spin reaches at least 75% of the commanded yaw within 4 s thanks to the driver's yaw-rate loop,
and the robot stays within 15 cm of where it started.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from nauts_drake.run import Simulate
from nauts_drake.spec.controllers import ScriptedTwist, TwistSegment
from nauts_drake.spec.diagram import DiagramSpec
from nauts_drake.spec.run import FailureConfig
from nauts_drake.spec.world import PatchworkTerrain, ScenarioConfig, TerrainPatch
from tests.conftest import flat_scenario, load

FLAT = flat_scenario(30)


def _scripted(scenario: ScenarioConfig, *segments: TwistSegment):
    spec = DiagramSpec(scenario=scenario, controller=ScriptedTwist(segments=list(segments)))
    return Simulate(spec, duration=sum(s.duration for s in segments))


def test_drives_straight_on_flat_ground():
    result = _scripted(FLAT, TwistSegment(8.0, 0.8, 0.0))
    x, y, _, _, _, yaw = result.logs["true_pose"][-1]
    assert x > 5.5  # 0.8 m/s for 8 s, minus the 3 m/s^2 ramp and wheel slip
    assert abs(y) < 0.05
    assert abs(yaw) < 0.02


def test_drives_nearly_straight_on_rough_ground():
    rough = load("rough_goto").scenario
    result = _scripted(dc.replace(rough, goal=[100.0, 0.0]), TwistSegment(8.0, 0.8, 0.0))
    pose = result.logs["true_pose"]
    assert pose[-1, 0] > 5.0
    assert np.max(np.abs(pose[:, 1])) < 0.4
    assert np.ptp(pose[:, 2]) > 0.03  # it really went over bumps


def test_turns_in_place():
    result = _scripted(FLAT, TwistSegment(4.0, 0.0, 1.0))
    pose = result.logs["true_pose"]
    yaw_turned = np.unwrap(pose[:, 5])[-1]
    assert yaw_turned > 0.75 * 4.0
    assert np.max(np.hypot(pose[:, 0], pose[:, 1])) < 0.15
    # The controller commanded a pure spin; the robot's own yaw rate followed it (the driver's
    # yaw-rate loop), while the forward speed stayed near zero.
    estimate = result.logs["estimated_state"]
    spinning = result.logs["t"] > 1.0
    assert np.median(estimate[spinning, 4]) == pytest.approx(1.0, abs=0.15)
    assert np.max(np.abs(estimate[spinning, 3])) < 0.1


def test_reaches_goal_on_flat_ground():
    result = Simulate(load("flat_goto"))
    assert result.reached_goal, result.Summary()
    assert result.failure is None
    assert result.time_s < 25.0
    assert result.distance_m == pytest.approx(np.hypot(10.0, 3.0), rel=0.15)


def test_reaches_goal_on_rough_ground():
    spec = load("rough_goto")
    result = Simulate(spec)
    assert result.reached_goal, result.Summary()
    final = result.logs["true_pose"][-1, :2]
    assert np.linalg.norm(final - np.asarray(spec.scenario.goal)) <= spec.scenario.goal_radius
    assert np.max(np.abs(result.logs["true_pose"][:, 3:5])) < 0.5  # never close to tipping


def test_swapping_the_controller_block_changes_behaviour():
    spec = load("rough_goto")
    pursuit = Simulate(spec, duration=12.0)
    scripted = Simulate(dc.replace(spec, controller=ScriptedTwist(
        segments=[TwistSegment(12.0, 0.5, 0.3)])), duration=12.0)
    a, b = pursuit.logs["true_pose"][-1, :2], scripted.logs["true_pose"][-1, :2]
    assert np.linalg.norm(a - b) > 3.0
    # The pursuit heads for the goal; the scripted arc curls away from it.
    goal = np.asarray(spec.scenario.goal)
    assert np.linalg.norm(a - goal) < np.linalg.norm(b - goal)


def test_standing_still_is_judged_stuck():
    spec = DiagramSpec(scenario=FLAT, controller=ScriptedTwist(segments=[]))
    result = Simulate(spec)
    assert not result.reached_goal
    assert result.failure == "stuck"
    assert result.sim_time_s == pytest.approx(spec.failure.stuck_window, abs=0.2)


def test_a_short_time_limit_is_a_timeout():
    spec = load("flat_goto")
    spec = dc.replace(spec, scenario=dc.replace(spec.scenario, time_limit=3.0))
    result = Simulate(spec)
    assert result.failure == "timeout"
    assert not result.reached_goal


def test_driving_off_the_terrain_ends_off_terrain_under_the_edge_rule_and_flipped_without():
    """A straight 0.8 m/s drive off an 8 m square (edge at x = 4 m): with the edge rule the
    trial ends when the chassis centre is 0.3 m from the edge, before it tips; without the
    rule the robot drives over the edge and the fall ends it as "flipped"."""
    small = dc.replace(flat_scenario(8), time_limit=20.0)
    drive = ScriptedTwist(segments=[TwistSegment(20.0, 0.8, 0.0)])
    ruled = DiagramSpec(scenario=small, controller=drive,
                        failure=FailureConfig(edge_margin=0.3))
    result = Simulate(ruled)
    assert result.failure == "off_terrain"
    x, _, _, roll, pitch, _ = result.logs["true_pose"][-1]
    assert 3.6 < x < 3.8  # judged at 3.7 m, within one logged sample at 0.8 m/s
    assert max(abs(roll), abs(pitch)) < 0.1  # still level: stopped before the fall
    assert Simulate(dc.replace(ruled, failure=FailureConfig())).failure == "flipped"


@pytest.mark.slow
def test_a_washboard_fails_a_fast_drive_under_the_ride_limit_and_passes_a_slow_one():
    """Course version 5's first candidate cost of speed (docs/benchmark.md): 5 cm ripples at
    40 cm. A wheel that follows them needs more than g downward above (0.4 / 2 pi) sqrt(g /
    0.05) = 0.89 m/s, so the same scripted drive, the same judge, fails at 1 m/s ("shock") and
    not at 0.5 m/s."""
    from nauts_drake.world.courses import RIDE_LIMIT

    washboard = PatchworkTerrain(
        size_x=16.0, size_y=6.0, center=[6.0, 0.0], resolution=0.1, base="concrete",
        patches=[TerrainPatch(type="concrete", center=[6.0, 0.0], size=[4.0, 6.0],
                              ripples=[0.05, 0.4])], flat_radius=2.0)
    scenario = ScenarioConfig(terrain=washboard, goal=[100.0, 0.0], time_limit=40.0, seed=1)
    judge = FailureConfig(max_vertical_acceleration=RIDE_LIMIT)

    def Drive(speed: float):
        spec = DiagramSpec(scenario=scenario, failure=judge, controller=ScriptedTwist(
            segments=[TwistSegment(10.0 / speed, speed, 0.0)]))
        return Simulate(spec, duration=10.0 / speed)

    fast, slow = Drive(1.0), Drive(0.5)
    assert fast.failure == "shock"
    assert 3.5 < fast.logs["true_pose"][-1][0] < 8.0  # on the washboard
    assert slow.failure is None
    assert slow.logs["true_pose"][-1][0] > 8.5  # across it


@pytest.mark.slow
def test_roots_fail_a_fast_drive_under_the_ride_limit_and_pass_a_slow_one():
    """Course version 5's roots on forest ground (`ROOTS`, docs/benchmark.md): the same
    scripted drive across four of them, judged by the same ride limit, fails at 1 m/s
    ("shock") and passes at 0.5 m/s: the verdict belongs to the speed, not to a controller."""
    from nauts_drake.world.courses import RIDE_LIMIT, ROOTS

    amplitude, wavelength, spacing = ROOTS["forest"]
    roots = [TerrainPatch(type="forest", center=[4.0 + k * spacing + wavelength / 2, 0.0],
                          size=[wavelength, 6.0], ripples=[amplitude, wavelength])
             for k in range(4)]
    terrain = PatchworkTerrain(
        size_x=16.0, size_y=6.0, center=[6.0, 0.0], resolution=0.1, base="concrete",
        patches=[TerrainPatch(type="forest", center=[7.0, 0.0], size=[8.0, 6.0]), *roots],
        relief=0.0, flat_radius=2.0)
    scenario = ScenarioConfig(terrain=terrain, goal=[100.0, 0.0], time_limit=40.0, seed=1)
    judge = FailureConfig(max_vertical_acceleration=RIDE_LIMIT)

    def Drive(speed: float, distance: float):
        spec = DiagramSpec(scenario=scenario, failure=judge, controller=ScriptedTwist(
            segments=[TwistSegment(distance / speed, speed, 0.0)]))
        return Simulate(spec, duration=distance / speed)

    # The soft forest floor and the roots hold the slow drive back: it is given more time.
    fast, slow = Drive(1.0, 10.5), Drive(0.5, 14.0)
    assert fast.failure == "shock"
    assert 3.5 < fast.logs["true_pose"][-1][0] < 9.5  # among the roots
    assert slow.failure is None
    assert slow.logs["true_pose"][-1][0] > 9.5  # across them
