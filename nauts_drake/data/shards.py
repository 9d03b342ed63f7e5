"""Demonstration shards: one driven episode's training samples, in a versioned .npz format.

A shard holds the samples of one episode (one demonstrator on one world) at the prediction
step dt (default 0.2 s, the paper's 5 Hz), for horizon T (default 9). Sample t is what the
robot had at time t plus what it did over the next T steps:

Arrays (S samples; shape, dtype, meaning):

- `observation` (S, C, H, W) uint8: the controller's observation at t, `round(255 * o)`;
- `goal` (S, 2) float32: hindsight goal g_t, the EKF displacement reached at t+T, in the
  robot frame at t (m);
- `actions` (S, T, 2) float32: commands [v, omega] in force over steps t+1..t+T (m/s, rad/s);
- `states` (S, T, 3) float32: EKF [dx, dy, dyaw] at t+1..t+T relative to t, robot frame at t
  (m, m, rad);
- `true_states` (S, T, 3) float32: the same from the true pose (labels and analysis only);
- `estimated_state` (S, 5) float32: EKF [x, y, yaw, v, omega] at t;
- `command` (S, 2) float32: the command in force at t;
- `true_pose` (S, 6) float32: true [x, y, z, roll, pitch, yaw] at t;
- `terrain_type` (S,) uint8: index into the metadata's `terrain_types`, the ground under the
  robot at t;
- `bumpiness` (S,) float32: std of the IMU's vertical specific force over (t - dt, t] (m/s^2);
- `collision` (S,) bool: the footprint is within 5 cm of a tree, a log or a rock taller than
  12 cm at t;
- `stuck`, `flipped` (S,) bool: the episode ends stuck (flipped) soon after t (see
  `nauts_drake.jobs.collect.EpisodeShard`);
- `time` (S,) float32: sim time t (s);
- `meta` () str: JSON, see `ShardMeta`.

Robot frame at t: x forward, y left, origin at the robot's planar position at t. Writes are
atomic; `ReadShard` checks the format name and version, every array's shape and dtype, and
names the file and the problem when it is truncated, corrupted or foreign.
"""

from __future__ import annotations

import dataclasses as dc
import json
import zipfile
from pathlib import Path

import numpy as np

from nauts_drake.io import AtomicWriteBytes, NpzBytes, UserInputError

FORMAT = "nauts-drake-shard"
VERSION = 1


class ShardError(UserInputError):
    """A shard file that cannot be read as a shard of this version (names the file)."""


@dc.dataclass
class ShardMeta:
    policy: str
    """The demonstrator's tag (e.g. MaxSpeed)."""
    terrain: str
    """The training scenario's name (e.g. concrete)."""
    episode: int
    """Episode index within the collection (decides start, goal and world)."""
    seed: int
    """The collection's seed."""
    world_seed: int
    """`scenario.seed` of the episode."""
    dt: float
    horizon: int
    terrain_types: list[str]
    verdict: str
    """How the episode ended: goal, stuck, flipped or timeout."""
    samples: int
    """Number of samples S."""
    sim_time: float
    project_version: str
    spec_yaml: str
    """The episode's whole diagram spec (yaml_dump_typed)."""
    overrides: list[str] = dc.field(default_factory=list)
    """The collection's `--set` fields (FIELD=VALUE), already inside `spec_yaml`; shards
    written before this field existed read as none."""
    format: str = FORMAT
    version: int = VERSION


ARRAYS: dict[str, tuple[tuple[str, ...], str]] = {
    "observation": (("S", "C", "H", "W"), "uint8"),
    "goal": (("S", 2), "float32"),
    "actions": (("S", "T", 2), "float32"),
    "states": (("S", "T", 3), "float32"),
    "true_states": (("S", "T", 3), "float32"),
    "estimated_state": (("S", 5), "float32"),
    "command": (("S", 2), "float32"),
    "true_pose": (("S", 6), "float32"),
    "terrain_type": (("S",), "uint8"),
    "bumpiness": (("S",), "float32"),
    "collision": (("S",), "bool"),
    "stuck": (("S",), "bool"),
    "flipped": (("S",), "bool"),
    "time": (("S",), "float32"),
}
"""Every array of a shard: symbolic shape (S samples, T horizon, C H W observation) and dtype."""


@dc.dataclass
class Shard:
    meta: ShardMeta
    arrays: dict[str, np.ndarray]

    @property
    def size(self) -> int:
        return len(self.arrays["time"])


def WriteShard(path: str | Path, shard: Shard) -> int:
    """Writes `shard` atomically (compressed .npz); returns its size in bytes."""
    _CheckArrays(shard.arrays, shard.meta.horizon, str(path))
    data = NpzBytes({"meta": np.array(json.dumps(dc.asdict(shard.meta))),
                     **{k: shard.arrays[k].astype(ARRAYS[k][1], copy=False) for k in ARRAYS}})
    AtomicWriteBytes(path, data)
    return len(data)


def ReadShardMeta(path: str | Path) -> ShardMeta:
    """Only the metadata (fast: one small member of the archive)."""
    with _Open(path) as archive:
        return _Meta(archive, str(path))


def ReadShard(path: str | Path) -> Shard:
    """The shard at `path`, checked; raises `ShardError` naming the file and what is wrong."""
    name = str(path)
    with _Open(path) as archive:
        meta = _Meta(archive, name)
        try:
            arrays = {k: archive[k] for k in ARRAYS}
        except KeyError as e:
            raise ShardError(f"{name}: not a complete shard (array {e} missing)") from e
        except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
            raise ShardError(f"{name}: corrupted shard ({e})") from e
    _CheckArrays(arrays, meta.horizon, name)
    return Shard(meta, arrays)


def _Open(path: str | Path):
    name = str(path)
    try:
        return np.load(path, allow_pickle=False)
    except FileNotFoundError as e:
        raise ShardError(f"{name}: no such shard file") from e
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        raise ShardError(f"{name}: not a shard (truncated or not an .npz archive: {e})") from e


def _Meta(archive, name: str) -> ShardMeta:
    if not hasattr(archive, "files") or "meta" not in archive.files:
        raise ShardError(f"{name}: not a {FORMAT} file (no metadata)")
    try:
        raw = json.loads(str(archive["meta"]))
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        raise ShardError(f"{name}: corrupted shard metadata ({e})") from e
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise ShardError(f"{name}: not a {FORMAT} file (format {raw.get('format')!r})"
                         if isinstance(raw, dict) else f"{name}: not a {FORMAT} file")
    if raw.get("version") != VERSION:
        raise ShardError(f"{name}: shard format version {raw.get('version')}, this code reads "
                         f"version {VERSION}")
    try:
        return ShardMeta(**raw)
    except TypeError as e:
        raise ShardError(f"{name}: shard metadata does not match version {VERSION} ({e})") from e


def _CheckArrays(arrays: dict[str, np.ndarray], horizon: int, name: str) -> None:
    sizes: dict[str, int] = {"T": horizon}
    for key, (shape, dtype) in ARRAYS.items():
        if key not in arrays:
            raise ShardError(f"{name}: array '{key}' missing")
        array = np.asarray(arrays[key])
        if array.ndim != len(shape):
            raise ShardError(f"{name}: array '{key}' has {array.ndim} dimensions, expected "
                             f"{len(shape)} {shape}")
        for axis, (symbol, n) in enumerate(zip(shape, array.shape, strict=True)):
            expected = sizes.setdefault(symbol, n) if isinstance(symbol, str) else symbol
            if n != expected:
                raise ShardError(f"{name}: array '{key}' axis {axis} has size {n}, expected "
                                 f"{expected} ({symbol})")
        if array.dtype != np.dtype(dtype) and not np.can_cast(array.dtype, dtype, "same_kind"):
            raise ShardError(f"{name}: array '{key}' has dtype {array.dtype}, expected {dtype}")
