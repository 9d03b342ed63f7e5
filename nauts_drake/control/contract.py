"""The controller port contract: the ports every controller block has, and a check for them.

Inputs
- `estimated_state`: [x, y, yaw, v, omega] -- planar pose in the world frame (m, m, rad), forward
  speed along the body x axis (m/s) and yaw rate about world z (rad/s). From the estimator,
  never from the plant directly.
- `observation`: the terrain observation, a flattened C x H x W tensor (size set by the
  diagram's `observation` config; see `nauts_drake.spec.sensors.ObservationConfig`).
- `goal`: [x_goal, y_goal] in the world frame, metres.

Outputs
- `twist_command`: [v, omega] (m/s, rad/s), clipped to the Husky limits (|v| <= 1.0,
  |omega| <= 2.0) and always finite.
- optional `local_plan`: T x 2 planned commands, flattened row-major.
- optional `policy_weights`: N values (the NAUTS negotiator's weights).

`ControllerBlock` declares these ports and the bookkeeping every block needs (a periodic update,
the command held in discrete state so the driver's reads call no Python, NaN protection, clipping).
A block overrides `ComputeTwist`. `CheckControllerPorts` is run by the diagram builder on every
controller before wiring it.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem, System

from nauts_drake.signals import (
    ESTIMATED_STATE,
    ESTIMATED_STATE_SIZE,
    GOAL,
    GOAL_SIZE,
    OBSERVATION,
    TWIST_COMMAND,
    TWIST_SIZE,
)
from nauts_drake.spec.sensors import CameraConfig, ObservationConfig
from nauts_drake.world.husky import HUSKY_LIMITS
from nauts_drake.world.world import World

__all__ = ["PortContractError", "CheckControllerPorts", "ClipTwist", "ControllerBlock",
           "ControllerSetup"]



@dc.dataclass
class ControllerSetup:
    """What a controller builder gets besides its config (`AddXxx(builder, config, setup)`)."""

    observation_size: int
    """Size of the `observation` input (`ObservationConfig.size`)."""
    seed: int = 0
    """The scenario seed (for a block's own random draws, e.g. a demonstrator's noise)."""
    world: World | None = None
    """The scenario's world (terrain map, obstacles, grass). PRIVILEGED: given only to blocks
    registered `privileged=True` (the demonstrators); None for every other block."""
    camera: CameraConfig | None = None
    """The robot's own camera (mount, field of view, depth range; not privileged): what a block
    needs to read geometry from the observation's depth channel. None when disabled."""
    observation: ObservationConfig | None = None
    """The observation's layout (channels x height x width)."""


class PortContractError(ValueError):
    """A controller block lacks a contract port or has one of the wrong size."""


def CheckControllerPorts(system: System, observation_size: int) -> None:
    """Raises `PortContractError` naming every missing or mis-sized contract port of `system`."""
    expected_inputs = {ESTIMATED_STATE: ESTIMATED_STATE_SIZE, OBSERVATION: observation_size,
                       GOAL: GOAL_SIZE}
    problems = []
    for name, size in expected_inputs.items():
        if not system.HasInputPort(name):
            problems.append(f"missing input port '{name}' (size {size})")
        elif system.GetInputPort(name).size() != size:
            problems.append(f"input port '{name}' has size {system.GetInputPort(name).size()}, "
                            f"the contract needs {size}")
    if not system.HasOutputPort(TWIST_COMMAND):
        problems.append(f"missing output port '{TWIST_COMMAND}' (size {TWIST_SIZE})")
    elif system.GetOutputPort(TWIST_COMMAND).size() != TWIST_SIZE:
        problems.append(f"output port '{TWIST_COMMAND}' has size "
                        f"{system.GetOutputPort(TWIST_COMMAND).size()}, the contract needs "
                        f"{TWIST_SIZE}")
    if problems:
        raise PortContractError(f"controller block '{system.get_name()}' breaks the port "
                                "contract: " + "; ".join(problems))


def ClipTwist(twist: np.ndarray) -> np.ndarray:
    """[v, omega] clipped to the Husky limits; a non-finite entry becomes 0 (stop, not NaN)."""
    v, omega = (float(x) if np.isfinite(x) else 0.0 for x in np.asarray(twist, float)[:2])
    return np.array([np.clip(v, -HUSKY_LIMITS.max_speed, HUSKY_LIMITS.max_speed),
                     np.clip(omega, -HUSKY_LIMITS.max_yaw_rate, HUSKY_LIMITS.max_yaw_rate)])


class ControllerBlock(LeafSystem):
    """Base of every controller block: the contract ports and a periodic twist update.

    Every `period` seconds `ComputeTwist(context, estimated_state, observation, goal)` is called;
    its result is sanitized by `ClipTwist` and held in discrete state, which `twist_command`
    publishes (so evaluating the output calls no Python).
    """

    def __init__(self, period: float, observation_size: int):
        super().__init__()
        if period <= 0:
            raise ValueError(f"controller period must be positive, got {period}")
        self._period = period
        self.DeclareVectorInputPort(ESTIMATED_STATE, ESTIMATED_STATE_SIZE)
        self.DeclareVectorInputPort(OBSERVATION, observation_size)
        self.DeclareVectorInputPort(GOAL, GOAL_SIZE)
        self._twist_index = self.DeclareDiscreteState(TWIST_SIZE)
        self.DeclareStateOutputPort(TWIST_COMMAND, self._twist_index)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._UpdateTwist)

    @property
    def period(self) -> float:
        return self._period

    def LastTwist(self, context: Context) -> np.ndarray:
        """The command this block published last ([v, omega], zeros before the first update)."""
        return context.get_discrete_state(self._twist_index).value()

    def ComputeTwist(self, context: Context, estimated_state: np.ndarray,
                     observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The block's policy: return [v, omega] (it is clipped afterwards)."""
        raise NotImplementedError

    def ComputeTwistAndState(self, context: Context, discrete_state: DiscreteValues,
                             estimated_state: np.ndarray, observation: np.ndarray,
                             goal: np.ndarray) -> np.ndarray:
        """For a block with memory of its own (declared discrete state, e.g. MPPI's nominal
        sequence and map): update it in `discrete_state` and return [v, omega]. The default
        calls `ComputeTwist`."""
        return self.ComputeTwist(context, estimated_state, observation, goal)

    def _UpdateTwist(self, context: Context, discrete_state: DiscreteValues) -> None:
        estimated_state = self.get_input_port(0).Eval(context)
        observation = (self.get_input_port(1).Eval(context)
                       if self.get_input_port(1).HasValue(context) else None)
        goal = self.get_input_port(2).Eval(context)
        if not (np.all(np.isfinite(estimated_state)) and np.all(np.isfinite(goal))):
            twist = np.zeros(TWIST_SIZE)  # no trustworthy estimate: stop
        else:
            twist = self.ComputeTwistAndState(context, discrete_state, estimated_state,
                                              observation, goal)
        discrete_state.set_value(self._twist_index, ClipTwist(twist))


