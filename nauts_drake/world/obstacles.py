"""Rocks, trees, logs and branches: where a scenario's seed puts them, and their geometry.

`PlaceObstacles` scatters every field of a `PatchworkTerrain` (`rocks`, `trees`, `logs`,
`branches`) over the ground of its terrain type, by dart throwing with minimum spacings, away
from the start and the goal. `AddObstacles` registers them on the plant:

- **Rocks** (ellipsoids), **trees** (trunk cylinders) and **logs** (lying cylinders) are welded
  to the world and *rigid hydroelastic*: the Husky's wheels and chassis are compliant, so they
  meet in hydroelastic contact; being on the world body they never touch the terrain (a rigid
  primitive against the rigid ground mesh would fall back to point contact, which uses the
  mesh's convex hull). Their looks are drawn into the terrain's visual tiles (one render object
  per tile, not one per rock: VTK costs about 35-60 us per object per frame here).
- **Branches** are light and deformable: with `free: false` (the shipped scenarios) a soft
  *compliant* hydroelastic box welded to the world, that a wheel presses half flat as it rolls
  over; with `free: true` a free body (compliant box resting on the rigid ground) that the
  robot can push. Free branches are dear: every compliant geometry that rests on the ground
  mesh costs about as much contact work as a wheel (measured: the test forest's 11 free
  branches took its real-time factor from 5.2 to 1.1; 2-3 of them to 2.2).
- Tree canopies are drawn for illustration only (recordings); the camera, pitched down, never
  sees that high, and top-down pictures then show the ground.

A rock's collision shape is the plain ellipsoid; its drawn shape is the same ellipsoid with
small lumps (up to 12% of the radius).

Frames: world W, z up; metres, kilograms.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    Cylinder,
    Ellipsoid,
    GeometryInstance,
    IllustrationProperties,
    Mesh,
    PerceptionProperties,
    ProximityProperties,
    Rgba,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import SpatialInertia

from nauts_drake.spec.world import (
    LOG_LOOKS,
    TREE_LOOKS,
    BranchField,
    LogField,
    PatchworkTerrain,
    RockField,
    TreeField,
)
from nauts_drake.world.meshes import (
    BoxMesh,
    CylinderMesh,
    ObjBuilder,
    RockMesh,
    Transform,
    VertexNormals,
    WorldCacheDir,
    WriteObj,
)
from nauts_drake.world.patchwork import Rng, TerrainMap, TileAt, VisualTile
from nauts_drake.world.terrain_types import GetTerrainType

ROCK_FRICTION = 0.7
WOOD_FRICTION = 0.6
BRANCH_MODULUS = 5e6
"""Hydroelastic modulus of a free branch's compliant box, Pa."""
SOFT_BRANCH_MODULUS = 2e5
"""Hydroelastic modulus of a welded (deformable) branch: a wheel presses it half flat, Pa."""
TREE_COLLISION_HEIGHT = 2.0
"""Only the lowest 2 m of a trunk has collision geometry (the robot is 0.4 m tall)."""
CANOPY_COLOR = Rgba(0.20, 0.36, 0.14, 1.0)


@dc.dataclass(frozen=True)
class Rock:
    center: tuple[float, float, float]
    """Centre of the ellipsoid in the world, metres."""
    rpy: tuple[float, float, float]
    """Orientation of the ellipsoid's axes (roll, pitch, yaw), radians."""
    semi_axes: tuple[float, float, float]
    height_above_ground: float
    """Top of the rock above the ground under its centre, metres."""
    field: int
    """Index of its `RockField` in the config."""

    @property
    def pose(self) -> RigidTransform:
        return RigidTransform(RollPitchYaw(*self.rpy), np.asarray(self.center))


@dc.dataclass(frozen=True)
class Tree:
    position: tuple[float, float, float]
    """Foot of the trunk (on the ground), metres."""
    radius: float
    height: float
    look: str


@dc.dataclass(frozen=True)
class Log:
    center: tuple[float, float, float]
    yaw: float
    radius: float
    length: float
    look: str

    @property
    def pose(self) -> RigidTransform:
        """Cylinder frame: its z axis along the log (horizontal, heading `yaw`)."""
        return RigidTransform(RotationMatrix.MakeZRotation(self.yaw)
                              @ RotationMatrix.MakeYRotation(np.pi / 2), np.asarray(self.center))


@dc.dataclass(frozen=True)
class Branch:
    center: tuple[float, float, float]
    yaw: float
    size: tuple[float, float, float]
    """Box extents [length, thickness, thickness], metres."""
    mass: float
    free: bool

    @property
    def pose(self) -> RigidTransform:
        return RigidTransform(RotationMatrix.MakeZRotation(self.yaw), np.asarray(self.center))


@dc.dataclass
class ObstacleLayout:
    rocks: list[Rock] = dc.field(default_factory=list)
    trees: list[Tree] = dc.field(default_factory=list)
    logs: list[Log] = dc.field(default_factory=list)
    branches: list[Branch] = dc.field(default_factory=list)
    shortfalls: list[Shortfall] = dc.field(default_factory=list)
    """The fields that could not place what their density asked for."""


@dc.dataclass(frozen=True)
class Shortfall:
    """A field that placed fewer objects than its density times its ground's area."""

    field: str
    """Its path in the terrain config, e.g. `trees[0]`."""
    placed: int
    """In the world."""
    asked: int
    cleared: int = 0
    """Drawn, then taken away near the start or the goal (`keep_clear_mode: remove`)."""

    def Message(self) -> str:
        where = ("among the other fields' objects" if self.cleared == 0 else
                 f"among the other fields' objects, and {self.cleared} more were taken away "
                 "near the start and the goal")
        return (f"scenario.terrain.{self.field}: placed {self.placed} of the {self.asked} its "
                f"density asks for (no room left at its spacing {where})")


# --- Placement -------------------------------------------------------------------------------


def PlaceObstacles(config: PatchworkTerrain, tmap: TerrainMap, seed: int,
                   keep_clear: list[tuple[float, float, float]]) -> ObstacleLayout:
    """Every obstacle of the config, placed by the seed, none within the `keep_clear` discs
    (x, y, radius: the start and the goal). `config.keep_clear_mode` says how: `remove` draws
    them as if there were no discs and then drops those whose footprint enters one (so where
    the discs are changes nothing else); `redraw` rejects candidate centres inside a disc
    (widened by the field's largest extent) while drawing."""
    layout = ObstacleLayout()
    remove = config.keep_clear_mode == "remove"
    taken: list[tuple[float, float, float]] = [] if remove else list(keep_clear)

    def Place(kind: str, fields: list, place) -> list:
        placed = []
        for k, field in enumerate(fields):
            drawn = place(k, field)
            kept = [o for o in drawn if not (remove and any(
                FootprintDistance(o, x, y) < r for x, y, r in keep_clear))]
            asked = _Count(field.density, tmap.area(field.ground))
            if len(drawn) < asked:
                layout.shortfalls.append(Shortfall(f"{kind}[{k}]", len(kept), asked,
                                                   len(drawn) - len(kept)))
            placed += kept
        return placed

    layout.trees = Place("trees", config.trees, lambda k, field: _PlaceTrees(
        field, tmap, Rng(seed, "trees", k), taken))
    layout.logs = Place("logs", config.logs, lambda k, field: _PlaceLogs(
        field, tmap, Rng(seed, "logs", k), taken))
    layout.rocks = Place("rocks", config.rocks, lambda k, field: _PlaceRocks(
        field, k, tmap, Rng(seed, "rocks", k), taken))
    layout.branches = Place("branches", config.branches, lambda k, field: _PlaceBranches(
        field, tmap, Rng(seed, "branches", k), taken))
    return layout


def FootprintDistance(obstacle: Rock | Tree | Log | Branch, x: float, y: float) -> float:
    """Horizontal distance from (x, y) to the obstacle's footprint (0 on it), metres: a rock's
    largest semi-axis and a trunk's radius as discs, a log or branch as its axis widened by its
    radius or half its thickness."""
    if isinstance(obstacle, Tree):
        cx, cy, _ = obstacle.position
        return max(0.0, float(np.hypot(x - cx, y - cy)) - obstacle.radius)
    if isinstance(obstacle, Rock):
        cx, cy, _ = obstacle.center
        return max(0.0, float(np.hypot(x - cx, y - cy)) - max(obstacle.semi_axes))
    if isinstance(obstacle, Log):
        half, width = obstacle.length / 2, obstacle.radius
    else:
        half, width = obstacle.size[0] / 2, obstacle.size[1] / 2
    cx, cy, _ = obstacle.center
    along = np.array([np.cos(obstacle.yaw), np.sin(obstacle.yaw)])
    offset = np.array([x - cx, y - cy])
    s = float(np.clip(offset @ along, -half, half))
    return max(0.0, float(np.linalg.norm(offset - s * along)) - width)


def ObstaclesAt(layout: ObstacleLayout, x: float, y: float) -> list[str]:
    """The obstacles whose footprint holds (x, y), named by kind, index and place."""
    found = []
    for kind in ("rocks", "trees", "logs", "branches"):
        for k, obstacle in enumerate(getattr(layout, kind)):
            if FootprintDistance(obstacle, x, y) <= 0.0:
                c = obstacle.position if isinstance(obstacle, Tree) else obstacle.center
                found.append(f"{kind[:-1]} {k} at ({c[0]:.2f}, {c[1]:.2f})")
    return found


def ScatterPoints(rng: np.random.Generator, tmap: TerrainMap, on: str, count: int,
                  min_spacing: float, taken: list[tuple[float, float, float]],
                  inset: float = 0.0, radius: float = 0.0) -> list[tuple[float, float]]:
    """Up to `count` points on ground of type `on`, at least `inset` inside it, `min_spacing`
    apart, outside every disc in `taken` (each point's disc `radius` included)."""
    GetTerrainType(on)
    f = tmap.field
    points: list[tuple[float, float]] = []
    if count <= 0 or tmap.area(on) == 0:
        return points
    disc = np.array(taken, float).reshape(-1, 3)
    attempts = 0
    while len(points) < count and attempts < 40 * count + 200:
        batch = 64
        attempts += batch
        xs = rng.uniform(f.x0, f.x_max, batch)
        ys = rng.uniform(f.y0, f.y_max, batch)
        for x, y in zip(xs, ys, strict=True):
            if len(points) >= count:
                break
            if tmap.terrain_type_at(x, y) != on:
                continue
            if inset > 0 and tmap.depth_inside(on, x, y) < inset:
                continue
            if len(disc) and np.any(np.hypot(disc[:, 0] - x, disc[:, 1] - y)
                                    < disc[:, 2] + radius):
                continue
            if points and np.min(np.hypot(*(np.array(points) - (x, y)).T)) < min_spacing:
                continue
            points.append((float(x), float(y)))
    return points


def _Count(density: float, area: float) -> int:
    return int(round(max(density, 0.0) * area))


def _PlaceTrees(field: TreeField, tmap: TerrainMap, rng, taken) -> list[Tree]:
    if field.look not in TREE_LOOKS:
        raise ValueError(f"tree look must be one of {TREE_LOOKS}, got {field.look!r}")
    count = _Count(field.density, tmap.area(field.ground))
    trees = []
    for x, y in ScatterPoints(rng, tmap, field.ground, count, field.min_spacing, taken,
                              radius=max(field.trunk_radius)):
        r = rng.uniform(*field.trunk_radius)
        h = rng.uniform(*field.height)
        trees.append(Tree((x, y, tmap.field.height(x, y) - 0.05), r, h, field.look))
        taken.append((x, y, r + 0.2))
    return trees


def _PlaceLogs(field: LogField, tmap: TerrainMap, rng, taken) -> list[Log]:
    if field.look not in LOG_LOOKS:
        raise ValueError(f"log look must be one of {LOG_LOOKS}, got {field.look!r}")
    count = _Count(field.density, tmap.area(field.ground))
    logs = []
    for x, y in ScatterPoints(rng, tmap, field.ground, count, max(field.length), taken,
                              radius=max(field.length) / 2):
        length = rng.uniform(*field.length)
        radius = rng.uniform(*field.radius)
        yaw = rng.uniform(0, np.pi)
        s = np.linspace(-length / 2, length / 2, 7)
        ground = np.min(tmap.field.height(x + s * np.cos(yaw), y + s * np.sin(yaw)))
        z = ground + radius * (1 - 2 * field.buried)
        logs.append(Log((x, y, float(z)), float(yaw), radius, length, field.look))
        taken.append((x, y, length / 2))
    return logs


def _PlaceRocks(field: RockField, index: int, tmap: TerrainMap, rng, taken) -> list[Rock]:
    count = _Count(field.density, tmap.area(field.ground))
    d_max = max(field.diameter)
    rocks = []
    new_discs = []
    for x, y in ScatterPoints(rng, tmap, field.ground, count, max(field.min_spacing, d_max), taken,
                              inset=field.inset, radius=d_max / 2):
        d = rng.uniform(*field.diameter)
        a = d / 2
        b = a * rng.uniform(0.65, 1.0)
        c = a * rng.uniform(0.6, 0.9)
        yaw = rng.uniform(-np.pi, np.pi)
        roll, pitch = rng.uniform(-0.15, 0.15, 2)
        ring = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        ground = min(tmap.field.height(x, y), float(np.min(tmap.field.height(
            x + a * np.cos(ring), y + a * np.sin(ring)))))
        z = ground + c * (1 - 2 * field.buried)
        rocks.append(Rock((x, y, float(z)), (float(roll), float(pitch), float(yaw)),
                          (float(a), float(b), float(c)),
                          float(z + c - tmap.field.height(x, y)), index))
        new_discs.append((x, y, a))
    taken += new_discs
    return rocks


def _PlaceBranches(field: BranchField, tmap: TerrainMap, rng, taken) -> list[Branch]:
    count = _Count(field.density, tmap.area(field.ground))
    branches = []
    for x, y in ScatterPoints(rng, tmap, field.ground, count, max(field.length) / 2, taken,
                              radius=max(field.length) / 2):
        length = rng.uniform(*field.length)
        t = rng.uniform(*field.thickness)
        yaw = rng.uniform(0, np.pi)
        s = np.linspace(-length / 2, length / 2, 7)
        ground = tmap.field.height(x + s * np.cos(yaw), y + s * np.sin(yaw))
        z = (np.max(ground) + t / 2 + 0.002) if field.free else (np.min(ground) + t / 4)
        branches.append(Branch((x, y, float(z)), float(yaw), (length, t, t),
                               field.wood_density * length * t * t, field.free))
        taken.append((x, y, 0.15))
    return branches


# --- Registration -----------------------------------------------------------------------------


def _Rigid(friction: float, resolution_hint: float | None = None) -> ProximityProperties:
    props = ProximityProperties()
    if resolution_hint is None:
        AddRigidHydroelasticProperties(props)
    else:
        AddRigidHydroelasticProperties(resolution_hint, props)
    AddContactMaterial(friction=CoulombFriction(friction, friction), properties=props)
    return props


def AddObstacles(plant: MultibodyPlant, layout: ObstacleLayout, tiles: list[VisualTile],
                 seed: int, cache_dir=None) -> list:
    """Registers the obstacles' collision geometry (and the free branches' bodies) on `plant`
    and draws the static ones into `tiles` (written later with the terrain). Returns the free
    branch bodies."""
    world = plant.world_body()
    rng = Rng(seed, "rocks", 999)  # the lumps of the drawn rocks
    for k, rock in enumerate(layout.rocks):
        hint = max(min(rock.semi_axes) / 2, 0.02)
        plant.RegisterCollisionGeometry(world, rock.pose, Ellipsoid(*rock.semi_axes),
                                        f"rock_{k}", _Rigid(ROCK_FRICTION, hint))
        v, f, uv = RockMesh(np.asarray(rock.semi_axes), rng)
        X = rock.pose
        verts = Transform(v, X.rotation().matrix(), X.translation())
        TileAt(tiles, *rock.center[:2]).Add("rock", verts, f,
                                                 VertexNormals(verts, f), uv)
    for k, tree in enumerate(layout.trees):
        x, y, z = tree.position
        X = RigidTransform([x, y, z + TREE_COLLISION_HEIGHT / 2])
        plant.RegisterCollisionGeometry(world, X, Cylinder(tree.radius, TREE_COLLISION_HEIGHT),
                                        f"tree_{k}", _Rigid(WOOD_FRICTION, tree.radius / 2))
        v, f, n, uv = CylinderMesh(tree.radius, tree.height, segments=10)
        TileAt(tiles, x, y).Add(tree.look, v + [x, y, z + tree.height / 2], f, n, uv)
        canopy = IllustrationProperties()
        canopy.AddProperty("phong", "diffuse", CANOPY_COLOR)
        r_canopy = 0.25 * tree.height
        instance = GeometryInstance(
            RigidTransform([x, y, z + tree.height - 0.6 * r_canopy]),
            Ellipsoid(r_canopy, r_canopy, 0.9 * r_canopy), f"canopy_{k}")
        instance.set_illustration_properties(canopy)
        plant.RegisterVisualGeometry(world, instance)
    for k, log in enumerate(layout.logs):
        plant.RegisterCollisionGeometry(world, log.pose, Cylinder(log.radius, log.length),
                                        f"log_{k}", _Rigid(WOOD_FRICTION, log.radius / 2))
        v, f, n, uv = CylinderMesh(log.radius, log.length, segments=12)
        X = log.pose
        R = X.rotation().matrix()
        TileAt(tiles, *log.center[:2]).Add(log.look, Transform(v, R, X.translation()), f,
                                                n @ R.T, uv)
    bodies = []
    directory = WorldCacheDir(cache_dir)
    branch_mesh = None
    for k, branch in enumerate(layout.branches):
        v, f, n, uv = BoxMesh(np.asarray(branch.size))
        if not branch.free:
            props = ProximityProperties()
            AddCompliantHydroelasticProperties(min(branch.size) / 2, SOFT_BRANCH_MODULUS, props)
            AddContactMaterial(dissipation=3.0, friction=CoulombFriction(WOOD_FRICTION,
                                                                         WOOD_FRICTION),
                               properties=props)
            plant.RegisterCollisionGeometry(world, branch.pose, Box(*branch.size),
                                            f"branch_{k}", props)
            X = branch.pose
            R = X.rotation().matrix()
            TileAt(tiles, *branch.center[:2]).Add("branch", Transform(v, R, X.translation()),
                                                       f, n @ R.T, uv)
            continue
        body = plant.AddRigidBody(f"branch_{k}", SpatialInertia.SolidBoxWithMass(
            branch.mass, *branch.size))
        props = ProximityProperties()
        AddCompliantHydroelasticProperties(min(branch.size) / 2, BRANCH_MODULUS, props)
        AddContactMaterial(dissipation=3.0, friction=CoulombFriction(WOOD_FRICTION,
                                                                     WOOD_FRICTION),
                           properties=props)
        plant.RegisterCollisionGeometry(body, RigidTransform(), Box(*branch.size),
                                        f"branch_{k}", props)
        # Unit box drawn scaled: one mesh file for every branch.
        if branch_mesh is None:
            mesh = ObjBuilder()
            uv_v, uv_f, uv_n, uv_uv = BoxMesh(np.ones(3))
            mesh.Add("branch", uv_v, uv_f, uv_n, uv_uv)
            branch_mesh = WriteObj(mesh, "branch", directory)
        instance = GeometryInstance(RigidTransform(),
                                    Mesh(str(branch_mesh), np.asarray(branch.size)),
                                    f"branch_{k}_visual")
        instance.set_illustration_properties(IllustrationProperties())
        instance.set_perception_properties(PerceptionProperties())
        plant.RegisterVisualGeometry(body, instance)
        plant.SetDefaultFloatingBaseBodyPose(body, branch.pose)
        bodies.append(body)
    return bodies
