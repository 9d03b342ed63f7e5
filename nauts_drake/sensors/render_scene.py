"""The cameras' own SceneGraph: a copy of the world's perception geometry, posed per frame.

Drake's SceneGraph updates the poses in *every* render engine it holds whenever its own pose
cache is refreshed, and the discrete plant refreshes it at every step (200 Hz) for contact.
A renderer in the plant's SceneGraph therefore re-poses every movable perception geometry (the
grass's cells and tufts, a robot's visuals) 40 times per 5 Hz frame; measured, that is about
4.4 µs per object per step, a third of tall_grass's simulation time with 123 grass objects.

`AddRenderScene` builds a second SceneGraph that holds the renderers and copies of the
perception geometry (same shapes, poses in their frames and perception properties), and a
`PoseMirror` that feeds it the world poses of the source frames read from the plant's
SceneGraph. Nothing pulls that SceneGraph but the cameras, so its poses (and its renderers')
are updated only when a camera renders. The images are the same, bit for bit, as with the
renderer in the plant's SceneGraph, on one condition: the engines must receive the geometry in
the same order, because where two surfaces tie in depth the first drawn wins. The renderers are
therefore added before the copies, which are registered in `GetAllGeometryIds` order, the order
in which the plant's SceneGraph hands its geometry to a renderer added after it. (Added after
the copies, the engines got them in another order, and a tall_grass trial's frame at 14.6 s
differed in 10 of its 3072 observation cells.) tests/test_sensors.py checks every frame of
the first 16 s of that trial, bit for bit.

Geometry registered with a perception role after `AddRenderScene` is not in the copy: the world
and the robot are built before the sensors (`nauts_drake.diagram.BuildDiagram`).
"""

from __future__ import annotations

import dataclasses as dc

from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    FrameId,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    PerceptionProperties,
    QueryObject,
    RenderEngine,
    Role,
    SceneGraph,
)
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem


@dc.dataclass
class RenderScene:
    """A camera-only SceneGraph and where the plant's frames are in it."""

    scene_graph: SceneGraph
    """Holds the copies of the perception geometry and the renderers; connect a camera's
    `query_object` input to its query output port."""
    mirror: PoseMirror
    frames: dict[FrameId, FrameId]
    """Frame of the plant's SceneGraph -> its mirror frame here (the world maps to itself)."""

    def Frame(self, source_frame: FrameId) -> FrameId:
        """The mirror of a frame of the plant's SceneGraph, e.g. a camera's parent body."""
        return self.frames[source_frame]


class PoseMirror(LeafSystem):
    """Poses the render scene's frames like their originals.

    Input `query_object`: the plant's SceneGraph query object.
    Output `geometry_pose`: `FramePoseVector` of the render scene's frames, each the world pose
    X_WF (metres, world frame W) of the frame it mirrors; it depends on the input alone, so it
    is computed only when a camera pulls the render scene's query object.
    """

    def __init__(self, frames: dict[FrameId, FrameId]):
        super().__init__()
        self._pairs = [(source, mirror) for source, mirror in frames.items()
                       if source != SceneGraph.world_frame_id()]
        query = self.DeclareAbstractInputPort("query_object", AbstractValue.Make(QueryObject()))
        self.DeclareAbstractOutputPort(
            "geometry_pose", lambda: AbstractValue.Make(FramePoseVector()), self._CalcPoses,
            prerequisites_of_calc={self.input_port_ticket(query.get_index())})

    def _CalcPoses(self, context: Context, output: AbstractValue) -> None:
        query = self.get_input_port(0).Eval(context)
        poses = output.get_mutable_value()
        poses.clear()
        for source, mirror in self._pairs:
            poses.set_value(mirror, query.GetPoseInWorld(source))


def AddRenderScene(builder: DiagramBuilder, scene_graph: SceneGraph,
                   renderers: dict[str, RenderEngine], extra_frames: tuple[FrameId, ...] = (),
                   name: str = "camera_scene_graph") -> RenderScene:
    """Adds the camera-only SceneGraph with `renderers` (name -> engine) and a copy of
    `scene_graph`'s perception geometry, and the `PoseMirror` that poses it. `extra_frames`:
    frames to mirror even without perception geometry (a camera's parent body)."""
    inspector = scene_graph.model_inspector()
    render = builder.AddNamedSystem(name, SceneGraph())
    for renderer_name, engine in renderers.items():  # first: each copy then reaches the
        render.AddRenderer(renderer_name, engine)    # engines in the order it is registered
    source = render.RegisterSource("mirror")
    world = SceneGraph.world_frame_id()
    frames: dict[FrameId, FrameId] = {world: render.world_frame_id()}

    def Mirror(frame: FrameId) -> FrameId:
        if frame not in frames:
            frames[frame] = render.RegisterFrame(
                source, GeometryFrame(f"mirror_{len(frames)}_{inspector.GetName(frame)}"))
        return frames[frame]

    for frame in extra_frames:
        Mirror(frame)
    for k, geometry in enumerate(inspector.GetAllGeometryIds(Role.kPerception)):
        frame = inspector.GetFrameId(geometry)
        # Names need only be unique here; sources of the plant's SceneGraph may repeat them.
        instance = GeometryInstance(inspector.GetPoseInFrame(geometry),
                                    inspector.GetShape(geometry),
                                    f"{k}_{inspector.GetName(geometry)}")
        instance.set_perception_properties(
            PerceptionProperties(inspector.GetPerceptionProperties(geometry)))
        if frame == world:
            render.RegisterAnchoredGeometry(source, instance)
        else:
            render.RegisterGeometry(source, Mirror(frame), instance)
    mirror = builder.AddNamedSystem(f"{name}_pose_mirror", PoseMirror(frames))
    builder.Connect(scene_graph.get_query_output_port(), mirror.get_input_port(0))
    builder.Connect(mirror.get_output_port(0), render.get_source_pose_port(source))
    return RenderScene(render, mirror, frames)
