"""Real-time factor of the terrain world: against the number of grass stalks, and per scenario.

    python benchmarks/terrain_rtf.py                 # both tables (about 10 minutes, 2 cores)
    python benchmarks/terrain_rtf.py --stalks-only   # or --scenarios-only
    python benchmarks/terrain_rtf.py --dynamic 0 100 500 2000 --json out/terrain_rtf.json

Table 1 -- stalks. The Husky drives at 0.8 m/s (open-loop wheel servo, no controller) through
an 8 m x 20 m band of tall grass on short-grass ground, for 10 s (it enters the band after
2.5 s). Two grass models side by side, each with the camera off and on (RgbdSensor at 5 Hz,
64 x 48, colour + depth, from nauts_drake.sensors):

- `tufts` (shipped, nauts_drake.world.grass): N tufts of 24 blades each; the density is
  N / 160 m^2, the drawing cells shrink with it (about 22 tufts per cell) and the per-tuft
  stiffness falls with it (the same push on the robot at every N).
- `multibody` (the naive design, for comparison; not shipped): N stalks, each a rod on two
  revolute joints in series (about y, then x, through a tiny body) with `RevoluteSpring`s,
  damping and limits, a chain of 3 collision spheres, stalk-terrain and stalk-stalk collisions
  filtered (the form a probe found stable; see DESIGN.md).

Table 2 -- scenarios. Every shipped diagram (diagrams/*.yaml except the two foundation ones),
as shipped (GoToGoal, EKF, sensors, camera at 5 Hz), for 15 s of simulated time, camera on and
off; and the full tall_grass trial to its verdict, camera on.

RTF = simulated seconds / wall seconds of `Simulator.AdvanceTo` (build time reported apart).
Other processes on the machine slow every figure alike; the load average is printed.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    CollisionFilterDeclaration,
    GeometryInstance,
    GeometrySet,
    IllustrationProperties,
    PerceptionProperties,
    ProximityProperties,
    Sphere,
)
from pydrake.geometry import Box as BoxShape
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import (
    BodyIndex,
    FixedOffsetFrame,
    RevoluteJoint,
    RevoluteSpring,
    SpatialInertia,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.diagram import StartPose  # noqa: E402
from nauts_drake.run import Simulate  # noqa: E402
from nauts_drake.sensors.camera import AddCamera  # noqa: E402
from nauts_drake.sensors.mount import SensorMount  # noqa: E402
from nauts_drake.spec.diagram import LoadDiagramSpec  # noqa: E402
from nauts_drake.spec.sensors import CameraConfig, ObservationConfig  # noqa: E402
from nauts_drake.spec.world import PatchworkTerrain, ScenarioConfig, TallGrassField, TerrainPatch  # noqa: E402
from nauts_drake.world.grass import PlaceGrass  # noqa: E402
from nauts_drake.world.husky import HUSKY, AddHusky  # noqa: E402
from nauts_drake.world.patchwork import MakeTerrainMap  # noqa: E402
from nauts_drake.world.world import AddWorld, ConnectWorld  # noqa: E402

BAND_AREA = 8.0 * 20.0
SPEED = 0.8
STALK_SIM_SECONDS = 10.0
SCENARIO_SIM_SECONDS = 15.0
SCENARIOS = ("concrete", "short_grass", "gravel", "medium_rocks", "large_rocks", "forest_train",
             "tall_grass", "forest")


def BandTerrain(stalks: int, tufts: bool) -> PatchworkTerrain:
    grass = []
    if stalks > 0 and tufts:
        density = stalks / BAND_AREA
        base = TallGrassField()
        grass = [dc.replace(base, density=density,
                            cell_size=base.cell_size * np.sqrt(base.density / density),
                            stiffness=base.stiffness * base.density / density)]
    return PatchworkTerrain(
        size_x=20.0, size_y=24.0, center=[6.0, 0.0], resolution=0.2, base="short_grass",
        patches=[TerrainPatch(type="tall_grass", center=[6.0, 0.0], size=[8.0, 20.0])],
        grass=grass)


def _PointContact() -> ProximityProperties:
    props = ProximityProperties()
    AddContactMaterial(friction=CoulombFriction(0.3, 0.3), properties=props)
    return props


def BuildBand(stalks: int, model: str, camera: bool):
    """The band world with the Husky, an open-loop wheel servo and optionally the camera."""
    scenario = ScenarioConfig(terrain=BandTerrain(stalks, model == "tufts"),
                              start=[0.0, 0.0, 0.0], goal=[30.0, 0.0], seed=1)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=0.005, discrete_contact_approximation="sap",
        contact_model="hydroelastic_with_fallback"), builder)
    world = AddWorld(builder, plant, scene_graph, scenario)
    count = len(world.grass_layouts[0]) if world.grass_layouts else 0
    if model == "multibody" and stalks > 0:
        layout = PlaceGrass(dc.replace(TallGrassField(), density=stalks / BAND_AREA), 0,
                            MakeTerrainMap(scenario.terrain, 1), 1, [])
        count = AddMultibodyStalks(plant, layout)
    husky = AddHusky(plant)
    plant.Finalize()
    if model == "multibody" and stalks > 0:
        _FilterStalks(plant, scene_graph)
    ConnectWorld(builder, world, plant, husky)
    rate = SPEED / HUSKY.wheel_radius
    wheels = builder.AddSystem(ConstantVectorSource(np.array([0.0] * 4 + [rate] * 4)))
    builder.Connect(wheels.get_output_port(), plant.get_desired_state_input_port(husky))
    if camera:
        mount = SensorMount(plant, scene_graph, husky, plant.GetBodyByName("base_link", husky),
                            ObservationConfig())
        AddCamera(builder, mount, CameraConfig())
    diagram = builder.Build()
    return diagram, plant, husky, world, count


def AddMultibodyStalks(plant, layout, stiffness: float = 2.0, damping: float = 0.3) -> int:
    """The naive grass: a jointed, sphere-chained stalk at each of the layout's tuft bases
    (see the module docstring); returns the count."""
    for k, (base, h) in enumerate(zip(layout.base, layout.height, strict=True)):
        anchor = plant.AddFrame(FixedOffsetFrame(f"stalk_{k}_anchor", plant.world_frame(),
                                                 RigidTransform(base)))
        hinge = plant.AddRigidBody(f"stalk_{k}_hinge", SpatialInertia.SolidSphereWithMass(
            1e-3, 0.01))
        rod = plant.AddRigidBody(f"stalk_{k}", SpatialInertia.SolidCylinderWithMassAboutEnd(
            0.05, 0.01, float(h), [0.0, 0.0, 1.0]))
        joints = [plant.AddJoint(RevoluteJoint(f"stalk_{k}_y", anchor, hinge.body_frame(),
                                               [0.0, 1.0, 0.0], damping)),
                  plant.AddJoint(RevoluteJoint(f"stalk_{k}_x", hinge.body_frame(),
                                               rod.body_frame(), [1.0, 0.0, 0.0], damping))]
        for joint in joints:
            joint.set_position_limits([-1.5], [1.5])
            plant.AddForceElement(RevoluteSpring(joint, 0.0, stiffness))
        for m, z in enumerate((h / 3, 2 * h / 3, h)):
            plant.RegisterCollisionGeometry(rod, RigidTransform([0.0, 0.0, z]), Sphere(0.03),
                                            f"stalk_{k}_{m}", _PointContact())
        instance = GeometryInstance(RigidTransform([0.0, 0.0, h / 2]),
                                    BoxShape(0.03, 0.03, float(h)), f"stalk_{k}_visual")
        instance.set_illustration_properties(IllustrationProperties())
        instance.set_perception_properties(PerceptionProperties())
        plant.RegisterVisualGeometry(rod, instance)
    return len(layout)


def _FilterStalks(plant, scene_graph) -> None:
    """Stalks jointed to the world still meet the terrain: filter stalk-world and stalk-stalk."""
    stalks = GeometrySet()
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        if body.name().startswith("stalk_"):
            stalks.Add(plant.GetCollisionGeometriesForBody(body))
    world = GeometrySet(plant.GetCollisionGeometriesForBody(plant.world_body()))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(stalks).ExcludeBetween(stalks, world))


def RunBand(stalks: int, model: str, camera: bool) -> dict:
    t0 = time.perf_counter()
    diagram, plant, husky, world, count = BuildBand(stalks, model, camera)
    build = time.perf_counter() - t0
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(context),
                          plant.GetBodyByName("base_link", husky),
                          StartPose(world.heightfield, 0.0, 0.0, 0.0))
    simulator.Initialize()
    t0 = time.perf_counter()
    simulator.AdvanceTo(STALK_SIM_SECONDS)
    wall = time.perf_counter() - t0
    x = plant.GetPositions(plant.GetMyContextFromRoot(context), husky)[4]
    objects = sum(g.num_render_objects for g in world.grass) if model == "tufts" else count
    return {"model": model, "stalks": count, "camera": camera, "build_s": round(build, 2),
            "rtf": round(STALK_SIM_SECONDS / wall, 2), "distance_m": round(float(x), 2),
            "grass_render_objects": objects}


def RunScenario(name: str, camera: bool, duration: float | None) -> dict:
    spec = LoadDiagramSpec(REPO / "diagrams" / f"{name}.yaml")
    spec = dc.replace(spec, sensors=dc.replace(spec.sensors, camera=dc.replace(
        spec.sensors.camera, enabled=camera)))
    t0 = time.perf_counter()
    result = Simulate(spec, duration=duration)
    total = time.perf_counter() - t0
    return {"scenario": name, "camera": camera, "sim_s": round(result.sim_time_s, 1),
            "build_s": round(total - result.wall_s, 2), "rtf": round(result.real_time_factor, 2),
            "verdict": "goal" if result.reached_goal else (
                result.failure if duration is None or result.failure != "timeout"
                else "(cut)")}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--stalks", type=int, nargs="*", default=[0, 100, 500, 2000])
    parser.add_argument("--dynamic", type=int, nargs="*", default=[0, 100, 500],
                        help="stalk counts for the naive multibody model (2000 takes minutes)")
    parser.add_argument("--stalks-only", action="store_true")
    parser.add_argument("--scenarios-only", action="store_true")
    parser.add_argument("--json", help="also write the rows to this JSON file")
    args = parser.parse_args(argv)
    print(f"# load average before: {os.getloadavg()[0]:.2f} (2 cores here)", flush=True)
    rows = []
    if not args.scenarios_only:
        print("\n| grass model | stalks | camera | grass render objects | build s | RTF | "
              "distance in 10 s (m) |\n|---|---|---|---|---|---|---|", flush=True)
        for model, counts in (("tufts", args.stalks), ("multibody", args.dynamic)):
            for n in counts:
                for camera in (False, True):
                    row = RunBand(n, model, camera)
                    rows.append(row)
                    print(f"| {model} | {row['stalks']} | {'on' if camera else 'off'} | "
                          f"{row['grass_render_objects']} | {row['build_s']} | {row['rtf']} | "
                          f"{row['distance_m']} |", flush=True)
    if not args.stalks_only:
        print("\n| scenario | camera | sim s | build s | RTF | verdict |\n"
              "|---|---|---|---|---|---|", flush=True)
        runs = [(n, c, SCENARIO_SIM_SECONDS) for n in SCENARIOS for c in (False, True)]
        runs.append(("tall_grass", True, None))
        for name, camera, duration in runs:
            row = RunScenario(name, camera, duration)
            label = name if duration else f"{name} (full trial)"
            rows.append(row)
            print(f"| {label} | {'on' if camera else 'off'} | {row['sim_s']} | {row['build_s']} "
                  f"| {row['rtf']} | {row['verdict']} |", flush=True)
    print(f"\n# load average after: {os.getloadavg()[0]:.2f}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
