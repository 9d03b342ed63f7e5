"""A chase-camera video of a run, through Drake's own `pydrake.visualization.VideoWriter`.

`AddChaseVideo` adds, only when a video is asked for:
- its own camera-only SceneGraph (`nauts_drake.sensors.render_scene.AddRenderScene`: a copy of
  the perception geometry, posed only when the video camera renders, so the plant's 200 Hz
  step pays nothing for it). It is built before the robot's camera hides the Husky from
  perception, so the copy keeps the robot;
- an `RgbdSensor` fixed to base_link behind and above the robot, looking ahead of it
  (`VideoConfig`): the chase camera;
- with `inset`, `InsetComposer`: the robot's own camera image (the controller's view, at the
  render size) pasted into the chase frame's top-right corner;
- the `VideoWriter` (PIL for .gif, cv2 for .mp4: `opencv-python-headless`, the `viz` extra),
  publishing every 1/fps seconds of sim time from t = 0, into a temporary file.

`ChaseVideo.Bytes()` finishes the file and returns it; the caller stages it with the run's
other outputs (`nauts_drake.io.OutputBatch`: written atomically, and never on Ctrl-C or an
error). Rendering is deterministic, so a seed gives the same frames.
"""

from __future__ import annotations

import dataclasses as dc
import shutil
import tempfile
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    RenderCameraCore,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem
from pydrake.systems.sensors import CameraInfo, ImageRgba8U, RgbdSensor

from nauts_drake.io import UserInputError
from nauts_drake.sensors.camera import MakeSceneRenderer
from nauts_drake.sensors.render_scene import AddRenderScene
from nauts_drake.spec.run import VideoConfig

BACKENDS = {".gif": "PIL", ".mp4": "cv2"}
"""Video file suffix -> VideoWriter backend."""
RENDERER_NAME = "video_vtk"


def CheckVideoPath(path: str | Path) -> str:
    """The backend of a video path; refuses another suffix, or .mp4 without OpenCV."""
    suffix = Path(path).suffix.lower()
    if suffix not in BACKENDS:
        raise UserInputError(f"--video {path}: the file must end in "
                             f"{' or '.join(BACKENDS)} (got {suffix or 'no suffix'})")
    if BACKENDS[suffix] == "cv2":
        try:
            import cv2  # noqa: F401
        except ImportError as e:
            raise UserInputError(f"--video {path}: an .mp4 needs OpenCV (pip install -e "
                                 "'.[viz]', which adds opencv-python-headless); a .gif needs "
                                 "only Pillow") from e
    return BACKENDS[suffix]


class InsetComposer(LeafSystem):
    """`chase` (ImageRgba8U) with `inset` (ImageRgba8U, the robot's camera) scaled to `scale`
    of the chase width, framed, in its top-right corner: output `image` (ImageRgba8U)."""

    def __init__(self, width: int, height: int, scale: float):
        super().__init__()
        self._chase = self.DeclareAbstractInputPort("chase", AbstractValue.Make(
            ImageRgba8U(width, height)))
        self._inset = self.DeclareAbstractInputPort("inset", AbstractValue.Make(ImageRgba8U()))
        self._scale = scale
        self.DeclareAbstractOutputPort(
            "image", lambda: AbstractValue.Make(ImageRgba8U(width, height)), self._Compose,
            prerequisites_of_calc={self.input_port_ticket(self._chase.get_index()),
                                   self.input_port_ticket(self._inset.get_index())})

    def _Compose(self, context: Context, output: AbstractValue) -> None:
        chase = self._chase.Eval(context).data
        inset = self._inset.Eval(context).data
        frame = chase.copy()
        h, w = frame.shape[:2]
        target_w = max(8, int(round(self._scale * w)))
        target_h = max(6, int(round(target_w * inset.shape[0] / max(inset.shape[1], 1))))
        if inset.size and target_w + 4 < w and target_h + 4 < h:
            rows = (np.arange(target_h) * inset.shape[0] / target_h).astype(int)
            cols = (np.arange(target_w) * inset.shape[1] / target_w).astype(int)
            frame[2:target_h + 6, w - target_w - 6:w - 2] = (255, 255, 255, 255)  # the frame
            frame[4:target_h + 4, w - target_w - 4:w - 4] = inset[rows][:, cols]
        output.get_mutable_value().mutable_data[:] = frame


@dc.dataclass
class ChaseVideo:
    writer: object
    """The `VideoWriter` system."""
    path: Path
    """Its temporary file."""

    def Bytes(self) -> bytes:
        """Finishes the video file and returns its contents (the temporary folder goes)."""
        try:
            self.writer.Save()
            return self.path.read_bytes()
        finally:
            self.Discard()

    def Discard(self) -> None:
        shutil.rmtree(self.path.parent, ignore_errors=True)


def ChasePose(config: VideoConfig) -> RigidTransform:
    """X_BC: the chase camera in base_link (Drake's camera frame: +Z along the view, +X right,
    +Y down), `behind` metres back and `above` up, looking at the point `look_ahead` ahead."""
    position = np.array([-config.behind, 0.0, config.above])
    z = np.array([config.look_ahead, 0.0, 0.0]) - position
    z /= np.linalg.norm(z)
    x = np.array([0.0, -1.0, 0.0])  # image right = the robot's right
    x -= (x @ z) * z
    x /= np.linalg.norm(x)
    return RigidTransform(RotationMatrix(np.column_stack([x, np.cross(z, x), z])), position)


def AddChaseVideo(builder: DiagramBuilder, plant, scene_graph, husky, config: VideoConfig,
                  suffix: str) -> tuple[ChaseVideo, InsetComposer | None]:
    """Adds the video's scene, chase camera and writer (call before the robot's camera hides
    the Husky). Returns the video and, with `inset`, the composer whose `inset` input the
    caller connects to the robot camera's colour image."""
    from pydrake.visualization import VideoWriter

    backend = BACKENDS[suffix]
    base = plant.GetBodyByName("base_link", husky)
    parent = plant.GetBodyFrameIdOrThrow(base.index())
    scene = AddRenderScene(builder, scene_graph, {RENDERER_NAME: MakeSceneRenderer()},
                           extra_frames=(parent,), name="video_scene_graph")
    core = RenderCameraCore(RENDERER_NAME, CameraInfo(config.width, config.height,
                                                      config.fov_y),
                            ClippingRange(0.1, 60.0), RigidTransform())
    sensor = builder.AddNamedSystem("video_camera", RgbdSensor(
        parent_id=scene.Frame(parent), X_PB=ChasePose(config),
        color_camera=ColorRenderCamera(core, False),
        depth_camera=DepthRenderCamera(core, DepthRange(0.1, 60.0))))
    builder.Connect(scene.scene_graph.get_query_output_port(), sensor.query_object_input_port())
    path = Path(tempfile.mkdtemp(prefix="nauts_video_")) / f"video{suffix}"
    writer = builder.AddNamedSystem("video_writer", VideoWriter(
        filename=str(path), fps=config.fps, backend=backend))
    composer = None
    if config.inset:
        composer = builder.AddNamedSystem("video_inset", InsetComposer(
            config.width, config.height, config.inset_scale))
        builder.Connect(sensor.color_image_output_port(), composer.GetInputPort("chase"))
        builder.Connect(composer.GetOutputPort("image"), writer.get_input_port())
    else:
        builder.Connect(sensor.color_image_output_port(), writer.get_input_port())
    return ChaseVideo(writer, path), composer


def ConnectInset(builder: DiagramBuilder, composer: InsetComposer, camera_on: bool,
                 camera_name: str = "camera") -> None:
    """Feeds the inset from the robot camera's colour image (an empty image, so no inset,
    when the camera is off)."""
    from pydrake.systems.primitives import ConstantValueSource

    cameras = [s for s in builder.GetSystems() if s.get_name() == camera_name]
    if camera_on and cameras and isinstance(cameras[0], RgbdSensor):
        builder.Connect(cameras[0].color_image_output_port(), composer.GetInputPort("inset"))
        return
    empty = builder.AddNamedSystem("video_inset_off", ConstantValueSource(
        AbstractValue.Make(ImageRgba8U())))
    builder.Connect(empty.get_output_port(), composer.GetInputPort("inset"))
