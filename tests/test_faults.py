"""Fault injection (nauts_drake.sensors.faults): each fault does what it says, a diagram without
faults gets no injector, and the controllers never pass a bad input on as a command."""

import numpy as np
import pytest

from nauts_drake.cli import main
from nauts_drake.diagram import BuildDiagram
from nauts_drake.sensors.faults import (
    ActuatorLimits,
    CameraTransform,
    FaultInjector,
    ImuTransform,
    OdometryTransform,
)
from nauts_drake.spec.diagram import LoadDiagramSpec
from nauts_drake.spec.faults import (
    CameraFaults,
    ImuFaults,
    ImuSpike,
    OdometryFaults,
    OdometrySlip,
    Window,
)
from tests.conftest import DIAGRAMS


def _Output(system, context, t: float, u=None) -> np.ndarray:
    context.SetTime(t)
    if u is not None:
        system.get_input_port().FixValue(context, u)
    return system.get_output_port().Eval(context).copy()


def test_camera_faults_black_out_break_and_freeze_the_observation():
    faults = CameraFaults(blackout=[Window(1.0, 1.0)], nan=[Window(3.0, 0.5)],
                          frozen=[Window(5.0, 1.0)])
    injector = FaultInjector("observation", 3, CameraTransform(faults), faults.frozen, 0.2)
    context = injector.CreateDefaultContext()
    np.testing.assert_array_equal(_Output(injector, context, 0.5, [0.2, 0.4, 0.6]),
                                  [0.2, 0.4, 0.6])  # no window: the input, unlagged
    np.testing.assert_array_equal(_Output(injector, context, 1.5), [0, 0, 0])
    assert np.isnan(_Output(injector, context, 3.2)).all()
    # Frozen: the injector sampled [0.7, 0.8, 0.9] before the window and holds it.
    context.SetTime(4.8)
    injector.get_input_port().FixValue(context, [0.7, 0.8, 0.9])
    context.SetDiscreteState(injector.EvalUniquePeriodicDiscreteUpdate(context))
    injector.get_input_port().FixValue(context, [0.1, 0.1, 0.1])
    np.testing.assert_array_equal(_Output(injector, context, 5.5), [0.7, 0.8, 0.9])
    np.testing.assert_array_equal(_Output(injector, context, 6.5), [0.1, 0.1, 0.1])


def test_imu_and_odometry_faults_change_only_their_fields_in_their_windows():
    imu = ImuTransform(ImuFaults(spikes=[ImuSpike(start=1.0, duration=0.1, gyro_z=2.0,
                                                  accel_z=30.0)],
                                 bias_step_time=5.0, gyro_z_bias=0.05))
    clean = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 9.81, 1.0])
    np.testing.assert_array_equal(imu(0.5, clean.copy()), clean)
    np.testing.assert_allclose(imu(1.05, clean.copy()), [0, 0, 2.1, 0, 0, 39.81, 1.0])
    np.testing.assert_allclose(imu(6.0, clean.copy()), [0, 0, 0.15, 0, 0, 9.81, 1.0])
    odometry = OdometryTransform(OdometryFaults(slips=[OdometrySlip(2.0, 1.0, factor=3.0)]))
    np.testing.assert_allclose(odometry(2.5, np.array([0.5, 0.1, 2.5])), [1.5, 0.3, 2.5])
    np.testing.assert_allclose(odometry(3.5, np.array([0.5, 0.1, 3.5])), [0.5, 0.1, 3.5])


def test_actuator_limits_clip_the_rates_and_stall_one_wheel():
    limits = ActuatorLimits(limit=5.0, stalled_wheel=2, stall_time=1.0)
    context = limits.CreateDefaultContext()
    targets = [1, 2, 3, 4, 8, -8, 3, 4]
    np.testing.assert_array_equal(_Output(limits, context, 0.5, targets),
                                  [1, 2, 3, 4, 5, -5, 3, 4])
    np.testing.assert_array_equal(_Output(limits, context, 1.5), [1, 2, 0, 4, 5, -5, 0, 4])


def test_a_diagram_without_faults_has_no_injector_and_bad_fault_fields_are_named(capsys):
    spec = LoadDiagramSpec(DIAGRAMS / "flat_goto.yaml")
    names = {s.get_name() for s in BuildDiagram(spec).diagram.GetSystems()}
    assert not {n for n in names if "fault" in n or n == "actuator_delay"}
    faulted = LoadDiagramSpec(DIAGRAMS / "flat_goto.yaml", [
        "faults.imu.spikes=[{start: 1, duration: 0.1, gyro_z: 1}]",
        "faults.actuators.delay=0.1"])
    names = {s.get_name() for s in BuildDiagram(faulted).diagram.GetSystems()}
    assert {"imu_faults", "actuator_faults", "actuator_delay"} <= names
    assert main(["simulate", str(DIAGRAMS / "flat_goto.yaml"), "--set",
                 "faults.actuators.saturation=0"]) == 2
    assert "faults.actuators.saturation" in capsys.readouterr().err


def test_nauts_under_a_camera_nan_keeps_its_weights_and_commands_stay_finite(tmp_path):
    logs = tmp_path / "nan.npz"
    assert main(["simulate", str(DIAGRAMS / "tall_grass.yaml"), "--controller", "nauts",
                 "--duration", "7", "--quiet", "--logs", str(logs), "--set",
                 "faults.camera.nan=[{start: 2, duration: 3}]"]) == 0
    with np.load(logs) as z:
        t, twist, weights = z["t"], z["twist_command"], z["policy_weights"]
        observation_nan = ~np.isfinite(z["observation"]).all(axis=1) if "observation" in \
            z.files else None
    assert np.isfinite(twist).all() and np.isfinite(weights).all()
    during = (t > 2.3) & (t < 5.0)
    np.testing.assert_array_equal(weights[during], np.broadcast_to(weights[during][0],
                                                                   weights[during].shape))
    # The plan goes stale one horizon (1.8 s) into the blackout: the robot stops, then drives
    # again once the camera is back.
    assert np.all(twist[(t > 4.2) & (t < 5.0), 0] == 0.0)
    assert twist[(t > 5.5), 0].max() > 0.5
    assert observation_nan is None or observation_nan.any()


@pytest.mark.parametrize("wheel", [0, 2])
def test_a_stalled_wheel_throws_the_robot_off_its_clean_path(wheel, tmp_path):
    runs = {}
    for name, extra in (("clean", []), ("stalled", ["--set",
                                                   f"faults.actuators.stalled_wheel={wheel}"])):
        path = tmp_path / f"{name}.npz"
        assert main(["simulate", str(DIAGRAMS / "flat_goto.yaml"), "--duration", "3", "--quiet",
                     "--logs", str(path), "--set", "estimator=!GroundTruthState {}",
                     *extra]) == 0
        with np.load(path) as z:
            runs[name] = z["true_pose"][-1]
    assert np.hypot(*(runs["stalled"][:2] - runs["clean"][:2])) > 0.2


def test_every_named_fault_is_a_valid_set_that_changes_the_diagram():
    """The fault table's and the soak's catalogue (nauts_drake.spec.faults.NAMED_FAULTS)."""
    from nauts_drake.spec.faults import NAMED_FAULTS, NamedFaultOverrides

    clean = LoadDiagramSpec(DIAGRAMS / "tall_grass.yaml", [])
    assert NamedFaultOverrides("none", 3.0) == []
    for name in NAMED_FAULTS:
        overrides = NamedFaultOverrides(name, 7.5)
        assert all("START" not in o for o in overrides)
        spec = LoadDiagramSpec(DIAGRAMS / "tall_grass.yaml", overrides)
        changed = (spec.faults != clean.faults) or (spec.sensors != clean.sensors)
        assert changed == (name != "none"), name
        if any("START" in o for o in NAMED_FAULTS[name].overrides):
            assert "7.5" in " ".join(overrides), name
        window = NAMED_FAULTS[name].window
        if window:  # the window the fault table reads is the one the overrides set
            assert f"duration: {window:g}" in " ".join(overrides), name
