"""The demonstration shards as a dataset in LeRobot's layout (codebase version v2.1).

`nauts-drake data export --format lerobot DIR OUT` writes:

- `OUT/meta/info.json`: codebase_version "v2.1", robot_type "husky", fps (1 / dt), the
  totals, `splits`, `data_path` (`data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}
  .parquet`), `video_path` null (images are stored in the parquet files) and `features`;
- `OUT/meta/tasks.jsonl`: one task per demonstrator policy ("drive to the goal, <Policy>
  style"): the per-policy task labels;
- `OUT/meta/episodes.jsonl`: per episode its index, task and length;
- `OUT/meta/episodes_stats.jsonl`: per episode and numeric feature min, max, mean, std, count;
- `OUT/data/chunk-000/episode_000000.parquet`, ...: a row per sample (frame): `observation.
  images.camera` (the controller's RGB observation as PNG, LeRobot's `image` feature: a struct
  of bytes and path), `observation.images.depth` (the depth channel, PNG), `observation.state`
  (the EKF's [x, y, yaw, v, omega]), `observation.goal` (the hindsight goal in the robot
  frame), `action` (the command [v, omega] over the next step), `timestamp` (s from the
  episode's first sample), `frame_index`, `episode_index`, `index` (over the dataset),
  `task_index`, and the labels `next.done`, `collision`, `bumpiness`.

Why not through `lerobot` itself: the newest `lerobot` the package index serves for Python
3.11 (0.4.4) pins torch < 2.11 and opencv-python-headless < 4.13, where this project pins torch
2.13 (the CPU build on these machines) and OpenCV 5.0, and it pulls diffusers, wandb, cmake
and rerun-sdk besides; it cannot share an environment with the project. So the export writes
LeRobot's on-disk layout with pyarrow (the viz extra), and the test reads it back with pyarrow
and checks it against the shards and against the layout's own rules (docs/data.md).
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from nauts_drake.data.dataset import ShardPaths
from nauts_drake.data.shards import ReadShard
from nauts_drake.io import AtomicWriteBytes, AtomicWriteText, UserInputError

CODEBASE_VERSION = "v2.1"
CHUNKS_SIZE = 1000
DATA_PATH = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
STATE_NAMES = ["x", "y", "yaw", "v", "omega"]
ACTION_NAMES = ["v", "omega"]


def ExportLeRobot(directory: Path, out: Path) -> dict:
    """Writes the dataset of shard folder `directory` in LeRobot's layout under `out`;
    returns info.json's content."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as e:
        raise UserInputError("data export --format lerobot needs pyarrow (pip install -e "
                             "'.[viz]')") from e
    from PIL import Image

    paths = ShardPaths(Path(directory))
    if not paths:
        raise UserInputError(f"{directory}: no shards to export")
    out = Path(out)
    if (out / "meta" / "info.json").exists():
        raise UserInputError(f"{out}: already holds a dataset")
    shards = [ReadShard(p) for p in paths]
    policies = sorted({s.meta.policy for s in shards})
    tasks = {p: f"drive to the goal, {p} style" for p in policies}
    task_index = {p: k for k, p in enumerate(policies)}
    episodes, stats_lines, index, features = [], [], 0, None
    for episode, shard in enumerate(shards):
        a = shard.arrays
        n = len(a["time"])
        images = [_Png(Image, np.moveaxis(frame[:3], 0, -1)) for frame in a["observation"]]
        depth = [_Png(Image, frame[-1]) for frame in a["observation"]]
        columns = {
            "observation.images.camera": [{"bytes": b, "path": None} for b in images],
            "observation.images.depth": [{"bytes": b, "path": None} for b in depth],
            "observation.state": a["estimated_state"].astype(np.float32).tolist(),
            "observation.goal": a["goal"].astype(np.float32).tolist(),
            "action": a["actions"][:, 0].astype(np.float32).tolist(),
            "timestamp": (a["time"] - a["time"][0]).astype(np.float32).tolist(),
            "frame_index": list(range(n)),
            "episode_index": [episode] * n,
            "index": list(range(index, index + n)),
            "task_index": [task_index[shard.meta.policy]] * n,
            "next.done": [False] * (n - 1) + [True],
            "collision": a["collision"].astype(bool).tolist(),
            "bumpiness": a["bumpiness"].astype(np.float32).tolist(),
        }
        table = pa.table(columns)
        buffer = pa.BufferOutputStream()
        pq.write_table(table, buffer)
        AtomicWriteBytes(out / DATA_PATH.format(episode_chunk=episode // CHUNKS_SIZE,
                                                episode_index=episode),
                         buffer.getvalue().to_pybytes())
        episodes.append({"episode_index": episode, "tasks": [tasks[shard.meta.policy]],
                         "length": n, "terrain": shard.meta.terrain})
        stats_lines.append({"episode_index": episode, "stats": {
            key: _Stats(np.asarray(columns[key], np.float64))
            for key in ("observation.state", "observation.goal", "action", "timestamp",
                        "bumpiness")}})
        index += n
        if features is None:
            c, h, w = a["observation"].shape[1:]
            features = _Features(h, w)
    fps = round(1.0 / float(shards[0].meta.dt), 6)  # the samples sit every dt
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": "husky",
            "total_episodes": len(shards), "total_frames": index,
            "total_tasks": len(policies), "total_videos": 0,
            "total_chunks": (len(shards) - 1) // CHUNKS_SIZE + 1, "chunks_size": CHUNKS_SIZE,
            "fps": fps, "splits": {"train": f"0:{len(shards)}"}, "data_path": DATA_PATH,
            "video_path": None, "features": features,
            "source": {"format": "nauts-drake shards", "folder": str(directory)}}
    AtomicWriteText(out / "meta" / "tasks.jsonl", "".join(
        json.dumps({"task_index": task_index[p], "task": tasks[p]}) + "\n" for p in policies))
    AtomicWriteText(out / "meta" / "episodes.jsonl",
                    "".join(json.dumps(e) + "\n" for e in episodes))
    AtomicWriteText(out / "meta" / "episodes_stats.jsonl",
                    "".join(json.dumps(s) + "\n" for s in stats_lines))
    AtomicWriteText(out / "meta" / "info.json", json.dumps(info, indent=2) + "\n")
    return info


def _Png(image_module, pixels: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    image_module.fromarray(np.ascontiguousarray(pixels.astype(np.uint8))).save(buffer, "PNG")
    return buffer.getvalue()


def _Stats(values: np.ndarray) -> dict:
    values = values.reshape(len(values), -1)
    return {"min": values.min(axis=0).tolist(), "max": values.max(axis=0).tolist(),
            "mean": values.mean(axis=0).tolist(), "std": values.std(axis=0).tolist(),
            "count": [len(values)]}


def _Features(height: int, width: int) -> dict:
    def Scalar(dtype: str) -> dict:
        return {"dtype": dtype, "shape": [1], "names": None}

    return {
        "observation.images.camera": {"dtype": "image", "shape": [height, width, 3],
                                      "names": ["height", "width", "channel"]},
        "observation.images.depth": {"dtype": "image", "shape": [height, width, 1],
                                     "names": ["height", "width", "channel"]},
        "observation.state": {"dtype": "float32", "shape": [5], "names": STATE_NAMES},
        "observation.goal": {"dtype": "float32", "shape": [2], "names": ["x", "y"]},
        "action": {"dtype": "float32", "shape": [2], "names": ACTION_NAMES},
        "timestamp": Scalar("float32"), "frame_index": Scalar("int64"),
        "episode_index": Scalar("int64"), "index": Scalar("int64"),
        "task_index": Scalar("int64"), "next.done": Scalar("bool"),
        "collision": Scalar("bool"), "bumpiness": Scalar("float32"),
    }
