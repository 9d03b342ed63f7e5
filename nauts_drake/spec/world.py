"""The world's configuration: terrain blocks, the objects scattered over them, the scenario.

`terrain: !FlatTerrain {}`, `!RoughTerrain {...}` or `!PatchworkTerrain {...}` in a diagram
YAML (`nauts_drake.world` builds them); `ScenarioConfig` says where the robot starts, where it
must go and which seed decides the random world. Units: SI throughout (metres, seconds,
radians); world frame W with z up. Each config checks its own ranges (`Problems`).
"""

import dataclasses as dc
import math

from nauts_drake.spec.checks import Problem, Problems
from nauts_drake.spec.registry import ConfigUnion, RegisterBlock

TERRAIN_TYPE_NAMES = ("concrete", "short_grass", "gravel", "medium_rocks", "large_rocks",
                      "forest", "tall_grass", "leaf_litter", "wood_chips", "mud")
"""Every terrain type a spec may name (`nauts_drake.world.terrain_types.TERRAIN_TYPES` holds
their physics and looks, and checks at import that it has exactly these)."""
PATCH_SHAPES = ("rectangle", "ellipse")
TREE_LOOKS = ("bark_brown", "bark_birch")
LOG_LOOKS = ("log_brown", "log_mossy")
KEEP_CLEAR_MODES = ("remove", "redraw")

MAX_OBJECTS_PER_FIELD = 5000
"""Most objects one field may ask for, estimated as density x the whole terrain's area (the
ground of its type is at most that). Rigid objects slow the build superlinearly (about 2,000
collision geometries is a practical world, docs/scenarios.md) and the placement tries about
40 draws per object; a field of 10 rocks/m^2 over a 40 m square took minutes and placed a
quarter of them."""
MAX_TUFTS_PER_FIELD = 20000
"""Most grass tufts one field may ask for (same estimate): each tuft is a drawn mesh and a
row of the grass system's state; 1000 tufts/m^2 filled the mesh cache with 1.46 GB."""
MAX_DENSITY = {"rocks": 5.0, "trees": 0.5, "logs": 0.2, "branches": 2.0, "grass": 10.0}
"""Upper bounds on each field's density (per m^2): beyond them the placement cannot keep its
minimum spacings, or the objects overlap into a wall."""

MAX_HEIGHT_OFFSET = 1.0
"""Largest |height offset| of a patch, metres: six wheel radii, a wall the Husky cannot climb
and a drop it cannot survive, so anything deeper is a typing error."""

MAX_TERRAIN_TRIANGLES = 1_000_000
"""Most ground-mesh triangles a spec may ask for (40 m x 40 m at 0.08 m). Writing the mesh alone
takes about 0.43 kB per triangle (measured), Drake's hydroelastic copy more, and the contact
query slows with it."""
MESH_BYTES_PER_TRIANGLE = 430
SEED_MAX = 2**32 - 1


class _GroundExtent:
    """The checks every terrain block shares: a positive extent, a centre, a mesh that fits."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.Positive(self, "size_x", "size_y")
        if hasattr(self, "terrain_type"):
            problems.OneOf(self, "terrain_type", TERRAIN_TYPE_NAMES)
        resolution = getattr(self, "resolution", None)
        if resolution is not None:
            problems.Positive(self, "resolution")
        if problems:
            return problems
        if len(self.center) != 2:
            return [("center", f"must be [x, y], got {len(self.center)} values")]
        if resolution is not None and round(min(self.size_x, self.size_y) / resolution) < 1:
            return [("resolution", f"{resolution} m is coarser than the terrain "
                     f"({self.size_x} m x {self.size_y} m): the height grid needs at least 2 x 2 "
                     f"points; give at most {min(self.size_x, self.size_y) / 2:g} m")]
        if resolution is not None:
            triangles = (2 * math.ceil(self.size_x / resolution)
                         * math.ceil(self.size_y / resolution))
            gigabytes = triangles * MESH_BYTES_PER_TRIANGLE / 1e9
            problems.Need(triangles <= MAX_TERRAIN_TRIANGLES, "resolution",
                          f"{resolution} m over {self.size_x} m x {self.size_y} m makes a mesh "
                          f"of about {triangles:,} triangles (about {gigabytes:.1f} GB to "
                          f"build); the limit is {MAX_TERRAIN_TRIANGLES:,} (a coarser "
                          f"resolution or a smaller terrain)")
        return problems

    def Contains(self, point: list[float], margin: float = 0.0) -> bool:
        """Whether the planar `point` [x, y] lies on the terrain at least `margin` (m) inside
        its edges (edges included)."""
        (x_low, x_high), (y_low, y_high) = self.Extent()
        return (x_low + margin <= point[0] <= x_high - margin
                and y_low + margin <= point[1] <= y_high - margin)

    def Extent(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((x_min, x_max), (y_min, y_max)) in the world frame, metres."""
        return ((self.center[0] - self.size_x / 2, self.center[0] + self.size_x / 2),
                (self.center[1] - self.size_y / 2, self.center[1] + self.size_y / 2))


@RegisterBlock("terrain", "nauts_drake.world.world:AddUniformWorld")
@dc.dataclass
class FlatTerrain(_GroundExtent):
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
class RoughTerrain(_GroundExtent):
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
    height_offset: float = 0.0
    """Metres added to the ground's height inside the patch: < 0 a ditch or a hollow, > 0 a
    raised ledge. Sharp, not blended like the bumps: every grid vertex inside takes it, so each
    wall is one grid cell wide (`PatchworkTerrain.resolution`). 0: level with its neighbours."""
    ripples: list[float] = dc.field(default_factory=list)
    """[amplitude, wavelength], metres: transverse ripples (a washboard) whose crests lie across
    the patch's x axis, amplitude * sin(2 pi u / wavelength) at the distance u from the patch's
    centre along that axis, blended at the border like the bumps. []: none."""

    def Problems(self) -> list[Problem]:
        problems = Problems()
        problems.OneOf(self, "type", TERRAIN_TYPE_NAMES)
        problems.OneOf(self, "shape", PATCH_SHAPES)
        problems.Need(abs(self.height_offset) <= MAX_HEIGHT_OFFSET, "height_offset",
                      f"must be within +-{MAX_HEIGHT_OFFSET} m, got {self.height_offset}")
        problems.Need(not self.ripples or (len(self.ripples) == 2 and self.ripples[0] >= 0
                                           and self.ripples[1] > 0), "ripples",
                      f"must be [] or [amplitude >= 0, wavelength > 0] (metres), got "
                      f"{self.ripples}")
        for name in ("center", "size", "center_jitter", "size_jitter"):
            problems.Need(len(getattr(self, name)) == 2, name,
                          f"must be [x, y] (2 values), got {len(getattr(self, name))} values")
        problems.Need(len(self.size) != 2 or min(self.size) > 0, "size",
                      f"extents must be positive, got {self.size}")
        problems.NonNegative(self, "edge_noise")
        problems.Need(0 <= self.count <= 1000, "count", f"must be in [0, 1000], got {self.count}")
        return problems


def _FieldProblems(field, kind: str, ranges: tuple[str, ...]) -> Problems:
    """What every scattered field shares: its ground named from the list, a density in
    [0, MAX_DENSITY[kind]], each [min, max] range positive and ordered."""
    problems = Problems()
    problems.OneOf(field, "ground", TERRAIN_TYPE_NAMES)
    bound = MAX_DENSITY[kind]
    problems.Need(0 <= field.density <= bound, "density",
                  f"must be in [0, {bound}] per square metre, got {field.density}")
    for name in ranges:
        value = getattr(field, name)
        problems.Need(len(value) == 2 and 0 < value[0] <= value[1], name,
                      f"must be [min, max] with 0 < min <= max, got {value}")
    return problems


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

    def Problems(self) -> list[Problem]:
        problems = _FieldProblems(self, "rocks", ("diameter",))
        problems.Need(0 <= self.buried < 1, "buried", f"must be in [0, 1), got {self.buried}")
        problems.NonNegative(self, "inset", "min_spacing")
        return problems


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

    def Problems(self) -> list[Problem]:
        problems = _FieldProblems(self, "trees", ("trunk_radius", "height"))
        problems.OneOf(self, "look", TREE_LOOKS)
        problems.NonNegative(self, "min_spacing")
        return problems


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

    def Problems(self) -> list[Problem]:
        problems = _FieldProblems(self, "logs", ("length", "radius"))
        problems.OneOf(self, "look", LOG_LOOKS)
        problems.Need(0 <= self.buried < 1, "buried", f"must be in [0, 1), got {self.buried}")
        return problems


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

    def Problems(self) -> list[Problem]:
        problems = _FieldProblems(self, "branches", ("length", "thickness"))
        problems.Positive(self, "wood_density")
        return problems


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

    def Problems(self) -> list[Problem]:
        problems = _FieldProblems(self, "grass", ("height",))
        problems.Positive(self, "blades_per_tuft", "tuft_radius", "blade_width", "stiffness",
                          "yield_angle", "natural_frequency", "cell_size")
        problems.Need(self.blades_per_tuft <= 200, "blades_per_tuft",
                      f"must be at most 200, got {self.blades_per_tuft}")
        problems.NonNegative(self, "damping_ratio", "max_awake_tufts")
        return problems


@RegisterBlock("terrain", "nauts_drake.world.world:AddPatchworkWorld")
@dc.dataclass
class PatchworkTerrain(_GroundExtent):
    """Ground composed of typed patches, plus the objects scattered over them.

    The ground is one heightfield (an open triangle mesh, as for `RoughTerrain`): the `base` type
    everywhere, covered by `patches` in order. Each triangle takes the type at its centroid; the
    triangles of one type form one rigid-hydroelastic collision mesh with that type's friction,
    and `terrain_type_at(x, y)` answers from the same triangles. Heights blend the bump spectra
    of the types (borders smoothed over about `blend` metres) plus a gentle `relief`, and fade to
    level inside `flat_radius` of `flat_center`. No object lies within `keep_clear` of the
    scenario's start or goal. Everything random is drawn from the scenario seed alone: with the
    default `keep_clear_mode: remove` the objects are drawn without regard to the start and the
    goal, and those within `keep_clear` of either are then taken away, so moving the goal
    changes nothing but what lay near it (and near the old one).
    """

    size_x: float = 30.0
    size_y: float = 20.0
    center: list[float] = dc.field(default_factory=lambda: [10.0, 0.0])
    resolution: float = 0.2
    """Grid spacing of the ground mesh, metres."""
    hazard_resolution: float = 0.0
    """Grid spacing (m) of the patches' hazards (`TerrainPatch.height_offset`, `ripples`), a
    whole fraction of `resolution` (0: the same grid). With it the map's grid is this finer
    one: the ground on `resolution` is kept exactly (the same bumps, the same types, its
    triangles cut in pieces that lie in their planes) and the hazards are added on the fine
    grid; the ground's collision meshes keep the coarse triangles wherever no hazard is, so
    a hazard that needs a fine grid costs fine triangles only where it lies."""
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
    """No object within this distance of the goal, or of the robot's footprint at the start,
    metres (object extents included). With 0 a goal on an object is refused, naming it."""
    keep_clear_mode: str = "remove"
    """How the start and the goal are kept clear. `remove`: the objects are drawn as if neither
    existed, then those within `keep_clear` are taken away (the world does not depend on where
    the goal is). `redraw`: the kept-clear discs reject candidate positions while the objects
    are drawn, so moving the start or the goal re-draws every object after the first it
    displaces. `redraw` was the only mode up to the benchmark's generator version 3, whose
    courses keep it."""
    rocks: list[RockField] = dc.field(default_factory=list)
    trees: list[TreeField] = dc.field(default_factory=list)
    logs: list[LogField] = dc.field(default_factory=list)
    branches: list[BranchField] = dc.field(default_factory=list)
    grass: list[TallGrassField] = dc.field(default_factory=list)

    def Problems(self) -> list[Problem]:
        problems = Problems(super().Problems())
        problems.OneOf(self, "base", TERRAIN_TYPE_NAMES)
        problems.NonNegative(self, "blend", "relief", "flat_radius", "keep_clear")
        problems.OneOf(self, "keep_clear_mode", KEEP_CLEAR_MODES)
        problems.Positive(self, "relief_wavelength")
        problems.NonNegative(self, "hazard_resolution")
        if self.hazard_resolution > 0 and self.resolution > 0:
            factor = self.resolution / self.hazard_resolution
            problems.Need(factor >= 2 - 1e-9 and abs(factor - round(factor)) < 1e-6,
                          "hazard_resolution",
                          f"must divide resolution ({self.resolution} m) a whole number of "
                          f"times, at least twice, got {self.hazard_resolution}")
        if problems or len(self.center) != 2:
            return problems
        area = self.size_x * self.size_y
        for kind in ("rocks", "trees", "logs", "branches", "grass"):
            limit = MAX_TUFTS_PER_FIELD if kind == "grass" else MAX_OBJECTS_PER_FIELD
            for k, field in enumerate(getattr(self, kind)):
                if 0 <= field.density <= MAX_DENSITY[kind]:
                    estimate = field.density * area
                    problems.Need(estimate <= limit, f"{kind}[{k}].density",
                                  f"{field.density}/m^2 over up to {area:.0f} m^2 of "
                                  f"{field.ground} asks for up to {estimate:,.0f} objects; the "
                                  f"limit is {limit:,} per field")
        return problems


TerrainConfig = ConfigUnion("terrain")
"""Tagged variant in the diagram YAML: `terrain: !FlatTerrain {}`, `!RoughTerrain {...}` or
`!PatchworkTerrain {...}` (the scenarios in diagrams/ use the last)."""



@dc.dataclass
class RouteSection:
    """One section of a benchmark course's route (nauts_drake.world.courses)."""

    type: str = "short_grass"
    """The section's type (what the benchmark's per-section tables are keyed by)."""
    end_m: float = 0.0
    """Where it ends: metres from the start along the straight line to the goal (the last
    section ends at the goal)."""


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
    sections: list[RouteSection] = dc.field(default_factory=list)
    """A benchmark course's sections in order from the start (`bench` writes them; empty
    elsewhere). Privileged: only reference rows read them (`!OracleSwitch` with `read:
    sections`); the ground itself comes from `terrain`."""

    def Station(self, x: float, y: float) -> float:
        """Station of world (x, y): metres from the start along the straight line to the goal."""
        dx, dy = self.goal[0] - self.start[0], self.goal[1] - self.start[1]
        return ((x - self.start[0]) * dx + (y - self.start[1]) * dy) / math.hypot(dx, dy)

    def SectionAt(self, station: float) -> str:
        """The type of the section at `station` (before the start: the first; past the goal:
        the last). Raises ValueError without `sections`."""
        if not self.sections:
            raise ValueError("the scenario names no sections (a benchmark course diagram "
                             "written by `bench` carries them)")
        for section in self.sections:
            if station < section.end_m:
                return section.type
        return self.sections[-1].type

    def Problems(self) -> list[Problem]:
        problems = Problems()
        for k, section in enumerate(self.sections):
            problems.InList(f"sections[{k}].type", section.type, TERRAIN_TYPE_NAMES)
            before = self.sections[k - 1].end_m if k else 0.0
            problems.Need(section.end_m > before, f"sections[{k}].end_m",
                          f"must be greater than {before} (the section before it ends there), "
                          f"got {section.end_m}")
        problems.Need(0 <= self.seed <= SEED_MAX, "seed",
                      f"must be an integer in [0, {SEED_MAX}], got {self.seed}")
        problems.Need(len(self.start) == 3, "start",
                      f"must be [x, y, yaw] (3 values), got {len(self.start)} values")
        problems.Need(len(self.goal) == 2, "goal",
                      f"must be [x, y] (2 values), got {len(self.goal)} values")
        problems.Positive(self, "goal_radius", "time_limit")
        if len(self.start) == 3 and len(self.goal) == 2 and self.goal_radius > 0:
            distance = math.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1])
            problems.Need(distance > self.goal_radius, "goal",
                          f"({self.goal[0]}, {self.goal[1]}) is {distance:.2f} m from the start, "
                          f"within goal_radius {self.goal_radius} m: the trial would end at t = 0")
        t = self.terrain
        if t.Problems():  # judged on its own; the extent below needs it sound
            return problems
        x_range, y_range = t.Extent()
        for field, point in (("start", self.start[:2]), ("goal", self.goal[:2])):
            if len(point) == 2 and not t.Contains(point):
                problems.append((field, f"({point[0]}, {point[1]}) lies outside the terrain (x "
                                 f"in [{x_range[0]}, {x_range[1]}], y in [{y_range[0]}, "
                                 f"{y_range[1]}])"))
        return problems
