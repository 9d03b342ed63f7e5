"""The stall recovery (nauts_drake.control.stall_recovery): it judges a stall from noisy GPS
fixes alone, backs a robot pressed against a wall out and turns it, leaves a moving robot
alone, and every row of the benchmark can take it as `<row>+recovery`."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator, Multiplexer

from nauts_drake.control.stall_recovery import (
    BACKING,
    DRIVING,
    RECOVERY_STATE,
    STEPPING,
    TURNING,
    GoalSide,
    GroundSpeed,
    Stalled,
    StallRecovery,
)
from nauts_drake.jobs.bench import METHODS, AddVariantMethods, ExpandMethods
from nauts_drake.run import Simulate
from nauts_drake.signals import ESTIMATED_STATE, GOAL, GPS, TWIST_COMMAND
from nauts_drake.spec.controllers import ScriptedTwist, TwistSegment
from nauts_drake.spec.diagram import DiagramSpec
from nauts_drake.spec.run import RecoveryConfig
from nauts_drake.spec.world import PatchworkTerrain, ScenarioConfig, TerrainPatch

GPS_NOISE = 0.5  # the default GpsConfig.noise_std, m
GPS_PERIOD = 0.2


def _Fixes(speed: float, command: float, seconds: float, seed: int) -> np.ndarray:
    """Rows [stamp, x, y, commanded v] of 5 Hz fixes of a robot at `speed` along x."""
    stamps = np.arange(0.0, seconds, GPS_PERIOD)
    noise = np.random.default_rng(seed).normal(0.0, GPS_NOISE, (len(stamps), 2))
    return np.column_stack([stamps, speed * stamps + noise[:, 0], noise[:, 1],
                            np.full(len(stamps), command)])


def test_the_ground_speed_is_the_slope_of_the_fixes():
    stamps = np.linspace(0.0, 6.0, 31)
    positions = np.column_stack([0.3 * stamps + 2.0, -0.4 * stamps])
    assert GroundSpeed(stamps, positions) == pytest.approx(0.5)


def test_a_robot_standing_still_under_a_forward_command_is_stalled_and_a_slow_one_moving_is_not():
    config = RecoveryConfig(enabled=True)
    stalls = [Stalled(_Fixes(0.0, 0.5, 6.2, seed), 6.0, config) for seed in range(200)]
    # A policy as slow as AdaptiveManeuvers (0.3 m/s) must not be backed out by the GPS noise.
    false_alarms = [Stalled(_Fixes(0.3, 0.3, 6.2, seed), 6.0, config) for seed in range(200)]
    assert sum(stalls) >= 180
    assert sum(false_alarms) <= 2


def test_no_stall_is_judged_before_a_whole_window_or_without_a_forward_command():
    config = RecoveryConfig(enabled=True)
    assert not Stalled(_Fixes(0.0, 0.5, 3.0, 0), 3.0, config)  # half a window
    assert not Stalled(_Fixes(0.0, 0.1, 6.2, 0), 6.0, config)  # it is not asked to move
    starting = _Fixes(0.0, 0.5, 6.2, 0)
    starting[:5, 3] = 0.0  # its first second turning on the spot, as at a start
    assert not Stalled(starting, 6.0, config)
    empty = np.full((32, 4), np.nan)
    assert not Stalled(empty, 6.0, config)


def test_the_first_turn_is_toward_the_goal_side():
    assert GoalSide(np.array([0.0, 0.0, 0.0, 0.0, 0.0]), np.array([5.0, 2.0])) == 1.0
    assert GoalSide(np.array([0.0, 0.0, 0.0, 0.0, 0.0]), np.array([5.0, -2.0])) == -1.0
    assert GoalSide(np.array([0.0, 0.0, np.pi, 0.0, 0.0]), np.array([5.0, 2.0])) == -1.0
    assert GoalSide(np.full(5, np.nan), np.array([5.0, 2.0])) == 1.0


def _Block(place: np.ndarray, fresh_fixes: bool, command=(0.6, 0.1)):
    """The block alone: the GPS reads `place` [x, y, valid], stamped with the time when
    `fresh_fixes` (a new fix every moment), else always stamped 0 (one fix, never renewed)."""
    builder = DiagramBuilder()
    block = builder.AddSystem(StallRecovery(RecoveryConfig(enabled=True), GPS_PERIOD))
    stamp = builder.AddSystem(Integrator(1))  # the time, as the fixes' stamp
    rate = builder.AddSystem(ConstantVectorSource([1.0 if fresh_fixes else 0.0]))
    builder.Connect(rate.get_output_port(), stamp.get_input_port())
    gps = builder.AddSystem(Multiplexer([3, 1]))
    builder.Connect(builder.AddSystem(ConstantVectorSource(place)).get_output_port(),
                    gps.get_input_port(0))
    builder.Connect(stamp.get_output_port(), gps.get_input_port(1))
    builder.Connect(gps.get_output_port(), block.GetInputPort(GPS))
    for port, value in ((TWIST_COMMAND, command), (ESTIMATED_STATE, np.zeros(5)),
                        (GOAL, [10.0, -3.0])):
        source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(source.get_output_port(), block.GetInputPort(port))
    return builder.Build(), block


def _Run(diagram, block, times):
    """[(twist_command, recovery_state)] at each of `times`."""
    simulator = Simulator(diagram)
    out = []
    for t in times:
        simulator.AdvanceTo(t)
        context = block.GetMyContextFromRoot(simulator.get_context())
        out.append((block.GetOutputPort(TWIST_COMMAND).Eval(context).copy(),
                    block.GetOutputPort(RECOVERY_STATE).Eval(context).copy()))
    return out


def test_the_block_passes_the_command_through_until_a_stall_then_backs_turns_and_steps_out():
    """One fix, never renewed, fills no window: the command passes. Fixes that keep coming
    from one place under a forward command back the robot out, turn it toward the goal's side
    (right: the goal is at y < 0), step it out and hand the wheel back."""
    config = RecoveryConfig(enabled=True)
    (twist, state), = _Run(*_Block(np.array([1.0, 2.0, 1.0]), fresh_fixes=False), [10.0])
    assert np.allclose(twist, [0.6, 0.1]) and state[1] == 0

    judged = config.window * 0.8 + 0.5  # the fixes span enough of the window by then
    backed = judged + config.back_time
    turned = backed + config.turn_time
    stepped = turned + config.step_time
    steps = _Run(*_Block(np.array([1.0, 2.0, 1.0]), fresh_fixes=True),
                 [1.0, judged, backed + 0.3, turned + 0.3, stepped + 0.3])
    assert [int(state[0]) for _, state in steps] == [DRIVING, BACKING, TURNING, STEPPING,
                                                     DRIVING]
    twists = [twist for twist, _ in steps]
    assert np.allclose(twists[0], [0.6, 0.1])
    assert np.allclose(twists[1], [-config.back_speed, 0.0])
    assert np.allclose(twists[2], [0.0, -config.turn_rate])
    assert np.allclose(twists[3], [config.step_speed, 0.0])
    assert np.allclose(twists[4], [0.6, 0.1]) and steps[4][1][1] == 1


def test_invalid_or_nan_fixes_never_judge_a_stall_nor_reach_the_command():
    for place in (np.array([np.nan, np.nan, 1.0]), np.array([1.0, 2.0, 0.0])):
        for twist, state in _Run(*_Block(place, fresh_fixes=True), [2.0, 8.0, 20.0]):
            assert np.allclose(twist, [0.6, 0.1]) and state[0] == DRIVING


def _Wall() -> ScenarioConfig:
    """Concrete with a 0.5 m ledge up at x = 3 m: a wall no Husky climbs."""
    ground = PatchworkTerrain(size_x=16.0, size_y=8.0, center=[4.0, 0.0], resolution=0.1,
                              base="concrete", relief=0.0,
                              patches=[TerrainPatch(type="concrete", center=[6.0, 0.0],
                                                    size=[6.0, 8.0], height_offset=0.5)],
                              flat_radius=1.0)
    return ScenarioConfig(terrain=ground, goal=[10.0, 1.0], time_limit=30.0, seed=3)


@pytest.mark.slow
def test_a_robot_driven_into_a_wall_is_backed_out_with_the_recovery_and_stuck_without():
    """It meets the wall at about 4 s; a window later the recovery backs it out, where without
    it the judge calls it stuck 10 s after the contact."""
    drive = ScriptedTwist(segments=[TwistSegment(18.0, 0.6, 0.0)])
    without = Simulate(DiagramSpec(scenario=_Wall(), controller=drive), duration=18.0)
    assert without.failure == "stuck"
    assert 1.5 < without.logs["true_pose"][-1, 0] < 3.0  # pressed against the wall

    rescued = Simulate(DiagramSpec(scenario=_Wall(), controller=drive,
                                   recovery=RecoveryConfig(enabled=True)), duration=18.0)
    logs = rescued.logs
    assert rescued.failure is None
    assert logs[RECOVERY_STATE][-1, 1] == 1
    pose, phase = logs["true_pose"], logs[RECOVERY_STATE][:, 0]
    first = int(np.argmax(phase == BACKING))
    assert pose[first, 0] - pose[first:, 0].min() > 0.25  # it really went back
    assert np.unwrap(pose[first:, 5]).max() > pose[first, 5] + 0.4  # and turned left, goalward
    assert np.all(np.isfinite(logs["twist_command"]))


def test_every_row_takes_the_recovery_suffix():
    assert ExpandMethods(["competence+recovery"]) == [
        f"{m}+recovery" for m in ExpandMethods(["competence"])]
    assert ExpandMethods(["competence@bc+recovery"])[0] == "alone_MaxSpeed@bc+recovery"
    AddVariantMethods(["nauts+recovery", "nauts+unheard_of"])
    assert METHODS["nauts+recovery"].overrides == (*METHODS["nauts"].overrides,
                                                   "recovery.enabled=true")
    assert "nauts+unheard_of" not in METHODS
