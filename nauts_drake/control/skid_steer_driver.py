"""SkidSteerDriver: twist command -> wheel-rate targets for the Husky's implicit-PD wheel servos.

Why this shape: the wheel-rate servo itself runs inside the plant's discrete (SAP) step as
Drake's implicit PD (p = 0, d = `wheel_damping_gain`), so no Python runs at the plant rate. This
driver updates at `DriverConfig.period` and

1. sanitizes the command (non-finite -> 0) and clips it to the Husky limits (1.0 m/s, 2.0 rad/s);
2. rate-limits it (3.0 m/s^2, 6.0 rad/s^2);
3. closes the **yaw-rate loop**: skid steering under-turns with isotropic friction (a probe
   reached only 33-47% of a commanded spin rate open loop), so the commanded yaw rate is
   corrected by a PI loop on the *estimated* yaw rate (the estimator's `omega`, which comes from
   the gyro once the EKF is in; never the plant's true state). The loop lives here, in the
   driver, so every controller block gets the same turning behaviour;
4. maps [v, omega_corrected] to left/right wheel rates with the kinematic skid-steer model
   (rate = (v -/+ omega * track / 2) / r), scaled down together if one exceeds the wheel limit.

Ports
- input `twist_command`: [v, omega] (m/s, rad/s).
- input `estimated_state`: [x, y, yaw, v, omega] (only omega is used: yaw-rate feedback).
- output `wheel_desired_state`: [q_d (4), v_d (4)] for the plant's desired-state input, wheel
  order front_left, front_right, rear_left, rear_right; q_d is unused (p = 0) and held at zero.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues, LeafSystem

from nauts_drake.control.contract import ClipTwist
from nauts_drake.signals import ESTIMATED_STATE, ESTIMATED_STATE_SIZE, TWIST_COMMAND, TWIST_SIZE
from nauts_drake.spec.run import DriverConfig
from nauts_drake.world.husky import HUSKY, HUSKY_LIMITS, WHEEL_SIDE

WHEEL_DESIRED_STATE = "wheel_desired_state"


class SkidSteerDriver(LeafSystem):
    def __init__(self, config: DriverConfig):
        super().__init__()
        if config.period <= 0:
            raise ValueError(f"driver period must be positive, got {config.period}")
        self._config = config
        self.DeclareVectorInputPort(TWIST_COMMAND, TWIST_SIZE)
        self.DeclareVectorInputPort(ESTIMATED_STATE, ESTIMATED_STATE_SIZE)
        # Internal: [rate-limited v, rate-limited omega, yaw-rate integral term].
        self._loop_index = self.DeclareDiscreteState(3)
        self._wheels_index = self.DeclareDiscreteState(8)
        self.DeclareStateOutputPort(WHEEL_DESIRED_STATE, self._wheels_index)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._Update)

    def _Update(self, context: Context, discrete_state: DiscreteValues) -> None:
        c = self._config
        dt = c.period
        v_ref, omega_ref = ClipTwist(self.get_input_port(0).Eval(context))
        omega_measured = float(self.get_input_port(1).Eval(context)[4])
        v_prev, omega_prev, integral = context.get_discrete_state(self._loop_index).value()

        v = v_prev + np.clip(v_ref - v_prev, -HUSKY_LIMITS.max_acceleration * dt,
                             HUSKY_LIMITS.max_acceleration * dt)
        omega = omega_prev + np.clip(omega_ref - omega_prev,
                                     -HUSKY_LIMITS.max_yaw_acceleration * dt,
                                     HUSKY_LIMITS.max_yaw_acceleration * dt)
        if not np.isfinite(omega_measured):
            omega_measured = omega  # no feedback this step: run open loop, keep the integral
        error = omega - omega_measured
        if v_ref == 0.0 and omega_ref == 0.0 and v == 0.0 and omega == 0.0:
            integral = 0.0  # at rest: nothing to correct, do not wind up against noise
        else:
            integral = float(np.clip(integral + c.yaw_rate_ki * error * dt,
                                     -c.yaw_rate_integral_limit, c.yaw_rate_integral_limit))
        omega_wheels = omega + c.yaw_rate_kp * error + integral

        rates = WheelRates(v, omega_wheels, c.max_wheel_rate)
        discrete_state.set_value(self._loop_index, [v, omega, integral])
        discrete_state.set_value(self._wheels_index, np.concatenate([np.zeros(4), rates]))


def WheelRates(v: float, omega: float, max_wheel_rate: float) -> np.ndarray:
    """Kinematic skid-steer wheel rates (rad/s) for body twist [v, omega], limit-scaled."""
    side = np.asarray(WHEEL_SIDE)
    # A point at lateral offset y on the body moves forward at v - omega * y.
    rates = (v - side * omega * HUSKY.track / 2) / HUSKY.wheel_radius
    peak = np.max(np.abs(rates))
    if peak > max_wheel_rate:
        rates *= max_wheel_rate / peak
    return rates


def AddSkidSteerDriver(builder: DiagramBuilder, config: DriverConfig) -> SkidSteerDriver:
    return builder.AddNamedSystem("skid_steer_driver", SkidSteerDriver(config))
