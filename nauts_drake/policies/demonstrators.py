"""The five demonstrators: PRIVILEGED controller blocks that play the paper's human expert.

In the paper a human drives the Husky with five navigational policies on the training terrains;
those demonstrations train the per-policy predictors. Here scripted experts drive. Each sees the
robot through the same `estimated_state` as every controller (its commands are what a driver
with that estimate would do), and the world through a privileged map (`PrivilegedMap`: the
true obstacles and terrain types), which no other controller block may read.

- `MaxSpeed`: 1.0 m/s toward the goal; steers only to hold the heading (around trees and logs).
- `ObstacleAvoidance`: plans around trees, logs, large rocks and tall grass, 0.6 m/s.
- `MinSteering`: fixed 0.75 m/s; low steering gain, low yaw-rate and yaw-acceleration caps, a
  long look-ahead: early, smooth turns in long arcs.
- `AdaptiveManeuvers`: speed by the terrain types ahead (fast on concrete and short grass,
  slower on gravel and medium rocks, slowest on large rocks and forest floor).
- `NoBias`: the four styles above switched at seeded random times, with seeded noise on v and
  omega (held `noise_period` seconds).

And a reference row that no data comes from: `OracleSwitch` drives with whichever of the first
four its table names for the terrain type just ahead (the benchmark's qualification picks the
table, docs/benchmark.md).

Core + system: each style is a plain `Policy` (no Drake: `Twist(t, state, goal, previous)`),
wrapped by `DemonstratorBlock`, a `ControllerBlock` (contract ports, periodic update, NaN
protection, clipping). Everything a policy draws at random is a pure function of the scenario
seed and the time (counter-based streams), so a Simulator reset or a cloned context replays it.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder

from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.policies.privileged_map import PrivilegedMap
from nauts_drake.sensors.noise import NoiseStream
from nauts_drake.signals import WrapAngle
from nauts_drake.spec.demonstrators import (
    AdaptiveManeuvers,
    MaxSpeed,
    MinSteering,
    NoBias,
    ObstacleAvoidance,
    OracleSwitch,
)
from nauts_drake.world.world import World


class Policy:
    """A demonstrator's driving law: [v, omega] from the time, the estimate and the goal."""

    def Twist(self, t: float, state: np.ndarray, goal: np.ndarray,
              previous: np.ndarray) -> np.ndarray:
        """`state` = [x, y, yaw, v, omega] (estimated), `goal` = [x, y], `previous` = the last
        command [v, omega]; returns [v, omega] (clipped to the Husky limits afterwards)."""
        raise NotImplementedError

    def InitialMemory(self) -> np.ndarray:
        """A policy with memory (`TwistAndMemory`) returns its start value (the block holds it
        in discrete state); empty: none."""
        return np.zeros(0)

    def TwistAndMemory(self, t: float, state: np.ndarray, goal: np.ndarray,
                       previous: np.ndarray, memory: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """`Twist` for a policy with memory: [v, omega] and the memory's next value."""
        return self.Twist(t, state, goal, previous), memory


class _PursuitPolicy(Policy):
    """Steer at the planned path's look-ahead point; speed from `Speed`, ramped near the goal."""

    def __init__(self, config, world: World):
        self.config = config
        self.map = PrivilegedMap(world, config.avoid)

    def Speed(self, state: np.ndarray, error: float) -> float:
        return self.config.speed

    def Twist(self, t, state, goal, previous):
        c = self.config
        x, y = state[:2]
        error = _HeadingError(self.map, state, goal, c.avoid.lookahead)
        omega = float(np.clip(c.heading_gain * error, -c.max_yaw_rate, c.max_yaw_rate))
        if abs(error) > c.turn_in_place_angle:
            return np.array([0.0, omega])
        distance = math.hypot(goal[0] - x, goal[1] - y)
        ramp = min(1.0, max(distance / c.slow_radius, 0.25)) if c.slow_radius > 0 else 1.0
        return np.array([self.Speed(state, error) * ramp * max(0.0, math.cos(error)), omega])


class MaxSpeedPolicy(_PursuitPolicy):
    pass


class ObstacleAvoidancePolicy(_PursuitPolicy):
    pass


class AdaptiveManeuversPolicy(_PursuitPolicy):
    def __init__(self, config: AdaptiveManeuvers, world: World):
        super().__init__(config, world)
        self._world = world
        self._speeds = {entry.type: entry.speed for entry in config.speeds}

    def Speed(self, state, error):
        x, y, yaw = state[:3]
        d = np.asarray(self.config.preview, float)
        types = self._world.terrain_type_at(x + d * math.cos(yaw), y + d * math.sin(yaw))
        return min(self.SpeedOn(str(name)) for name in types)

    def SpeedOn(self, ground: str) -> float:
        """The speed (m/s) it drives on terrain type `ground`."""
        return self._speeds.get(ground, self.config.default_speed)


class MinSteeringPolicy(Policy):
    """Fixed speed; the yaw rate follows a low-gain law, capped in size and in rate of change."""

    def __init__(self, config: MinSteering, world: World):
        self.config = config
        self.map = PrivilegedMap(world, config.avoid)

    def Twist(self, t, state, goal, previous):
        c = self.config
        x, y = state[:2]
        error = _HeadingError(self.map, state, goal, c.avoid.lookahead)
        wanted = float(np.clip(c.heading_gain * error, -c.max_yaw_rate, c.max_yaw_rate))
        step = c.max_yaw_acceleration * c.period
        omega = float(previous[1]) + float(np.clip(wanted - previous[1], -step, step))
        if math.hypot(goal[0] - x, goal[1] - y) < 0.3:
            return np.zeros(2)
        return np.array([c.speed, omega])


class NoBiasPolicy(Policy):
    """Switches among the styles at seeded random times; adds seeded, held noise."""

    def __init__(self, config: NoBias, world: World, seed: int):
        self.config = config
        self.styles: list[Policy] = [
            MaxSpeedPolicy(config.max_speed, world),
            ObstacleAvoidancePolicy(config.obstacle_avoidance, world),
            MinSteeringPolicy(config.min_steering, world),
            AdaptiveManeuversPolicy(config.adaptive_maneuvers, world)]
        self._schedule = NoiseStream(seed, "no_bias.schedule", 2)
        self._noise = NoiseStream(seed, "no_bias.noise", 2)
        self._ends: list[float] = []
        self._choice: list[int] = []

    def StyleAt(self, t: float) -> int:
        """Index of the style driving at time t (a pure function of the seed and t)."""
        low, high = self.config.segment_duration
        while not self._ends or self._ends[-1] <= t:
            u = self._schedule.Uniform(len(self._ends))
            start = self._ends[-1] if self._ends else 0.0
            self._ends.append(start + low + (high - low) * float(u[0]))
            self._choice.append(min(int(u[1] * len(self.styles)), len(self.styles) - 1))
        k = int(np.searchsorted(self._ends, t, side="right"))
        return self._choice[k]

    def Noise(self, t: float) -> np.ndarray:
        """The [v, omega] noise added at time t (held for `noise_period`; zero before 0)."""
        if t < 0:
            return np.zeros(2)
        noise = self._noise.Normal(int(t // self.config.noise_period))
        return np.array([self.config.speed_noise * noise[0],
                         self.config.yaw_rate_noise * noise[1]])

    def Twist(self, t, state, goal, previous):
        # A style sees its own previous command, without the noise added to it: a style that
        # rate-limits its command (MinSteering) would otherwise integrate the held noise into
        # a drifting yaw rate (it spun the robot around).
        clean = np.asarray(previous, float) - self.Noise(t - self.config.period)
        twist = self.styles[self.StyleAt(t)].Twist(t, state, goal, clean)
        if twist[0] == 0.0 and twist[1] == 0.0:
            return twist  # at the goal: stop, no noise
        return twist + self.Noise(t)


class OracleSwitchPolicy(Policy):
    """Drives with the style its table names for the terrain type just ahead (privileged)."""

    def __init__(self, config: OracleSwitch, world: World):
        self.config = config
        self._world = world
        self.styles: dict[str, Policy] = {
            "max_speed": MaxSpeedPolicy(config.max_speed, world),
            "obstacle_avoidance": ObstacleAvoidancePolicy(config.obstacle_avoidance, world),
            "min_steering": MinSteeringPolicy(config.min_steering, world),
            "adaptive_maneuvers": AdaptiveManeuversPolicy(config.adaptive_maneuvers, world)}
        self._choices = {choice.type: choice.demonstrator for choice in config.choices}
        CheckGroundReading(world, config.read, "OracleSwitch")

    def StyleAt(self, state: np.ndarray, goal: np.ndarray | None = None,
                reached: float = -math.inf) -> str:
        """The style for the ground `preview` m ahead (along the yaw, or toward `goal`); with
        `switch: slower`, the slower of it and the style for the ground under the robot. With
        `read: sections`, `reached` (m) is the furthest station the robot has reached: no
        point is read short of it (see `SectionsReached`)."""
        read = self.config.read
        ahead = PointAhead(state, goal, self.config.preview, self.config.preview_direction)
        ground = GroundAt(self._world, read, *ahead, reached)
        style = self._choices.get(ground, self.config.default)
        if self.config.switch == "ahead":
            return style
        under = GroundAt(self._world, read, *state[:2], reached)
        here = self._choices.get(under, self.config.default)
        return here if self.StyleSpeed(here, under) < self.StyleSpeed(style, ground) else style

    def StyleSpeed(self, style: str, ground: str) -> float:
        """The speed (m/s) style `style` drives on `ground` on a straight path."""
        if style == "adaptive_maneuvers":
            return self.styles[style].SpeedOn(ground)
        return getattr(self.config, style).speed

    def Twist(self, t, state, goal, previous):
        return self.styles[self.StyleAt(state, goal)].Twist(t, state, goal, previous)

    def InitialMemory(self) -> np.ndarray:
        return np.full(1, -math.inf) if self.config.read == "sections" else np.zeros(0)

    def TwistAndMemory(self, t, state, goal, previous, memory):
        if self.config.read != "sections":
            return self.Twist(t, state, goal, previous), memory
        reached = SectionsReached(self._world, state, float(memory[0]))
        style = self.StyleAt(state, goal, reached)
        return self.styles[style].Twist(t, state, goal, previous), np.array([reached])


def PointAhead(state: np.ndarray, goal: np.ndarray | None, distance: float, direction: str
               ) -> tuple[float, float]:
    """The world point `distance` m ahead of `state` ([x, y, yaw, ...]): along the yaw
    (`direction` "heading", or "goal" without a goal) or along the line to `goal` ("goal"):
    where an oracle reads the ground it chooses by."""
    x, y, yaw = state[:3]
    if direction == "goal" and goal is not None:
        yaw = math.atan2(goal[1] - y, goal[0] - x)
    return x + distance * math.cos(yaw), y + distance * math.sin(yaw)


def GroundAt(world: World, read: str, x: float, y: float, reached: float = -math.inf) -> str:
    """The ground type an oracle reads at world (x, y): the map's (`read` "map") or the type
    of the course section at (x, y)'s station, or at `reached` (m) if that lies further
    ("sections", see `SectionsReached`)."""
    if read == "sections":
        return world.scenario.SectionAt(max(world.scenario.Station(x, y), reached))
    return str(world.terrain_type_at(x, y))


def SectionsReached(world: World, state: np.ndarray, reached: float) -> float:
    """The furthest station (m) reached, `reached` before and `state`'s now. A section counts
    as entered from the first time the robot reaches its start, as the judge counts it
    (nauts_drake.evaluation.sections): a robot turning on a section's border, its station
    swinging a few centimetres back and forth, would otherwise switch between the two
    sections' styles, which steer for different points (at a tall-grass band the oracle turned
    in place between them)."""
    return max(reached, world.scenario.Station(*state[:2]))


def CheckGroundReading(world: World, read: str, tag: str) -> None:
    """Raises ValueError when `read` is "sections" and the scenario names none."""
    if read == "sections" and not world.scenario.sections:
        raise ValueError(f"!{tag} with read: sections reads the scenario's sections, and this "
                         "scenario names none (the course diagrams `nauts-drake bench` writes "
                         "carry them; one written before they did must be written again)")


class DemonstratorBlock(ControllerBlock):
    """A `Policy` behind the controller port contract (privileged: built with the world)."""

    def __init__(self, policy: Policy, period: float, observation_size: int):
        super().__init__(period, observation_size)
        self.policy = policy
        memory = policy.InitialMemory()
        self._memory = self.DeclareDiscreteState(memory) if memory.size else None

    def ComputeTwist(self, context: Context, estimated_state: np.ndarray,
                     observation: np.ndarray | None, goal: np.ndarray) -> np.ndarray:
        return self.policy.Twist(context.get_time(), estimated_state, goal,
                                 self.LastTwist(context))

    def ComputeTwistAndState(self, context, discrete_state, estimated_state, observation, goal):
        if self._memory is None:
            return self.ComputeTwist(context, estimated_state, observation, goal)
        twist, memory = self.policy.TwistAndMemory(
            context.get_time(), estimated_state, goal, self.LastTwist(context),
            context.get_discrete_state(self._memory).value())
        discrete_state.set_value(self._memory, memory)
        return twist


POLICIES: dict[type, type] = {MaxSpeed: MaxSpeedPolicy, ObstacleAvoidance: ObstacleAvoidancePolicy,
                              MinSteering: MinSteeringPolicy,
                              AdaptiveManeuvers: AdaptiveManeuversPolicy, NoBias: NoBiasPolicy,
                              OracleSwitch: OracleSwitchPolicy}
"""Demonstrator config -> its policy core (the registry names `AddDemonstrator` for all)."""


def AddDemonstrator(builder: DiagramBuilder, config, setup: ControllerSetup
                    ) -> DemonstratorBlock:
    """The registered builder of every demonstrator: its policy core, on the world (which the
    diagram builder hands to privileged blocks only), behind the port contract."""
    tag = type(config).__name__
    world = _World(setup, tag)
    policy_class = POLICIES[type(config)]
    policy = (policy_class(config, world, setup.seed) if policy_class is NoBiasPolicy
              else policy_class(config, world))
    block = DemonstratorBlock(policy, config.period, setup.observation_size)
    return builder.AddNamedSystem(f"controller ({tag} demonstrator, privileged)", block)


def _World(setup: ControllerSetup, tag: str) -> World:
    if setup.world is None:
        raise ValueError(f"the {tag} demonstrator reads the world (privileged) but was built "
                         "without one; build it through nauts_drake.diagram.build_diagram")
    return setup.world


def _HeadingError(plan: PrivilegedMap, state: np.ndarray, goal: np.ndarray,
                  lookahead: float) -> float:
    """Heading error (rad) to the point `lookahead` metres along the planned path."""
    x, y, yaw = state[:3]
    carrot = plan.Carrot(x, y, goal, lookahead, yaw)
    return WrapAngle(math.atan2(carrot[1] - y, carrot[0] - x) - yaw)
