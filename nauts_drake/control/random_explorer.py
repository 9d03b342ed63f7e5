"""RandomExplorer: random steering at a fixed speed, the data-collection policy of BADGR.

BADGR learns what collisions and bumps look like from the robot's own experience, gathered by
driving at random (Kahn et al. 2021); the demonstrators avoid obstacles with their privileged
map, so their episodes hold few collisions. This block drives at `speed` and holds a yaw rate
for a random duration in `segment` (seconds), then draws the next: with probability
`goal_bias` one that turns toward the goal (heading gain 1.5, clipped), else uniform in
±`max_yaw_rate`. It reads only `estimated_state` and `goal` (not privileged).

State (discrete, in the Context): the yaw rate held, the time the segment ends, and the draw
counter; each draw's random numbers come from (scenario seed, counter), so an episode replays
exactly. Collect with `nauts-drake collect --policy random_explorer ...`.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues

from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.signals import WrapAngle
from nauts_drake.spec.controllers import RandomExplorer


class RandomExplorerController(ControllerBlock):
    def __init__(self, config: RandomExplorer, setup: ControllerSetup):
        super().__init__(config.period, setup.observation_size)
        self._config, self._seed = config, setup.seed
        self._omega = self.DeclareDiscreteState(1)
        self._until = self.DeclareDiscreteState([-1.0])
        self._count = self.DeclareDiscreteState([0.0])

    def ComputeTwistAndState(self, context: Context, discrete_state: DiscreteValues,
                             estimated_state: np.ndarray, observation: np.ndarray | None,
                             goal: np.ndarray) -> np.ndarray:
        c = self._config
        now = context.get_time()
        omega = float(context.get_discrete_state(self._omega).value()[0])
        if now >= context.get_discrete_state(self._until).value()[0]:
            count = int(context.get_discrete_state(self._count).value()[0])
            rng = np.random.default_rng([self._seed, count])
            if rng.random() < c.goal_bias:
                x, y, yaw = estimated_state[:3]
                error = WrapAngle(math.atan2(goal[1] - y, goal[0] - x) - yaw)
                omega = float(np.clip(1.5 * error, -c.max_yaw_rate, c.max_yaw_rate))
            else:
                omega = float(rng.uniform(-c.max_yaw_rate, c.max_yaw_rate))
            discrete_state.set_value(self._omega, [omega])
            discrete_state.set_value(self._until, [now + rng.uniform(*c.segment)])
            discrete_state.set_value(self._count, [count + 1])
        return np.array([c.speed, omega])


def AddRandomExplorer(builder: DiagramBuilder, config: RandomExplorer, setup: ControllerSetup
                      ) -> RandomExplorerController:
    return builder.AddNamedSystem("random_explorer", RandomExplorerController(config, setup))
