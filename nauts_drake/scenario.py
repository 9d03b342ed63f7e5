"""The diagram YAML schema: the shared vocabulary of every block's configuration.

A diagram spec (`diagrams/*.yaml`) is one `DiagramSpec`. Blocks that can be swapped are tagged
variants: the YAML names the block by its class, e.g. `controller: !GoToGoal {cruise_speed: 0.8}`
or `terrain: !RoughTerrain {...}`; the builder in `nauts_drake.diagram` maps each tag to its
system. Drake's own config structs (`MultibodyPlantConfig`, `SimulatorConfig`) are used as they
are. `LoadDiagramSpec` checks every field against this schema first, so a wrong field is reported
with the file, line and dotted field name.

Units: SI throughout (metres, seconds, radians, m/s, rad/s); world frame W with z up.
"""


import copy as copy_module
import dataclasses as dc
import math
from pathlib import Path
from typing import Any

from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from nauts_drake.blocks import ConfigUnion, EntryFromTag, RegisterBlock, UnknownBlockError
from nauts_drake.schema_check import (
    ApplyOverrides,
    CheckAgainstSchema,
    DumpDocument,
    FieldLocations,
    Overrides,
    ReadYamlDocument,
    SpecError,
)

# --- Terrain --------------------------------------------------------------------------------

@RegisterBlock("terrain", "nauts_drake.world.world:AddUniformWorld")
@dc.dataclass
class FlatTerrain:
    """A flat square of ground at z = 0 (still a rigid-hydroelastic mesh)."""

    size_x: float = 40.0
    """Extent along world x, metres (centred on `center`)."""
    size_y: float = 40.0
    """Extent along world y, metres."""
    center: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    """Centre of the patch in the world frame [x, y], metres."""
    friction: float = 0.8
    """Coulomb friction coefficient (static = dynamic) of the ground."""
    color: list[float] = dc.field(default_factory=lambda: [0.55, 0.55, 0.52, 1.0])
    """Diffuse RGBA of the ground."""
    terrain_type: str = "concrete"
    """What `terrain_type_at` reports everywhere (a label: friction and colour come from here)."""


@RegisterBlock("terrain", "nauts_drake.world.world:AddUniformWorld")
@dc.dataclass
class RoughTerrain:
    """A seeded random heightfield: a sum of sinusoidal bumps over a band of wavelengths.

    The field is scaled so that its largest |height| over the patch equals `bump_amplitude`.
    Heights ramp to zero within `flat_radius_start` of `flat_center` so the robot starts level.
    """

    size_x: float = 30.0
    size_y: float = 20.0
    center: list[float] = dc.field(default_factory=lambda: [7.5, 0.0])
    resolution: float = 0.2
    """Grid spacing of the mesh, metres (triangle count = 2 * (size_x/res) * (size_y/res))."""
    bump_amplitude: float = 0.12
    """Largest |height| of the bumps, metres."""
    wavelengths: list[float] = dc.field(default_factory=lambda: [1.5, 3.0, 6.0])
    """Wavelengths of the bump components, metres; shorter ones get proportionally less height."""
    components_per_wavelength: int = 6
    """Random directions (and phases) summed per wavelength."""
    flat_center: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    flat_radius: float = 1.0
    """Heights fade to zero inside this radius around `flat_center` (the start pose), metres."""
    friction: float = 0.8
    color: list[float] = dc.field(default_factory=lambda: [0.42, 0.36, 0.26, 1.0])
    terrain_type: str = "medium_rocks"
    """What `terrain_type_at` reports everywhere (a label: friction and colour come from here)."""


@dc.dataclass
class TerrainPatch:
    """A region of one terrain type in a `PatchworkTerrain`: a rectangle or an ellipse.

    Every draw is seeded by the scenario seed: the centre, extents and yaw get uniform jitter, and
    the border gets a smooth random wobble, so one seed gives one layout. With `count` > 1 the
    patch is drawn that many times, each copy with its own jitter (a scatter of patches: use a
    large `center_jitter`). Later patches cover earlier ones.
    """

    type: str = "short_grass"
    """Terrain type name (`nauts_drake.world.terrain_types.TERRAIN_TYPES`)."""
    shape: str = "rectangle"
    """"rectangle" or "ellipse"."""
    center: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    """Nominal centre [x, y] in the world frame, metres."""
    size: list[float] = dc.field(default_factory=lambda: [4.0, 4.0])
    """Nominal full extents [along the patch's x, along its y], metres (before `yaw`)."""
    yaw: float = 0.0
    """Rotation of the patch about world z, radians."""
    center_jitter: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    """The centre moves by a uniform draw in [-j, j] along world x and y, metres."""
    size_jitter: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    """Each extent changes by a uniform draw in [-j, j], metres."""
    yaw_jitter: float = 0.0
    """The yaw changes by a uniform draw in [-j, j], radians."""
    edge_noise: float = 0.0
    """Amplitude of the smooth random wobble of the border (about 2 m long waves), metres."""
    count: int = 1
    """Number of copies drawn (each with its own jitter)."""


@dc.dataclass
class RockField:
    """Rigid rocks scattered over the ground of one terrain type.

    Each rock is an ellipsoid welded to the world (rigid hydroelastic, so the compliant wheels and
    chassis touch it; it does not touch the terrain), partly buried. "Diameter" is the rock's
    largest horizontal extent; its height is 0.6-0.9 of that.
    """

    ground: str = "medium_rocks"
    """Terrain type whose ground the rocks are scattered over (YAML reads a key `on` as true,
    hence the name)."""
    density: float = 0.5
    """Rocks per square metre of that ground (the count is rounded from density x area)."""
    diameter: list[float] = dc.field(default_factory=lambda: [0.10, 0.20])
    """[min, max] diameter, metres (uniform)."""
    buried: float = 0.35
    """Fraction of each rock's height below the ground."""
    inset: float = 0.0
    """Rocks keep at least this far inside the area of `ground` (e.g. deep inside tall grass), m."""
    min_spacing: float = 0.3
    """Smallest centre-to-centre distance between rocks of this field, metres."""


@dc.dataclass
class TreeField:
    """Static trees (world-welded trunks; the canopy is drawn for illustration only)."""

    ground: str = "forest"
    density: float = 0.04
    """Trees per square metre of the `ground` type."""
    trunk_radius: list[float] = dc.field(default_factory=lambda: [0.10, 0.25])
    """[min, max] trunk radius, metres."""
    height: list[float] = dc.field(default_factory=lambda: [5.0, 9.0])
    """[min, max] tree height, metres."""
    min_spacing: float = 2.2
    """Smallest distance between trunk centres (keeps gaps the 0.67 m wide robot fits), m."""
    look: str = "bark_brown"
    """Bark texture: "bark_brown" (training forest) or "bark_birch" (unseen forest)."""


@dc.dataclass
class LogField:
    """Fallen logs: horizontal cylinders welded to the world, partly sunk into the ground."""

    ground: str = "forest"
    density: float = 0.01
    """Logs per square metre of the `ground` type."""
    length: list[float] = dc.field(default_factory=lambda: [1.5, 3.0])
    radius: list[float] = dc.field(default_factory=lambda: [0.08, 0.15])
    buried: float = 0.3
    """Fraction of the diameter below the ground."""
    look: str = "log_brown"
    """Texture: "log_brown" or "log_mossy"."""


@dc.dataclass
class BranchField:
    """Light fallen branches: soft (compliant hydroelastic) boxes welded to the world that a
    wheel presses flat as it rolls over, or, with `free: true`, free bodies the robot can push
    (each costs about as much contact work as a wheel: see `nauts_drake.world.obstacles`)."""

    ground: str = "leaf_litter"
    density: float = 0.05
    """Branches per square metre of the `ground` type."""
    length: list[float] = dc.field(default_factory=lambda: [0.6, 1.4])
    thickness: list[float] = dc.field(default_factory=lambda: [0.025, 0.05])
    """[min, max] side of the square cross-section, metres."""
    wood_density: float = 500.0
    """kg/m^3 (a 1 m x 4 cm branch weighs 0.8 kg); used by free branches."""
    free: bool = False


@dc.dataclass
class TallGrassField:
    """Deformable tall grass over the ground of one terrain type (see `nauts_drake.world.grass`).

    The grass is made of tufts (clumps of blades around one base). Each tuft bends as a
    spring-damped rod when the robot's hull pushes it and springs back after; it pushes back on
    the robot. Tufts are drawn for the camera and for recordings; they have no collision
    geometry (the contact with the hull is computed by the grass system).
    """

    ground: str = "tall_grass"
    density: float = 2.5
    """Tufts per square metre."""
    blades_per_tuft: int = 24
    height: list[float] = dc.field(default_factory=lambda: [0.6, 1.2])
    """[min, max] tuft height, metres."""
    tuft_radius: float = 0.25
    """Blades stand within this radius of the tuft's base, metres."""
    blade_width: float = 0.055
    """Width of a blade at its foot, metres (blades taper to 40% of it at the top)."""
    stiffness: float = 48.0
    """Bending stiffness of one tuft about its base, N*m/rad (up to `yield_angle`); at the
    default heights a band resists a robot pushing through with about 0.36 x stiffness x
    density newtons on average (about 43 N with the defaults)."""
    yield_angle: float = 0.5
    """Past this bend (rad) the blades buckle: the moment falls linearly to 20% of its peak at
    twice this angle and stays there."""
    natural_frequency: float = 4.0
    """Spring-back natural frequency of a free tuft, rad/s."""
    damping_ratio: float = 0.7
    """Spring-back damping ratio."""
    update_period: float = 0.02
    """Period of the grass system's update (bending, forces, drawn poses), seconds."""
    cell_size: float = 3.0
    """Resting grass is drawn as one merged mesh per cell of this size, metres."""
    wake_margin: float = 0.5
    """A cell is drawn tuft by tuft while one of its tufts is bent, still moving, or within this
    distance ahead of or beside the hull, metres."""
    max_awake_tufts: int = 80
    """Size of the pool of individually drawn tufts. Every drawn grass object costs about 4 us
    per plant step once a camera renders the scene (measured), so this bounds the cost."""


@RegisterBlock("terrain", "nauts_drake.world.world:AddPatchworkWorld")
@dc.dataclass
class PatchworkTerrain:
    """Ground composed of typed patches, plus the objects scattered over them.

    The ground is one heightfield (an open triangle mesh, as for `RoughTerrain`): the `base` type
    everywhere, covered by `patches` in order. Each triangle takes the type at its centroid; the
    triangles of one type form one rigid-hydroelastic collision mesh with that type's friction,
    and `terrain_type_at(x, y)` answers from the same triangles. Heights blend the bump spectra
    of the types (borders smoothed over about `blend` metres) plus a gentle `relief`, and fade to
    level inside `flat_radius` of `flat_center`. No object is placed within `keep_clear` of the
    scenario's start or goal. Everything random is drawn from the scenario seed alone.
    """

    size_x: float = 30.0
    size_y: float = 20.0
    center: list[float] = dc.field(default_factory=lambda: [10.0, 0.0])
    resolution: float = 0.2
    """Grid spacing of the ground mesh, metres."""
    base: str = "short_grass"
    """Terrain type wherever no patch lies."""
    patches: list[TerrainPatch] = dc.field(default_factory=list)
    blend: float = 0.4
    """Width over which the bump spectra of neighbouring types blend, metres."""
    relief: float = 0.0
    """Largest |height| of the gentle large-scale undulation, metres."""
    relief_wavelength: float = 15.0
    """Typical wavelength of that undulation, metres."""
    flat_center: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    flat_radius: float = 1.0
    keep_clear: float = 1.5
    """No object centre within this distance of the start or the goal (or of the robot's
    footprint at the start), metres."""
    rocks: list[RockField] = dc.field(default_factory=list)
    trees: list[TreeField] = dc.field(default_factory=list)
    logs: list[LogField] = dc.field(default_factory=list)
    branches: list[BranchField] = dc.field(default_factory=list)
    grass: list[TallGrassField] = dc.field(default_factory=list)


TerrainConfig = ConfigUnion("terrain")
"""Tagged variant in the diagram YAML: `terrain: !FlatTerrain {}`, `!RoughTerrain {...}` or
`!PatchworkTerrain {...}` (the scenarios in diagrams/ use the last)."""


# --- Scenario -------------------------------------------------------------------------------


@dc.dataclass
class ScenarioConfig:
    """Where the robot starts, where it must go, and what decides the random world."""

    terrain: TerrainConfig = dc.field(default_factory=RoughTerrain)
    start: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Start pose [x, y, yaw] in the world frame (m, m, rad); z comes from the terrain."""
    goal: list[float] = dc.field(default_factory=lambda: [15.0, 0.0])
    """Goal [x, y] in the world frame, metres."""
    goal_radius: float = 1.0
    """The goal counts as reached within this planar distance, metres."""
    time_limit: float = 60.0
    """A trial that has not reached the goal by then fails with "timeout", seconds."""
    seed: int = 0
    """The one seed that decides the random world (terrain, later grass, rocks and noise)."""


# --- Controller blocks (all honour the port contract in nauts_drake.control.contract) --------


@RegisterBlock("controller", "nauts_drake.control.go_to_goal:AddGoToGoalController")
@dc.dataclass
class GoToGoal:
    """Heading-proportional pursuit of the goal, using only `estimated_state` and `goal`."""

    period: float = 0.1
    """Control update period, seconds."""
    cruise_speed: float = 0.8
    """Forward speed far from the goal when heading straight at it, m/s."""
    heading_gain: float = 1.5
    """omega = heading_gain * heading error (rad/s per rad), then clipped."""
    max_yaw_rate: float = 1.0
    """Clip on the commanded yaw rate, rad/s."""
    turn_in_place_angle: float = 1.2
    """Above this |heading error| (rad) the block turns in place (v = 0)."""
    slow_radius: float = 2.0
    """Speed ramps down linearly inside this distance to the goal, metres."""
    min_speed: float = 0.2
    """Speed floor while approaching (so the robot does not stall before the goal), m/s."""
    stop_radius: float = 0.3
    """Within this distance of the goal the block commands zero twist, metres."""


SHIPPED_POLICY_MODELS = [f"models/policies/{name}.npz" for name in (
    "MaxSpeed", "ObstacleAvoidance", "MinSteering", "AdaptiveManeuvers", "NoBias")]


@RegisterBlock("controller", "nauts_drake.control.nauts:AddNautsController")
@dc.dataclass
class Nauts:
    """NAUTS: per-policy GP forecasts, negotiated weights, the blended plan followed.

    nauts_drake.control.nauts builds it: one GP predictor per policy model, the negotiator, the
    plan follower. Paper defaults where the paper gives them."""

    policies: list[str] = dc.field(default_factory=lambda: list(SHIPPED_POLICY_MODELS))
    """Policy model files (absolute, or relative to the working directory or the project)."""
    objective: str = "paper"
    """paper | paper_normalize | hedge | simplex_qp | terrain_softmax
    (nauts_drake.negotiation.objectives). The default is the ablation's best by fewest
    failures, then time, over both test scenarios (docs/nauts.md): the paper's own setting.
    `objective: hedge, regret: progress` is the one that adapts to the terrain."""
    regret: str = "paper"
    """Eq. 2 variant: paper | progress | uncertainty | progress_uncertainty."""
    horizon: int = 9
    """T, steps forecast (paper: 9); must match the model files."""
    dt: float = 0.2
    """Forecast step and predictor period, seconds (paper: 5 Hz); must match the models."""
    negotiation_period: float = 0.2
    """Seconds between negotiations of the weights (paper: about 4 s)."""
    period: float = 0.05
    """Plan-follower update period, seconds."""
    lambda3: float = 1.0
    """paper objectives: weight of the regret fit (paper: 1)."""
    lambda4: float = 0.1
    """paper objectives: weight of the exploration norm (paper: 0.1)."""
    discount: float = 0.8
    """Discount of the excess regret over the horizon (hedge, simplex_qp, terrain_softmax)."""
    temperature: float = 0.5
    """hedge: tau as a fraction of the excess-regret spread."""
    uniform_mix: float = 0.05
    """hedge: share spread uniformly after each step."""
    mu: float = 1.0
    """simplex_qp: pull toward uniform weights, a multiple of the excess-regret spread."""
    w_min: float = 0.02
    """simplex_qp: floor of every weight."""
    learning_rate: float = 5.0
    """terrain_softmax: mirror-descent step."""
    angle_cap: float = 10.0
    """Eq. 2: cap of the angle term."""
    progress_weight: float = 40.0
    """Eq. 2 progress variants: weight of the progress shortfall (a fraction of the horizon's
    reach). 40 puts being a whole horizon behind on the scale of Eq. 2's effort term, which
    reaches 36 (m/s)^2 at k = T = 9 for 1 m/s; at 1 the effort term decides alone and the
    slowest policy always wins (docs/nauts.md)."""
    uncertainty_weight: float = 1.0
    """Eq. 2 uncertainty variants: weight of the planar variance, 1/m^2."""


@RegisterBlock("controller", "nauts_drake.control.mppi:AddMppiController")
@dc.dataclass
class Mppi:
    """MPPI: sampled command sequences, unicycle rollouts, a depth-built obstacle map.

    Williams et al. 2016 (nauts_drake.control.mppi). Sample count and temperature after Nav2's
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


@RegisterBlock("controller", "nauts_drake.control.tral:AddTralController")
@dc.dataclass
class Tral:
    """TRAL: terrain features -> learned speed and steering gain, heading for the goal.

    After Siva et al. 2019, simplified (nauts_drake.control.tral); the model from
    `nauts-drake train-baseline tral`."""

    model: str = "models/baselines/tral.npz"
    """The TRAL model file (absolute, or relative to the working directory or the project)."""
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


@dc.dataclass
class LearnedPlanner:
    """The settings BADGR and LaND share: a learned event predictor costing command sequences
    sampled at a fixed speed (nauts_drake.control.badgr). Not a block itself."""

    model: str = ""
    """The model file (absolute, or relative to the working directory or the project)."""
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


@RegisterBlock("controller", "nauts_drake.control.badgr:AddBadgrController", fixed_speed=True)
@dc.dataclass
class Badgr(LearnedPlanner):
    """BADGR: predicted collision and bumpiness per command sequence, fixed speed.

    After Kahn et al. 2021 (nauts_drake.control.badgr); the model from `nauts-drake
    train-baseline badgr`."""

    model: str = "models/baselines/badgr.npz"
    """The BADGR model file (absolute, or relative to the working directory or the project)."""
    bump_weight: float = 0.2
    """Weight of the summed predicted bumpiness (standardized)."""


@RegisterBlock("controller", "nauts_drake.control.badgr:AddLandController", fixed_speed=True)
@dc.dataclass
class Land(LearnedPlanner):
    """LaND: predicted disengagement per command sequence, fixed speed.

    After Kahn et al. 2021 (nauts_drake.control.badgr); the model from `nauts-drake
    train-baseline land`."""

    model: str = "models/baselines/land.npz"
    """The LaND model file (absolute, or relative to the working directory or the project)."""


@RegisterBlock("controller", "nauts_drake.control.random_explorer:AddRandomExplorer",
               fixed_speed=True)
@dc.dataclass
class RandomExplorer:
    """Random steering at a fixed speed: BADGR's data-collection policy (not a controller to
    compare; nauts_drake.control.random_explorer)."""

    period: float = 0.1
    """Control update period, seconds."""
    speed: float = 0.8
    """The fixed forward speed, m/s."""
    max_yaw_rate: float = 1.0
    """Random yaw rates are drawn in +-max_yaw_rate, rad/s."""
    segment: list[float] = dc.field(default_factory=lambda: [1.0, 3.0])
    """Each yaw rate is held for a duration drawn in [min, max], seconds."""
    goal_bias: float = 0.3
    """Probability that a draw turns toward the goal instead."""


@dc.dataclass
class TwistSegment:
    """One piece of a scripted twist sequence: hold [v, omega] for `duration` seconds."""

    duration: float = 1.0
    v: float = 0.0
    omega: float = 0.0


@RegisterBlock("controller", "nauts_drake.control.scripted_twist:AddScriptedTwistController")
@dc.dataclass
class ScriptedTwist:
    """A timed sequence of twists (open loop; for tests and demos). Zero twist after the end."""

    period: float = 0.05
    segments: list[TwistSegment] = dc.field(
        default_factory=lambda: [TwistSegment(duration=5.0, v=0.8, omega=0.0)])


# --- Demonstrators (nauts_drake.policies): PRIVILEGED controller blocks ----------------------
# They play the paper's human expert: they read the scenario's world (terrain types, obstacles,
# tall grass) to drive, and their runs say `"privileged": true`. They exist to collect training
# data, never as a result.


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


@RegisterBlock("controller", "nauts_drake.policies.demonstrators:AddDemonstrator",
               privileged=True)
@dc.dataclass
class MaxSpeed:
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
class ObstacleAvoidance:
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
class AdaptiveManeuvers:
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


ControllerConfig = ConfigUnion("controller")
"""Tagged variant of every registered controller block: `controller: !GoToGoal {...}`, ...
(`nauts-drake blocks` lists them)."""


# --- Sensors (nauts_drake.sensors) -------------------------------------------------------------
# Every noise stream is seeded from `scenario.seed` and the sensor's name, so a scenario seed
# decides the sensor noise as it decides the terrain.


@dc.dataclass
class ImuConfig:
    """Gyroscope and accelerometer on base_link: truth + turn-on bias + bias random walk + white
    noise, sampled every `period`. Measured in the sensor frame (axes of base_link)."""

    period: float = 0.02
    """Sample period, seconds (50 Hz); the EKF predicts at this rate."""
    position: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.1])
    """Sensor origin in base_link [x, y, z], metres (axes aligned with base_link)."""
    gyro_noise_density: float = 0.003
    """Gyro white noise, rad/s/sqrt(Hz) (per-sample std = density / sqrt(period))."""
    gyro_bias_std: float = 0.003
    """Std of each gyro axis's turn-on bias (what a start-up calibration leaves), rad/s."""
    gyro_bias_walk: float = 1e-4
    """Gyro bias random walk, rad/s/sqrt(s)."""
    accel_noise_density: float = 0.02
    """Accelerometer white noise, m/s^2/sqrt(Hz)."""
    accel_bias_std: float = 0.05
    """Std of each accelerometer axis's turn-on bias, m/s^2."""
    accel_bias_walk: float = 1e-3
    """Accelerometer bias random walk, m/s^2/sqrt(s)."""


@dc.dataclass
class GpsDropout:
    """A window with no fix: the receiver reports `valid = 0` and NaN position."""

    start: float = 0.0
    """Simulation time the outage begins, seconds."""
    duration: float = 10.0
    """Length of the outage, seconds."""


@dc.dataclass
class GpsOutlier:
    """A window of corrupted fixes (multipath, a bad solution): each valid fix is shifted by
    `offset`. For fault-injection tests of the EKF's gate."""

    start: float = 0.0
    duration: float = 1.0
    offset: list[float] = dc.field(default_factory=lambda: [20.0, 0.0])
    """Added to the fix [dx, dy] in the world frame, metres."""


@dc.dataclass
class GpsConfig:
    """Horizontal position fix of the antenna (at base_link's origin) in the world frame."""

    period: float = 0.2
    """Fix period, seconds (5 Hz)."""
    noise_std: float = 0.5
    """White noise std of each horizontal axis, metres."""
    dropout_probability: float = 0.0
    """Chance that any one fix is lost (independently of the others)."""
    dropouts: list[GpsDropout] = dc.field(default_factory=list)
    """Scheduled outages."""
    outliers: list[GpsOutlier] = dc.field(default_factory=list)
    """Scheduled corrupted fixes."""


@dc.dataclass
class WheelOdometryConfig:
    """Forward speed and yaw rate from the four wheel-joint speeds with the skid-steer kinematic
    model -- wrong whenever the wheels slip, as on the real robot."""

    period: float = 0.02
    """Sample period, seconds (50 Hz)."""
    wheel_radius_multiplier: float = 1.0
    """Wheel radius the odometry assumes, as a multiple of the true 0.1651 m."""
    wheel_separation_multiplier: float = 1.875
    """Effective track as a multiple of the geometric 0.5708 m (skid-steer wheels slip sideways
    when turning; 1.875 is Clearpath's husky_control value)."""
    speed_noise_std: float = 0.01
    """White noise on the reported forward speed, m/s."""
    yaw_rate_noise_std: float = 0.01
    """White noise on the reported yaw rate, rad/s."""


@dc.dataclass
class CameraConfig:
    """RGB-D camera (Drake `RgbdSensor`, `RenderEngineVtk`) at the front of base_link, pitched
    down; its frames are encoded into the contract's `observation` (see `ObservationConfig`)."""

    enabled: bool = True
    """Off: no renderer, and `observation` is a constant zero vector (faster simulations for
    controller blocks that do not read it)."""
    period: float = 0.2
    """Frame period, seconds (5 Hz); each frame is rendered, encoded and held."""
    width: int = 64
    """Rendered width, pixels: an integer multiple of `observation.width`."""
    height: int = 48
    """Rendered height, pixels: an integer multiple of `observation.height`."""
    fov_y: float = 0.9
    """Vertical field of view, radians (about 52 degrees)."""
    position: list[float] = dc.field(default_factory=lambda: [0.45, 0.0, 0.40])
    """Camera origin in base_link [x, y, z], metres (a short mast at the front)."""
    pitch: float = 0.5
    """Downward pitch of the optical axis below base_link's x axis, radians."""
    depth_range: list[float] = dc.field(default_factory=lambda: [0.1, 10.0])
    """[min, max] valid depth, metres; the depth channel is normalized over this range."""
    backend: str = ""
    """`RenderEngineVtkParams.backend`: "" (Drake's default) or "EGL" (headless)."""
    render_robot: bool = False
    """Whether the robot's own geometry is rendered. From the default mount none of it is in
    view; leaving it out spares the renderer a pose update of its visuals at every plant step
    (about 8% of the real-time factor). Turn it on for a mount that sees the robot."""


@dc.dataclass
class SensorsConfig:
    """The robot's sensors. The controller sees the world only through these (via the EKF and
    the camera observation)."""

    imu: ImuConfig = dc.field(default_factory=ImuConfig)
    gps: GpsConfig = dc.field(default_factory=GpsConfig)
    odometry: WheelOdometryConfig = dc.field(default_factory=WheelOdometryConfig)
    camera: CameraConfig = dc.field(default_factory=CameraConfig)


# --- Estimation ------------------------------------------------------------------------------


@RegisterBlock("estimator", "nauts_drake.estimation.estimators:AddEkf")
@dc.dataclass
class Ekf:
    """Extended Kalman filter over IMU, wheel odometry and GPS (nauts_drake.estimation.ekf).

    State [x, y, yaw, v, omega, gyro_bias]; predicts at the IMU rate with a constant-speed,
    constant-turn-rate model; updates with the gyro, the odometry and GPS, each gated by its
    Mahalanobis distance. The prior mean is the scenario's start pose at rest. Defaults are
    matched to the sensor defaults (see docs/estimation.md).
    """

    initial_position_std: float = 0.3
    """Prior std of x and y about the scenario's start, metres."""
    initial_yaw_std: float = 0.05
    """Prior std of yaw about the scenario's start yaw, radians."""
    initial_speed_std: float = 0.1
    """Prior std of v (the robot starts at rest), m/s."""
    initial_yaw_rate_std: float = 0.1
    """Prior std of omega, rad/s."""
    initial_gyro_bias_std: float = 0.01
    """Prior std of the gyro bias, rad/s."""
    position_noise: float = 0.02
    """Process noise of x and y at rest, m/sqrt(s)."""
    position_noise_per_speed: float = 0.1
    """Extra process noise of x and y per unit speed (slip, terrain tilt), sqrt(s):
    the std per sqrt(s) is position_noise + position_noise_per_speed * |v|."""
    yaw_noise: float = 0.01
    """Process noise of yaw, rad/sqrt(s)."""
    speed_noise: float = 1.0
    """Random walk of v (unmodelled acceleration), m/s/sqrt(s)."""
    yaw_rate_noise: float = 2.0
    """Random walk of omega, rad/s/sqrt(s)."""
    gyro_bias_noise: float = 3e-4
    """Random walk of the gyro bias, rad/s/sqrt(s)."""
    gps_std: float = 0.5
    """Assumed GPS noise per horizontal axis, metres."""
    gyro_std: float = 0.03
    """Assumed per-sample gyro noise (z axis), rad/s."""
    odometry_speed_std: float = 0.03
    """Assumed odometry speed noise at rest, m/s."""
    odometry_speed_slip: float = 0.1
    """Extra odometry speed std per unit reported speed (slip), dimensionless."""
    odometry_speed_turn_slip: float = 1.0
    """Extra odometry speed std per unit reported yaw rate (skid-steer wheels slip most in
    turns), m/s per rad/s."""
    odometry_yaw_rate_std: float = 0.05
    """Assumed odometry yaw-rate noise when driving straight, rad/s."""
    odometry_yaw_rate_slip: float = 1.5
    """Extra odometry yaw-rate std per unit reported yaw rate (turning slip), dimensionless."""
    odometry_yaw_rate_speed_slip: float = 1.0
    """Extra odometry yaw-rate std per unit reported speed, rad/m. While the robot moves, the
    wheel-speed difference says more about the driver's yaw-rate loop fighting the terrain than
    about turning, so by default the odometry's yaw rate counts only near standstill (a
    zero-rotation update that observes the gyro bias) and GPS heading observes the bias in
    motion."""
    gate_probability: float = 0.999
    """A measurement whose Mahalanobis distance lies beyond this chi-square quantile is
    rejected as an outlier."""
    gate_reacquire_time: float = 2.0
    """A sensor whose every measurement has been rejected for this long is trusted again: the
    states it observes are reset to it (a diverged filter re-locks instead of ignoring its
    sensors forever), seconds."""


@RegisterBlock("estimator", "nauts_drake.estimation.estimators:AddGroundTruthEstimator",
               privileged=True)
@dc.dataclass
class GroundTruthState:
    """DEBUG ONLY: publishes the plant's *true* state as `estimated_state`.

    It reads privileged ground truth, so no controller result obtained with it counts; a diagram
    that uses it says so in its summary. The shipped diagrams use `!Ekf`.
    """


EstimatorConfig = ConfigUnion("estimator")
"""Tagged variant: `estimator: !Ekf {...}` (the default) or `!GroundTruthState {}` (debug)."""


# --- Observation, driver, failures, logging, recording --------------------------------------


@dc.dataclass
class ObservationConfig:
    """Shape of the `observation` vector: a channels x height x width tensor, flattened C-order.

    The camera's `ObservationEncoder` fills it (`nauts_drake.sensors.camera`); with the
    camera disabled it is a zero vector of this size.
    """

    channels: int = 4
    height: int = 24
    width: int = 32

    @property
    def size(self) -> int:
        return self.channels * self.height * self.width


@dc.dataclass
class DriverConfig:
    """Skid-steer driver: twist command -> wheel-rate targets for the plant's implicit PD."""

    period: float = 0.02
    """Driver update period, seconds (the wheel servo itself runs inside the plant step)."""
    wheel_damping_gain: float = 30.0
    """Implicit-PD d gain of each wheel motor, N*m*s/rad (p = 0: a wheel-rate servo)."""
    yaw_rate_kp: float = 1.0
    """Proportional gain of the yaw-rate loop on the estimated yaw rate (dimensionless)."""
    yaw_rate_ki: float = 4.0
    """Integral gain of the yaw-rate loop, 1/s."""
    yaw_rate_integral_limit: float = 3.0
    """Anti-windup bound on the integral term's contribution, rad/s."""
    max_wheel_rate: float = 12.0
    """Clip on each wheel's target rate, rad/s (the SDF's joint velocity limit)."""


@dc.dataclass
class FailureConfig:
    """When a trial counts as failed (paper Sec. IV: failures per 10 trials)."""

    flip_angle: float = 1.0
    """|roll| or |pitch| beyond this (rad, about 57 deg) is "flipped"."""
    stuck_window: float = 10.0
    """Seconds over which progress is measured for "stuck"."""
    stuck_distance: float = 0.3
    """Less planar displacement than this (m) over the window is "stuck"."""


@dc.dataclass
class LoggingConfig:
    period: float = 0.05
    """Sample period of every logged signal, seconds."""
    observation: bool = False
    """Also log the controller's `observation` (C*H*W values per sample; the data collector
    turns it on) and the IMU measurement `imu` (7: gyro xyz rad/s, specific force xyz m/s^2,
    sample time s)."""


@dc.dataclass
class RecordingConfig:
    """Headless Meshcat recording (exported as one self-contained HTML file)."""

    publish_rate: float = 20.0
    """Frames per simulated second in the recording; lower makes smaller files."""


# --- The whole diagram -----------------------------------------------------------------------


def _default_plant() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(time_step=0.005, discrete_contact_approximation="sap",
                                contact_model="hydroelastic_with_fallback")


@dc.dataclass
class DiagramSpec:
    """One simulation: the world, the blocks, and how to run and record it."""

    scenario: ScenarioConfig = dc.field(default_factory=ScenarioConfig)
    controller: ControllerConfig = dc.field(default_factory=GoToGoal)
    estimator: EstimatorConfig = dc.field(default_factory=Ekf)
    sensors: SensorsConfig = dc.field(default_factory=SensorsConfig)
    observation: ObservationConfig = dc.field(default_factory=ObservationConfig)
    driver: DriverConfig = dc.field(default_factory=DriverConfig)
    failure: FailureConfig = dc.field(default_factory=FailureConfig)
    logging: LoggingConfig = dc.field(default_factory=LoggingConfig)
    recording: RecordingConfig = dc.field(default_factory=RecordingConfig)
    plant: MultibodyPlantConfig = dc.field(default_factory=_default_plant)
    simulator: SimulatorConfig = dc.field(default_factory=SimulatorConfig)


def ControllerConfigFromTag(tag: str) -> ControllerConfig:
    """The default config of the controller block whose YAML tag is `tag` (case-insensitive)."""
    try:
        return EntryFromTag("controller", tag).config()
    except UnknownBlockError as e:
        raise SpecError(str(e)) from e


def LoadDiagramSpec(path: str | Path,
                    overrides: Overrides = None) -> DiagramSpec:
    """Reads a diagram YAML, with `overrides` layered on top, and checks it.

    `overrides` are dotted fields with YAML values, as `nauts-drake --set` takes them
    (`["scenario.goal=[30, 5]", "controller.cruise_speed=0.5"]`), or a mapping of dotted
    fields to Python values (`{"scenario.seed": 3}`); a field inside a tagged block keeps the
    block (`controller.cruise_speed` changes the document's controller), a value with a tag
    swaps it (`controller=!ScriptedTwist {}`).

    Raises `SpecError`, naming the file and line (or the override) and the dotted field, for an
    unreadable, binary, empty or malformed file, a duplicate key, an unknown, ill-typed or
    wrongly tagged field, and a value out of range (`SpecProblems`).
    """
    path = Path(path)
    filename = str(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise SpecError(f"{path}: cannot read diagram spec: {e.strerror}") from e
    root = ApplyOverrides(ReadYamlDocument(data, filename), overrides)
    CheckAgainstSchema(root, DiagramSpec, filename)
    try:
        spec = yaml_load_typed(schema=DiagramSpec, data=DumpDocument(root))
    except Exception as e:  # the checks above should have caught it; still name the file
        raise SpecError(f"{path}: {e}") from e
    problems = SpecProblems(spec)
    if problems:
        field, message = problems[0]
        where = FieldLocations(root, filename).get(field, f"{filename} (default value)")
        raise SpecError(f"{where}: field '{field}': {message}")
    return spec


# --- Value ranges ---------------------------------------------------------------------------

MAX_TERRAIN_TRIANGLES = 1_000_000
"""Most ground-mesh triangles a spec may ask for (40 m x 40 m at 0.08 m). Writing the mesh alone
takes about 0.43 kB per triangle (measured), Drake's hydroelastic copy more, and the contact
query slows with it."""
MESH_BYTES_PER_TRIANGLE = 430
SEED_MAX = 2**32 - 1
USABLE_CONTACT_APPROXIMATIONS = ("sap", "lagged")
"""The wheel servos are Drake's implicit PD, which only these discrete solvers honour."""


def SpecProblems(spec: DiagramSpec) -> list[tuple[str, str]]:
    """(dotted field, what is wrong) for every value out of range, in document order.

    The schema check has already made sure of types; this checks what types cannot say: positive
    periods and sizes, lengths of pose lists, a goal on the terrain, a mesh that fits in memory,
    camera and observation sizes that divide, and Drake's enumerated strings against Drake's own
    lists.
    """
    problems: list[tuple[str, str]] = []

    def need(ok: bool, field: str, message: str) -> None:
        if not ok:
            problems.append((field, message))

    s = spec.scenario
    need(0 <= s.seed <= SEED_MAX, "scenario.seed",
         f"must be an integer in [0, {SEED_MAX}], got {s.seed}")
    need(len(s.start) == 3, "scenario.start",
         f"must be [x, y, yaw] (3 values), got {len(s.start)} values")
    need(len(s.goal) == 2, "scenario.goal",
         f"must be [x, y] (2 values), got {len(s.goal)} values")
    need(s.goal_radius > 0, "scenario.goal_radius", f"must be positive, got {s.goal_radius}")
    need(s.time_limit > 0, "scenario.time_limit", f"must be positive, got {s.time_limit}")
    problems += _TerrainProblems(s)
    for field, value in _PositiveFields(spec):
        need(value > 0, field, f"must be positive, got {value}")

    problems += _ControllerProblems(spec.controller)

    camera, observation = spec.sensors.camera, spec.observation
    need(observation.channels in (1, 3, 4), "observation.channels",
         f"must be 4 (RGB-D), 3 (RGB) or 1 (depth), got {observation.channels}")
    for name in ("width", "height"):
        rendered, encoded = getattr(camera, name), getattr(observation, name)
        need(encoded > 0, f"observation.{name}", f"must be positive, got {encoded}")
        need(rendered > 0 and encoded > 0 and rendered % encoded == 0,
             f"sensors.camera.{name}",
             f"must be a positive multiple of observation.{name} ({encoded}), got {rendered}")
    need(0 < camera.fov_y < math.pi, "sensors.camera.fov_y",
         f"must lie in (0, pi) radians, got {camera.fov_y}")
    need(len(camera.depth_range) == 2 and 0 < camera.depth_range[0] < camera.depth_range[-1],
         "sensors.camera.depth_range", f"must be [min, max] with 0 < min < max, got "
         f"{camera.depth_range}")

    plant = spec.plant
    need(plant.time_step > 0, "plant.time_step",
         f"must be positive (a discrete plant; SAP runs only discrete), got {plant.time_step}")
    for field, message in _DrakePlantProblems(plant):
        need(False, field, message)
    need(plant.discrete_contact_approximation in USABLE_CONTACT_APPROXIMATIONS
         or any(f == "plant.discrete_contact_approximation" for f, _ in problems),
         "plant.discrete_contact_approximation",
         f"must be one of {', '.join(USABLE_CONTACT_APPROXIMATIONS)} (the wheel servos are "
         f"implicit PD, which other solvers ignore), got {plant.discrete_contact_approximation!r}")
    schemes = _IntegrationSchemes()
    need(spec.simulator.integration_scheme in schemes, "simulator.integration_scheme",
         f"unknown integration scheme {spec.simulator.integration_scheme!r}; Drake's schemes: "
         + ", ".join(schemes))
    return problems


NAUTS_OBJECTIVES = ("paper", "paper_normalize", "hedge", "simplex_qp", "terrain_softmax")
"""The negotiation objectives by name (nauts_drake.negotiation.objectives.OBJECTIVES)."""
NAUTS_REGRETS = ("paper", "progress", "uncertainty", "progress_uncertainty")
"""The Eq. 2 variants by name (nauts_drake.negotiation.regret.VARIANTS)."""


def _ControllerProblems(controller) -> list[tuple[str, str]]:
    """Ranges of the NAUTS and MPPI blocks' fields (names and counts a type cannot say)."""
    problems: list[tuple[str, str]] = []

    def need(ok: bool, field: str, message: str) -> None:
        if not ok:
            problems.append((f"controller.{field}", message))

    if isinstance(controller, Nauts):
        need(controller.objective in NAUTS_OBJECTIVES, "objective",
             f"must be one of {', '.join(NAUTS_OBJECTIVES)}, got {controller.objective!r}")
        need(controller.regret in NAUTS_REGRETS, "regret",
             f"must be one of {', '.join(NAUTS_REGRETS)}, got {controller.regret!r}")
        need(len(controller.policies) >= 1, "policies", "must name at least one model file")
        for name in ("dt", "temperature", "mu", "learning_rate", "lambda3"):
            need(getattr(controller, name) > 0, name,
                 f"must be positive, got {getattr(controller, name)}")
        need(controller.horizon >= 1, "horizon", f"must be >= 1, got {controller.horizon}")
        need(0 < controller.discount <= 1, "discount",
             f"must lie in (0, 1], got {controller.discount}")
        need(0 <= controller.uniform_mix < 1, "uniform_mix",
             f"must lie in [0, 1), got {controller.uniform_mix}")
        need(0 <= controller.w_min < 1 / max(len(controller.policies), 1), "w_min",
             f"must lie in [0, 1/N) for N = {len(controller.policies)} policies, got "
             f"{controller.w_min}")
    if isinstance(controller, Mppi):
        need(controller.samples >= 2, "samples", f"must be >= 2, got {controller.samples}")
        for name in ("step", "temperature", "grid_resolution", "grid_size", "max_speed"):
            need(getattr(controller, name) > 0, name,
                 f"must be positive, got {getattr(controller, name)}")
        need(controller.horizon_steps >= 1, "horizon_steps",
             f"must be >= 1, got {controller.horizon_steps}")
        need(controller.iterations >= 1, "iterations",
             f"must be >= 1, got {controller.iterations}")
        need(len(controller.noise) == 2 and min(controller.noise) >= 0, "noise",
             f"must be [std v, std omega] >= 0, got {controller.noise}")
        need(controller.min_speed < controller.max_speed, "min_speed",
             f"must be below max_speed ({controller.max_speed}), got {controller.min_speed}")
        need(controller.goal_cost in ("cost_to_go", "euclidean"), "goal_cost",
             f"must be cost_to_go or euclidean, got {controller.goal_cost!r}")
        need(controller.cost_to_go_pool >= 1, "cost_to_go_pool",
             f"must be >= 1, got {controller.cost_to_go_pool}")
        need(controller.grid_size / max(controller.grid_resolution, 1e-9) <= 1000, "grid_size",
             f"grid_size / grid_resolution must be <= 1000 cells a side, got "
             f"{controller.grid_size} / {controller.grid_resolution}")
    if isinstance(controller, LearnedPlanner):
        need(controller.goal_from in ("kinematics", "model"), "goal_from",
             f"must be kinematics or model, got {controller.goal_from!r}")
        need(controller.samples >= 2 and controller.horizon >= 1, "samples",
             f"need samples >= 2 and horizon >= 1, got {controller.samples}, "
             f"{controller.horizon}")
    return problems


def _TerrainProblems(s: ScenarioConfig) -> list[tuple[str, str]]:
    problems: list[tuple[str, str]] = []
    t = s.terrain
    for name in ("size_x", "size_y"):
        if getattr(t, name) <= 0:
            problems.append((f"scenario.terrain.{name}", f"must be positive, got "
                             f"{getattr(t, name)}"))
    resolution = getattr(t, "resolution", None)
    if resolution is not None and resolution <= 0:
        problems.append(("scenario.terrain.resolution", f"must be positive, got {resolution}"))
    if problems:
        return problems
    if len(t.center) != 2:
        return [("scenario.terrain.center", f"must be [x, y], got {len(t.center)} values")]
    if resolution is not None:
        triangles = 2 * math.ceil(t.size_x / resolution) * math.ceil(t.size_y / resolution)
        if triangles > MAX_TERRAIN_TRIANGLES:
            gigabytes = triangles * MESH_BYTES_PER_TRIANGLE / 1e9
            problems.append(("scenario.terrain.resolution",
                             f"{resolution} m over {t.size_x} m x {t.size_y} m makes a mesh of "
                             f"about {triangles:,} triangles (about {gigabytes:.1f} GB to "
                             f"build); the limit is {MAX_TERRAIN_TRIANGLES:,} (a coarser "
                             f"resolution or a smaller terrain)"))
    x_range = (t.center[0] - t.size_x / 2, t.center[0] + t.size_x / 2)
    y_range = (t.center[1] - t.size_y / 2, t.center[1] + t.size_y / 2)
    for field, point in (("scenario.start", s.start[:2]), ("scenario.goal", s.goal[:2])):
        if len(point) == 2 and not (x_range[0] <= point[0] <= x_range[1]
                                    and y_range[0] <= point[1] <= y_range[1]):
            problems.append((field, f"({point[0]}, {point[1]}) lies outside the terrain "
                             f"(x in [{x_range[0]}, {x_range[1]}], y in [{y_range[0]}, "
                             f"{y_range[1]}])"))
    return problems


def _PositiveFields(spec: DiagramSpec) -> list[tuple[str, float]]:
    """Every `period`, `*_period` and `publish_rate` field anywhere in the spec (any block)."""
    found: list[tuple[str, float]] = []

    def walk(value: Any, path: str) -> None:
        if dc.is_dataclass(value):
            for f in dc.fields(value):
                child = getattr(value, f.name)
                child_path = f"{path}.{f.name}" if path else f.name
                if (f.name == "period" or f.name.endswith("_period")
                        or f.name == "publish_rate") and isinstance(child, int | float):
                    found.append((child_path, child))
                walk(child, child_path)
        elif isinstance(value, list):
            for k, item in enumerate(value):
                walk(item, f"{path}[{k}]")

    walk(spec, "")
    return found


def _DrakePlantProblems(plant: MultibodyPlantConfig) -> list[tuple[str, str]]:
    """Drake's own verdict on the plant config's enumerated strings: it builds an empty plant,
    which parses them (about 0.1 ms)."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.framework import DiagramBuilder

    try:
        AddMultibodyPlant(_WithPositiveStep(plant), DiagramBuilder())
    except RuntimeError as e:
        message = str(e)
        for field in ("contact_model", "discrete_contact_approximation",
                      "contact_surface_representation"):
            if field in message:
                return [(f"plant.{field}", f"{message} (Drake 1.51 knows: "
                         f"{_DRAKE_PLANT_CHOICES[field]})")]
        return [("plant", message)]
    return []


_DRAKE_PLANT_CHOICES = {
    "contact_model": "point, hydroelastic, hydroelastic_with_fallback",
    "discrete_contact_approximation": "tamsi, sap, similar, lagged",
    "contact_surface_representation": "triangle, polygon",
}


def _WithPositiveStep(plant: MultibodyPlantConfig) -> MultibodyPlantConfig:
    copy = copy_module.copy(plant)
    # Judged on their own above; only the strings are parsed here (and Drake warns on tamsi).
    if not copy.time_step > 0:
        copy.time_step = 1e-3
    if copy.discrete_contact_approximation == "tamsi":
        copy.discrete_contact_approximation = "sap"
    return copy


def _IntegrationSchemes() -> list[str]:
    from pydrake.systems.analysis import GetIntegrationSchemes

    return list(GetIntegrationSchemes())
