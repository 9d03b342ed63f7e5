"""Sensors: deterministic seeded noise, IMU / GPS / wheel-odometry models, the camera and its
observation encoder, and how they are wired (the controller sees the world only through them).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from nauts_drake.diagram import BuildDiagram
from nauts_drake.estimation.ekf import EkfEstimator
from nauts_drake.run import Simulate
from nauts_drake.sensors.camera import (
    CHANNEL_NAMES,
    CameraPose,
    CheckCameraConfig,
    EncodeObservation,
    ObservationEncoder,
    ObservationTensor,
)
from nauts_drake.sensors.gps import GpsSensor
from nauts_drake.sensors.imu import ImuSensor
from nauts_drake.sensors.noise import BLOCK, NoiseStream
from nauts_drake.sensors.wheel_odometry import WheelOdometry
from nauts_drake.signals import ESTIMATED_STATE, OBSERVATION
from nauts_drake.spec.controllers import ScriptedTwist, TwistSegment
from nauts_drake.spec.diagram import DiagramSpec, LoadDiagramSpec
from nauts_drake.spec.estimation import Ekf, GroundTruthState
from nauts_drake.spec.sensors import (
    CameraConfig,
    GpsConfig,
    GpsDropout,
    GpsOutlier,
    ImuConfig,
    ObservationConfig,
    SensorsConfig,
    WheelOdometryConfig,
)
from nauts_drake.world.husky import HUSKY
from tests.conftest import DIAGRAMS, flat_scenario, load

FLAT = flat_scenario(20)


def _run_source_into(system, inputs: list[np.ndarray], duration: float, period: float,
                     output: int = 0) -> np.ndarray:
    """Runs `system` with constant inputs; returns its output sampled every `period` (K, n)."""
    builder = DiagramBuilder()
    builder.AddSystem(system)
    for k, value in enumerate(inputs):
        source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(source.get_output_port(), system.get_input_port(k))
    port = system.get_output_port(output)
    logger = builder.AddSystem(VectorLogSink(port.size(), period))
    builder.Connect(port, logger.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    return logger.FindLog(simulator.get_context()).data().T


# --- Noise streams ------------------------------------------------------------------------------


def test_noise_is_a_pure_function_of_seed_name_and_index():
    a, b = NoiseStream(7, "imu/white", 3), NoiseStream(7, "imu/white", 3)
    far = 5 * BLOCK + 17
    # Access order does not matter: the k-th sample is the k-th sample.
    np.testing.assert_array_equal(a.Normal(far), b.Normal(far))
    np.testing.assert_array_equal(a.Normal(3), b.Normal(3))
    np.testing.assert_array_equal(a.Uniform(far), b.Uniform(far))
    assert not np.array_equal(a.Normal(3), NoiseStream(8, "imu/white", 3).Normal(3))
    assert not np.array_equal(a.Normal(3), NoiseStream(7, "gps/white", 3).Normal(3))
    draws = np.array([a.Normal(k) for k in range(4000)])
    assert abs(draws.mean()) < 0.05 and abs(draws.std() - 1.0) < 0.05
    with pytest.raises(ValueError):
        a.Normal(-1)


# --- IMU ----------------------------------------------------------------------------------------


def test_imu_adds_bias_and_white_noise_of_the_configured_size():
    config = ImuConfig(period=0.01, gyro_noise_density=0.01, gyro_bias_std=0.02,
                       gyro_bias_walk=0.0, accel_noise_density=0.05, accel_bias_std=0.1,
                       accel_bias_walk=0.0)
    imu = ImuSensor(config, seed=3)
    bias = imu.GetBias(imu.CreateDefaultContext())
    assert np.all(bias != 0.0)
    truth = ([0.1, -0.2, 0.3], [0.0, 0.0, 9.81])
    samples = _run_source_into(imu, list(truth), duration=20.0, period=config.period)[1:]
    assert samples.shape[1] == 7
    measured = samples[:, :6] - np.concatenate(truth)
    expected_std = np.array(3 * [0.01] + 3 * [0.05]) / np.sqrt(config.period)
    # Mean within 4 standard errors of the bias; std within 8% of density / sqrt(period).
    assert np.all(np.abs(measured.mean(axis=0) - bias) < 4 * expected_std / np.sqrt(len(samples)))
    np.testing.assert_allclose(measured.std(axis=0), expected_std, rtol=0.08)
    # Stamps are the sample times.
    np.testing.assert_allclose(np.diff(samples[:, 6]), config.period, atol=1e-9)


def test_imu_bias_walks_and_reruns_replay_exactly():
    config = ImuConfig(period=0.02, gyro_bias_walk=0.01)
    truth = ([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
    first = _run_source_into(ImuSensor(config, seed=1), list(truth), 10.0, 0.02)
    again = _run_source_into(ImuSensor(config, seed=1), list(truth), 10.0, 0.02)
    other = _run_source_into(ImuSensor(config, seed=2), list(truth), 10.0, 0.02)
    np.testing.assert_array_equal(first[1:], again[1:])
    assert not np.allclose(first[1:, :6], other[1:, :6])
    assert np.all(np.isnan(first[0, :6]))  # before the first sample: NaN, not a fake zero


# --- GPS ----------------------------------------------------------------------------------------


def test_gps_noise_dropouts_and_outliers():
    config = GpsConfig(period=0.2, noise_std=0.5,
                       dropouts=[GpsDropout(start=10.0, duration=5.0)],
                       outliers=[GpsOutlier(start=30.0, duration=2.0, offset=[20.0, -3.0])])
    fixes = _run_source_into(GpsSensor(config, seed=5), [[3.0, -1.0, 0.2]], 40.0, 0.2)[1:]
    t = fixes[:, 3]
    valid = fixes[:, 2] == 1.0
    outage = (t >= 10.0) & (t < 15.0)
    assert not np.any(valid[outage]) and np.all(valid[~outage])
    assert np.all(np.isnan(fixes[outage, :2]))
    jump = (t >= 30.0) & (t < 32.0)
    np.testing.assert_allclose(fixes[jump, :2].mean(axis=0), [23.0, -4.0], atol=0.5)
    clean = valid & ~jump
    error = fixes[clean, :2] - [3.0, -1.0]
    assert abs(error.mean()) < 0.1
    assert error.std(axis=0) == pytest.approx([0.5, 0.5], rel=0.15)


def test_gps_random_dropouts_are_seeded():
    config = GpsConfig(period=0.1, dropout_probability=0.3)
    a = _run_source_into(GpsSensor(config, seed=9), [[0.0, 0.0, 0.0]], 60.0, 0.1)[1:, 2]
    b = _run_source_into(GpsSensor(config, seed=9), [[0.0, 0.0, 0.0]], 60.0, 0.1)[1:, 2]
    np.testing.assert_array_equal(a, b)
    assert np.mean(a == 0.0) == pytest.approx(0.3, abs=0.05)
    with pytest.raises(ValueError, match="dropout_probability"):
        GpsSensor(GpsConfig(dropout_probability=1.5), seed=0)


# --- Wheel odometry -----------------------------------------------------------------------------


def test_odometry_kinematics():
    odometry = WheelOdometry(WheelOdometryConfig(wheel_separation_multiplier=1.0), seed=0)
    r, track = HUSKY.wheel_radius, HUSKY.track
    np.testing.assert_allclose(odometry.Kinematics([2.0, 2.0, 2.0, 2.0]), [2 * r, 0.0])
    # Left wheels back, right wheels forward: turning left (counter-clockwise) in place.
    np.testing.assert_allclose(odometry.Kinematics([-1.0, 1.0, -1.0, 1.0]),
                               [0.0, 2 * r / track])
    scaled = WheelOdometry(WheelOdometryConfig(wheel_separation_multiplier=2.0,
                                               wheel_radius_multiplier=1.1), seed=0)
    np.testing.assert_allclose(scaled.Kinematics([-1.0, 1.0, -1.0, 1.0]),
                               [0.0, 1.1 * 2 * r / (2 * track)])


def test_wheel_rate_selector_picks_the_wheels_in_order():
    built = BuildDiagram(DiagramSpec(scenario=FLAT, sensors=SensorsConfig(
        camera=CameraConfig(enabled=False))))
    context = built.diagram.CreateDefaultContext()
    plant_context = built.plant.GetMyMutableContextFromRoot(context)
    v = np.zeros(built.plant.num_velocities(built.husky))
    v[6:] = [1.0, 2.0, 3.0, 4.0]  # the four wheel joints, after the floating base's six
    for k, name in enumerate(("front_left", "front_right", "rear_left", "rear_right")):
        joint = built.plant.GetJointByName(f"{name}_wheel_joint", built.husky)
        joint.set_angular_rate(plant_context, float(k + 1))
    selector = built.diagram.GetSubsystemByName("wheel_odometry_wheel_rates")
    rates = selector.get_output_port().Eval(selector.GetMyContextFromRoot(context))
    np.testing.assert_array_equal(rates, v[6:])


def test_odometry_is_fooled_by_skid():
    """In a turn in place the wheels skid sideways: kinematic odometry (geometric track)
    reports much more rotation than the gyro, as on a real skid-steer robot."""
    spec = DiagramSpec(scenario=FLAT, controller=ScriptedTwist(segments=[TwistSegment(3.0, 0.0,
                                                                                      1.0)]))
    odometry = dc.replace(spec.sensors.odometry, wheel_separation_multiplier=1.0)
    spec = dc.replace(spec, sensors=dc.replace(spec.sensors, odometry=odometry,
                                               camera=CameraConfig(enabled=False)))
    built = BuildDiagram(spec)
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.SetInitialState(context)
    simulator.AdvanceTo(3.0)
    measured = built.sensors.odometry.get_output_port().Eval(
        built.sensors.odometry.GetMyContextFromRoot(context))
    assert abs(measured[0]) < 0.1  # in place
    gyro_z = built.sensors.imu.get_output_port().Eval(
        built.sensors.imu.GetMyContextFromRoot(context))[2]
    assert gyro_z > 0.5  # it does turn (yaw-rate loop)
    assert measured[1] > 1.5 * gyro_z  # ...but far less than the wheels claim


# --- Camera and observation ---------------------------------------------------------------------


def test_encoder_layout_ranges_and_block_mean():
    observation = ObservationConfig(channels=4, height=2, width=3)
    color = np.zeros((4, 6, 4), np.uint8)
    color[:2, :2, 0] = 255  # top-left 2 x 2 block pure red
    color[:, :, 3] = 255
    depth = np.full((4, 6, 1), 5.0, np.float32)
    depth[0, 0] = np.inf  # too far / sky
    depth[3, 5] = 0.0  # too close
    depth[2, 0] = np.nan
    tensor = EncodeObservation(color, depth, observation, [1.0, 9.0])
    assert tensor.shape == (4, 2, 3)
    assert tensor[0, 0, 0] == 1.0 and tensor[0, 0, 1] == 0.0 and tensor[1].max() == 0.0
    assert np.all((tensor >= 0.0) & (tensor <= 1.0))
    mid = (5.0 - 1.0) / 8.0
    assert tensor[3, 0, 0] == pytest.approx((1.0 + 3 * mid) / 4)  # inf counts as far
    assert tensor[3, 1, 2] == pytest.approx((0.0 + 3 * mid) / 4)  # 0 counts as near
    assert tensor[3, 1, 0] == pytest.approx((1.0 + 3 * mid) / 4)  # NaN counts as far
    vector = tensor.ravel()
    np.testing.assert_array_equal(ObservationTensor(vector, observation), tensor)
    with pytest.raises(ValueError, match="needs 24"):
        ObservationTensor(vector[:-1], observation)
    rgb = EncodeObservation(color, None, ObservationConfig(3, 2, 3), [1.0, 9.0])
    np.testing.assert_array_equal(rgb, tensor[:3])
    depth_only = EncodeObservation(None, depth, ObservationConfig(1, 2, 3), [1.0, 9.0])
    np.testing.assert_array_equal(depth_only, tensor[3:])
    assert CHANNEL_NAMES[4] == ("red", "green", "blue", "depth")


def test_camera_config_is_checked():
    with pytest.raises(ValueError, match="integer multiple"):
        CheckCameraConfig(CameraConfig(width=50), ObservationConfig())
    with pytest.raises(ValueError, match="channels"):
        CheckCameraConfig(CameraConfig(), ObservationConfig(channels=2))
    with pytest.raises(ValueError, match="depth_range"):
        CheckCameraConfig(CameraConfig(depth_range=[5.0, 1.0]), ObservationConfig())


def test_camera_looks_forward_and_down():
    X_BC = CameraPose(CameraConfig(pitch=0.5, position=[0.45, 0.0, 0.4]))
    R = X_BC.rotation().matrix()
    np.testing.assert_allclose(R[:, 2], [np.cos(0.5), 0.0, -np.sin(0.5)], atol=1e-12)
    np.testing.assert_allclose(R[:, 0], [0.0, -1.0, 0.0], atol=1e-12)  # image right = robot right
    assert R[2, 1] < 0  # image down points down
    np.testing.assert_allclose(X_BC.translation(), [0.45, 0.0, 0.4])


@pytest.fixture(scope="module")
def rough_camera_frame():
    """rough_goto's diagram with its camera, after the first frame (t = 0)."""
    built = BuildDiagram(load("rough_goto"))
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.SetInitialState(context)
    simulator.AdvanceTo(0.05)
    encoder = built.sensors.camera
    vector = encoder.get_output_port().Eval(encoder.GetMyContextFromRoot(context))
    return built, encoder, vector


def test_camera_observation_sees_the_terrain_ahead(rough_camera_frame):
    built, encoder, vector = rough_camera_frame
    spec = built.spec
    assert isinstance(encoder, ObservationEncoder)
    assert vector.size == spec.observation.size
    tensor = encoder.AsTensor(vector)
    rgb, depth = tensor[:3], tensor[3]
    assert np.all((tensor >= 0) & (tensor <= 1))
    # The bottom rows see the ground just ahead, the top rows far ground or the sky.
    assert depth[-1].mean() < 0.2
    assert depth[0].mean() > depth[-1].mean() + 0.3
    assert np.all(np.diff(depth.mean(axis=1)) <= 1e-9)  # farther toward the top of the image
    assert rgb.std() > 0.0 and rgb.mean() > 0.05  # a lit, textured image, not blank


def test_observation_and_estimate_reach_the_controller_only_through_sensors(rough_camera_frame):
    built, encoder, _ = rough_camera_frame
    sources = {(sys.get_name(), sys.get_input_port(i).get_name()): (src.get_name(),
                                                                     src.get_output_port(j).get_name())
               for (sys, i), (src, j) in built.diagram.connection_map().items()}
    controller = built.controller.get_name()
    assert sources[(controller, OBSERVATION)] == (encoder.get_name(), OBSERVATION)
    ekf = built.estimator
    assert isinstance(ekf, EkfEstimator)
    assert sources[(controller, ESTIMATED_STATE)] == (ekf.get_name(), ESTIMATED_STATE)
    assert sources[("skid_steer_driver", ESTIMATED_STATE)] == (ekf.get_name(), ESTIMATED_STATE)
    ekf_sources = {src for (name, _), (src, _) in sources.items() if name == ekf.get_name()}
    assert ekf_sources == {"imu", "wheel_odometry", "gps"}
    # Nothing the controller reads comes from the plant or the privileged ground truth.
    controller_sources = {src for (name, _), (src, _) in sources.items() if name == controller}
    assert not controller_sources & {"plant", "true_pose"}


def test_a_context_whose_frames_are_held_keeps_its_last_frame_and_the_run_goes_on():
    """DAgger's forks hold the camera (`HoldFrames`): their observation stays the frame of the
    fork's start while the robot drives on; the run they were cloned from still renders."""
    built = BuildDiagram(load("rough_goto"))
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.SetInitialState(context)
    simulator.AdvanceTo(1.05)
    encoder = built.sensors.camera
    at_fork = encoder.get_output_port().Eval(encoder.GetMyContextFromRoot(context)).copy()
    fork = context.Clone()
    encoder.HoldFrames(encoder.GetMyMutableContextFromRoot(fork))
    Simulator(built.diagram, fork).AdvanceTo(2.05)
    simulator.AdvanceTo(2.05)
    held = encoder.get_output_port().Eval(encoder.GetMyContextFromRoot(fork))
    rendered = encoder.get_output_port().Eval(encoder.GetMyContextFromRoot(context))
    np.testing.assert_array_equal(held, at_fork)
    assert not np.array_equal(rendered, at_fork)  # the robot moved: the run's frame is new
    assert built.plant.GetPositions(built.plant.GetMyContextFromRoot(fork)) == pytest.approx(
        built.plant.GetPositions(built.plant.GetMyContextFromRoot(context)))  # same driving


def _frame(camera: CameraConfig) -> np.ndarray:
    built = BuildDiagram(DiagramSpec(scenario=FLAT, sensors=SensorsConfig(camera=camera)))
    context = built.diagram.CreateDefaultContext()
    built.SetInitialState(context)
    sensor = built.diagram.GetSubsystemByName("camera")
    return np.array(sensor.color_image_output_port().Eval(sensor.GetMyContextFromRoot(context))
                    .data)


def test_the_robot_is_out_of_its_cameras_view_so_leaving_it_unrendered_changes_nothing():
    np.testing.assert_array_equal(_frame(CameraConfig(render_robot=False)),
                                  _frame(CameraConfig(render_robot=True)))
    # A mount looking down at the chassis does see the difference.
    overhead = dict(position=[0.0, 0.0, 1.0], pitch=1.5)
    assert not np.array_equal(_frame(CameraConfig(render_robot=False, **overhead)),
                              _frame(CameraConfig(render_robot=True, **overhead)))


def test_camera_can_be_switched_off():
    spec = DiagramSpec(scenario=FLAT, sensors=SensorsConfig(camera=CameraConfig(enabled=False)))
    built = BuildDiagram(spec)
    assert built.sensors.camera is None
    names = {s.get_name() for s in built.diagram.GetSystems()}
    assert "observation_off (camera disabled)" in names and "camera" not in names
    context = built.diagram.CreateDefaultContext()
    observation = built.controller.GetInputPort(OBSERVATION).Eval(
        built.controller.GetMyContextFromRoot(context))
    assert observation.size == spec.observation.size and not observation.any()


# --- Whole diagrams -----------------------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(DIAGRAMS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_diagram_uses_the_ekf(path):
    from nauts_drake.spec.diagram import LoadDiagramSpec

    assert isinstance(LoadDiagramSpec(path).estimator, Ekf)
    assert isinstance(DiagramSpec().estimator, Ekf)  # also the default


def test_sensor_and_estimator_yaml(tmp_path):
    from nauts_drake.spec.diagram import LoadDiagramSpec
    from nauts_drake.spec.yaml_document import SpecError

    path = tmp_path / "spec.yaml"
    path.write_text("estimator: !Ekf {gps_std: 0.3}\nsensors:\n  gps:\n    dropouts:\n"
                    "      - {start: 5.0, duration: 2.0}\n  camera: {enabled: false}\n")
    spec = LoadDiagramSpec(path)
    assert spec.estimator.gps_std == 0.3 and spec.estimator.gate_probability == 0.999
    assert spec.sensors.gps.dropouts == [GpsDropout(start=5.0, duration=2.0)]
    assert not spec.sensors.camera.enabled and spec.sensors.imu.period == 0.02
    path.write_text("estimator: !GroundTruthState {}\n")
    assert isinstance(LoadDiagramSpec(path).estimator, GroundTruthState)
    path.write_text("sensors:\n  gps:\n    noise_sdt: 1.0\n")
    with pytest.raises(SpecError, match="field 'sensors.gps.noise_sdt': unknown field"):
        LoadDiagramSpec(path)
    path.write_text("estimator: !Kalman {}\n")
    with pytest.raises(SpecError, match="expected one of !Ekf, !GroundTruthState"):
        LoadDiagramSpec(path)


def test_runs_are_reproducible_and_the_seed_decides_the_noise():
    spec = DiagramSpec(scenario=FLAT, controller=ScriptedTwist(
        segments=[TwistSegment(3.0, 0.8, 0.3)]),
        sensors=SensorsConfig(camera=CameraConfig(enabled=False)))
    a, b = Simulate(spec, duration=3.0).logs, Simulate(spec, duration=3.0).logs
    for name in ("estimated_state", "gps", "ekf_covariance_diagonal", "true_pose"):
        np.testing.assert_array_equal(a[name], b[name])
    reseeded = dc.replace(spec, scenario=dc.replace(FLAT, seed=1))
    c = Simulate(reseeded, duration=3.0).logs
    valid = (a["gps_valid"][:, 0] == 1) & (c["gps_valid"][:, 0] == 1)
    assert not np.allclose(a["gps"][valid, :2], c["gps"][valid, :2])


def test_ground_truth_stays_available_as_a_named_debug_option():
    spec = DiagramSpec(scenario=FLAT, estimator=GroundTruthState(),
                       controller=ScriptedTwist(segments=[TwistSegment(2.0, 0.5, 0.0)]),
                       sensors=SensorsConfig(camera=CameraConfig(enabled=False)))
    built = BuildDiagram(spec)
    assert "debug" in built.estimator.get_name()
    logs = Simulate(spec, duration=2.0).logs
    assert not logs["ekf_covariance_diagonal"].any()
    np.testing.assert_allclose(logs["estimated_state"][-1, :2], logs["true_pose"][-1, :2],
                               atol=0.02)


def _grass_frames(pose_updates: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """Colour and depth after 1.5 s driving into tall_grass's band (its tufts bend, so the
    grass's render objects move), and whether the plant's SceneGraph holds a renderer."""
    spec = LoadDiagramSpec(DIAGRAMS / "tall_grass.yaml",
                           [f"sensors.camera.pose_updates={pose_updates}",
                            "scenario.start=[15.5, -2.0, 0.0]"])
    built = BuildDiagram(spec)
    simulator = Simulator(built.diagram)
    built.SetInitialState(simulator.get_mutable_context())
    simulator.AdvanceTo(1.5)
    context = simulator.get_context()
    sensor = built.diagram.GetSubsystemByName("camera")
    sensor_context = sensor.GetMyContextFromRoot(context)
    color = np.array(sensor.color_image_output_port().Eval(sensor_context).data)
    depth = np.array(sensor.depth_image_32F_output_port().Eval(sensor_context).data)
    scene_graph = built.diagram.GetSubsystemByName("scene_graph")
    return color, depth, scene_graph.RendererCount() > 0


def test_the_cameras_own_scene_renders_the_same_images_as_the_plants_scene():
    color, depth, plant_renders = _grass_frames("per_frame")
    color_step, depth_step, plant_renders_step = _grass_frames("per_step")
    assert not plant_renders and plant_renders_step  # per frame: no renderer to re-pose
    assert (depth < 3.0).mean() > 0.3  # the bent grass fills much of the view
    np.testing.assert_array_equal(color, color_step)
    np.testing.assert_array_equal(depth, depth_step)


@pytest.mark.slow
def test_the_cameras_own_scene_gives_every_frame_of_a_nauts_trial_bit_for_bit():
    # 16 s of tall_grass seed 11 with NAUTS: the frame at 14.6 s is one where two surfaces tie
    # in depth, which a render scene that registered its geometry in another order drew
    # differently (nauts_drake.sensors.render_scene).
    def observations(pose_updates: str) -> np.ndarray:
        spec = LoadDiagramSpec(DIAGRAMS / "tall_grass.yaml",
                               ["controller=!Nauts {}", "logging.observation=true",
                                f"sensors.camera.pose_updates={pose_updates}"])
        return Simulate(spec, duration=16.0).logs["observation"]

    per_frame, per_step = observations("per_frame"), observations("per_step")
    assert per_frame.shape == per_step.shape and len(per_frame) > 300
    np.testing.assert_array_equal(per_frame, per_step)
