"""A run's logs as MCAP, for Foxglove (and any MCAP reader): `simulate --logs out.mcap`.

Why MCAP rather than Rerun's .rrd: the `mcap` writer is a small pure-Python package (the viz
extra), the file is an open, indexed container that Foxglove opens directly and Rerun imports,
and it is read back in the tests with the same library. Messages are JSON with JSON schemas
(the `jsonschema` / `json` encodings), timestamped in sim time (log_time = t in ns):

- `/tf` (foxglove.FrameTransforms): world -> `base_link` (the true pose) and world ->
  `base_link_estimated` (the EKF's x, y, yaw, drawn at the true height);
- `/camera/rgb`, `/camera/depth` (foxglove.RawImage): the controller's observation (C x H x W
  in [0, 1]) as `rgb8` and `mono8` images (`--logs *.mcap` turns the observation's logging on);
- `/twist_command`, `/ekf/covariance_diagonal` (nauts_drake.Signal): [v, omega]; the EKF's
  covariance diagonal;
- `/nauts/weights`, `/nauts/local_plan` (nauts_drake.Signal): NAUTS's weights by policy, the
  blended plan's first command;
- `/terrain_type` (nauts_drake.Terrain): the ground type under the robot (privileged: for
  analysis).

`nauts_drake.Signal` is {"values": {name: number}}; Foxglove plots its fields by path.
`McapBytes(logs)` builds the file from the same dict the `.npz` holds.
"""

from __future__ import annotations

import base64
import io
import json
import math

import numpy as np

from nauts_drake.io import UserInputError

TRANSFORMS_SCHEMA = {
    "type": "object", "title": "foxglove.FrameTransforms",
    "properties": {"transforms": {"type": "array", "items": {
        "type": "object", "properties": {
            "timestamp": {"type": "object", "properties": {
                "sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
            "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
            "translation": {"type": "object", "properties": {
                axis: {"type": "number"} for axis in "xyz"}},
            "rotation": {"type": "object", "properties": {
                axis: {"type": "number"} for axis in "xyzw"}}}}}}}
IMAGE_SCHEMA = {
    "type": "object", "title": "foxglove.RawImage",
    "properties": {"timestamp": TRANSFORMS_SCHEMA["properties"]["transforms"]["items"][
                       "properties"]["timestamp"],
                   "frame_id": {"type": "string"}, "width": {"type": "integer"},
                   "height": {"type": "integer"}, "encoding": {"type": "string"},
                   "step": {"type": "integer"},
                   "data": {"type": "string", "contentEncoding": "base64"}}}
SIGNAL_SCHEMA = {"type": "object", "title": "nauts_drake.Signal",
                 "properties": {"values": {"type": "object",
                                           "additionalProperties": {"type": "number"}}}}
TERRAIN_SCHEMA = {"type": "object", "title": "nauts_drake.Terrain",
                  "properties": {"type": {"type": "string"}}}


def CheckMcapPath(path) -> None:
    """Refuses `--logs *.mcap` without the `mcap` package (the viz extra)."""
    try:
        import mcap  # noqa: F401
    except ImportError as e:
        raise UserInputError(f"--logs {path}: MCAP logs need the mcap package (pip install -e "
                             "'.[viz]'); a .npz needs nothing extra") from e


def McapBytes(logs: dict[str, np.ndarray], observation_shape: tuple[int, int, int] | None = None
              ) -> bytes:
    """The MCAP file of a run's logs (the `.npz` dict: `t`, `true_pose`, ...)."""
    from mcap.writer import Writer

    buffer = io.BytesIO()
    writer = Writer(buffer)
    writer.start(profile="", library="nauts-drake")
    schemas = {name: writer.register_schema(name=schema["title"], encoding="jsonschema",
                                            data=json.dumps(schema).encode())
               for name, schema in (("tf", TRANSFORMS_SCHEMA), ("image", IMAGE_SCHEMA),
                                    ("signal", SIGNAL_SCHEMA), ("terrain", TERRAIN_SCHEMA))}
    channels: dict[str, int] = {}

    def Write(topic: str, schema: str, t: float, message: dict) -> None:
        if topic not in channels:
            channels[topic] = writer.register_channel(topic=topic, message_encoding="json",
                                                      schema_id=schemas[schema])
        stamp = int(round(t * 1e9))
        writer.add_message(channels[topic], log_time=stamp, publish_time=stamp,
                           data=json.dumps(message).encode())

    names = [str(n) for n in logs.get("policy_names", [])]
    terrain_names = [str(n) for n in logs.get("terrain_type_names", [])]
    for k, t in enumerate(np.asarray(logs["t"], float)):
        stamp = {"sec": int(t), "nsec": int(round((t - int(t)) * 1e9))}
        x, y, z, roll, pitch, yaw = (float(v) for v in logs["true_pose"][k])
        transforms = [_Transform(stamp, "base_link", (x, y, z), _Quaternion(roll, pitch, yaw))]
        if "estimated_state" in logs:
            ex, ey, eyaw = (float(v) for v in logs["estimated_state"][k][:3])
            transforms.append(_Transform(stamp, "base_link_estimated", (ex, ey, z),
                                         _Quaternion(0.0, 0.0, eyaw)))
        Write("/tf", "tf", t, {"transforms": transforms})
        Write("/twist_command", "signal", t, {"values": dict(zip(
            ("v", "omega"), (float(v) for v in logs["twist_command"][k]), strict=True))})
        if "ekf_covariance_diagonal" in logs:
            Write("/ekf/covariance_diagonal", "signal", t, {"values": {
                f"p{i}": float(v) for i, v in enumerate(logs["ekf_covariance_diagonal"][k])}})
        if "policy_weights" in logs and names:
            Write("/nauts/weights", "signal", t, {"values": dict(zip(
                names, (float(v) for v in logs["policy_weights"][k]), strict=True))})
        if "local_plan" in logs:
            v, omega = (float(v) for v in logs["local_plan"][k][:2])
            Write("/nauts/local_plan", "signal", t, {"values": {"v": v, "omega": omega}})
        if "terrain_type" in logs and terrain_names:
            Write("/terrain_type", "terrain", t,
                  {"type": terrain_names[int(logs["terrain_type"][k])]})
        if "observation" in logs and observation_shape is not None:
            for topic, image in _Images(logs["observation"][k], observation_shape):
                Write(topic, "image", t, {"timestamp": stamp, "frame_id": "camera", **image})
    writer.finish()
    return buffer.getvalue()


def _Images(observation: np.ndarray, shape: tuple[int, int, int]) -> list[tuple[str, dict]]:
    """The observation tensor (C x H x W in [0, 1]) as RawImage fields: rgb8 and/or mono8."""
    c, h, w = shape
    tensor = np.clip(np.asarray(observation, float).reshape(shape), 0.0, 1.0)
    pixels = (255.0 * tensor + 0.5).astype(np.uint8)
    out = []
    if c >= 3:
        rgb = np.ascontiguousarray(np.moveaxis(pixels[:3], 0, -1))
        out.append(("/camera/rgb", {"width": w, "height": h, "encoding": "rgb8", "step": 3 * w,
                                    "data": base64.b64encode(rgb.tobytes()).decode()}))
    if c in (1, 4):
        out.append(("/camera/depth", {"width": w, "height": h, "encoding": "mono8", "step": w,
                                      "data": base64.b64encode(pixels[-1].tobytes()).decode()}))
    return out


def _Transform(stamp: dict, child: str, translation, rotation) -> dict:
    return {"timestamp": stamp, "parent_frame_id": "world", "child_frame_id": child,
            "translation": dict(zip("xyz", translation, strict=True)),
            "rotation": dict(zip("xyzw", rotation, strict=True))}


def _Quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)
