"""The whole world of a scenario: terrain, obstacles, tall grass, soft ground.

    world = AddWorld(builder, plant, scene_graph, spec.scenario)   # before plant.Finalize()
    husky = AddHusky(plant)
    plant.Finalize()
    ConnectWorld(builder, world, plant, husky)

`AddWorld` registers everything the scenario's terrain config describes; for a
`PatchworkTerrain` that is the typed ground (collision mesh per type, textured visual tiles), the
rocks, trees, logs and branches (`nauts_drake.world.obstacles`), and one `TallGrass` system per
grass field. `ConnectWorld` wires the systems that need the robot: the grass and the rolling
resistance read the Husky's state and push on its base_link. `FlatTerrain` and `RoughTerrain`
give the bare heightfield as before (no extra systems).

`World.terrain_type_at(x, y)` answers from the very triangles registered; `World.Fingerprint()`
hashes the meshes and every placement (same seed -> same fingerprint).
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from nauts_drake.io import UserInputError
from nauts_drake.signals import HUSKY_STATE
from nauts_drake.spec.registry import EntryFor
from nauts_drake.spec.world import PatchworkTerrain, ScenarioConfig
from nauts_drake.world.grass import GrassLayout, PlaceGrass, TallGrass
from nauts_drake.world.obstacles import AddObstacles, ObstacleLayout, ObstaclesAt, PlaceObstacles
from nauts_drake.world.patchwork import (
    AddTerrainCollision,
    AddVisualTiles,
    MakeTerrainMap,
    TerrainMap,
    TerrainVisualTiles,
)
from nauts_drake.world.soft_ground import RollingResistance
from nauts_drake.world.terrain import AddTerrain, Heightfield

START_FOOTPRINT = 0.6
"""Radius around the start pose kept clear of objects beyond `keep_clear`, metres."""


@dc.dataclass
class World:
    scenario: ScenarioConfig
    terrain_map: TerrainMap
    obstacles: ObstacleLayout
    grass_layouts: list[GrassLayout]
    grass: list[TallGrass]
    branch_bodies: list
    mesh_paths: list[Path]
    scene_graph: SceneGraph
    rolling_resistance: RollingResistance | None = None

    @property
    def heightfield(self) -> Heightfield:
        return self.terrain_map.field

    def terrain_type_at(self, x, y):
        """Terrain type name of the ground under world (x, y) (arrays give arrays)."""
        return self.terrain_map.terrain_type_at(x, y)

    def Fingerprint(self) -> str:
        """Hash of every mesh file's content and every placement (obstacles, tufts)."""
        h = hashlib.sha256()
        for path in sorted(self.mesh_paths, key=lambda p: p.name):
            h.update(Path(path).read_bytes())
        h.update(repr(self.obstacles).encode())
        for layout in self.grass_layouts:
            for array in (layout.base, layout.yaw, layout.variant):
                h.update(np.ascontiguousarray(array).tobytes())
        return h.hexdigest()


def AddWorld(builder: DiagramBuilder, plant: MultibodyPlant, scene_graph: SceneGraph,
             scenario: ScenarioConfig, cache_dir: Path | None = None) -> World:
    """Registers the scenario's world on `plant` (not yet finalized) and adds its systems to
    `builder`; call `ConnectWorld` once the Husky is in and the plant finalized. The terrain
    block's builder comes from the block registry (`nauts_drake.spec.registry`)."""
    add = EntryFor(scenario.terrain).Builder()
    return add(builder, plant, scene_graph, scenario, cache_dir)


def AddUniformWorld(builder: DiagramBuilder, plant: MultibodyPlant, scene_graph: SceneGraph,
                    scenario: ScenarioConfig, cache_dir: Path | None = None) -> World:
    """A `FlatTerrain` or `RoughTerrain`: one mesh of one terrain type, nothing on it."""
    config = scenario.terrain
    field, mesh_path = AddTerrain(plant, config, scenario.seed, cache_dir)
    tmap = TerrainMap.Uniform(field, config.terrain_type)
    return World(scenario, tmap, ObstacleLayout(), [], [], [], [mesh_path], scene_graph)


def AddPatchworkWorld(builder: DiagramBuilder, plant: MultibodyPlant, scene_graph: SceneGraph,
                      scenario: ScenarioConfig, cache_dir: Path | None = None) -> World:
    """A `PatchworkTerrain`: typed ground patches, obstacles, textured tiles and tall grass."""
    config = scenario.terrain
    seed = scenario.seed
    tmap = MakeTerrainMap(config, seed)
    keep_clear = KeepClearDiscs(scenario)
    obstacles = PlaceObstacles(config, tmap, seed, keep_clear)
    CheckGoalClear(scenario, obstacles)
    for shortfall in obstacles.shortfalls:  # said, not silent (the run goes on with fewer)
        logging.getLogger("nauts_drake").warning("%s", shortfall.Message())
    paths = AddTerrainCollision(plant, tmap, cache_dir)
    tiles = TerrainVisualTiles(tmap)
    branch_bodies = AddObstacles(plant, obstacles, tiles, seed, cache_dir)
    paths += AddVisualTiles(plant, tiles, cache_dir)
    layouts, grass = [], []
    for k, field in enumerate(config.grass):
        layout = PlaceGrass(field, k, tmap, seed, keep_clear, config.keep_clear_mode)
        system = builder.AddNamedSystem(f"tall_grass_{k}", TallGrass(
            layout, scene_graph, cache_dir, seed, name=f"tall_grass_{k}"))
        builder.Connect(system.GetOutputPort("geometry_pose"),
                        scene_graph.get_source_pose_port(system.source_id))
        layouts.append(layout)
        grass.append(system)
    return World(scenario, tmap, obstacles, layouts, grass, branch_bodies, paths, scene_graph)


def PatchworkObstacles(scenario: ScenarioConfig) -> ObstacleLayout:
    """The obstacles `AddWorld` places for the scenario (none but for a `PatchworkTerrain`),
    without a plant: for labels computed from a recorded episode's spec."""
    config = scenario.terrain
    if not isinstance(config, PatchworkTerrain):
        return ObstacleLayout()
    tmap = MakeTerrainMap(config, scenario.seed)
    return PlaceObstacles(config, tmap, scenario.seed, KeepClearDiscs(scenario))


class GoalOnObstacleError(UserInputError):
    """The scenario's goal lies on an obstacle (with `keep_clear: 0`, nothing clears it)."""


def CheckGoalClear(scenario: ScenarioConfig, obstacles: ObstacleLayout) -> None:
    """Refuses a goal that lies on an obstacle's footprint, naming the obstacle."""
    on = ObstaclesAt(obstacles, scenario.goal[0], scenario.goal[1])
    if on:
        raise GoalOnObstacleError(
            f"scenario.goal {list(scenario.goal)} lies on {', '.join(on)} (seed "
            f"{scenario.seed}); move the goal, or set scenario.terrain.keep_clear > 0 to clear "
            "the obstacles near it")


def KeepClearDiscs(scenario: ScenarioConfig) -> list[tuple[float, float, float]]:
    """Discs (x, y, radius) around the start and the goal that no obstacle centre enters."""
    keep = scenario.terrain.keep_clear
    return [(scenario.start[0], scenario.start[1], keep + START_FOOTPRINT),
            (scenario.goal[0], scenario.goal[1], keep)]


def ConnectWorld(builder: DiagramBuilder, world: World, plant: MultibodyPlant,
                 husky: ModelInstanceIndex) -> None:
    """Wires the world's systems to the Husky: its state in, forces on its base_link out."""
    if not isinstance(world.scenario.terrain, PatchworkTerrain):
        return
    base = plant.GetBodyByName("base_link", husky)
    husky_state = plant.get_state_output_port(husky)
    mass = sum(plant.get_body(i).default_mass() for i in plant.GetBodyIndices(husky))
    rolling = builder.AddNamedSystem("rolling_resistance", RollingResistance(
        world.terrain_map, mass, base.index()))
    world.rolling_resistance = rolling
    sources = [rolling] + world.grass
    for system in sources:
        builder.Connect(husky_state, system.GetInputPort(HUSKY_STATE))
    for grass in world.grass:
        grass.SetRobotBody(base.index())
    mux = builder.AddNamedSystem("world_forces",
                                 ExternallyAppliedSpatialForceMultiplexer(len(sources)))
    for k, system in enumerate(sources):
        builder.Connect(system.GetOutputPort("spatial_forces"), mux.get_input_port(k))
    builder.Connect(mux.get_output_port(), plant.get_applied_spatial_force_input_port())
