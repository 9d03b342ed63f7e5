"""Figures from a run's logs (`nauts-drake simulate --logs LOGS.npz`).

- `PlotPaths`: several runs' true paths over one map, one colour per run (campaign folders
  label a run by its controller).
- `PlotWeights`: the policy-importance plot of the paper (Fig. 4c / 5c): the negotiated
  `policy_weights` over time as stacked areas, with the terrain type under the robot as a band
  underneath (`terrain_type`, `terrain_type_names`: logged by every run).
- `PlotPath`: the robot's true path (and the EKF's estimate) over a top-down picture of the map,
  the true path coloured by the policy with the largest weight at each moment (NAUTS) or plain.

Both write a PNG atomically.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path

import numpy as np

from nauts_drake.io import AtomicWriteBytes, UserInputError


def LoadLogs(path: str | Path, needed: tuple[str, ...]) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as archive:
            logs = {k: archive[k] for k in archive.files}
    except FileNotFoundError as e:
        raise UserInputError(f"{path}: no such logs file") from e
    except Exception as e:  # noqa: BLE001 - any unreadable archive is the same user error
        raise UserInputError(f"{path}: not a logs file of nauts-drake simulate ({e})") from e
    missing = [k for k in needed if k not in logs]
    if missing:
        hint = " (a NAUTS run logs policy_weights)" if "policy_weights" in missing else ""
        raise UserInputError(f"{path}: logs lack {', '.join(missing)}{hint}")
    return logs


def _Pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _Save(fig, out: str | Path) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    AtomicWriteBytes(out, buffer.getvalue())


def _PolicyNames(logs: dict[str, np.ndarray]) -> list[str]:
    n = logs["policy_weights"].shape[1]
    names = logs.get("policy_names")
    return [str(x) for x in names] if names is not None and len(names) == n else [
        f"policy {i}" for i in range(n)]


def PlotWeights(logs: dict[str, np.ndarray], out: str | Path, title: str = "") -> None:
    plt = _Pyplot()
    t, weights = logs["t"], logs["policy_weights"]
    names = _PolicyNames(logs)
    fig, (top, band) = plt.subplots(2, 1, figsize=(8, 3.8), sharex=True,
                                    gridspec_kw={"height_ratios": [5, 1]})
    colors = plt.cm.tab10(np.arange(len(names)) % 10)
    top.stackplot(t, weights.T, labels=names, colors=colors, alpha=0.9)
    top.set(ylim=(0, 1), ylabel="policy weight", title=title or "negotiated policy weights")
    top.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    terrain_names = [str(x) for x in logs.get("terrain_type_names", np.array(["?"]))]
    terrain = logs.get("terrain_type", np.zeros(len(t), int))
    palette = plt.cm.Set2(np.arange(len(terrain_names)) % 8)
    band.imshow(palette[terrain][None], aspect="auto",
                extent=(float(t[0]), float(t[-1]), 0, 1), interpolation="nearest")
    band.set(yticks=[], xlabel="time (s)", ylabel="terrain")
    for k, name in enumerate(terrain_names):
        band.plot([], [], "s", color=palette[k], label=name)
    band.legend(loc="upper left", bbox_to_anchor=(1.01, 1.2), fontsize=8, frameon=False)
    fig.tight_layout()
    _Save(fig, out)
    plt.close(fig)


def PlotPath(logs: dict[str, np.ndarray], top_image: np.ndarray,
             to_pixel: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
             start: np.ndarray, goal: np.ndarray, out: str | Path, title: str = "") -> None:
    plt = _Pyplot()
    fig, ax = plt.subplots(figsize=(8, 8 * top_image.shape[0] / top_image.shape[1] + 0.6))
    ax.imshow(top_image)
    px, py = to_pixel(logs["true_pose"][:, 0], logs["true_pose"][:, 1])
    if "policy_weights" in logs:
        names = _PolicyNames(logs)
        colors = plt.cm.tab10(np.arange(len(names)) % 10)
        leader = np.argmax(logs["policy_weights"], axis=1)
        for i, name in enumerate(names):
            where = leader == i
            if where.any():
                ax.scatter(px[where], py[where], s=6, color=colors[i], label=f"{name} leads")
    else:
        ax.plot(px, py, "-", color="tab:blue", lw=2, label="true path")
    ex, ey = to_pixel(logs["estimated_state"][:, 0], logs["estimated_state"][:, 1])
    ax.plot(ex, ey, "--", color="white", lw=0.8, label="EKF estimate")
    for (x, y), color, label in ((start[:2], "white", "start"), (goal, "red", "goal")):
        gx, gy = to_pixel(np.array([x]), np.array([y]))
        ax.plot(gx, gy, "o", mfc="none", mec=color, ms=12, mew=2, label=label)
    ax.set(xticks=[], yticks=[], title=title or "path over the map")
    ax.legend(loc="lower right", fontsize=7, markerscale=0.6)
    fig.tight_layout()
    _Save(fig, out)
    plt.close(fig)


def PlotPaths(paths: dict[str, np.ndarray], top_image: np.ndarray,
              to_pixel: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
              start: np.ndarray, goal: np.ndarray, out: str | Path, title: str = "") -> None:
    """Several runs' true paths over one map (the paper's "paths taken by different methods"):
    `paths` maps a label to its (S, 2+) true planar positions, m, world frame."""
    plt = _Pyplot()
    fig, ax = plt.subplots(figsize=(8, 8 * top_image.shape[0] / top_image.shape[1] + 0.6))
    ax.imshow(top_image)
    colors = plt.cm.tab10(np.arange(len(paths)) % 10)
    for color, (label, xy) in zip(colors, paths.items(), strict=True):
        px, py = to_pixel(xy[:, 0], xy[:, 1])
        ax.plot(px, py, "-", color=color, lw=2, label=label)
        ax.plot(px[-1:], py[-1:], "x", color=color, ms=9, mew=2)  # where the run ended
    for (x, y), color, label in ((start[:2], "white", "start"), (goal, "red", "goal")):
        gx, gy = to_pixel(np.array([x]), np.array([y]))
        ax.plot(gx, gy, "o", mfc="none", mec=color, ms=12, mew=2, label=label)
    ax.set(xticks=[], yticks=[], title=title or "paths over the map")
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    _Save(fig, out)
    plt.close(fig)

