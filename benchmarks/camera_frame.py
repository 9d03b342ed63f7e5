"""What one camera frame costs, and where: the geometry in view, the image size, colour against
depth, the lights, and whether `RenderEngineGl` runs here.

    python benchmarks/camera_frame.py [--diagram tall_grass forest] [--time 3.0] [--repeats 40]

For each diagram: builds it as shipped (GoToGoal drives), simulates `--time` seconds, then
freezes the scene: every perception geometry of the camera's render scene is copied, anchored
at its world pose of that instant, into small SceneGraphs that each hold one variant of the
renderer and one subset of the geometry. Each variant renders the robot camera's view from its
pose of that instant (Drake's `QueryObject.RenderColorImage` / `RenderDepthImage`, so no
simulation runs between frames); `--repeats` renders per cell, interleaved across variants,
medians in ms. The first row is the shipped frame (all geometry, sun light, 64 x 48, colour and
depth: what the `ObservationEncoder` pulls every 0.2 s), and each ratio is against it, measured
in the same run. The images of the shipped variant are checked equal to the camera's own, so
the copy renders what the robot sees.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pydrake.geometry import (  # noqa: E402
    ColorRenderCamera,
    DepthRenderCamera,
    GeometryInstance,
    MakeRenderEngineGl,
    MakeRenderEngineVtk,
    PerceptionProperties,
    RenderCameraCore,
    RenderEngineGlParams,
    RenderEngineVtkParams,
    Role,
    SceneGraph,
)
from pydrake.math import RigidTransform  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.sensors import CameraInfo  # noqa: E402

from nauts_drake.diagram import BuildDiagram  # noqa: E402
from nauts_drake.sensors.camera import SKY_COLOR, MakeSceneRenderer  # noqa: E402
from nauts_drake.spec.diagram import LoadDiagramSpec  # noqa: E402


def FrozenScene(diagram: str, at_time: float):
    """The camera's render geometry at `at_time` s of the shipped diagram: a list of (name,
    shape, X_WG, perception properties), the camera's world pose X_WC, its colour and depth
    cameras, the images the camera itself rendered then, and the grass as recordings draw it
    (a third of the blades, in one plain colour), posed alike."""
    spec = LoadDiagramSpec(diagram, ["controller=!GoToGoal {}"])
    built = BuildDiagram(spec)
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.SetInitialState(context)
    simulator.Initialize()
    simulator.AdvanceTo(at_time)
    sensor = built.diagram.GetSubsystemByName("camera")
    render = built.diagram.GetSubsystemByName("camera_scene_graph")
    query = render.get_query_output_port().Eval(render.GetMyContextFromRoot(context))
    inspector = query.inspector()
    geometry = []
    for g in inspector.GetAllGeometryIds(Role.kPerception):
        geometry.append((inspector.GetName(g), inspector.GetShape(g), query.GetPoseInWorld(g),
                         PerceptionProperties(inspector.GetPerceptionProperties(g))))
    plant_scene = built.diagram.GetSubsystemByName("scene_graph")
    plant_query = plant_scene.get_query_output_port().Eval(
        plant_scene.GetMyContextFromRoot(context))
    plant_inspector = plant_query.inspector()
    fewer_blades = [(plant_inspector.GetName(g), plant_inspector.GetShape(g),
                     plant_query.GetPoseInWorld(g), PerceptionProperties())
                    for g in plant_inspector.GetAllGeometryIds(Role.kIllustration)
                    if "grass" in plant_inspector.GetName(g)]
    X_WC = query.GetPoseInWorld(sensor.default_parent_frame_id()) @ sensor.default_X_PB()
    sensor_context = sensor.GetMyContextFromRoot(context)
    images = (np.array(sensor.color_image_output_port().Eval(sensor_context).data),
              np.array(sensor.depth_image_32F_output_port().Eval(sensor_context).data))
    return (geometry, X_WC, sensor.default_color_render_camera(),
            sensor.default_depth_render_camera(), images, fewer_blades)


class Variant:
    """One renderer holding one subset of the frozen geometry, rendering at one image size."""

    def __init__(self, engine, geometry, color, depth, size: tuple[int, int] | None = None):
        self.scene_graph = SceneGraph()
        self.scene_graph.AddRenderer(color.core().renderer_name(), engine)
        source = self.scene_graph.RegisterSource("frozen")
        for k, (name, shape, X_WG, properties) in enumerate(geometry):
            instance = GeometryInstance(X_WG, shape, f"{k}_{name}")
            instance.set_perception_properties(properties)
            self.scene_graph.RegisterAnchoredGeometry(source, instance)
        self.context = self.scene_graph.CreateDefaultContext()
        core = color.core()
        if size is not None:
            core = RenderCameraCore(core.renderer_name(), CameraInfo(size[0], size[1], 0.9),
                                    core.clipping(), RigidTransform())
        self.color = ColorRenderCamera(core, False)
        self.depth = DepthRenderCamera(core, depth.depth_range())

    def Query(self):
        return self.scene_graph.get_query_output_port().Eval(self.context)

    def Color(self, X_WC):
        return self.Query().RenderColorImage(self.color, SceneGraph.world_frame_id(), X_WC)

    def Depth(self, X_WC):
        return self.Query().RenderDepthImage(self.depth, SceneGraph.world_frame_id(), X_WC)


def Unlit():
    """The shipped engine without its sun: VTK's default headlight."""
    params = RenderEngineVtkParams()
    params.default_clear_color = np.array(SKY_COLOR)
    return MakeRenderEngineVtk(params)


def Vertices(entry) -> np.ndarray:
    """World positions (n, 3) of a frozen mesh geometry's vertices."""
    _, shape, X_WG, _ = entry
    with open(shape.source().path()) as obj:
        v = np.array([line.split()[1:4] for line in obj if line.startswith("v ")], float)
    return v @ X_WG.rotation().matrix().T + X_WG.translation()


def InFrustum(entry, X_WC: RigidTransform, color: ColorRenderCamera) -> bool:
    """Whether the geometry's bounding box, in the camera frame, can reach the view frustum
    (conservative: a box that fails is wholly outside, so dropping it changes no pixel)."""
    intrinsics = color.core().intrinsics()
    far = color.core().clipping().far()
    tan_x = intrinsics.width() / 2 / intrinsics.focal_x()
    tan_y = intrinsics.height() / 2 / intrinsics.focal_y()
    X_CW = X_WC.inverse()
    p_C = Vertices(entry) @ X_CW.rotation().matrix().T + X_CW.translation()
    lo, hi = p_C.min(axis=0), p_C.max(axis=0)
    reach_x, reach_y = hi[2] * tan_x, hi[2] * tan_y
    return not (hi[2] < 0 or lo[2] > far or lo[0] > reach_x or hi[0] < -reach_x
                or lo[1] > reach_y or hi[1] < -reach_y)


def GlAvailable() -> str:
    try:
        MakeRenderEngineGl(RenderEngineGlParams())
    except Exception as error:  # noqa: BLE001 (reported, not handled)
        return f"no: {str(error).splitlines()[0]}"
    return "yes"


def Measure(diagram: str, at_time: float, repeats: int) -> None:
    geometry, X_WC, color, depth, images, fewer_blades = FrozenScene(diagram, at_time)
    grass = [g for g in geometry if "grass" in g[0]]
    terrain = [g for g in geometry if "terrain" in g[0]]
    in_view = [g for g in geometry if InFrustum(g, X_WC, color)]
    subsets = {"shipped (all geometry, sun, 64 x 48)": geometry,
               "frustum-culled by us (what VTK culls itself)": in_view,
               "no grass": [g for g in geometry if g not in grass],
               "grass with a third of its blades (as recordings draw it)":
                   [g for g in geometry if g not in grass] + fewer_blades,
               "terrain only": terrain,
               "nothing (clear only)": []}
    variants = {
        "shipped (all geometry, sun, 64 x 48)": Variant(MakeSceneRenderer(), geometry, color,
                                                        depth),
        **{name: Variant(MakeSceneRenderer(), subset, color, depth)
           for name, subset in list(subsets.items())[1:]},
        "no sun (VTK's headlight)": Variant(Unlit(), geometry, color, depth),
        "32 x 24": Variant(MakeSceneRenderer(), geometry, color, depth, (32, 24)),
        "128 x 96": Variant(MakeSceneRenderer(), geometry, color, depth, (128, 96)),
    }
    vertices = {id(g): len(Vertices(g)) for g in geometry + fewer_blades}
    same = {name: np.array_equal(np.array(v.Color(X_WC).data), images[0])
            and np.array_equal(np.array(v.Depth(X_WC).data), images[1])
            for name, v in variants.items()}
    times = {name: {"colour": [], "depth": []} for name in variants}
    for _ in range(repeats):
        for name, variant in variants.items():
            for channel, render in (("colour", variant.Color), ("depth", variant.Depth)):
                start = time.perf_counter()
                render(X_WC)
                times[name][channel].append(time.perf_counter() - start)
    print(f"\n{Path(diagram).stem} at {at_time} s: {len(geometry)} perception geometries "
          f"({len(grass)} grass, {len(terrain)} terrain); the copy renders the camera's own "
          f"images: {'yes, bit for bit' if same[next(iter(variants))] else 'NO'}\n")
    print("| variant | vertices | colour (ms) | depth (ms) | frame (ms) | frame / shipped | "
          "images as shipped |")
    print("|---|---:|---:|---:|---:|---:|---|")
    reference = None
    for name in variants:
        c, d = (1e3 * float(np.median(times[name][k])) for k in ("colour", "depth"))
        reference = reference or c + d
        count = sum(vertices[id(g)] for g in subsets.get(name, geometry))
        print(f"| {name} | {count} | {c:.2f} | {d:.2f} | {c + d:.2f} | "
              f"{(c + d) / reference:.2f} | {'yes' if same[name] else 'no'} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--diagram", nargs="+", default=["tall_grass", "forest"])
    parser.add_argument("--time", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=40)
    args = parser.parse_args()
    logging.getLogger("drake").setLevel(logging.WARNING)
    print(f"RenderEngineGl runs here: {GlAvailable()}")
    for diagram in args.diagram:
        path = diagram if diagram.endswith(".yaml") else str(REPO / "diagrams" / f"{diagram}.yaml")
        Measure(path, args.time, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
