"""Estimator blocks: the registered builders for `estimator: !Ekf` and `!GroundTruthState`.

Each builder adds its block, wires it to what it reads (`EstimatorInputs`) and returns an
`EstimatorBlock`: the system (its `estimated_state` output is the contract's, see
`nauts_drake.signals`) and the ports of the EKF signals the diagram logs. A block without those
signals (the debug `GroundTruthState`) logs zeros of the same sizes, so every log has the same
arrays.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import ConstantVectorSource

from nauts_drake.estimation.ekf import DIAGNOSTIC_NAMES, STATE_SIZE, AddEkfEstimator
from nauts_drake.sensors.suite import Sensors
from nauts_drake.signals import (
    COVARIANCE,
    COVARIANCE_DIAGONAL,
    DIAGNOSTICS,
    GPS,
    HUSKY_STATE,
    IMU,
    WHEEL_ODOMETRY,
)
from nauts_drake.spec.diagram import DiagramSpec
from nauts_drake.spec.estimation import Ekf, GroundTruthState
from nauts_drake.world.ground_truth import GroundTruthState as GroundTruthStateSystem

EKF_LOG_SIZES = {"ekf_covariance_diagonal": STATE_SIZE, "ekf_covariance": STATE_SIZE * STATE_SIZE,
                 "ekf_diagnostics": len(DIAGNOSTIC_NAMES)}
"""The EKF's logged signals and their sizes (see `nauts_drake.diagram.LOGGED_SIGNALS`)."""


@dc.dataclass
class EstimatorInputs:
    """What an estimator builder may read."""

    spec: DiagramSpec
    husky_state: OutputPort
    """The plant's Husky state (privileged: only a block registered `privileged` reads it)."""
    sensors: Sensors


@dc.dataclass
class EstimatorBlock:
    system: System
    logs: dict[str, OutputPort]
    """Source port of each name in EKF_LOG_SIZES."""


def AddEkf(builder: DiagramBuilder, config: Ekf, inputs: EstimatorInputs) -> EstimatorBlock:
    """The EKF, predicting at the IMU rate from the scenario's start pose, fed by the sensors."""
    spec, sensors = inputs.spec, inputs.sensors
    ekf = AddEkfEstimator(builder, config, spec.sensors.imu.period, spec.scenario.start)
    builder.Connect(sensors.imu.get_output_port(), ekf.GetInputPort(IMU))
    builder.Connect(sensors.odometry.get_output_port(), ekf.GetInputPort(WHEEL_ODOMETRY))
    builder.Connect(sensors.gps.GetOutputPort(GPS), ekf.GetInputPort(GPS))
    return EstimatorBlock(ekf, {"ekf_covariance_diagonal": ekf.GetOutputPort(COVARIANCE_DIAGONAL),
                                "ekf_covariance": ekf.GetOutputPort(COVARIANCE),
                                "ekf_diagnostics": ekf.GetOutputPort(DIAGNOSTICS)})


def AddGroundTruthEstimator(builder: DiagramBuilder, config: GroundTruthState,
                            inputs: EstimatorInputs) -> EstimatorBlock:
    """DEBUG: the plant's true planar state as `estimated_state`; the EKF logs are zeros."""
    truth = builder.AddNamedSystem("GroundTruthState (debug: reads the plant)",
                                   GroundTruthStateSystem())
    builder.Connect(inputs.husky_state, truth.GetInputPort(HUSKY_STATE))
    zeros = {name: builder.AddNamedSystem(f"{name} (zeros: GroundTruthState)",
                                          ConstantVectorSource(np.zeros(size))).get_output_port()
             for name, size in EKF_LOG_SIZES.items()}
    return EstimatorBlock(truth, zeros)
