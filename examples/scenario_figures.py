"""Draws docs/figures/scenario_<name>.png for every shipped scenario: a top-down picture of the
whole map (start: white ring, goal: red ring) beside what the robot's camera sees from its
start pose (tall grass: 2.5 m before the band), at 320 x 240 and at the observation camera's
own 64 x 48 (enlarged).

    python examples/scenario_figures.py [--out docs/figures] [--seed N] [name ...]

Rendering is headless (VTK through Mesa); nothing here is random beyond the scenario seeds.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nauts_drake.sensors.camera import CameraPose  # noqa: E402
from nauts_drake.spec.diagram import LoadDiagramSpec  # noqa: E402
from nauts_drake.spec.sensors import CameraConfig  # noqa: E402
from nauts_drake.world.textures import WritePng  # noqa: E402
from nauts_drake.world.views import WorldViewer  # noqa: E402

SCENARIOS = ("concrete", "short_grass", "gravel", "medium_rocks", "large_rocks", "forest_train",
             "tall_grass", "forest", "trunks_train")
TOP = (480, 300)
FRAME = (320, 240)


def ViewPose(viewer: WorldViewer, start: list[float], goal: list[float]) -> tuple[float, ...]:
    """The robot's pose for the camera frame: the start, facing the goal; in front of the tall
    grass if the straight line to the goal crosses some."""
    x0, y0 = start[:2]
    heading = float(np.arctan2(goal[1] - y0, goal[0] - x0))
    s = np.linspace(0.0, 1.0, 500)
    xs, ys = x0 + s * (goal[0] - x0), y0 + s * (goal[1] - y0)
    grass = np.nonzero(viewer.world.terrain_type_at(xs, ys) == "tall_grass")[0]
    if len(grass):
        k = grass[0]
        back = 2.5 / max(np.hypot(goal[0] - x0, goal[1] - y0), 1e-9)
        return float(xs[k] - back * (goal[0] - x0)), float(ys[k] - back * (goal[1] - y0)), \
            heading
    return float(x0), float(y0), heading


def _Ring(image: np.ndarray, px: float, py: float, radius: float, color) -> None:
    h, w, _ = image.shape
    yy, xx = np.mgrid[0:h, 0:w]
    d = np.hypot(xx - px, yy - py)
    image[(d >= radius - 1.5) & (d <= radius + 1.5)] = color


def Figure(name: str, seed: int | None) -> np.ndarray:
    spec = LoadDiagramSpec(REPO / "diagrams" / f"{name}.yaml")
    scenario = spec.scenario if seed is None else dc.replace(spec.scenario, seed=seed)
    camera = CameraConfig()
    big = WorldViewer(scenario, CameraPose(camera), *FRAME, camera.fov_y, top_size=TOP)
    pose = ViewPose(big, scenario.start, scenario.goal)
    big.PlaceRobot(*scenario.start[:2], float(np.arctan2(
        scenario.goal[1] - scenario.start[1], scenario.goal[0] - scenario.start[0])))
    top = big.TopImage().copy()
    for (x, y), color in ((scenario.start[:2], (255, 255, 255)), (scenario.goal, (230, 30, 30))):
        px, py = big.TopPixel(x, y)
        _Ring(top, px, py, 7, color)
    if pose[:2] != tuple(scenario.start[:2]):
        px, py = big.TopPixel(*pose[:2])
        _Ring(top, px, py, 5, (255, 230, 0))
    big.PlaceRobot(*pose)
    frame = big.RobotImage()
    small = WorldViewer(scenario, CameraPose(camera), camera.width, camera.height,
                        camera.fov_y, top_size=(16, 10))
    small.PlaceRobot(*pose)
    tiny = small.RobotImage()
    tiny = np.kron(tiny, np.ones((FRAME[1] // camera.height, FRAME[0] // camera.width, 1),
                                 np.uint8))
    frames = np.concatenate([frame, np.full((6, FRAME[0], 3), 255, np.uint8), tiny], axis=0)
    height = max(top.shape[0], frames.shape[0])
    pad = lambda im: np.pad(im, ((0, height - im.shape[0]), (0, 0), (0, 0)),  # noqa: E731
                            constant_values=255)
    return np.concatenate([pad(top), np.full((height, 8, 3), 255, np.uint8), pad(frames)],
                          axis=1)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("names", nargs="*", default=list(SCENARIOS))
    parser.add_argument("--out", default=str(REPO / "docs" / "figures"))
    parser.add_argument("--seed", type=int, help="override each scenario's seed")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.names:
        path = out / f"scenario_{name}.png"
        WritePng(path, Figure(name, args.seed))
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
