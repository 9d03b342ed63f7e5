"""The benchmark's courses: seeded off-road routes made of terrain sections (docs/benchmark.md).

`GenerateCourse(seed)` draws one course: a straight route of 20-40 m from the origin in a random
direction, the robot's start yaw drawn at random against it (the goal may lie behind the
robot), and 3-5 *sections* along the route, each of one `SECTION_TYPES` type with that type's
obstacles. `Course.Scenario(trial_seed)` gives the `ScenarioConfig` a diagram runs: a
`PatchworkTerrain` whose patches are the sections (stripes across the route, no jitter: the
layout belongs to the course), while the scenario seed decides what every scenario seed
decides (the bumps, each rock, tree, log and tuft, the sensor noise). So a course is a fixed
sequence of terrain, and its trial seeds are draws of the same design.

A section of type
- concrete, short_grass, gravel, mud: bare ground of that type;
- medium_rocks, large_rocks: that ground with the training scenarios' rocks;
- forest: the training forest (brown trunks, logs);
- leaf_litter: the unseen forest (birch trunks, mossy logs, rocks and branches in the litter);
- tall_grass: short grass with a band of deformable tall grass across the route hiding rocks,
  open on one side (the way around is 2.5-5 m off the route).

`Course.Failure()` adds the ride limit (`RIDE_LIMIT`) and the edge rule (`EDGE_MARGIN`) to the
usual failures: the course's task is to reach the goal without a shock beyond it and without
leaving the course's terrain.

`CourseDifficulty(course, seed)` gives the BARN-style difficulty metrics of one (course, seed)
from its placed obstacles (no Drake plant is built).

A new version is made whenever the same seed would give another course; each suites file
(`diagrams/bench/suites.yaml` for version 4, `suites-v5.yaml` for version 5) names the version
it was fixed with, and loading it as another version is refused. `GENERATOR_VERSION` is the
version the benchmark runs unless told otherwise.

Frames: world W, z up; the route frame has its x along the route from the start (station s,
metres) and y to the left (lateral offset, metres).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

from nauts_drake.spec.run import FailureConfig
from nauts_drake.spec.world import (
    BranchField,
    LogField,
    PatchworkTerrain,
    RockField,
    RouteSection,
    ScenarioConfig,
    TallGrassField,
    TerrainPatch,
    TreeField,
)

GENERATOR_VERSION = 4
"""The version the benchmark runs by default (the one whose suites qualified). 1: the first
design (docs/benchmark.md); 2: wider margins around the route (the learned controllers drove
off version 1's terrain behind the start when the goal lay behind them); 3: version 2's
courses with a ride limit (`RIDE_LIMIT`: on version 2 speed cost nothing, so the fastest
demonstrator was best on 7 of 9 section types); 4: version 3's courses with the edge rule
(`EDGE_MARGIN`: on version 3 every "flipped" verdict on `test` was a fall off the terrain's
edge); 5 (in qualification since 2026-12-25): version 4's routes and sections, with the ground
of some section types rippled (`RIPPLES`) or crossed by roots (`ROOTS`), on a grid fine enough
to carry them (`HAZARD_GRIDS`): on version 4 `test` the fastest style was still best on 6 of 9
types."""
VERSIONS = (4, 5)
"""The versions this code generates (`GenerateCourse(seed, version)`)."""

RIPPLES: dict[str, tuple[float, float]] = {
    "gravel": (0.05, 0.40),
}
"""Version 5: section type -> transverse ripples [amplitude, wavelength] (m) over the whole
section (`TerrainPatch.ripples`): a gravel road's washboard. A wheel that follows ripples of
amplitude A and wavelength L at speed v needs A (2 pi v / L)^2 of downward acceleration, more
than g above v* = (L / 2 pi) sqrt(g / A): 0.89 m/s for 5 cm / 40 cm, so the ride limit fails the
top speed and not a careful one (docs/benchmark.md, "Version 5"). Sized by the Husky
(models/husky/README.md): 16.5 cm wheels, which bridge shorter ripples (at 30 cm the measured
bound lies 0.1-0.2 m/s above the formula), and 11 cm of clearance, which 2 A must not exceed
by much (the chassis would strike the crests at any speed). Mud cannot carry ripples: on its
low friction and high rolling resistance every demonstrator stuck on 6 cm / 40 cm. Version 5's
qualification on `dev` began on 2026-12-25 (docs/benchmark.md): from then on a change here,
in `ROOTS` or in `HAZARD_GRIDS` is a new version."""

ROOTS: dict[str, tuple[float, float, float]] = {
    "forest": (0.08, 0.60, 1.5),
}
"""Version 5: section type -> roots across the way [amplitude, wavelength, spacing] (m): one
period of ripples (a rut, then a ridge) every `spacing` metres along the section, each its own
patch of the section's ground across the whole terrain (`RootPatches`). Blended at its borders
like every patch, a root of 8 cm / 60 cm is a 5-6 cm rut beside a 5 cm ridge on a 0.1 m grid
(`benchmarks/speed_cost_probe.py`, `roots_8_60`: 11 cm from trough to crest, the Husky's
clearance, models/husky/README.md). The spacing is about three wheelbases (0.512 m), so one
axle at a time meets a root and the wheels land on level ground between them. Driven
straight across four of them on forest ground at fixed speeds (seeds 1 and 2) the judge's
largest vertical acceleration is 4.2-5.1 m/s^2 at 0.5 m/s, 8.0-8.5 at 0.7, 8.3-9.4 at 0.85
and 10.1-12.8 at 1.0: the ride limit fails the top speed, and no slower one (docs/benchmark.md,
"Version 5's grid and its roots"). Not on leaf litter: on its low friction the same roots
stick a robot at 0.3 and 0.5 m/s."""

HAZARD_GRIDS = {4: 0.0, 5: 0.1}
"""Grid of each version's hazards, metres (`PatchworkTerrain.hazard_resolution`; 0: none).
The ripples need four grid cells per wavelength: on the ground's 0.2 m (`RESOLUTION`) an
axis-aligned grid samples a 40 cm ripple twice, at a phase and a slant set by the route's
heading, and across `dev`'s rippled sections the wheels met an aliased washboard of 0.6-4.0 cm
(median 2.8) whose speed bound v* lay at 0.99-2.73 m/s, mostly above the top speed
(`python benchmarks/course_grid.py`); on 0.1 m, 3.4-4.5 cm and 0.92-1.11 m/s. The rest of
the ground stays on 0.2 m: version 5's ground between its hazards is version 4's exactly,
and its collision meshes keep version 4's triangles there (a uniform 0.1 m grid tripled the
build)."""

RIDE_LIMIT = 9.81
"""m/s^2 (1 g): a trial fails with "shock" when the chassis' vertical acceleration exceeds it
(`FailureConfig.max_vertical_acceleration`): the chassis fell freely (the wheels left the
ground) or was pushed up at twice its weight (a hard landing, a strike). The paper's expert
slows on rugged ground "to reduce the jerkiness of the robot"; this is that cost, judged the
same for every method."""

EDGE_MARGIN = 0.3
"""m: a trial fails with "off_terrain" when the chassis centre comes within it of the terrain's
edge (`FailureConfig.edge_margin`), before the fall off the world tips it over. No success of
run 3 on `test` came within 0.93 m of an edge."""

SECTION_TYPES = ("concrete", "short_grass", "gravel", "medium_rocks", "large_rocks", "forest",
                 "tall_grass", "leaf_litter", "mud")
"""The six training types, the two unseen ones of the paper's tests (tall grass hiding rocks,
the unseen forest's leaf litter) and one unseen type whose physics no training ground has
(mud: the lowest friction but leaf litter's, the highest rolling resistance)."""
UNSEEN_SECTION_TYPES = ("tall_grass", "leaf_litter", "mud")
ROUGH_SECTION_TYPES = ("gravel", "medium_rocks", "large_rocks", "forest", "leaf_litter", "mud")
"""Sections whose ground is bumpy, strewn or soft (the difficulty metric's rough fraction)."""

LENGTH_RANGE = (20.0, 40.0)
"""Route length, start to goal, metres."""
MIN_SECTION_LENGTH = 5.0
ROUTE_STREAM = 1
"""The random stream of the route and its sections (unchanged since version 1: version 2 has
the same routes and sections for the same seeds)."""
HALF_WIDTH = 8.0
"""The terrain reaches at least this far either side of the route, metres (version 1: 7)."""
START_MARGIN = 8.0
"""... this far behind the start (version 1: 3; a robot whose goal lies behind it may drive
several metres away before it turns), metres ..."""
GOAL_MARGIN = 4.0
"""... and this far beyond the goal (version 1: 3), metres."""
RESOLUTION = 0.2
"""Ground mesh grid, metres (gravel's shortest bumps, 0.3 m, are cut at this grid)."""
TOP_SPEED = 1.0
"""The Husky's top speed, m/s: the optimal time OT of a course is its length over it."""
GOAL_RADIUS = 1.0
GRASS_GAP_RANGE = (2.5, 5.0)
"""How far off the route (m) the tall-grass band ends on its open side."""
OBSTACLE_HEIGHT = 0.12
"""Rocks at least this tall above ground count as obstacles in the metrics (the demonstrators'
`rock_min_height`: the chassis catches them)."""


@dc.dataclass(frozen=True)
class Section:
    type: str
    start_m: float
    """Station of the section's start along the route, metres (the first starts at 0)."""
    end_m: float
    """Station of its end (the last ends at the goal, the route's length)."""
    grass_side: int = 0
    """tall_grass: the side (+1 left, -1 right of the route) where the band is open."""
    grass_gap_m: float = 0.0
    """tall_grass: how far off the route the band ends on that side, metres."""

    @property
    def length_m(self) -> float:
        return self.end_m - self.start_m


@dc.dataclass(frozen=True)
class Course:
    seed: int
    version: int
    heading: float
    """Direction of the route (start to goal) in the world frame, radians."""
    start_yaw: float
    """The robot's yaw at the start, radians (anything relative to `heading`)."""
    length_m: float
    sections: tuple[Section, ...]

    @property
    def name(self) -> str:
        return f"c{self.seed}"

    @property
    def direction(self) -> np.ndarray:
        return np.array([math.cos(self.heading), math.sin(self.heading)])

    @property
    def goal(self) -> np.ndarray:
        return self.length_m * self.direction

    @property
    def optimal_time_s(self) -> float:
        """OT: the route's length at the top speed, seconds."""
        return self.length_m / TOP_SPEED

    @property
    def time_limit_s(self) -> float:
        """Four times OT plus 20 s: the slowest demonstrator (0.3 m/s on large rocks) finishes
        a course of large rocks within it."""
        return 4.0 * self.optimal_time_s + 20.0

    def Station(self, xy: np.ndarray) -> np.ndarray:
        """Station s along the route (m) of world points (..., 2)."""
        return np.asarray(xy, float) @ self.direction

    def Lateral(self, xy: np.ndarray) -> np.ndarray:
        """Offset to the left of the route (m) of world points (..., 2)."""
        d = self.direction
        return np.asarray(xy, float) @ np.array([-d[1], d[0]])

    def SectionAt(self, station: float) -> int:
        """Index of the section at a station (clipped to the first and the last)."""
        for k, section in enumerate(self.sections):
            if station < section.end_m:
                return k
        return len(self.sections) - 1

    def Terrain(self) -> PatchworkTerrain:
        """The ground and its obstacles as a `PatchworkTerrain` (the layout has no jitter)."""
        d, n = self.direction, np.array([-self.direction[1], self.direction[0]])
        corners = [s * d + w * n for s in (-START_MARGIN, self.length_m + GOAL_MARGIN)
                   for w in (-HALF_WIDTH, HALF_WIDTH)]
        low, high = np.min(corners, axis=0), np.max(corners, axis=0)
        across = 2.0 * float(np.hypot(*(high - low)))  # a stripe spans the whole terrain
        patches = []
        last = len(self.sections) - 1
        for k, section in enumerate(self.sections):
            begin = -START_MARGIN - 1.0 if k == 0 else section.start_m
            end = self.length_m + GOAL_MARGIN + 1.0 if k == last else section.end_m
            ground = "short_grass" if section.type == "tall_grass" else section.type
            middle = 0.5 * (begin + end) * d
            ripples = (list(RIPPLES[section.type])
                       if self.version >= 5 and section.type in RIPPLES else [])
            patches.append(TerrainPatch(type=ground, center=_List(middle),
                                        size=[end - begin, across], yaw=self.heading,
                                        edge_noise=0.25, ripples=ripples))
            if section.type == "tall_grass":
                # The band: from beyond the far edge of the terrain to `grass_gap_m` off the
                # route on its open side, 0.5 m short of the section's ends.
                band_width = across
                offset = section.grass_side * (section.grass_gap_m - band_width / 2)
                centre = 0.5 * (section.start_m + section.end_m) * d + offset * n
                patches.append(TerrainPatch(
                    type="tall_grass", center=_List(centre),
                    size=[max(section.length_m - 1.0, 1.0), band_width], yaw=self.heading,
                    edge_noise=0.4))
        if self.version >= 5:
            patches += self.RootPatches(across)
        return PatchworkTerrain(
            size_x=_Round(high[0] - low[0]), size_y=_Round(high[1] - low[1]),
            center=_List(0.5 * (low + high)), resolution=RESOLUTION,
            hazard_resolution=HAZARD_GRIDS[self.version], base="short_grass",
            patches=patches, relief=0.06, relief_wavelength=12.0, flat_center=[0.0, 0.0],
            flat_radius=1.0, keep_clear=1.5, keep_clear_mode="redraw",  # version 3's worlds
            **_Obstacles({s.type for s in self.sections}))

    def RootPatches(self, across: float) -> list[TerrainPatch]:
        """Version 5's roots (`ROOTS`): on each section of a rooted type, one patch of one
        ripple period across the terrain every `spacing` metres, the first `spacing` / 2 into
        the section, none within half a wavelength of its end."""
        d = self.direction
        patches = []
        for section in self.sections:
            if section.type not in ROOTS:
                continue
            amplitude, wavelength, spacing = ROOTS[section.type]
            station = section.start_m + 0.5 * spacing
            while station + wavelength <= section.end_m:
                patches.append(TerrainPatch(type=section.type, center=_List(station * d),
                                            size=[wavelength, across], yaw=self.heading,
                                            ripples=[amplitude, wavelength]))
                station += spacing
        return patches

    def Failure(self) -> FailureConfig:
        """When a trial on this course fails: the default rules, the ride limit, the edge rule."""
        return FailureConfig(max_vertical_acceleration=RIDE_LIMIT, edge_margin=EDGE_MARGIN)

    def Scenario(self, trial_seed: int) -> ScenarioConfig:
        """The scenario of one trial on this course."""
        return ScenarioConfig(terrain=self.Terrain(), start=[0.0, 0.0, _Round(self.start_yaw, 4)],
                              goal=_List(self.goal), goal_radius=GOAL_RADIUS,
                              time_limit=_Round(self.time_limit_s), seed=int(trial_seed),
                              sections=[RouteSection(s.type, s.end_m) for s in self.sections])


def GenerateCourse(seed: int, version: int = GENERATOR_VERSION) -> Course:
    """The course of one generator seed in one of `VERSIONS`. Versions 4 and 5 draw the same
    route and sections for a seed (so its sections, OT and score are the same); only the
    ground differs (`Course.Terrain`)."""
    if version not in VERSIONS:
        raise ValueError(f"generator version {version}: this code generates versions "
                         f"{', '.join(map(str, VERSIONS))}")
    rng = np.random.default_rng([int(seed), ROUTE_STREAM, 0xC0C5E])
    length = float(rng.uniform(*LENGTH_RANGE))
    heading = float(rng.uniform(-math.pi, math.pi))
    start_yaw = _Wrap(heading + float(rng.uniform(-math.pi, math.pi)))
    count = int(np.clip(round(length / 8.0), 3, 5))
    spare = length - count * MIN_SECTION_LENGTH
    lengths = MIN_SECTION_LENGTH + spare * rng.dirichlet(2.0 * np.ones(count))
    types = rng.choice(len(SECTION_TYPES), size=count, replace=False)
    ends = np.cumsum(lengths)
    sections = []
    for k, type_index in enumerate(types):
        begin = 0.0 if k == 0 else float(ends[k - 1])
        section = Section(type=SECTION_TYPES[int(type_index)], start_m=_Round(begin),
                          end_m=_Round(length if k == count - 1 else float(ends[k])))
        if section.type == "tall_grass":
            section = dc.replace(section, grass_side=int(rng.choice([-1, 1])),
                                 grass_gap_m=_Round(float(rng.uniform(*GRASS_GAP_RANGE))))
        sections.append(section)
    return Course(seed=int(seed), version=int(version), heading=_Round(heading, 4),
                  start_yaw=_Round(start_yaw, 4), length_m=_Round(length), sections=tuple(sections))


# --- Difficulty (BARN-style) -----------------------------------------------------------------


def CourseDifficulty(course: Course, trial_seed: int) -> dict[str, float]:
    """The difficulty metrics of one (course, seed), from the placed obstacles and ground.

    - length_m: the route's length;
    - turn_rad: |start yaw - route heading| (pi: the goal straight behind the robot);
    - obstacle_density: obstacles (trees, logs, rocks >= `OBSTACLE_HEIGHT` tall) per m^2
      within 2 m of the route;
    - narrowest_gap_m: the tightest passage near the route: over the obstacles within 2 m of
      it, the smallest edge-to-edge distance to another obstacle (5 m when none is closer);
    - rough_fraction, unseen_fraction, grass_fraction: the share of the route's length over
      `ROUGH_SECTION_TYPES`, `UNSEEN_SECTION_TYPES` and tall grass.
    """
    from nauts_drake.world.obstacles import PlaceObstacles
    from nauts_drake.world.patchwork import MakeTerrainMap
    from nauts_drake.world.world import KeepClearDiscs

    scenario = course.Scenario(trial_seed)
    tmap = MakeTerrainMap(scenario.terrain, scenario.seed)
    layout = PlaceObstacles(scenario.terrain, tmap, scenario.seed, KeepClearDiscs(scenario))
    discs = ObstacleDiscs(layout)
    near = np.zeros(0, bool)
    if len(discs):
        station = course.Station(discs[:, :2])
        lateral = np.abs(course.Lateral(discs[:, :2]))
        near = (station >= 0) & (station <= course.length_m) & (lateral - discs[:, 2] <= 2.0)
    gap = 5.0
    for k in np.flatnonzero(near):
        others = np.delete(discs, k, axis=0)
        if len(others):
            edge = np.hypot(*(others[:, :2] - discs[k, :2]).T) - others[:, 2] - discs[k, 2]
            gap = min(gap, float(max(edge.min(), 0.0)))
    share = {name: sum(s.length_m for s in course.sections if s.type in types) / course.length_m
             for name, types in (("rough", ROUGH_SECTION_TYPES), ("unseen", UNSEEN_SECTION_TYPES),
                                 ("grass", ("tall_grass",)))}
    return {"length_m": course.length_m,
            "turn_rad": abs(_Wrap(course.start_yaw - course.heading)),
            "obstacle_density": float(np.count_nonzero(near)) / (4.0 * course.length_m),
            "narrowest_gap_m": gap,
            "rough_fraction": share["rough"], "unseen_fraction": share["unseen"],
            "grass_fraction": share["grass"]}


def ObstacleDiscs(layout) -> np.ndarray:
    """(K, 3) discs [x, y, radius] of the obstacles that block the robot: trees, logs (each a
    chain of discs along it), rocks at least `OBSTACLE_HEIGHT` tall."""
    discs = [(t.position[0], t.position[1], t.radius) for t in layout.trees]
    for log in layout.logs:
        half = 0.5 * log.length
        direction = np.array([math.cos(log.yaw), math.sin(log.yaw)])
        for f in np.linspace(-1.0, 1.0, max(2, int(log.length / log.radius / 2) + 1)):
            x, y = np.asarray(log.center[:2]) + f * half * direction
            discs.append((x, y, log.radius))
    for rock in layout.rocks:
        if rock.height_above_ground >= OBSTACLE_HEIGHT:
            discs.append((rock.center[0], rock.center[1], max(rock.semi_axes[:2])))
    return np.array(discs, float).reshape(-1, 3)


# --- Helpers ---------------------------------------------------------------------------------


def _Obstacles(types: set[str]) -> dict[str, list]:
    """The obstacle fields of the section types present (keyed by their ground type)."""
    fields: dict[str, list] = {"rocks": [], "trees": [], "logs": [], "branches": [], "grass": []}
    if "medium_rocks" in types:
        fields["rocks"].append(RockField(ground="medium_rocks", density=0.5,
                                         diameter=[0.10, 0.20], buried=0.35, min_spacing=0.5))
    if "large_rocks" in types:
        fields["rocks"].append(RockField(ground="large_rocks", density=0.12,
                                         diameter=[0.20, 0.35], buried=0.4, min_spacing=1.0))
    if "forest" in types:
        fields["trees"].append(TreeField(ground="forest", density=0.04,
                                         trunk_radius=[0.12, 0.25], min_spacing=2.5,
                                         look="bark_brown"))
        fields["logs"].append(LogField(ground="forest", density=0.006, length=[1.5, 3.0],
                                       radius=[0.08, 0.14], look="log_brown"))
    if "leaf_litter" in types:
        fields["trees"].append(TreeField(ground="leaf_litter", density=0.045,
                                         trunk_radius=[0.10, 0.22], min_spacing=2.4,
                                         look="bark_birch"))
        fields["logs"].append(LogField(ground="leaf_litter", density=0.006, length=[1.5, 3.0],
                                       radius=[0.08, 0.14], look="log_mossy"))
        fields["rocks"].append(RockField(ground="leaf_litter", density=0.03,
                                         diameter=[0.15, 0.30], buried=0.4, min_spacing=1.0))
        fields["branches"].append(BranchField(ground="leaf_litter", density=0.02,
                                              length=[0.6, 1.4], thickness=[0.025, 0.05]))
    if "tall_grass" in types:
        fields["rocks"].append(RockField(ground="tall_grass", density=0.03,
                                         diameter=[0.28, 0.40], buried=0.3, inset=1.5,
                                         min_spacing=2.0))
        fields["grass"].append(TallGrassField(ground="tall_grass", density=2.5,
                                              height=[0.6, 1.2]))
    return fields


def _Wrap(angle: float) -> float:
    return float((angle + math.pi) % (2 * math.pi) - math.pi)


def _Round(value: float, digits: int = 3) -> float:
    return round(float(value), digits)


def _List(point: np.ndarray) -> list[float]:
    return [_Round(v) for v in point]
