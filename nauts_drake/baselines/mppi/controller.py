"""MPPI (Williams et al. 2016): sampled control sequences on a kinematic skid-steer model, the
cost from the goal, the control effort and a geometric obstacle map built from depth.

Every `period` the block
1. adds the observation's steep depth cells (a surface rising more steeply than `max_slope`
   from the ground below it in the image: `MppiCore.AddObstacles`; `DepthPoints`, base_link
   frame, placed in the world with the EKF's pose) to an occupancy grid in the world frame, each
   inflated by `inflation` (the robot's half width plus a margin). Anything that stands up is
   an obstacle: tall grass too (the paper's point about geometric planners);
2. samples K sequences of H commands [v, omega] around its nominal sequence (Gaussian noise,
   std `noise`, clipped to the limits), rolls each out on the unicycle model of a skid-steer
   base (x' = v cos yaw, y' = v sin yaw, yaw' = omega) from the EKF's estimate, and costs it:
   goal_weight x the mean distance to the goal over the horizon + terminal_weight x the final
   distance + obstacle_weight x the steps spent in occupied cells + control_weight x the
   commands' squared magnitude + reverse_weight x the backward speed. The distance to the goal
   is by default the path length around the obstacles seen so far (`goal_cost: cost_to_go`, a
   Dijkstra cost-to-go on the coarsened grid, as an MPPI local planner follows a global
   planner's cost map); `euclidean` is the straight distance, with which a 2.5 s horizon stops
   in front of any obstacle wider than it can see around (measured: `tests/test_mppi.py`);
3. updates the nominal sequence by the path-integral rule, U <- U + sum_k w_k eps_k with
   w = softmax(-(S - min S) / temperature), executes U[0] and shifts U by one step.

State (discrete, in the Context): the nominal sequence (H x 2), the grid (cells x cells, 1 =
occupied after inflation), the grid's origin (set at the first update: midway between the robot
and the goal, so the grid covers both), and the update counter (with the scenario seed, it
seeds each update's samples: reruns are identical). `MppiCore` holds the numerics (no Drake) and
is what `benchmarks/mppi.py` times against pytorch-mppi.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context, DiagramBuilder, DiscreteValues

from nauts_drake.baselines.mppi.sampler import MppiCore
from nauts_drake.control.contract import ControllerBlock, ControllerSetup
from nauts_drake.sensors.camera import DepthPoints
from nauts_drake.spec.baselines import Mppi


class MppiController(ControllerBlock):
    """The MPPI block behind the port contract (see the module docstring)."""

    def __init__(self, config: Mppi, setup: ControllerSetup):
        super().__init__(config.period, setup.observation_size)
        self.core = MppiCore(config)
        self._camera, self._layout, self._seed = setup.camera, setup.observation, setup.seed
        cells = self.core.cells
        self._nominal = self.DeclareDiscreteState(np.zeros(2 * config.horizon_steps))
        self._grid = self.DeclareDiscreteState(np.zeros(cells * cells))
        self._origin = self.DeclareDiscreteState([np.nan, np.nan])
        self._count = self.DeclareDiscreteState([0.0])

    def ComputeTwistAndState(self, context: Context, discrete_state: DiscreteValues,
                             estimated_state: np.ndarray, observation: np.ndarray | None,
                             goal: np.ndarray) -> np.ndarray:
        c, core = self.core.config, self.core
        pose = np.asarray(estimated_state[:3], float)
        origin = context.get_discrete_state(self._origin).value().copy()
        if not np.all(np.isfinite(origin)):
            origin = (pose[:2] + goal) / 2
        grid = context.get_discrete_state(self._grid).value().reshape(core.cells, core.cells
                                                                      ).copy()
        if self._camera is not None and observation is not None and np.all(
                np.isfinite(observation)) and np.any(observation):
            core.AddObstacles(grid, origin, pose, DepthPoints(observation, self._camera,
                                                              self._layout))
        nominal = context.get_discrete_state(self._nominal).value().reshape(-1, 2)
        count = int(context.get_discrete_state(self._count).value()[0])
        rng = np.random.default_rng([self._seed, count])
        updated = nominal
        for _ in range(c.iterations):
            updated, _ = core.Iterate(updated, pose, np.asarray(goal, float), grid, origin, rng)
        twist = updated[0].copy()
        shifted = np.vstack([updated[1:], updated[-1:]])
        discrete_state.set_value(self._nominal, shifted.ravel())
        discrete_state.set_value(self._grid, grid.ravel())
        discrete_state.set_value(self._origin, origin)
        discrete_state.set_value(self._count, [count + 1])
        if np.linalg.norm(goal - pose[:2]) < c.stop_radius:
            return np.zeros(2)
        return twist

    def Grid(self, context: Context) -> tuple[np.ndarray, np.ndarray]:
        """The occupancy grid (cells, cells) and its centre (world), for tests and plots."""
        cells = self.core.cells
        return (context.get_discrete_state(self._grid).value().reshape(cells, cells),
                context.get_discrete_state(self._origin).value())

def AddMppiController(builder: DiagramBuilder, config: Mppi, setup: ControllerSetup
                      ) -> MppiController:
    return builder.AddNamedSystem("mppi", MppiController(config, setup))
