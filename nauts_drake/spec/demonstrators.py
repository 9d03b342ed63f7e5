"""The demonstrators' configs (`nauts_drake.policies`): PRIVILEGED controller blocks.

They play the paper's human expert: they read the scenario's world (terrain types, obstacles,
tall grass) to drive, and their runs say `"privileged": true`. They exist to collect training
data and to bracket results as reference rows, never as a result.
"""

import dataclasses as dc

from nauts_drake.spec.checks import Problem, Problems
from nauts_drake.spec.controllers import POLICY_NAMES, PRECISIONS, SHIPPED_POLICY_MODELS
from nauts_drake.spec.registry import RegisterBlock
from nauts_drake.spec.world import TERRAIN_TYPE_NAMES

SIGHTS = ("all", "camera")
"""`Avoidance.sight`: what a demonstrator's plan knows of the obstacles."""


@dc.dataclass
class Avoidance:
    """What a demonstrator steers around, from the world's true obstacle list (privileged)."""

    trees: bool = True
    logs: bool = True
    rocks: bool = True
    """Whether rocks at least `rock_min_diameter` wide *and* `rock_min_height` tall count as
    obstacles."""
    rock_min_diameter: float = 0.0
    """Metres (a rock's largest horizontal extent)."""
    rock_min_height: float = 0.12
    """Metres above the ground: taller rocks catch the chassis (the Husky's wheels roll over
    lower ones), so every demonstrator steers around them, as a driver would."""
    terrain_types: list[str] = dc.field(default_factory=list)
    """Ground of these types counts as an obstacle (e.g. tall_grass)."""
    margin: float = 0.25
    """Clearance kept beyond the robot's half-width (0.34 m), metres."""
    cell: float = 0.2
    """Planning grid cell, metres."""
    lookahead: float = 1.5
    """The robot steers at the point this far along its planned path, metres."""
    sight: str = "all"
    """What the plan knows of the obstacles: `all` (every one on the map: the demonstrators of
    the benchmark) or `camera` (only those the robot's camera could show now: within
    `sight_range` of the robot and `sight_half_angle` of its heading, the rest of the ground
    taken as free). `camera` makes a teacher whose turns follow from what a learner sees
    (issue 35); it plans on a window around the robot at every step."""
    sight_range: float = 4.0
    """Metres from `base_link` (`sight: camera`)."""
    sight_half_angle: float = 0.57
    """rad either side of the heading (`sight: camera`): half the default camera's horizontal
    field of view (2 atan(tan(0.45) 64 / 48) = 1.14 rad)."""
    sight_near: float = 1.5
    """Metres all around `base_link` that a sighted plan also knows (`sight: camera`): what
    the robot has just passed. Without it the plan steers back into an obstacle the moment
    the swerve turns it out of the sector."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Positive(self, "cell", "lookahead", "sight_range", "sight_half_angle")
        problems.NonNegative(self, "margin", "sight_near")
        problems.InList("sight", self.sight, SIGHTS)
        for k, name in enumerate(self.terrain_types):
            problems.InList(f"terrain_types[{k}]", name, TERRAIN_TYPE_NAMES)
        return problems


class _PursuitChecks:
    """The checks MaxSpeed, ObstacleAvoidance and AdaptiveManeuvers share."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Positive(self, "heading_gain", "max_yaw_rate", "turn_in_place_angle")
        problems.NonNegative(self, "slow_radius")
        if hasattr(self, "speed"):
            problems.Positive(self, "speed")
        return problems


@RegisterBlock("controller", "nauts_drake.policies.demonstrators:AddDemonstrator",
               privileged=True)
@dc.dataclass
class MaxSpeed(_PursuitChecks):
    """Demonstrator (privileged): top speed toward the goal, steering only to hold the heading."""

    period: float = 0.1
    speed: float = 1.0
    """Forward speed, m/s (the Husky's top speed)."""
    heading_gain: float = 2.0
    """Yaw rate per rad of heading error to the path's look-ahead point, 1/s."""
    max_yaw_rate: float = 1.0
    turn_in_place_angle: float = 1.2
    """Above this heading error (rad) it turns in place."""
    slow_radius: float = 1.0
    """Speed ramps down inside this distance to the goal, metres."""
    avoid: Avoidance = dc.field(default_factory=lambda: Avoidance(margin=0.2))


@RegisterBlock("controller", "nauts_drake.policies.demonstrators:AddDemonstrator",
               privileged=True)
@dc.dataclass
class ObstacleAvoidance(_PursuitChecks):
    """Demonstrator (privileged): plans around trees, logs, large rocks and tall grass at a
    moderate speed."""

    period: float = 0.1
    speed: float = 0.6
    """Forward speed on a straight path, m/s (it slows in turns: v = speed * cos(error))."""
    heading_gain: float = 1.5
    max_yaw_rate: float = 1.0
    turn_in_place_angle: float = 1.0
    slow_radius: float = 1.5
    avoid: Avoidance = dc.field(default_factory=lambda: Avoidance(
        rock_min_diameter=0.2, rock_min_height=0.0, terrain_types=["tall_grass"], margin=0.45,
        lookahead=1.2))


@RegisterBlock("controller", "nauts_drake.policies.demonstrators:AddDemonstrator",
               privileged=True, fixed_speed=True)
@dc.dataclass
class MinSteering:
    """Demonstrator (privileged): fixed 0.75 m/s, turning early and smoothly in long arcs."""

    period: float = 0.1
    speed: float = 0.75
    """Fixed forward speed, m/s (also while turning)."""
    heading_gain: float = 0.6
    """Low gain: turns start early and stay gentle, 1/s."""
    max_yaw_rate: float = 0.35
    """rad/s: the tightest arc has a radius of speed / max_yaw_rate (2.1 m)."""
    max_yaw_acceleration: float = 0.5
    """The yaw rate changes by at most this much per second, rad/s^2 (smooth turns)."""
    avoid: Avoidance = dc.field(default_factory=lambda: Avoidance(margin=0.35, lookahead=3.0))

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Positive(self, "speed", "heading_gain", "max_yaw_rate", "max_yaw_acceleration")
        return problems


@dc.dataclass
class TerrainSpeed:
    """The speed `adaptive_maneuvers` drives on one terrain type."""

    type: str = "concrete"
    speed: float = 1.0
    """m/s."""


def _DefaultTerrainSpeeds() -> list[TerrainSpeed]:
    return [TerrainSpeed(name, v) for name, v in (
        ("concrete", 1.0), ("short_grass", 0.9), ("gravel", 0.6), ("medium_rocks", 0.55),
        ("large_rocks", 0.3), ("forest", 0.4), ("leaf_litter", 0.4), ("wood_chips", 0.4),
        ("tall_grass", 0.35))]


@RegisterBlock("controller", "nauts_drake.policies.demonstrators:AddDemonstrator",
               privileged=True)
@dc.dataclass
class AdaptiveManeuvers(_PursuitChecks):
    """Demonstrator (privileged): speed by the terrain ahead (fast on concrete and short grass,
    slower on gravel and medium rocks, slowest on large rocks and forest floor)."""

    period: float = 0.1
    speeds: list[TerrainSpeed] = dc.field(default_factory=_DefaultTerrainSpeeds)
    default_speed: float = 0.5
    """Speed on a type not in `speeds`, m/s."""
    preview: list[float] = dc.field(default_factory=lambda: [0.3, 1.0, 2.0])
    """Distances ahead (m, along the heading) whose terrain types set the speed: the slowest."""
    heading_gain: float = 1.5
    max_yaw_rate: float = 1.0
    turn_in_place_angle: float = 1.2
    slow_radius: float = 1.5
    avoid: Avoidance = dc.field(default_factory=Avoidance)

    def Problems(self) -> list[Problem]:
        problems = Problems(super().Problems())
        problems.Positive(self, "default_speed")
        for k, entry in enumerate(self.speeds):
            problems.InList(f"speeds[{k}].type", entry.type, TERRAIN_TYPE_NAMES)
            problems.Need(entry.speed > 0, f"speeds[{k}].speed",
                          f"must be positive, got {entry.speed}")
        problems.Need(all(d >= 0 for d in self.preview), "preview",
                      f"distances must be >= 0, got {self.preview}")
        return problems


@RegisterBlock("controller", "nauts_drake.policies.demonstrators:AddDemonstrator",
               privileged=True)
@dc.dataclass
class NoBias:
    """Demonstrator (privileged): the other four styles, switched at random and mixed with
    noise ("multiple experts without particular bias")."""

    period: float = 0.1
    segment_duration: list[float] = dc.field(default_factory=lambda: [3.0, 8.0])
    """[min, max] seconds a style is kept before the next (uniform; drawn from the seed)."""
    speed_noise: float = 0.1
    """Std of the noise added to v, m/s."""
    yaw_rate_noise: float = 0.15
    """Std of the noise added to omega, rad/s."""
    noise_period: float = 0.5
    """The noise is held for this long (piecewise constant, then smoothed by the driver), s."""
    max_speed: MaxSpeed = dc.field(default_factory=MaxSpeed)
    obstacle_avoidance: ObstacleAvoidance = dc.field(default_factory=ObstacleAvoidance)
    min_steering: MinSteering = dc.field(default_factory=MinSteering)
    adaptive_maneuvers: AdaptiveManeuvers = dc.field(default_factory=AdaptiveManeuvers)


@dc.dataclass
class TerrainChoice:
    """The demonstrator `OracleSwitch` drives with on one terrain type."""

    type: str = "concrete"
    demonstrator: str = "max_speed"
    """One of `ORACLE_STYLES`."""


ORACLE_STYLES = ("max_speed", "obstacle_avoidance", "min_steering", "adaptive_maneuvers")
"""The demonstrators an oracle can switch between (NoBias, a random mix, is not a style)."""


ORACLE_DEFAULT_CHOICES: tuple[tuple[str, str], ...] = (
    ("concrete", "max_speed"), ("short_grass", "max_speed"), ("gravel", "max_speed"),
    ("medium_rocks", "min_steering"), ("large_rocks", "min_steering"),
    ("forest", "obstacle_avoidance"), ("tall_grass", "obstacle_avoidance"),
    ("leaf_litter", "min_steering"), ("mud", "max_speed"))
"""The best of the four styles per section type in the benchmark's qualification on `dev`
(generator version 3, docs/benchmark.md; NoBias, best on forest there, is not a style, so the
forest gets the best style after it), by ground type: a tall-grass section's band is
tall_grass ground."""


ORACLE_V5_CHOICES: tuple[tuple[str, str], ...] = (
    ("concrete", "max_speed"), ("short_grass", "max_speed"), ("gravel", "obstacle_avoidance"),
    ("medium_rocks", "min_steering"), ("large_rocks", "adaptive_maneuvers"),
    ("forest", "obstacle_avoidance"), ("tall_grass", "obstacle_avoidance"),
    ("leaf_litter", "obstacle_avoidance"), ("mud", "max_speed"))
ORACLE_V5_DEFAULT = "min_steering"
"""Version 5's table: the best of the four styles per section type in version 5's
qualification on `dev` (`DemonstratorOracleChoices` on `results/bench/dev-v5`, which
tests/test_oracle_learned.py checks), and as the default the style with the best mean score
there. Frozen before `test` (the `oracle_v5` rows)."""


GROUND_READINGS = ("map", "sections")
"""How an oracle names the ground at a point (`!OracleSwitch`'s and `!OracleLearned`'s `read`)."""


ORACLE_V5_SCORE_CHOICES: tuple[tuple[str, str], ...] = (
    ("concrete", "max_speed"), ("short_grass", "max_speed"), ("gravel", "obstacle_avoidance"),
    ("medium_rocks", "min_steering"), ("large_rocks", "max_speed"),
    ("forest", "obstacle_avoidance"), ("tall_grass", "obstacle_avoidance"),
    ("leaf_litter", "max_speed"), ("mud", "max_speed"))
"""Version 5's table by the score rule: of every table of the four styles, the one with the
best modelled mean score on version 5's `dev` courses (`DemonstratorOracleChoices(...,
"score")`, which tests/test_oracle_learned.py checks; the `oracle_v5_score` row). It differs
from `ORACLE_V5_CHOICES` on large rocks and leaf litter (MaxSpeed for AdaptiveManeuvers and
ObstacleAvoidance)."""


def _DefaultOracleChoices() -> list[TerrainChoice]:
    return [TerrainChoice(name, style) for name, style in ORACLE_DEFAULT_CHOICES]


@RegisterBlock("controller", "nauts_drake.policies.demonstrators:AddDemonstrator",
               privileged=True)
@dc.dataclass
class OracleSwitch:
    """Reference row (privileged): drives with the demonstrator that does best on the terrain
    type ahead of the robot (from the privileged map), by a table of choices."""

    period: float = 0.1
    choices: list[TerrainChoice] = dc.field(default_factory=_DefaultOracleChoices)
    default: str = "max_speed"
    """The demonstrator on a type the table does not name (the qualification's overall
    best)."""
    preview: float = 1.0
    """The type this far ahead of the robot (m, along `preview_direction`) decides."""
    preview_direction: str = "heading"
    """`heading`: ahead along the robot's yaw. At a border that makes the choice chatter: the
    style chosen steers the robot, which turns the point ahead back over the border (on the
    benchmark the oracle crossed 3 of 7 tall-grass sections). `goal`: ahead along the straight
    line to the goal, which the steering does not swing."""
    switch: str = "ahead"
    """`ahead`: the style the table names for the ground `preview` m ahead (versions 3 and 4's
    oracle). `slower`: of the styles named for the ground under the robot and for the ground
    ahead, the one that drives slower there (each style's own speed on its ground), so the robot
    slows before it enters a type and speeds up only once it has left one. With `ahead`, a
    strip of the base's short grass at a section's end (edge noise) names MaxSpeed a metre
    before the robot is off a washboard (docs/benchmark.md)."""
    read: str = "map"
    """What names the ground at a point. `map`: the terrain type there (the privileged map;
    every oracle row before `oracle_v5_sections`). `sections`: the type of the course section
    at the point's station along the route (the scenario's `sections`), the key of the
    per-section tables the choices come from. The map names the ground a section is not: its
    edge noise, and beside a tall-grass band the short grass the robot detours over, where
    ObstacleAvoidance steering for the band's open side and MaxSpeed steering for the goal
    took turns (docs/benchmark.md)."""
    max_speed: MaxSpeed = dc.field(default_factory=MaxSpeed)
    obstacle_avoidance: ObstacleAvoidance = dc.field(default_factory=ObstacleAvoidance)
    min_steering: MinSteering = dc.field(default_factory=MinSteering)
    adaptive_maneuvers: AdaptiveManeuvers = dc.field(default_factory=AdaptiveManeuvers)

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.OneOf(self, "default", ORACLE_STYLES)
        problems.OneOf(self, "preview_direction", ("heading", "goal"))
        problems.OneOf(self, "switch", ("ahead", "slower"))
        problems.OneOf(self, "read", GROUND_READINGS)
        problems.NonNegative(self, "preview")
        for k, choice in enumerate(self.choices):
            problems.InList(f"choices[{k}].demonstrator", choice.demonstrator, ORACLE_STYLES)
            problems.InList(f"choices[{k}].type", choice.type, TERRAIN_TYPE_NAMES)
        return problems


LEARNED_ORACLE_TABLE = "models/policies/oracle_learned.npz"
"""The shipped models' learned-oracle table (`nauts-drake bench oracle-table`, from `dev`)."""


@RegisterBlock("controller", "nauts_drake.policies.oracle_learned:AddOracleLearned",
               privileged=True, reads_camera=True)
@dc.dataclass
class OracleLearned:
    """Reference row (privileged): follows the forecast of the learned policy that did best
    alone on the section type just ahead (from the privileged map), by a table written from
    `dev` (issue 36: the ceiling of negotiation among the learned parts).

    nauts_drake.policies.oracle_learned builds it: the policies' forecasts as NAUTS makes them
    (`nauts.predictors`), a switch by the ground ahead instead of the negotiator, NAUTS's plan
    follower. With one policy named for every type it drives as `alone_<policy>` does."""

    policies: list[str] = dc.field(default_factory=lambda: list(SHIPPED_POLICY_MODELS))
    """The learned policies' model files, each a different policy of the table's five."""
    table: str = LEARNED_ORACLE_TABLE
    """The table (nauts_drake.evaluation.oracle_table): refused unless written from `dev`
    records of these same model files."""
    preview: float = 1.0
    """The type this far ahead of the robot (m, along `preview_direction`) decides."""
    preview_direction: str = "goal"
    """`goal` (ahead along the straight line to the goal, which the steering does not swing, so
    the choice does not chatter at a border as `heading` makes it; docs/benchmark.md) or
    `heading` (along the estimated yaw, as `!OracleSwitch` does by default)."""
    horizon: int = 9
    """T, steps forecast; must match the model files."""
    dt: float = 0.2
    """Forecast step and predictor period, seconds; must match the model files."""
    period: float = 0.05
    """Plan-follower update period, seconds."""
    precision: str = "float32"
    """Floating point of the forecasts' kernel (as `!Nauts`'s `precision`)."""
    read: str = "map"
    """What names the ground ahead: `map` (the terrain type there) or `sections` (the type of
    the course section there), as `!OracleSwitch`'s `read`."""

    def ModelFields(self) -> list[str]:
        return ["policies", "table"]

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.OneOf(self, "preview_direction", ("heading", "goal"))
        problems.OneOf(self, "read", GROUND_READINGS)
        problems.OneOf(self, "precision", PRECISIONS)
        problems.NonNegative(self, "preview")
        problems.Positive(self, "dt", "period")
        problems.Need(self.horizon >= 1, "horizon", f"must be >= 1, got {self.horizon}")
        problems.Need(len(self.policies) >= 1, "policies", "must name at least one model file")
        return problems


DAGGER_TEACHERS = POLICY_NAMES
"""The demonstrators a DAgger episode can take as its teacher (by tag)."""


@RegisterBlock("controller", "nauts_drake.policies.dagger:AddDagger", privileged=True,
               reads_camera=True)
@dc.dataclass
class Dagger:
    """DAgger's driver (privileged): a learned policy alone and its demonstrator, the teacher
    driving a seeded share `beta` of the episode's segments, the learner the rest.

    nauts_drake.policies.dagger builds it; the DAgger collection (`nauts-drake collect
    --learner`) forks the simulation at each labelled state and lets the teacher drive the
    fork, for the labels (docs/prediction.md, "Closed-loop imitation")."""

    learner: str = "models/policies/MaxSpeed.npz"
    """The learned policy's model file (driven as `!Nauts {policies: [learner]}`)."""
    teacher: str = "MaxSpeed"
    """The demonstrator's tag (one of `DAGGER_TEACHERS`), with its default settings."""
    beta: float = 0.0
    """Share of segments the teacher drives (0: the learner alone, as in DAgger's later
    rounds; 1: the teacher alone, its own demonstration)."""
    segment: float = 2.0
    """Seconds one driver keeps the wheel before the next seeded draw (switching every tick
    would make a rate-limited teacher and a learner fight)."""
    teacher_sight: str = "all"
    """The teacher's `Avoidance.sight` (one of `SIGHTS`; `camera`: a teacher whose turns follow
    from what the learner's camera shows)."""

    def ModelFields(self) -> list[str]:
        return ["learner"]

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.OneOf(self, "teacher", DAGGER_TEACHERS)
        problems.OneOf(self, "teacher_sight", SIGHTS)
        problems.Positive(self, "segment")
        problems.Need(0.0 <= self.beta <= 1.0, "beta", f"must lie in [0, 1], got {self.beta}")
        return problems


def WithSight(config, sight: str):
    """A copy of demonstrator `config` whose plans (its own and, for NoBias and OracleSwitch,
    every style's) know the obstacles by `sight` (`Avoidance.sight`); other configs as they
    are."""
    if sight not in SIGHTS:
        raise ValueError(f"sight {sight!r}: one of {', '.join(SIGHTS)}")
    if not dc.is_dataclass(config):
        return config
    changes = {}
    for field in dc.fields(config):
        value = getattr(config, field.name)
        if isinstance(value, Avoidance):
            changes[field.name] = dc.replace(value, sight=sight)
        elif isinstance(value, (MaxSpeed, ObstacleAvoidance, MinSteering, AdaptiveManeuvers)):
            changes[field.name] = WithSight(value, sight)
    return dc.replace(config, **changes)
