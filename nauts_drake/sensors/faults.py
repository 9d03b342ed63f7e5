"""Fault injection between the sensors and their readers, and between the driver and the plant.

`AddSensorFaults(builder, sensors, faults)` puts a `FaultInjector` after each sensor that has a
fault configured (`nauts_drake.spec.faults`) and hands the readers the injector instead (it
replaces the sensor in `sensors`, with the same output port name), so the EKF and the
controller read the faulted signal and the logs hold what they read:

- camera (`observation`): a blackout sets every value to 0, a NaN window every value to NaN, a
  frozen window holds the last frame from before it;
- IMU (`imu`: gyro xyz, specific force xyz, stamp): spikes add to the yaw rate and the vertical
  specific force over their window; a bias step adds to the yaw rate from its time on;
- wheel odometry (`wheel_odometry`: speed, yaw rate, stamp): a slip multiplies speed and yaw
  rate by its factor over its window.

`AddActuatorFaults(builder, source, faults, driver_period, max_wheel_rate)` returns the port to
feed the plant's desired-state input instead of the driver's `wheel_desired_state` ([q_d (4),
v_d (4)]): the targets delayed (Drake's `DiscreteTimeDelay` at the driver's period), clipped to
the saturation's share of the maximum wheel rate, and one wheel held at rate 0 from its stall
time on.

A sensor without a fault gets no injector: the diagram is then exactly the one without faults.
Every injector's output is a function of its input and the time, except a frozen window's,
which is the discrete state the injector samples at the sensor's period (it holds the input
while no window covers the time, so outside windows the output is the input, unlagged).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
    OutputPort,
)
from pydrake.systems.primitives import DiscreteTimeDelay

from nauts_drake.signals import IMU, IMU_ACCEL, IMU_GYRO_Z, OBSERVATION, WHEEL_ODOMETRY
from nauts_drake.spec.faults import ActuatorFaults, FaultsConfig, Window

Transform = Callable[[float, np.ndarray], np.ndarray]


class FaultInjector(LeafSystem):
    """Input `<name>_clean` (size n) -> output `<name>` (size n): `transform(t, u)`, or the
    held value inside a `hold` window (see the module docstring)."""

    def __init__(self, name: str, size: int, transform: Transform, hold: list[Window],
                 period: float):
        super().__init__()
        self._input = self.DeclareVectorInputPort(f"{name}_clean", size)
        self._transform, self._hold = transform, list(hold)
        self._held = self.DeclareDiscreteState(np.zeros(size)) if self._hold else None
        if self._hold:
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Sample)
        self.DeclareVectorOutputPort(name, size, self._Calc, prerequisites_of_calc={
            self.time_ticket(), self.input_port_ticket(self._input.get_index()),
            self.all_state_ticket()})

    def _Holding(self, t: float) -> bool:
        return any(w.Covers(t) for w in self._hold)

    def _Sample(self, context: Context, state: DiscreteValues) -> None:
        if not self._Holding(context.get_time()):
            state.set_value(self._held, self._input.Eval(context))

    def _Calc(self, context: Context, output: BasicVector) -> None:
        t = context.get_time()
        if self._held is not None and self._Holding(t):
            output.SetFromVector(context.get_discrete_state(self._held).value())
            return
        output.SetFromVector(self._transform(t, np.array(self._input.Eval(context))))


def CameraTransform(faults) -> Transform:
    def Apply(t: float, u: np.ndarray) -> np.ndarray:
        if any(w.Covers(t) for w in faults.nan):
            return np.full_like(u, np.nan)
        if any(w.Covers(t) for w in faults.blackout):
            return np.zeros_like(u)
        return u
    return Apply


def ImuTransform(faults) -> Transform:
    def Apply(t: float, u: np.ndarray) -> np.ndarray:
        for spike in faults.spikes:
            if spike.Covers(t):
                u[IMU_GYRO_Z] += spike.gyro_z
                u[IMU_ACCEL.stop - 1] += spike.accel_z
        if 0 <= faults.bias_step_time <= t:
            u[IMU_GYRO_Z] += faults.gyro_z_bias
        return u
    return Apply


def OdometryTransform(faults) -> Transform:
    def Apply(t: float, u: np.ndarray) -> np.ndarray:
        for slip in faults.slips:
            if slip.Covers(t):
                u[:2] *= slip.factor
        return u
    return Apply


def AddSensorFaults(builder: DiagramBuilder, sensors: dict, faults: FaultsConfig,
                    periods: dict[str, float]) -> None:
    """Inserts an injector after every faulted sensor (see the module docstring); `periods`:
    each sensor's sample period, s."""
    plans = (("camera", OBSERVATION, faults.camera.blackout or faults.camera.frozen
              or faults.camera.nan, CameraTransform(faults.camera), faults.camera.frozen),
             ("imu", IMU, faults.imu.spikes or faults.imu.bias_step_time >= 0,
              ImuTransform(faults.imu), []),
             ("odometry", WHEEL_ODOMETRY, faults.odometry.slips,
              OdometryTransform(faults.odometry), []))
    for key, port, active, transform, hold in plans:
        sensor = sensors.get(key)
        if not active or sensor is None:
            continue
        source = sensor.GetOutputPort(port)
        injector = builder.AddNamedSystem(f"{key}_faults", FaultInjector(
            port, source.size(), transform, hold, periods[key]))
        builder.Connect(source, injector.GetInputPort(f"{port}_clean"))
        sensors[key] = injector


class ActuatorLimits(LeafSystem):
    """[q_d (4), v_d (4)] -> the same with v_d clipped to +-`limit` rad/s and one wheel held
    (q_d, v_d = 0 from `stall_time` on; its position target is not used: p gain 0)."""

    def __init__(self, limit: float, stalled_wheel: int, stall_time: float):
        super().__init__()
        self._input = self.DeclareVectorInputPort("wheel_targets", 8)
        self._limit, self._wheel, self._time = limit, stalled_wheel, stall_time
        self.DeclareVectorOutputPort("wheel_desired_state", 8, self._Calc,
                                     prerequisites_of_calc={
                                         self.time_ticket(),
                                         self.input_port_ticket(self._input.get_index())})

    def _Calc(self, context: Context, output: BasicVector) -> None:
        u = np.array(self._input.Eval(context))
        u[4:] = np.clip(u[4:], -self._limit, self._limit)
        if self._wheel >= 0 and context.get_time() >= self._time:
            u[self._wheel] = u[4 + self._wheel] = 0.0
        output.SetFromVector(u)


def AddActuatorFaults(builder: DiagramBuilder, source: OutputPort, faults: ActuatorFaults,
                      driver_period: float, max_wheel_rate: float) -> OutputPort:
    """The port the plant's wheel servos read (`source` itself when no fault is set)."""
    if not faults.Active():
        return source
    steps = int(round(faults.delay / driver_period))
    if steps > 0:
        delay = builder.AddNamedSystem("actuator_delay", DiscreteTimeDelay(
            driver_period, steps, source.size()))
        builder.Connect(source, delay.get_input_port())
        source = delay.get_output_port()
    limits = builder.AddNamedSystem("actuator_faults", ActuatorLimits(
        faults.saturation * max_wheel_rate, faults.stalled_wheel, faults.stall_time))
    builder.Connect(source, limits.get_input_port())
    return limits.get_output_port()
