"""The baselines' configs: MPPI, TRAL, BADGR and LaND as controller blocks.

Each is built by its package in `nauts_drake.baselines` and honours the same port contract as
NAUTS; each config checks its own ranges (`Problems`).
"""

import dataclasses as dc

from nauts_drake.spec.checks import Problem, Problems
from nauts_drake.spec.registry import RegisterBlock


@RegisterBlock("controller", "nauts_drake.baselines.mppi.controller:AddMppiController",
               reads_camera=True)
@dc.dataclass
class Mppi:
    """MPPI: sampled command sequences, unicycle rollouts, a depth-built obstacle map.

    Williams et al. 2016 (nauts_drake.baselines.mppi). Sample count and temperature after Nav2's
    MPPI defaults (about 1000-2000 samples); the horizon is 2.5 s in 0.1 s steps, one per
    control period."""

    period: float = 0.1
    """Control update period, seconds."""
    samples: int = 1000
    """K, sampled sequences per iteration."""
    horizon_steps: int = 25
    """H, steps per sequence."""
    step: float = 0.1
    """Rollout step, seconds (the control period: the nominal shifts by one step per update)."""
    iterations: int = 1
    """MPPI iterations per control update."""
    temperature: float = 0.3
    """lambda of the path-integral weights, in cost units."""
    noise: list[float] = dc.field(default_factory=lambda: [0.3, 0.8])
    """Sampling std of [v, omega], m/s and rad/s."""
    max_speed: float = 1.0
    """Command limits: v in [min_speed, max_speed] m/s, |omega| <= max_yaw_rate rad/s."""
    min_speed: float = -0.2
    max_yaw_rate: float = 1.5
    goal_weight: float = 1.0
    """Weight of the mean distance to the goal over the horizon (1/m)."""
    terminal_weight: float = 2.0
    """Weight of the final distance to the goal (1/m)."""
    obstacle_weight: float = 50.0
    """Cost of each step spent in an occupied (inflated) cell."""
    control_weight: float = 0.05
    """Weight of the commands' squared magnitude, per second."""
    reverse_weight: float = 2.0
    """Weight of backward speed, per (m/s) second."""
    heading_weight: float = 1.0
    """Weight of the heading error at the horizon's end beyond `heading_free`, per radian: the
    angle between the robot's yaw and the bearing from its end position to the goal (none
    within `stop_radius` + 1 m of the goal). The 2.5 s horizon cannot see that turning round
    pays (a half turn at the top yaw rate takes 2.1 s of it), so with a goal behind the robot
    the distance terms alone keep it creeping backwards. 0: no heading term, Williams et al.'s
    cost."""
    heading_free: float = 1.5707963267948966
    """Heading errors up to this are free, rad (pi/2: only a goal behind the robot is charged,
    so the cost-to-go's detours around obstacles are not pulled straight)."""
    max_slope: float = 1.5
    """A depth cell rising from the one below it in the image more steeply than this (rise over
    run; 1.5 is about 56 degrees) is an obstacle."""
    min_step: float = 0.06
    """... and by more than this, m (smaller steps are bumps the Husky drives over)."""
    max_range: float = 6.0
    """Depth points farther than this (horizontal, m) are ignored (block-averaged depth is
    coarse far away)."""
    inflation: float = 0.5
    """Obstacle cells are inflated by this radius, m (the Husky's half width plus a margin)."""
    goal_cost: str = "cost_to_go"
    """cost_to_go (path length around the obstacles seen so far) or euclidean."""
    cost_to_go_pool: int = 2
    """The cost-to-go is computed on the grid coarsened by this factor (0.5 m cells)."""
    grid_resolution: float = 0.25
    """Obstacle grid cell, m."""
    grid_size: float = 80.0
    """Obstacle grid side, m (centred midway between the start and the goal)."""
    stop_radius: float = 0.3
    """Within this distance of the goal the block commands zero twist, m."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Need(self.samples >= 2, "samples", f"must be >= 2, got {self.samples}")
        problems.NonNegative(self, "heading_weight", "heading_free")
        problems.Positive(self, "step", "temperature", "grid_resolution", "grid_size",
                          "max_speed")
        problems.Need(self.horizon_steps >= 1, "horizon_steps",
                      f"must be >= 1, got {self.horizon_steps}")
        problems.Need(self.iterations >= 1, "iterations",
                      f"must be >= 1, got {self.iterations}")
        problems.Need(len(self.noise) == 2 and min(self.noise) >= 0, "noise",
                      f"must be [std v, std omega] >= 0, got {self.noise}")
        problems.Need(self.min_speed < self.max_speed, "min_speed",
                      f"must be below max_speed ({self.max_speed}), got {self.min_speed}")
        problems.Need(self.goal_cost in ("cost_to_go", "euclidean"), "goal_cost",
                      f"must be cost_to_go or euclidean, got {self.goal_cost!r}")
        problems.Need(self.cost_to_go_pool >= 1, "cost_to_go_pool",
                      f"must be >= 1, got {self.cost_to_go_pool}")
        problems.Need(self.grid_size / max(self.grid_resolution, 1e-9) <= 1000, "grid_size",
                      f"grid_size / grid_resolution must be <= 1000 cells a side, got "
                      f"{self.grid_size} / {self.grid_resolution}")
        return problems


@RegisterBlock("controller", "nauts_drake.baselines.tral.controller:AddTralController",
               reads_camera=True)
@dc.dataclass
class Tral:
    """TRAL: terrain features -> learned speed and steering gain, heading for the goal.

    After Siva et al. 2019, simplified (nauts_drake.baselines.tral); the model from
    `nauts-drake train-baseline tral`."""

    model: str = "models/baselines/tral.npz"
    """The TRAL model file (absolute, or relative: see nauts_drake.shipped.ModelPathResolver)."""
    period: float = 0.1
    """Control update period, seconds."""
    min_speed: float = 0.2
    """The learned speed is clipped to [min_speed, max_speed], m/s."""
    max_speed: float = 1.0
    min_gain: float = 0.3
    """The learned steering gain is clipped to [min_gain, max_gain], (rad/s) per rad."""
    max_gain: float = 3.0
    turn_in_place_angle: float = 1.2
    """Above this heading error (rad) the block turns in place."""
    stop_radius: float = 0.3
    """Within this distance of the goal the block commands zero twist, m."""

    def ModelFields(self) -> list[str]:
        return ["model"]


@dc.dataclass
class LearnedPlanner:
    """The settings BADGR and LaND share: a learned event predictor costing command sequences
    sampled at a fixed speed (nauts_drake.baselines.events). Not a block itself."""

    model: str = ""
    """The model file (absolute, or relative: see nauts_drake.shipped.ModelPathResolver)."""
    period: float = 0.2
    """Control update period, seconds (one step of the predictor: the nominal shifts by one)."""
    speed: float = 0.8
    """The fixed forward speed, m/s (BADGR's and LaND's setting)."""
    horizon: int = 8
    """H, steps of the candidate command sequences (the model's horizon)."""
    step: float = 0.2
    """Seconds per step (the training data's)."""
    samples: int = 256
    """K, candidate sequences per update."""
    steering_noise: float = 0.6
    """Sampling std of omega, rad/s."""
    max_yaw_rate: float = 1.2
    """|omega| limit, rad/s."""
    temperature: float = 0.3
    """lambda of the path-integral weights, in cost units."""
    event_weight: float = 5.0
    """Weight of the summed predicted event probability."""
    goal_weight: float = 2.0
    """Weight of the final position's angle to the goal (/ pi)."""
    goal_from: str = "kinematics"
    """The final position for the goal term: kinematics (the unicycle rollout) or model (the
    learned position head, BADGR's own choice; it steers poorly here: docs/baselines.md)."""
    stop_radius: float = 0.3
    """Within this distance of the goal the block commands zero twist, m."""

    def ModelFields(self) -> list[str]:
        return ["model"] if self.model else []

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Need(self.goal_from in ("kinematics", "model"), "goal_from",
                      f"must be kinematics or model, got {self.goal_from!r}")
        problems.Need(self.samples >= 2 and self.horizon >= 1, "samples",
                      f"need samples >= 2 and horizon >= 1, got {self.samples}, "
                      f"{self.horizon}")
        return problems


@RegisterBlock("controller", "nauts_drake.baselines.badgr.controller:AddBadgrController",
               fixed_speed=True, reads_camera=True)
@dc.dataclass
class Badgr(LearnedPlanner):
    """BADGR: predicted collision and bumpiness per command sequence, fixed speed.

    After Kahn et al. 2021 (nauts_drake.baselines.badgr); the model from `nauts-drake
    train-baseline badgr`."""

    model: str = "models/baselines/badgr.npz"
    """The BADGR model file (absolute, or relative: see nauts_drake.shipped.ModelPathResolver)."""
    bump_weight: float = 0.2
    """Weight of the summed predicted bumpiness (standardized)."""
    goal_weight: float = 10.0
    """Weight of the final position's angle to the goal (/ pi). 10, not the shared 2: the best
    of 2, 3, 5 and 10 on the benchmark's `dev` suite (8, 17, 21 and 26 of 30 reached; at 2 it
    stuck and timed out, wandering where its model saw risk everywhere; docs/baselines.md,
    "Tuning on `dev`")."""


@RegisterBlock("controller", "nauts_drake.baselines.land.controller:AddLandController",
               fixed_speed=True, reads_camera=True)
@dc.dataclass
class Land(LearnedPlanner):
    """LaND: predicted disengagement per command sequence, fixed speed.

    After Kahn et al. 2021 (nauts_drake.baselines.land); the model from `nauts-drake
    train-baseline land`."""

    model: str = "models/baselines/land.npz"
    """The LaND model file (absolute, or relative: see nauts_drake.shipped.ModelPathResolver)."""
    goal_weight: float = 3.0
    """Weight of the final position's angle to the goal (/ pi). 3, not the shared 2: at 2 LaND
    wandered to the time limit on 6 of `rough_goto`'s seeds 1-10; at 3 it reaches all ten and,
    at event weight 5, still steers around a trunk on its line, which at goal weight 5 it no
    longer does (docs/baselines.md, "Baselines at full strength"). At the tuned event weight 1
    it drives into that trunk (the trunk test holds it at 5)."""
    event_weight: float = 1.0
    """Weight of the summed predicted disengagement probability. 1, not the shared 5: the best
    of 0, 1, 2, 5 and 10 on the benchmark's `dev` suite (23 of 30 reached at 1; at 5, 10 of
    30, stopping against trunks; at 0, the model unused, 20 of 30 and half the forest sections
    it entered; docs/baselines.md, "Tuning on `dev`")."""
