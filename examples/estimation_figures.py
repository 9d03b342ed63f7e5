"""The figures of docs/estimation.md: a camera frame with its encoded observation, and the EKF's
estimated path against the truth through a GPS outage.

Run:  /work/venv/bin/python examples/estimation_figures.py     (about 30 s)

Writes (deterministic: seeded scenarios, no wall-clock dependence)
- docs/figures/estimation_camera.png: the rendered colour and depth frame (64 x 48) of the
  robot's camera placed facing the tall-grass band of `diagrams/tall_grass.yaml`, and the four
  channels of the 4 x 24 x 32 observation the controller receives;
- docs/figures/estimation_path.png: the 60 s estimation lap (nauts_drake.estimation.course) with
  the standard 10 s GPS outage -- true and estimated path, GPS fixes, the outage marked; the
  position error with the EKF's 2-sigma bound; the position NEES with its 95% band.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nauts_drake.diagram import BuildDiagram, StartPose  # noqa: E402
from nauts_drake.estimation.consistency import (  # noqa: E402
    Chi2Band,
    PositionErrors,
    PositionNees,
    Summarize,
)
from nauts_drake.estimation.course import DROPOUT, LapSpec  # noqa: E402
from nauts_drake.run import Simulate  # noqa: E402
from nauts_drake.sensors.camera import CHANNEL_NAMES  # noqa: E402
from nauts_drake.spec.diagram import LoadDiagramSpec

REPO = Path(__file__).resolve().parents[1]
FIGURES = REPO / "docs" / "figures"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--diagram", type=Path, default=REPO / "diagrams" / "tall_grass.yaml",
                        help="world for the camera frame")
    parser.add_argument("--pose", type=float, nargs=3, default=[9.0, 0.0, 0.0],
                        metavar=("X", "Y", "YAW"), help="robot pose for the camera frame")
    parser.add_argument("--out", type=Path, default=FIGURES)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    camera_png = args.out / "estimation_camera.png"
    CameraFigure(args.diagram, args.pose, camera_png)
    print(f"wrote {camera_png}")
    path_png = args.out / "estimation_path.png"
    summary = PathFigure(path_png)
    print(f"wrote {path_png}: {summary}")


def CameraFigure(diagram: Path, pose: list[float], path: Path) -> None:
    spec = LoadDiagramSpec(diagram)
    spec = dc.replace(spec, sensors=dc.replace(spec.sensors, camera=dc.replace(
        spec.sensors.camera, enabled=True)))
    built = BuildDiagram(spec)
    context = built.diagram.CreateDefaultContext()
    x, y, yaw = pose
    built.plant.SetFreeBodyPose(built.plant.GetMyMutableContextFromRoot(context),
                                built.plant.GetBodyByName("base_link", built.husky),
                                StartPose(built.heightfield, x, y, yaw))
    sensor = built.diagram.GetSubsystemByName("camera")
    sensor_context = sensor.GetMyContextFromRoot(context)
    color = np.asarray(sensor.color_image_output_port().Eval(sensor_context).data)[..., :3]
    depth = np.asarray(sensor.depth_image_32F_output_port().Eval(sensor_context).data)[..., 0]
    encoder = built.sensors.camera
    values = encoder.EvalUniquePeriodicDiscreteUpdate(encoder.GetMyContextFromRoot(context))
    tensor = encoder.AsTensor(values.get_vector(0).value())
    camera, observation = spec.sensors.camera, spec.observation

    names = CHANNEL_NAMES[observation.channels]
    fig = plt.figure(figsize=(11, 5.2), constrained_layout=True)
    grid = fig.add_gridspec(2, max(3, len(names)))
    ax = fig.add_subplot(grid[0, 0])
    ax.imshow(color, interpolation="nearest")
    ax.set_title(f"rendered colour {camera.width}x{camera.height}")
    ax = fig.add_subplot(grid[0, 1])
    shown = np.where(np.isfinite(depth), depth, camera.depth_range[1])
    image = ax.imshow(shown, cmap="viridis", interpolation="nearest")
    fig.colorbar(image, ax=ax, shrink=0.8, label="m")
    ax.set_title("rendered depth")
    if "red" in names:
        ax = fig.add_subplot(grid[0, 2])
        ax.imshow(np.moveaxis(tensor[:3], 0, -1), interpolation="nearest")
        ax.set_title(f"observation RGB {observation.width}x{observation.height}")
    for k, name in enumerate(names):
        ax = fig.add_subplot(grid[1, k])
        image = ax.imshow(tensor[k], cmap="gray" if name != "depth" else "viridis", vmin=0,
                          vmax=1, interpolation="nearest")
        ax.set_title(f"{k}: {name}" + (" (0 near, 1 far)" if name == "depth" else ""), fontsize=9)
        fig.colorbar(image, ax=ax, shrink=0.8)
    for ax in fig.axes:
        if ax.images and ax.get_label() != "<colorbar>":
            ax.set_xticks([])
            ax.set_yticks([])
    fig.suptitle(f"{diagram.name}: robot at ({x:g}, {y:g}) m, yaw {yaw:g} rad; camera "
                 f"{camera.position} m in base_link, pitched {camera.pitch:g} rad down; "
                 f"observation = {observation.channels} x {observation.height} x "
                 f"{observation.width} in [0, 1]", fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def PathFigure(path: Path):
    logs = Simulate(LapSpec(dropout=True)).logs
    t = logs["t"]
    true_xy = logs["true_pose"][:, :2]
    est_xy = logs["estimated_state"][:, :2]
    end = DROPOUT.start + DROPOUT.duration
    outage = (t >= DROPOUT.start) & (t < end)
    fixes = logs["gps"]
    valid = fixes[:, 2] == 1.0
    _, first = np.unique(fixes[valid, 3], return_index=True)  # each fix once
    fix_xy = fixes[valid][first, :2]
    error = np.linalg.norm(PositionErrors(logs), axis=1)
    sigma = np.sqrt(logs["ekf_covariance_diagonal"][:, :2].sum(axis=1))
    nees = PositionNees(logs)
    lo, hi = Chi2Band(2)
    summary = Summarize(logs)

    fig = plt.figure(figsize=(12, 5.8), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.25, 1])
    ax = fig.add_subplot(grid[:, 0])
    ax.scatter(fix_xy[:, 0], fix_xy[:, 1], s=4, color="0.7", label="GPS fixes (5 Hz, 0.5 m)")
    ax.plot(true_xy[:, 0], true_xy[:, 1], color="k", lw=1.6, label="true path")
    ax.plot(est_xy[:, 0], est_xy[:, 1], color="tab:blue", lw=1.0, label="EKF estimate")
    ax.plot(est_xy[outage, 0], est_xy[outage, 1], color="tab:red", lw=2.0,
            label=f"estimate during the GPS outage ({DROPOUT.start:g}-{end:g} s)")
    ax.plot(true_xy[outage, 0], true_xy[outage, 1], color="tab:orange", lw=2.0,
            label="true path during the outage")
    ax.plot(*true_xy[0], "go", label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.17), ncol=3)
    ax.set_title("60 s lap over rough_goto's terrain at 1 m/s (closed loop on the estimate)",
                 fontsize=9)

    ax = fig.add_subplot(grid[0, 1])
    ax.axvspan(DROPOUT.start, end, color="tab:red", alpha=0.12, label="GPS outage")
    ax.plot(t, error, color="tab:blue", lw=1.0, label="position error")
    ax.plot(t, 2 * sigma, color="0.4", lw=0.8, ls="--",
            label=r"EKF $2\sqrt{P_{xx}+P_{yy}}$")
    ax.set_ylabel("m")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"error: RMS {summary.position_rms:.2f} m, max {summary.position_max:.2f} m",
                 fontsize=9)

    ax = fig.add_subplot(grid[1, 1], sharex=ax)
    ax.axvspan(DROPOUT.start, end, color="tab:red", alpha=0.12)
    ax.semilogy(t, np.maximum(nees, 1e-4), color="tab:blue", lw=0.8, label="position NEES")
    ax.axhline(lo, color="0.4", ls="--", lw=0.8, label="95% band of chi-square(2)")
    ax.axhline(hi, color="0.4", ls="--", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"NEES inside the band for {100 * summary.nees_inside_95:.1f}% of steps "
                 f"(mean {summary.nees_mean:.2f}; 2 is consistent)", fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return summary


if __name__ == "__main__":
    main()
