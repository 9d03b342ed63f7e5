"""Pictures of a scenario's world: a robot-mounted camera frame and a top-down view.

`WorldViewer` builds the world alone (terrain, obstacles, grass, the Husky at a pose; no
controller or sensors) with a VTK renderer, and renders colour (and depth) images from a
camera on base_link (pose X_BC given by the caller, e.g. `nauts_drake.sensors.camera.
CameraPose`) or from above the map. The docs' scenario figures and the grass tests use it.
Rendering is headless (Mesa); pass backend="EGL" where the default finds no display.

Camera frames follow Drake's convention: +z out of the lens, +x right, +y down in the image.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from nauts_drake.spec.world import ScenarioConfig
from nauts_drake.world.husky import HUSKY, AddHusky
from nauts_drake.world.world import AddWorld, ConnectWorld

RENDERER = "world_views_vtk"
SKY = (0.60, 0.75, 0.92)


class WorldViewer:
    """A scenario's world with a robot camera and a top-down camera.

    `robot_camera`: (X_BC, width, height, fov_y rad, far m). The top-down camera looks straight
    down on the whole map (`top_size` pixels wide).
    """

    def __init__(self, scenario: ScenarioConfig, X_BC: RigidTransform, width: int = 64,
                 height: int = 48, fov_y: float = 0.9, far: float = 20.0,
                 top_size: tuple[int, int] = (640, 400), backend: str = ""):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
            time_step=0.005, discrete_contact_approximation="sap",
            contact_model="hydroelastic_with_fallback"), builder)
        self.world = AddWorld(builder, plant, scene_graph, scenario)
        self.husky = AddHusky(plant)
        plant.Finalize()
        ConnectWorld(builder, self.world, plant, self.husky)
        params = RenderEngineVtkParams()
        params.backend = backend
        params.default_clear_color = np.array(SKY)
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(params))
        base = plant.GetBodyByName("base_link", self.husky)
        self.robot_camera = self._AddCamera(
            builder, scene_graph, plant.GetBodyFrameIdOrThrow(base.index()), X_BC, width,
            height, fov_y, 0.05, far, "robot_camera")
        f = self.world.heightfield
        cx, cy = (f.x0 + f.x_max) / 2, (f.y0 + f.y_max) / 2
        w_px, h_px = top_size
        top_fov = 0.25  # from high up: little perspective
        span = max((f.x_max - f.x0) * h_px / w_px, f.y_max - f.y0) * 1.02
        self._top_frame = (cx, cy, w_px, h_px, h_px / span)
        altitude = span / 2 / np.tan(top_fov / 2)
        # Looking down (-z), image right = +x, image down = -y: north (+y) up in the picture.
        R = RotationMatrix(np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]))
        self.top_camera = self._AddCamera(
            builder, scene_graph, SceneGraph.world_frame_id(),
            RigidTransform(R, [cx, cy, altitude]), w_px, h_px, top_fov,
            max(altitude - 20.0, 0.5), altitude + 20.0, "top_camera")
        self.plant = plant
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()

    @staticmethod
    def _AddCamera(builder, scene_graph, parent, X_PC, width, height, fov_y, near, far, name):
        core = RenderCameraCore(RENDERER, CameraInfo(width, height, fov_y),
                                ClippingRange(near, far), RigidTransform())
        sensor = builder.AddNamedSystem(name, RgbdSensor(
            parent_id=parent, X_PB=X_PC, color_camera=ColorRenderCamera(core, False),
            depth_camera=DepthRenderCamera(core, DepthRange(near * 1.01, far * 0.99))))
        builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
        return sensor

    def PlaceRobot(self, x: float, y: float, yaw: float) -> None:
        """Puts the Husky at (x, y, yaw) on the ground (time reset to 0, grass at rest)."""
        self.context.SetTime(0.0)
        self.diagram.SetDefaultContext(self.context)
        field = self.world.heightfield
        c, s = np.cos(yaw), np.sin(yaw)
        ground = max(field.height(x + c * a - s * b, y + s * a + c * b)
                     for a in (HUSKY.wheelbase / 2, -HUSKY.wheelbase / 2)
                     for b in (HUSKY.track / 2, -HUSKY.track / 2))
        plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.plant.SetFreeBodyPose(plant_context, self.plant.GetBodyByName("base_link",
                                                                           self.husky),
                                   RigidTransform(RotationMatrix.MakeZRotation(yaw),
                                                  [x, y, ground + HUSKY.axle_height + 0.02]))
        self.simulator.Initialize()

    def Advance(self, t: float) -> None:
        """Simulates the world (the Husky standing, wheels free) until time t."""
        self.simulator.AdvanceTo(t)

    def RobotImage(self, depth: bool = False) -> np.ndarray:
        """The robot camera's (h, w, 3) uint8 colour image, or (h, w) depth in metres."""
        return self._Image(self.robot_camera, depth)

    def TopPixel(self, x, y):
        """World (x, y) on the ground -> (column, row) in `TopImage` (arrays give arrays; the
        top camera frames `span` metres over the picture's height, with little perspective)."""
        cx, cy, w_px, h_px, scale = self._top_frame
        return w_px / 2 + (np.asarray(x) - cx) * scale, h_px / 2 - (np.asarray(y) - cy) * scale

    def TopImage(self) -> np.ndarray:
        """The top-down (h, w, 3) uint8 colour image of the whole map (north up)."""
        return self._Image(self.top_camera, False)

    def _Image(self, sensor: RgbdSensor, depth: bool) -> np.ndarray:
        context = sensor.GetMyContextFromRoot(self.context)
        if depth:
            return np.array(sensor.depth_image_32F_output_port().Eval(context).data)[..., 0]
        return np.array(sensor.color_image_output_port().Eval(context).data)[..., :3]
