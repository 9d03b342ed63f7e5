"""The sampling planner BADGR and LaND share, behind the controller port contract.

**The planner** (`LearnedPlannerController`): every `period`, K command sequences around the
nominal one with the speed fixed (v = `speed`, BADGR's and LaND's fixed-speed setting) and
omega sampled, from MPPI's sampler (`MppiCore.SampleCommands` / `UpdateNominal`); each costed by
the predictor: event_weight x sum_k P(event by k) (the probability with the positive class
weight of training taken back out of the logit, so that it is calibrated), + bump_weight x
sum_k predicted bumpiness (BADGR), + goal_weight x the angle between the final position and
the goal direction (/ pi); the nominal updated by the path-integral rule, its first command
executed. The final position is by default the unicycle rollout's (`goal_from: kinematics`):
the learned position head came out nearly blind to the steering on the demonstration data
(final dy +0.09 to -0.14 m for omega from -0.8 to +0.8 rad/s: the wrong sign;
docs/baselines.md), and with it (`goal_from: model`, BADGR's own choice) the planner did not
steer toward the goal.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues

from nauts_drake.baselines.events.model import EventNet, ReadEventModel
from nauts_drake.baselines.mppi.sampler import MppiCore
from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.io import UserInputError
from nauts_drake.shipped import ResolveModelPath
from nauts_drake.spec.baselines import LearnedPlanner, Mppi


class LearnedPlannerController(ControllerBlock):
    """BADGR's or LaND's planner behind the port contract (see the module docstring)."""

    def __init__(self, config: LearnedPlanner, setup: ControllerSetup, net: EventNet,
                 stats: dict):
        super().__init__(config.period, setup.observation_size)
        self._config, self._net, self._stats = config, net, stats
        layout = setup.observation
        self._shape = (layout.channels, layout.height, layout.width) if layout else None
        self._seed = setup.seed
        self.sampler = MppiCore(Mppi(samples=config.samples, horizon_steps=config.horizon,
                                     step=config.step, temperature=config.temperature,
                                     noise=[0.0, config.steering_noise],
                                     min_speed=config.speed, max_speed=config.speed,
                                     max_yaw_rate=config.max_yaw_rate))
        self._nominal = self.DeclareDiscreteState(
            np.tile([config.speed, 0.0], config.horizon))
        self._count = self.DeclareDiscreteState([0.0])

    def Costs(self, observation: np.ndarray | None, commands: np.ndarray, goal_bearing: float
              ) -> np.ndarray:
        c = self._config
        with torch.no_grad():
            if observation is None or not np.all(np.isfinite(observation)):
                observation = np.zeros(int(np.prod(self._shape)))
            o = torch.from_numpy(np.asarray(observation, np.float32).reshape((1,) + self._shape))
            out = self._net.Roll(self._net.Encode(o), torch.from_numpy(
                commands.astype(np.float32))).numpy()
        # Training weighted the rare positives by w (pos_weight): that shifts the logit by
        # log w; undo it so that the costs see calibrated probabilities.
        event = 1 / (1 + np.exp(-(out[..., 0] - math.log(self._stats["positive_weight"]))))
        cost = c.event_weight * event.sum(axis=1)
        if self._net.kind == "badgr":
            cost += c.bump_weight * np.maximum(out[..., 1], 0.0).sum(axis=1)
        final = out[:, -1, -2:] if c.goal_from == "model" else \
            self.sampler.Rollout(commands, np.zeros(3))[:, -1]
        angle = np.abs(np.angle(np.exp(1j * (np.arctan2(final[:, 1], final[:, 0])
                                              - goal_bearing))))
        return cost + c.goal_weight * angle / math.pi

    def ComputeTwistAndState(self, context: Context, discrete_state: DiscreteValues,
                             estimated_state: np.ndarray, observation: np.ndarray | None,
                             goal: np.ndarray) -> np.ndarray:
        c = self._config
        x, y, yaw = estimated_state[:3]
        bearing = math.atan2(goal[1] - y, goal[0] - x) - yaw
        nominal = context.get_discrete_state(self._nominal).value().reshape(-1, 2)
        count = int(context.get_discrete_state(self._count).value()[0])
        rng = np.random.default_rng([self._seed, count])
        commands, eps = self.sampler.SampleCommands(nominal, rng)
        updated = self.sampler.UpdateNominal(nominal, eps, self.Costs(observation, commands,
                                                                      bearing))
        discrete_state.set_value(self._nominal, np.vstack([updated[1:], updated[-1:]]).ravel())
        discrete_state.set_value(self._count, [count + 1])
        if math.hypot(goal[0] - x, goal[1] - y) < c.stop_radius:
            return np.zeros(2)
        return updated[0].copy()


def AddLearnedPlanner(builder: DiagramBuilder, config: LearnedPlanner, setup: ControllerSetup,
                      kind: str) -> LearnedPlannerController:
    """The planner with the `kind` ("badgr" or "land") model of `config.model`, named `kind`."""
    path = ResolveModelPath(config.model)
    header, net = ReadEventModel(path, kind)
    if header.get("horizon") not in (None, config.horizon):
        raise UserInputError(f"{path}: a {kind} model of horizon {header['horizon']}; the "
                             f"controller plans {config.horizon} steps (set controller.horizon: "
                             f"{header['horizon']}, or train a model of horizon "
                             f"{config.horizon})")
    return builder.AddNamedSystem(kind, LearnedPlannerController(config, setup, net,
                                                                 header["stats"]))
