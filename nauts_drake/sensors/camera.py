"""RGB-D camera and the ObservationEncoder that turns its frames into the `observation` vector.

The camera is Drake's `RgbdSensor` rendered by `RenderEngineVtk` (headless through Mesa; set
`CameraConfig.backend: EGL` where the default backend finds no display). It is fixed to
base_link at `CameraConfig.position`, looking forward and pitched down by `CameraConfig.pitch`
toward the terrain ahead. Rendering is expensive (about 4 ms per colour + depth frame at
64 x 48), so nothing pulls the sensor's image ports except the encoder, once per frame period.
The robot's own geometry is not rendered (out of view from the default mount;
`CameraConfig.render_robot` puts it back). By default the renderer sits in a camera-only copy of
the world's perception geometry, posed once per frame rather than at every plant step
(`nauts_drake.sensors.render_scene`, `CameraConfig.pose_updates`).

**Observation layout** (what every controller block receives on `observation`): a
C x H x W tensor (`ObservationConfig`), flattened in C order (channel-major, then rows top to
bottom, then columns left to right), float64:

- C = 4: red, green, blue, depth;  C = 3: red, green, blue;  C = 1: depth.
- colour channels: the rendered RGB divided by 255, in [0, 1];
- depth: metres clipped to `CameraConfig.depth_range` [d_min, d_max] (too close -> d_min; too
  far, sky or invalid -> d_max) and mapped linearly to [0, 1] (0 = near, 1 = far);
- the rendered image (`CameraConfig.width` x `height`) is reduced to W x H by averaging
  non-overlapping blocks, so the render size must be an integer multiple of W x H.

`ObservationTensor(vector, config)` gives the vector back as the C x H x W array (a view).
Before the first frame the observation is all zeros.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    LightParameter,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    Role,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
)
from pydrake.systems.sensors import CameraInfo, ImageDepth32F, ImageRgba8U, RgbdSensor

from nauts_drake.sensors.mount import SensorMount
from nauts_drake.sensors.render_scene import AddRenderScene
from nauts_drake.signals import OBSERVATION
from nauts_drake.spec.camera_geometry import (  # noqa: F401 (the camera's geometry, re-exported)
    CHANNEL_NAMES,
    CameraPose,
    DepthPoints,
    ObservationTensor,
)
from nauts_drake.spec.sensors import CameraConfig, ObservationConfig

RENDERER_NAME = "nauts_drake_vtk"
SKY_COLOR = (0.60, 0.75, 0.92)
"""Background (clear) colour of the render, RGB in [0, 1]."""
SUN_DIRECTION = (0.4, 0.3, -1.0)
"""Direction of the one directional light (the sun), world frame: from above, a little behind
and to the side of a robot heading +x, so bumps are shaded (VTK's default headlight leaves the
ground dark and flat)."""


class ObservationEncoder(LeafSystem):
    """Every `CameraConfig.period`: reads (and so renders) the camera's images, encodes them and
    holds the result.

    Inputs
    - `color_image`: ImageRgba8U from `RgbdSensor.color_image_output_port()` (read only when
      the observation has colour channels).
    - `depth_image`: ImageDepth32F (metres) from `RgbdSensor.depth_image_32F_output_port()`
      (read only when the observation has a depth channel).

    Output `observation` (C * H * W): the encoded frame, layout in the module docstring; a state
    output port, so reading it renders nothing and calls no Python.
    """

    def __init__(self, camera: CameraConfig, observation: ObservationConfig):
        super().__init__()
        CheckCameraConfig(camera, observation)
        self._camera = camera
        self._observation = observation
        channels = CHANNEL_NAMES[observation.channels]
        self._needs_color = "red" in channels
        self._needs_depth = "depth" in channels
        self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self.DeclareAbstractInputPort("depth_image", AbstractValue.Make(ImageDepth32F()))
        self._encoded = self.DeclareDiscreteState(np.zeros(observation.size))
        self.DeclareStateOutputPort(OBSERVATION, self._encoded)
        self.DeclarePeriodicDiscreteUpdateEvent(camera.period, 0.0, self._Encode)
        self._rendering = self.DeclareNumericParameter(BasicVector([1.0]))

    @property
    def observation_config(self) -> ObservationConfig:
        return self._observation

    def AsTensor(self, vector: np.ndarray) -> np.ndarray:
        """`vector` (this encoder's output) as the C x H x W array."""
        return ObservationTensor(vector, self._observation)

    def HoldFrames(self, context: Context) -> None:
        """In `context` (this encoder's own), render no more frames: `observation` keeps the last
        one. For simulations in which no block reads the images (DAgger's forks, which only the
        privileged teacher drives: a sixth of a DAgger episode's time went to their frames)."""
        context.get_mutable_numeric_parameter(self._rendering).SetAtIndex(0, 0.0)

    def _Encode(self, context: Context, discrete_state: DiscreteValues) -> None:
        if context.get_numeric_parameter(self._rendering).GetAtIndex(0) < 0.5:
            return  # held (`HoldFrames`): the state keeps the last frame
        color = (np.asarray(self.get_input_port(0).Eval(context).data)
                 if self._needs_color else None)
        depth = (np.asarray(self.get_input_port(1).Eval(context).data)
                 if self._needs_depth else None)
        tensor = EncodeObservation(color, depth, self._observation, self._camera.depth_range)
        discrete_state.set_value(self._encoded, tensor.ravel())


def EncodeObservation(color: np.ndarray | None, depth: np.ndarray | None,
                      observation: ObservationConfig,
                      depth_range: list[float] | tuple[float, float]) -> np.ndarray:
    """The C x H x W observation of one frame.

    `color`: (h, w, 3 or 4) uint8 (alpha ignored); `depth`: (h, w) or (h, w, 1) metres; either
    may be None when the observation does not use it. h, w must be multiples of H, W.
    """
    channels = CHANNEL_NAMES.get(observation.channels)
    if channels is None:
        raise ValueError(f"observation.channels must be one of {sorted(CHANNEL_NAMES)}, got "
                         f"{observation.channels}")
    planes = []
    if "red" in channels:
        if color is None:
            raise ValueError("this observation needs the colour image")
        planes += list(np.moveaxis(np.asarray(color)[..., :3].astype(float) / 255.0, -1, 0))
    if "depth" in channels:
        if depth is None:
            raise ValueError("this observation needs the depth image")
        d_min, d_max = float(depth_range[0]), float(depth_range[1])
        d = np.asarray(depth, float).reshape(np.shape(depth)[:2])
        d = np.where(np.isfinite(d), d, d_max)  # NaN / inf: nothing within range
        planes.append((np.clip(d, d_min, d_max) - d_min) / (d_max - d_min))
    return _BlockMean(np.stack(planes), observation.height, observation.width)


def CheckCameraConfig(camera: CameraConfig, observation: ObservationConfig) -> None:
    """Raises ValueError if the camera cannot produce the configured observation."""
    if observation.channels not in CHANNEL_NAMES:
        raise ValueError(f"observation.channels must be one of {sorted(CHANNEL_NAMES)} (RGB-D, "
                         f"RGB, depth), got {observation.channels}")
    if camera.period <= 0:
        raise ValueError(f"camera period must be positive, got {camera.period}")
    if (camera.width % observation.width or camera.height % observation.height
            or camera.width < observation.width or camera.height < observation.height):
        raise ValueError(f"camera render size {camera.width} x {camera.height} must be an "
                         f"integer multiple of the observation's {observation.width} x "
                         f"{observation.height}")
    if len(camera.depth_range) != 2 or not 0 < camera.depth_range[0] < camera.depth_range[1]:
        raise ValueError(f"camera depth_range must be [min, max] with 0 < min < max, got "
                         f"{camera.depth_range}")
    if len(camera.position) != 3:
        raise ValueError(f"camera position must be [x, y, z], got {camera.position}")


def AddCamera(builder: DiagramBuilder, mount: SensorMount, camera: CameraConfig, seed: int = 0,
              name: str = "camera") -> ObservationEncoder:
    """Adds the VTK renderer (once per SceneGraph), an `RgbdSensor` fixed to `body` and the
    `ObservationEncoder` fed by it. Returns the encoder (its output is `observation`)."""
    del seed  # a camera adds no noise of its own
    plant, scene_graph, body, observation = (mount.plant, mount.scene_graph, mount.base,
                                             mount.observation)
    CheckCameraConfig(camera, observation)
    if not camera.render_robot:
        HideFromCameras(plant, scene_graph, body.model_instance())
    parent = plant.GetBodyFrameIdOrThrow(body.index())
    if camera.pose_updates == "per_frame":
        scene = AddRenderScene(builder, scene_graph,
                               {RENDERER_NAME: MakeSceneRenderer(camera.backend)},
                               extra_frames=(parent,), name=f"{name}_scene_graph")
        scene_graph, parent = scene.scene_graph, scene.Frame(parent)
    elif not scene_graph.HasRenderer(RENDERER_NAME):
        scene_graph.AddRenderer(RENDERER_NAME, MakeSceneRenderer(camera.backend))
    d_min, d_max = camera.depth_range
    core = RenderCameraCore(RENDERER_NAME, CameraInfo(camera.width, camera.height, camera.fov_y),
                            ClippingRange(0.5 * d_min, 2.0 * d_max), RigidTransform())
    sensor = builder.AddNamedSystem(name, RgbdSensor(
        parent_id=parent, X_PB=CameraPose(camera),
        color_camera=ColorRenderCamera(core, False), depth_camera=DepthRenderCamera(
            core, DepthRange(d_min, d_max))))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    encoder = builder.AddNamedSystem(f"{name}_observation_encoder",
                                     ObservationEncoder(camera, observation))
    builder.Connect(sensor.color_image_output_port(), encoder.GetInputPort("color_image"))
    builder.Connect(sensor.depth_image_32F_output_port(), encoder.GetInputPort("depth_image"))
    return encoder


def MakeSceneRenderer(backend: str = ""):
    """The VTK engine every camera of the world renders with: the sky colour and the sun."""
    params = RenderEngineVtkParams()
    params.backend = backend
    params.default_clear_color = np.array(SKY_COLOR)
    params.lights = [LightParameter(type="directional", direction=np.array(SUN_DIRECTION),
                                    frame="world", intensity=1.0)]
    return MakeRenderEngineVtk(params)


def HideFromCameras(plant: MultibodyPlant, scene_graph: SceneGraph,
                    instance: ModelInstanceIndex) -> int:
    """Removes the perception role from every visual geometry of model `instance` (so no camera
    renders it, and the render engines need not follow its poses). Returns how many."""
    count = 0
    for index in plant.GetBodyIndices(instance):
        for geometry in plant.GetVisualGeometriesForBody(plant.get_body(index)):
            if scene_graph.model_inspector().GetPerceptionProperties(geometry) is not None:
                scene_graph.RemoveRole(plant.get_source_id(), geometry, Role.kPerception)
                count += 1
    return count


def _BlockMean(planes: np.ndarray, height: int, width: int) -> np.ndarray:
    c, h, w = planes.shape
    if h % height or w % width:
        raise ValueError(f"image {w} x {h} is not an integer multiple of {width} x {height}")
    return planes.reshape(c, height, h // height, width, w // width).mean(axis=(2, 4))
