"""Recording and export: headless Meshcat -> one self-contained HTML file; the diagram's graph.

Drake's own `Meshcat` serves on localhost and needs no browser or display. A recording is built
frame by frame by `MeshcatVisualizer` during the simulation, then `Meshcat.StaticHtml()` inlines
the scene, the animation and Meshcat's JavaScript into one HTML file that opens from disk with no
network. Each process takes an ephemeral port (port 0), so parallel runs do not collide.

Every file is written atomically (temp file + rename, `nauts_drake.io`).
"""

from __future__ import annotations

import dataclasses as dc
import shutil
import subprocess
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Cylinder,
    Meshcat,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder

from nauts_drake.io import AtomicWriteBytes, OutputBatch
from nauts_drake.spec.run import RecordingConfig


class MeshcatRecorder:
    """Owns a headless Meshcat and the visualizer that records into it."""

    def __init__(self, builder: DiagramBuilder, scene_graph: SceneGraph,
                 config: RecordingConfig):
        if config.publish_rate <= 0:
            raise ValueError(f"recording.publish_rate must be positive, got {config.publish_rate}")
        self.meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
        params = MeshcatVisualizerParams(publish_period=1.0 / config.publish_rate,
                                         role=Role.kIllustration)
        self.visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, self.meshcat,
                                                         params)
        self._recording = False

    def StartRecording(self) -> None:
        self.visualizer.StartRecording(set_transforms_while_recording=False)
        self._recording = True

    def SetView(self, start_xy: np.ndarray, goal_xyz: np.ndarray) -> None:
        """Camera above and behind the start, looking at the middle of the route; no grid.

        Lighting: Meshcat's two point lights sit near the origin and leave a large terrain dark
        with two bright spots, so they are switched off and the ambient and fill lights raised.
        """
        start = np.append(np.asarray(start_xy, float)[:2], goal_xyz[2])
        middle = (start + goal_xyz) / 2
        route = goal_xyz - start
        length = max(float(np.linalg.norm(route)), 1e-9)
        eye = start - 0.35 * route + np.array([0.0, 0.0, 3.0 + 0.45 * length])
        self.meshcat.SetProperty("/Grid", "visible", False)
        self.meshcat.SetProperty("/Axes", "visible", False)
        for light in ("PointLightNegativeX", "PointLightPositiveX"):
            self.meshcat.SetProperty(f"/Lights/{light}", "visible", False)
        self.meshcat.SetProperty("/Lights/AmbientLight/<object>", "intensity", 0.9)
        self.meshcat.SetProperty("/Lights/FillLight/<object>", "intensity", 0.9)
        self.meshcat.SetCameraPose(eye, middle)

    def AddGoalMarker(self, x: float, y: float, z: float, radius: float) -> None:
        self.meshcat.SetObject("/goal", Cylinder(radius, 0.05), Rgba(0.1, 0.8, 0.2, 0.5))
        self.meshcat.SetTransform("/goal", RigidTransform([x, y, z + 0.03]))

    def Html(self) -> bytes:
        """Stops the recording, publishes it and returns the self-contained HTML page."""
        if self._recording:
            self.visualizer.StopRecording()
            self.visualizer.PublishRecording()
            self._recording = False
        return self.meshcat.StaticHtml().encode()

    def ExportHtml(self, path: str | Path) -> int:
        """`Html()` written atomically to `path`; returns its size in bytes."""
        data = self.Html()
        AtomicWriteBytes(path, data)
        return len(data)


@dc.dataclass
class DiagramGraph:
    files: dict[Path, bytes]
    """Path -> content: the `.dot` text, and the rendered `.svg`/`.png` when Graphviz is there."""
    note: str | None = None
    """Why a rendering was skipped and how to make it (None when everything asked was made)."""


def MakeDiagramGraph(diagram: Diagram, path: str | Path, max_depth: int = 2) -> DiagramGraph:
    """The diagram's Graphviz graph for `path`: `.dot` text always; `.svg`/`.png` rendered by
    Graphviz's `dot`, with the `.dot` beside it. Without `dot` (Debian package `graphviz`) only
    the `.dot` is made and the note says how to render it: a missing renderer never costs a run.
    """
    path = Path(path)
    if path.suffix not in (".dot", ".svg", ".png"):
        raise ValueError(f"graph path must end in .dot, .svg or .png, got {path}")
    dot_text = diagram.GetGraphvizString(max_depth=max_depth).encode()
    dot_path = path.with_suffix(".dot")
    if path.suffix == ".dot":
        return DiagramGraph({dot_path: dot_text})
    dot = shutil.which("dot")
    if dot is None:
        return DiagramGraph({dot_path: dot_text},
                            f"Graphviz 'dot' is not installed, so {path} was not rendered; the "
                            f"graph is in {dot_path} (render it with: dot -T{path.suffix[1:]} "
                            f"{dot_path} -o {path}; Debian: apt-get install graphviz)")
    rendered = subprocess.run([dot, f"-T{path.suffix[1:]}"], input=dot_text, check=True,
                              capture_output=True, timeout=120).stdout
    return DiagramGraph({dot_path: dot_text, path: rendered})


def WriteDiagramGraph(diagram: Diagram, path: str | Path, max_depth: int = 2) -> DiagramGraph:
    """`MakeDiagramGraph`, its files written together (atomically)."""
    graph = MakeDiagramGraph(diagram, path, max_depth)
    with OutputBatch() as batch:
        for file, data in graph.files.items():
            batch.Stage(file, data)
    return graph
