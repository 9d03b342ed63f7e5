"""StallRecovery: backs a stalled robot out and turns it, then hands the wheel back.

Why: on `dev` most failures of the learned policies are "stuck", pressed against a rock or a
trunk that the camera no longer shows (docs/prediction.md, "Why the learners get stuck"). The
EKF does not see the stall (its speed follows the spinning wheels' odometry), and imitation
cannot teach the way out: in the DAgger rounds' stalled states the demonstrators themselves
push on forward and stay where they are (docs/prediction.md, "A stall the teachers do not
leave"). Mobile-robot stacks answer this with a recovery behaviour outside the planner (ROS
move_base's back-up-and-rotate); this block is one. It reads no privileged signal: the stall
is judged from the GPS fixes and the command alone.

Every GPS period (`GpsConfig.period`) the block

1. stores the newest valid fix (x, y, stamp) and the controller's commanded forward speed;
2. when normal, fits x(t) and y(t) by least squares over the fixes of the last `window`
   seconds; the robot is **stalled** when the fixes span at least 0.8 of the window, the
   commanded forward speed was at least `min_command` at every one of them, and the fitted
   ground speed is below both `stall_speed` and `stall_ratio` times the mean commanded speed;
3. on a stall, overrides the command: `back_time` seconds at -`back_speed`, then `turn_time`
   seconds turning in place at `turn_rate`, toward the goal's side the first time and to
   alternate sides after, then `step_time` seconds forward at `step_speed` along the new
   heading (so that the controller starts again beside the obstacle, not facing it); then it
   clears the fixes (a new stall needs a whole new window) and passes the controller's
   command through again.

Ports
- input `twist_command`: the controller's [v, omega] (m/s, rad/s).
- input `gps`: [x, y] (world, m), valid (1 or 0), stamp (s) of the latest fix.
- input `estimated_state`: [x, y, yaw, v, omega] (only x, y, yaw: the goal's side).
- input `goal`: [x, y] (world, m).
- output `twist_command`: the command to drive, [v, omega] (the input's, passed through,
  unless recovering).
- output `recovery_state` (2): [phase (0 driving, 1 backing out, 2 turning, 3 stepping
  out), recoveries so far].
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
    OutputPort,
)

from nauts_drake.signals import (
    ESTIMATED_STATE,
    ESTIMATED_STATE_SIZE,
    GOAL,
    GOAL_SIZE,
    GPS,
    TWIST_COMMAND,
    TWIST_SIZE,
)
from nauts_drake.spec.run import RecoveryConfig

RECOVERY_STATE = "recovery_state"
DRIVING, BACKING, TURNING, STEPPING = 0, 1, 2, 3
_SPAN_FRACTION = 0.8
"""The fixes must span this share of the window before a stall is judged."""


class StallRecovery(LeafSystem):
    def __init__(self, config: RecoveryConfig, gps_period: float):
        super().__init__()
        if gps_period <= 0:
            raise ValueError(f"the GPS period must be positive, got {gps_period}")
        self._config = config
        self._slots = int(math.ceil(config.window / gps_period)) + 2
        self._twist_in = self.DeclareVectorInputPort(TWIST_COMMAND, TWIST_SIZE)
        self._gps = self.DeclareVectorInputPort(GPS, 4)
        self._state_in = self.DeclareVectorInputPort(ESTIMATED_STATE, ESTIMATED_STATE_SIZE)
        self._goal = self.DeclareVectorInputPort(GOAL, GOAL_SIZE)
        # Ring buffer rows [stamp, x, y, commanded v] (NaN: empty), then the memory:
        # [next slot, last stamp, phase, phase end time, next turn sign (0: goal side), count].
        self._fixes = self.DeclareDiscreteState(np.full(4 * self._slots, np.nan))
        self._memory = self.DeclareDiscreteState(np.array([0.0, -np.inf, DRIVING, 0.0, 0.0,
                                                           0.0]))
        self.DeclareVectorOutputPort(
            TWIST_COMMAND, TWIST_SIZE, self._CalcTwist,
            prerequisites_of_calc={self._twist_in.ticket(),
                                   self.discrete_state_ticket(self._memory)})
        self.DeclareVectorOutputPort(
            RECOVERY_STATE, 2, self._CalcRecoveryState,
            prerequisites_of_calc={self.discrete_state_ticket(self._memory)})
        self.DeclarePeriodicDiscreteUpdateEvent(gps_period, 0.0, self._Update)

    def twist_output(self) -> OutputPort:
        return self.GetOutputPort(TWIST_COMMAND)

    # --- outputs ------------------------------------------------------------------------------

    def _CalcTwist(self, context: Context, output: BasicVector) -> None:
        memory = context.get_discrete_state(self._memory).value()
        phase, sign = int(memory[2]), memory[4]
        c = self._config
        if phase == BACKING:
            output.SetFromVector([-c.back_speed, 0.0])
        elif phase == TURNING:
            output.SetFromVector([0.0, sign * c.turn_rate])
        elif phase == STEPPING:
            output.SetFromVector([c.step_speed, 0.0])
        else:
            output.SetFromVector(self._twist_in.Eval(context))

    def _CalcRecoveryState(self, context: Context, output: BasicVector) -> None:
        memory = context.get_discrete_state(self._memory).value()
        output.SetFromVector([memory[2], memory[5]])

    # --- the update ---------------------------------------------------------------------------

    def _Update(self, context: Context, discrete_state: DiscreteValues) -> None:
        c = self._config
        t = context.get_time()
        fixes = context.get_discrete_state(self._fixes).value().reshape(self._slots, 4).copy()
        slot, last_stamp, phase, phase_end, sign, count = \
            context.get_discrete_state(self._memory).value()
        if phase == BACKING and t >= phase_end - 1e-9:
            phase, phase_end = TURNING, t + c.turn_time
        elif phase == TURNING and t >= phase_end - 1e-9:
            phase, phase_end = STEPPING, t + c.step_time
        if phase == STEPPING and t >= phase_end - 1e-9:
            phase, sign = DRIVING, -sign  # the next recovery turns the other way
            fixes[:] = np.nan
        if phase == DRIVING:
            gps = self._gps.Eval(context)
            command_v = float(self._twist_in.Eval(context)[0])
            if gps[2] > 0.5 and np.all(np.isfinite(gps)) and gps[3] > last_stamp:
                fixes[int(slot)] = [gps[3], gps[0], gps[1],
                                    command_v if math.isfinite(command_v) else 0.0]
                slot, last_stamp = (slot + 1) % self._slots, gps[3]
            if Stalled(fixes, t, c):
                phase, phase_end, count = BACKING, t + c.back_time, count + 1
                if sign == 0.0:
                    sign = GoalSide(self._state_in.Eval(context), self._goal.Eval(context))
        discrete_state.set_value(self._fixes, fixes.reshape(-1))
        discrete_state.set_value(self._memory, [slot, last_stamp, phase, phase_end, sign, count])


def AddStallRecovery(builder: DiagramBuilder, config: RecoveryConfig,
                     gps_period: float) -> StallRecovery:
    return builder.AddNamedSystem("stall_recovery", StallRecovery(config, gps_period))


# --- helpers ----------------------------------------------------------------------------------

def Stalled(fixes: np.ndarray, now: float, config: RecoveryConfig) -> bool:
    """Whether the fixes (rows [stamp, x, y, commanded v], NaN rows empty) of the last
    `config.window` seconds say stalled (see the module doc)."""
    rows = fixes[np.isfinite(fixes[:, 0]) & (fixes[:, 0] >= now - config.window - 1e-9)]
    if len(rows) < 3 or np.ptp(rows[:, 0]) < _SPAN_FRACTION * config.window:
        return False
    # Forward throughout: a robot turning on the spot, or starting, is not stalled.
    if float(np.min(rows[:, 3])) < config.min_command:
        return False
    speed = GroundSpeed(rows[:, 0], rows[:, 1:3])
    return speed < config.stall_speed and speed < config.stall_ratio * float(np.mean(rows[:, 3]))


def GroundSpeed(stamps: np.ndarray, positions: np.ndarray) -> float:
    """|d(x, y)/dt| of the least-squares line through the positions (N, 2) at the stamps (N,)."""
    centred = stamps - stamps.mean()
    slope = centred @ (positions - positions.mean(axis=0)) / float(centred @ centred)
    return float(np.hypot(*slope))


def GoalSide(estimated_state: np.ndarray, goal: np.ndarray) -> float:
    """+1 (turn left) when the goal lies to the robot's left or straight ahead, -1 to its
    right; +1 when the estimate is not finite."""
    x, y, yaw = (float(v) for v in estimated_state[:3])
    if not all(math.isfinite(v) for v in (x, y, yaw, *goal)):
        return 1.0
    left = -math.sin(yaw) * (goal[0] - x) + math.cos(yaw) * (goal[1] - y)
    return 1.0 if left >= 0 else -1.0
