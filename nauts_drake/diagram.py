"""build_diagram(spec): the one place where blocks meet.

Maps each config tag in a `DiagramSpec` to its block and wires the whole diagram:

    plant (terrain + Husky) --> sensors (IMU, wheel odometry, GPS) --> EKF --estimated_state-->
        controller
    plant --> camera (RgbdSensor) --> ObservationEncoder --observation--> controller
        (a zero source when the camera is disabled) <--goal-- goal source
    controller --twist_command--> skid_steer_driver --wheel_desired_state--> plant
        (with `recovery.enabled`, through the stall recovery, which also reads the GPS)
    EKF --estimated_state--> skid_steer_driver (yaw-rate feedback)

plus `TruePose` (privileged, for logs and metrics only), the signal loggers and, when asked, the
Meshcat recorder. Controllers are checked against the port contract before they are wired.

The estimator is the EKF (`estimator: !Ekf`); `!GroundTruthState` (reads the plant) exists
only as an explicitly named debugging option.
"""

from __future__ import annotations

import dataclasses as dc
import logging

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, System
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from nauts_drake.control.contract import CheckControllerPorts, ControllerSetup
from nauts_drake.control.skid_steer_driver import WHEEL_DESIRED_STATE, AddSkidSteerDriver
from nauts_drake.control.stall_recovery import RECOVERY_STATE, AddStallRecovery
from nauts_drake.estimation.estimators import EstimatorBlock, EstimatorInputs
from nauts_drake.recording import MeshcatRecorder
from nauts_drake.sensors.faults import AddActuatorFaults, AddSensorFaults
from nauts_drake.sensors.suite import AddSensors, Sensors
from nauts_drake.signals import (
    ESTIMATED_STATE,
    GOAL,
    GPS,
    GPS_VALID,
    LOCAL_PLAN,
    OBSERVATION,
    POLICY_WEIGHTS,
    TWIST_COMMAND,
)
from nauts_drake.spec.diagram import DiagramSpec
from nauts_drake.spec.registry import EntryFor
from nauts_drake.spec.run import RecordingConfig
from nauts_drake.video import AddChaseVideo, ChaseVideo, ConnectInset
from nauts_drake.world.ground_truth import TruePose
from nauts_drake.world.husky import HUSKY, AddHusky
from nauts_drake.world.terrain import Heightfield
from nauts_drake.world.world import AddWorld, ConnectWorld, World

LOGGED_SIGNALS = ("true_pose", "estimated_state", "twist_command", "wheel_rate_command",
                  "ekf_covariance_diagonal", "ekf_covariance", "ekf_diagnostics", "gps",
                  "gps_valid")
"""Logged signals. ekf_covariance_diagonal (6): variances of [x, y, yaw, v, omega, gyro_bias];
ekf_covariance (36): the full covariance, row-major; ekf_diagnostics: see
nauts_drake.estimation.ekf.DIAGNOSTIC_NAMES; gps (4): [x, y, valid, t_sample] of the latest fix;
gps_valid (1): 1 while the latest fix is valid. With `!GroundTruthState` the EKF signals are
zeros. `twist_command` is the command driven (the stall recovery's when it is on; then also
`recovery_state` (2), see nauts_drake.control.stall_recovery). With `logging.observation` also
`observation` (C*H*W) and `imu` (7). A controller with
`policy_weights` (N) or `local_plan` (2 T) outputs (NAUTS) has them logged too."""


@dc.dataclass
class BuiltDiagram:
    spec: DiagramSpec
    diagram: Diagram
    plant: MultibodyPlant
    husky: ModelInstanceIndex
    heightfield: Heightfield
    controller: System
    true_pose: TruePose
    loggers: dict[str, VectorLogSink]
    recorder: MeshcatRecorder | None
    estimator: System | None = None
    video: ChaseVideo | None = None
    """The chase-camera video (only when asked for)."""
    sensors: Sensors | None = None
    world: World | None = None
    """The scenario's world: terrain map, obstacles, grass (see nauts_drake.world.world)."""

    def terrain_type_at(self, x, y):
        """Terrain type name of the ground under world (x, y) (privileged: for metrics and
        demonstrators; arrays give arrays)."""
        return self.world.terrain_type_at(x, y)

    def SetInitialState(self, context: Context) -> None:
        """Puts the Husky at the scenario's start pose, resting on the terrain."""
        x, y, yaw = self.spec.scenario.start
        self.plant.SetFreeBodyPose(self.plant.GetMyMutableContextFromRoot(context),
                                   self.plant.GetBodyByName("base_link", self.husky),
                                   StartPose(self.heightfield, x, y, yaw))

    def LogFinalSample(self, context: Context) -> None:
        """Logs the signals at the context's time if the last periodic sample is older (a run
        stopped by its verdict ends between samples; the logs must hold the deciding pose)."""
        for logger in self.loggers.values():
            logger_context = logger.GetMyContextFromRoot(context)
            times = logger.FindLog(context).sample_times()
            if len(times) == 0 or times[-1] < context.get_time() - 1e-9:
                logger.ForcedPublish(logger_context)

    def Logs(self, context: Context) -> dict[str, np.ndarray]:
        """The logged signals: `t` (K,) and each signal (K, size), sampled together."""
        logs: dict[str, np.ndarray] = {}
        for name, logger in self.loggers.items():
            log = logger.FindLog(context)
            logs.setdefault("t", log.sample_times().copy())
            logs[name] = log.data().T.copy()
        size = min(len(v) for v in logs.values())
        return {k: v[:size] for k, v in logs.items()}


def BuildDiagram(spec: DiagramSpec, recording: RecordingConfig | None = None,
                 video: str | None = None) -> BuiltDiagram:
    """Builds the diagram that `spec` describes; with `recording`, adds a Meshcat recorder;
    with `video` (a file suffix, .gif or .mp4), the chase-camera video (`spec.video`)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(spec.plant, builder)
    world = AddWorld(builder, plant, scene_graph, spec.scenario)
    heightfield = world.heightfield
    husky = AddHusky(plant, wheel_damping_gain=spec.driver.wheel_damping_gain)
    plant.Finalize()
    ConnectWorld(builder, world, plant, husky)
    husky_state = plant.get_state_output_port(husky)

    true_pose = builder.AddNamedSystem("true_pose", TruePose())
    builder.Connect(husky_state, true_pose.get_input_port())
    chase, inset = (AddChaseVideo(builder, plant, scene_graph, husky, spec.video, video)
                    if video else (None, None))  # before the robot's camera hides the Husky
    sensors = AddSensors(builder, plant, scene_graph, husky, spec.sensors, spec.observation,
                         spec.scenario.seed)
    if inset is not None:
        ConnectInset(builder, inset, sensors.camera is not None)
    AddSensorFaults(builder, sensors, spec.faults, {
        "camera": spec.sensors.camera.period, "imu": spec.sensors.imu.period,
        "odometry": spec.sensors.odometry.period})
    estimator_block: EstimatorBlock = EntryFor(spec.estimator).Builder()(
        builder, spec.estimator, EstimatorInputs(spec, husky_state, sensors))
    estimator = estimator_block.system

    observation_size = spec.observation.size
    observation = sensors.camera if sensors.camera is not None else builder.AddNamedSystem(
        "observation_off (camera disabled)", ConstantVectorSource(np.zeros(observation_size)))
    goal = builder.AddNamedSystem("goal", ConstantVectorSource(np.asarray(spec.scenario.goal,
                                                                          float)))
    controller = _AddController(builder, spec, world)
    builder.Connect(estimator.GetOutputPort(ESTIMATED_STATE),
                    controller.GetInputPort(ESTIMATED_STATE))
    builder.Connect(observation.get_output_port(), controller.GetInputPort(OBSERVATION))
    builder.Connect(goal.get_output_port(), controller.GetInputPort(GOAL))

    command = controller.GetOutputPort(TWIST_COMMAND)
    recovery = None
    if spec.recovery.enabled:
        recovery = AddStallRecovery(builder, spec.recovery, spec.sensors.gps.period)
        builder.Connect(command, recovery.GetInputPort(TWIST_COMMAND))
        builder.Connect(sensors.gps.GetOutputPort(GPS), recovery.GetInputPort(GPS))
        builder.Connect(estimator.GetOutputPort(ESTIMATED_STATE),
                        recovery.GetInputPort(ESTIMATED_STATE))
        builder.Connect(goal.get_output_port(), recovery.GetInputPort(GOAL))
        command = recovery.twist_output()
    driver = AddSkidSteerDriver(builder, spec.driver)
    builder.Connect(command, driver.GetInputPort(TWIST_COMMAND))
    builder.Connect(estimator.GetOutputPort(ESTIMATED_STATE), driver.GetInputPort(ESTIMATED_STATE))
    builder.Connect(AddActuatorFaults(builder, driver.GetOutputPort(WHEEL_DESIRED_STATE),
                                      spec.faults.actuators, spec.driver.period,
                                      spec.driver.max_wheel_rate),
                    plant.get_desired_state_input_port(husky))

    period = spec.logging.period
    sources = {
        "true_pose": true_pose.get_output_port(),
        "estimated_state": estimator.GetOutputPort(ESTIMATED_STATE),
        "twist_command": command,
        "wheel_rate_command": driver.GetOutputPort(WHEEL_DESIRED_STATE),
        "gps": sensors.gps.GetOutputPort(GPS),
        "gps_valid": sensors.gps.GetOutputPort(GPS_VALID),
        **estimator_block.logs,
    }
    logged = list(LOGGED_SIGNALS)
    if recovery is not None:
        sources[RECOVERY_STATE] = recovery.GetOutputPort(RECOVERY_STATE)
        logged.append(RECOVERY_STATE)
    for optional in (POLICY_WEIGHTS, LOCAL_PLAN):  # NAUTS: the weight trace and the plan
        if controller.HasOutputPort(optional):
            sources[optional] = controller.GetOutputPort(optional)
            logged.append(optional)
    if spec.logging.observation:
        sources["observation"] = observation.get_output_port()
        sources["imu"] = sensors.imu.get_output_port()
        logged += ["observation", "imu"]
    loggers = {}
    for name in logged:
        logger = builder.AddNamedSystem(f"log_{name}", VectorLogSink(sources[name].size(),
                                                                      period))
        builder.Connect(sources[name], logger.get_input_port())
        loggers[name] = logger

    recorder = MeshcatRecorder(builder, scene_graph, recording) if recording else None
    diagram = builder.Build()
    diagram.set_name("nauts_drake")
    return BuiltDiagram(spec=spec, diagram=diagram, plant=plant, husky=husky,
                        heightfield=heightfield, controller=controller, true_pose=true_pose,
                        loggers=loggers, recorder=recorder, estimator=estimator,
                        sensors=sensors, world=world, video=chase)


def StartPose(field: Heightfield, x: float, y: float, yaw: float,
              clearance: float = 0.02) -> RigidTransform:
    """base_link pose at (x, y, yaw) with every wheel at or above the ground (by `clearance`)."""
    c, s = np.cos(yaw), np.sin(yaw)
    corners = [(sx * HUSKY.wheelbase / 2, sy * HUSKY.track / 2) for sx in (1, -1)
               for sy in (1, -1)]
    ground = max(field.height(x + c * a - s * b, y + s * a + c * b) for a, b in corners)
    return RigidTransform(RotationMatrix.MakeZRotation(yaw),
                          [x, y, ground + HUSKY.axle_height + clearance])


def _AddController(builder: DiagramBuilder, spec: DiagramSpec, world: World) -> System:
    """The controller block its registry entry builds, checked against the port contract. Only a
    block registered as privileged (a demonstrator) is handed the world."""
    entry = EntryFor(spec.controller)
    camera = spec.sensors.camera
    if entry.reads_camera and not camera.enabled:  # said, not silent (the run goes on blind)
        logging.getLogger("nauts_drake").warning(
            "controller %s steers by the camera, but this diagram's camera is off "
            "(sensors.camera.enabled: false): it drives blind on a zero observation; "
            "--set sensors.camera.enabled=true turns the camera on", entry.tag)
    setup = ControllerSetup(observation_size=spec.observation.size, seed=spec.scenario.seed,
                            world=world if entry.privileged else None,
                            camera=camera if camera.enabled else None,
                            observation=spec.observation)
    controller = entry.Builder()(builder, spec.controller, setup)
    CheckControllerPorts(controller, setup.observation_size)
    return controller
