"""Bus messages -> MCAP (``run.mcap``): Foxglove well-known schemas for viewing, raw bus messages for replay.

Two kinds of channel:

* **raw**: every bus message, byte for byte as received, on a channel whose topic is its Zenoh key, with
  message encoding ``"sapling"`` (the codec of :mod:`services.bus.messages`), a schema named
  ``sapling.<Type>.v<version>`` (schema encoding ``"sapling"``, data: a JSON description of the fields) and
  channel metadata ``{"zenoh_key", "sapling_type", "type_id", "version"}``. :mod:`.replay` puts these back
  onto the bus.
* **foxglove** (protobuf, topics start with ``/`` so they never collide with a Zenoh key):

  ============================  =========================  ==============================================
  topic                          schema                     from
  ============================  =========================  ==============================================
  ``/<robot>/map``               foxglove.Grid              OccupancyGrid + GridUpdate (throttled copy)
  ``/<robot>/pose``              foxglove.PoseInFrame       Odometry (``/<robot>/ground_truth`` for truth)
  ``/tf``                        foxglove.FrameTransform    Odometry: ``world`` -> ``base_link``
  ``/<robot>/scan``              foxglove.LaserScan         LaserScan (frame ``world``, pose = sensor pose)
  ``/<robot>/scene/walls``       foxglove.SceneUpdate       WorldInfo boxes as cubes
  ``/<robot>/scene/robot``       foxglove.SceneUpdate       base box (frame ``base_link``, frame locked)
  ``/<robot>/scene/arm``         foxglove.SceneUpdate       JointState -> arm line strip (``base_link``), when moved
  ``/<robot>/scene/<key>``       foxglove.SceneUpdate       Path (line strip), TreeEdges (line list)
  ``/<robot>/points/<key>``      foxglove.PointCloud        Points (x, y, z, value)
  ``/<robot>/log``               foxglove.Log               LogLine, Collision
  ``/<robot>/stats/<service>``   JSON (jsonschema)          ServiceStats with rates parsed
  ============================  =========================  ==============================================

Times: log time = wall clock [ns] when the recorder received the message, publish time = the message's sim
stamp [ns]; timestamps inside Foxglove messages are sim time. Chunks are small and :meth:`McapWriter.flush`
closes the current one, so a recorder killed with SIGKILL leaves a file readable (by a reader tolerant of
the missing summary and footer, see :func:`services.recording.replay.iter_messages`) up to its last flush.
Not thread-safe: call from one thread.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector2_pb2 import Vector2
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.writer import CompressionType
from mcap.writer import Writer as _McapFileWriter
from mcap_protobuf.schema import register_schema

from services.bus import messages as m

from ..grid_mirror import GridMirror
from .rerun_writer import ArmRedraw, RobotModel, relative_key

__all__ = ["RAW_ENCODING", "WORLD_FRAME", "McapWriter", "raw_schema_name"]

RAW_ENCODING = "sapling"
"""Message (and schema) encoding of the raw channels: the bus codec."""
WORLD_FRAME = "world"
BASE_FRAME = "base_link"

_LOG_LEVELS = {"debug": Log.DEBUG, "info": Log.INFO, "warn": Log.WARNING, "warning": Log.WARNING,
               "error": Log.ERROR, "critical": Log.FATAL, "fatal": Log.FATAL}


def raw_schema_name(cls: type[m.Message]) -> str:
    """``sapling.LaserScan.v1``: the schema name of a raw channel."""
    return f"sapling.{cls.__name__}.v{cls.VERSION}"


def _layout_json(cls: type[m.Message]) -> bytes:
    sample = cls()
    fields = []
    for f in dataclasses.fields(cls):
        value = getattr(sample, f.name)
        if isinstance(value, np.ndarray):
            fields.append({"name": f.name, "kind": "array", "dtype": value.dtype.str, "ndim": value.ndim})
        else:
            fields.append({"name": f.name, "kind": "scalar", "type": type(value).__name__})
    return json.dumps({"type": cls.__name__, "type_id": cls.TYPE_ID, "version": cls.VERSION,
                       "wire": "services.bus.messages: b'SPL1' | u16 type_id | u16 version | i64 stamp_ns | "
                               "u32 seq | u32 meta_len | JSON meta | raw arrays", "fields": fields}).encode()


def _stamp(ns: int) -> Timestamp:
    ns = max(int(ns), 0)
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _yaw_quat(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw_quat(yaw))


def _color(r: float, g: float, b: float, a: float = 1.0) -> Color:
    return Color(r=r, g=g, b=b, a=a)


def _points3(xyz: np.ndarray) -> list[Point3]:
    return [Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in xyz]


def _as_xyz(points: np.ndarray, z: float) -> np.ndarray:
    pts = np.asarray(points, np.float64)
    if pts.ndim != 2 or pts.shape[1] < 2:
        raise ValueError(f"expected points of shape (n, d >= 2); got {pts.shape}")
    return pts[:, :3] if pts.shape[1] >= 3 else np.column_stack([pts[:, :2], np.full(len(pts), z)])


@dataclasses.dataclass
class _GridChannel:
    """The grid of one robot and when it was last written."""

    mirror: GridMirror = dataclasses.field(default_factory=GridMirror)
    written_version: int = 0
    written_wall_ns: int = -(1 << 62)
    changed_wall_ns: int = 0


class McapWriter:
    """Writes bus messages to an MCAP file: :meth:`record` each message with the bytes received.

    ``chunk_size`` [bytes]: a chunk is closed when it grows past this (and at every :meth:`flush`).
    ``grid_period_s``: the Foxglove grid is re-written at most this often [s of wall time].
    """

    def __init__(self, path: Path, *, chunk_size: int = 256 * 1024, grid_period_s: float = 0.5,
                 robot: RobotModel | None = None, metadata: dict[str, str] | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.robot = robot or RobotModel()
        self.arm_redraw = ArmRedraw()
        self.grid_period_ns = int(grid_period_s * 1e9)
        self.counts: dict[str, int] = {}
        self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._w = _McapFileWriter(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="sapling recorder")
        if metadata:
            self._w.add_metadata("sapling", {str(k): str(v) for k, v in metadata.items()})
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}  # (topic, schema name) -> channel id
        self._grids: dict[str, _GridChannel] = {}  # per robot
        self._world_digest: dict[str, int] = {}
        self._robot_scene_sent: set[str] = set()
        self._closed = False

    # -- channels ---------------------------------------------------------------------------------
    def _schema_id(self, name: str, encoding: str, data: Callable[[], bytes]) -> int:
        if name not in self._schemas:
            self._schemas[name] = self._w.register_schema(name=name, encoding=encoding, data=data())
        return self._schemas[name]

    def _channel(self, topic: str, schema_name: str, schema_id: int, encoding: str,
                 metadata: dict[str, str] | None = None) -> int:
        ident = (topic, schema_name)
        if ident not in self._channels:
            self._channels[ident] = self._w.register_channel(topic=topic, message_encoding=encoding,
                                                             schema_id=schema_id, metadata=metadata or {})
        return self._channels[ident]

    def _write_proto(self, topic: str, proto: Any, wall_ns: int, stamp_ns: int) -> None:
        name = type(proto).DESCRIPTOR.full_name
        if name not in self._schemas:
            self._schemas[name] = register_schema(self._w, type(proto))
        channel = self._channel(topic, name, self._schemas[name], "protobuf")
        self._w.add_message(channel_id=channel, log_time=wall_ns, data=proto.SerializeToString(),
                            publish_time=max(int(stamp_ns), 0))
        self.counts[name] = self.counts.get(name, 0) + 1

    def _write_json(self, topic: str, obj: dict[str, Any], wall_ns: int, stamp_ns: int) -> None:
        sid = self._schema_id("sapling.ServiceStats.json", "jsonschema", lambda: b'{"type": "object"}')
        channel = self._channel(topic, "sapling.ServiceStats.json", sid, "json")
        self._w.add_message(channel_id=channel, log_time=wall_ns, data=json.dumps(obj).encode(),
                            publish_time=max(int(stamp_ns), 0))

    def write_raw(self, key: str, msg_type: type[m.Message], payload: bytes, *, wall_ns: int, stamp_ns: int,
                  seq: int = 0) -> None:
        """Write ``payload`` (bus bytes of a ``msg_type``) on the raw channel of ``key``."""
        schema = raw_schema_name(msg_type)
        sid = self._schema_id(schema, RAW_ENCODING, lambda: _layout_json(msg_type))
        channel = self._channel(key, schema, sid, RAW_ENCODING, {
            "zenoh_key": key, "sapling_type": msg_type.__name__, "type_id": str(msg_type.TYPE_ID),
            "version": str(msg_type.VERSION)})
        self._w.add_message(channel_id=channel, log_time=wall_ns, data=bytes(payload),
                            publish_time=max(int(stamp_ns), 0), sequence=int(seq) & 0xFFFFFFFF)
        self.counts["raw"] = self.counts.get("raw", 0) + 1

    # -- dispatch ---------------------------------------------------------------------------------
    def record(self, key: str, msg: m.Message, payload: bytes | None = None, wall_ns: int | None = None) -> None:
        """Write ``msg`` received on ``key``: raw (``payload`` as received, else re-encoded) and, where a
        Foxglove schema fits, converted."""
        wall = time.time_ns() if wall_ns is None else int(wall_ns)
        self.write_raw(key, type(msg), m.encode(msg) if payload is None else payload, wall_ns=wall,
                       stamp_ns=msg.stamp_ns, seq=msg.seq)
        parts = key.split("/")
        robot = parts[1] if len(parts) > 2 and parts[0] == "sapling" else "robot"
        rel = relative_key(key)
        base = f"/{robot}"
        t = msg.stamp_ns
        if isinstance(msg, m.Odometry):
            self._odom(base, rel, msg, wall)
        elif isinstance(msg, m.LaserScan):
            n = len(msg.ranges)
            self._write_proto(f"{base}/scan", LaserScan(
                timestamp=_stamp(t), frame_id=WORLD_FRAME, pose=_pose(msg.sensor_x, msg.sensor_y, self.robot.lidar_z,
                                                                     msg.sensor_yaw),
                start_angle=msg.angle_min, end_angle=msg.angle_min + msg.angle_increment * max(n - 1, 0),
                ranges=np.asarray(msg.ranges, np.float64).tolist()), wall, t)
        elif isinstance(msg, m.OccupancyGrid | m.GridUpdate):
            ch = self._grids.setdefault(robot, _GridChannel())
            if isinstance(msg, m.OccupancyGrid):
                ch.mirror.apply_full(msg)
            else:
                ch.mirror.apply_update(msg)
            ch.changed_wall_ns = wall
            self._maybe_write_grid(robot)
        elif isinstance(msg, m.WorldInfo):
            self._world(base, msg, wall)
        elif isinstance(msg, m.JointState):
            q = np.asarray(msg.position, np.float64)
            pts = self.robot.arm_points(q) if self.arm_redraw.due(q) else None
            if pts is not None:
                self._write_proto(f"{base}/scene/arm", SceneUpdate(entities=[SceneEntity(
                    timestamp=_stamp(t), frame_id=BASE_FRAME, id="arm", frame_locked=True,
                    lines=[LinePrimitive(type=LinePrimitive.LINE_STRIP, pose=_pose(), thickness=0.03,
                                         points=_points3(pts), color=_color(0.3, 0.3, 0.35))])]), wall, t)
        elif isinstance(msg, m.Path):
            xyz = _as_xyz(msg.points, 0.02)
            self._write_proto(f"{base}/scene/{rel}", SceneUpdate(entities=[SceneEntity(
                timestamp=_stamp(t), frame_id=WORLD_FRAME, id=rel, lines=[LinePrimitive(
                    type=LinePrimitive.LINE_STRIP, pose=_pose(), thickness=0.04, points=_points3(xyz),
                    color=_color(0.1, 0.35, 0.9))])]), wall, t)
        elif isinstance(msg, m.TreeEdges):
            seg = np.asarray(msg.segments, np.float64)
            if seg.ndim != 3 or seg.shape[1] != 2:
                raise ValueError(f"tree edges on {key} must have shape (n, 2, d); got {seg.shape}")
            xyz = _as_xyz(seg.reshape(-1, seg.shape[2]), 0.01)
            self._write_proto(f"{base}/scene/{rel}", SceneUpdate(entities=[SceneEntity(
                timestamp=_stamp(t), frame_id=WORLD_FRAME, id=rel, lines=[LinePrimitive(
                    type=LinePrimitive.LINE_LIST, pose=_pose(), thickness=0.01, points=_points3(xyz),
                    color=_color(0.5, 0.5, 0.9, 0.6))])]), wall, t)
        elif isinstance(msg, m.Points):
            self._points(f"{base}/points/{rel}", msg, wall)
        elif isinstance(msg, m.LogLine):
            level = _LOG_LEVELS.get(msg.level.lower(), Log.INFO)
            self._write_proto(f"{base}/log", Log(timestamp=_stamp(t), level=level, message=msg.text,
                                                 name=msg.service), wall, t)
        elif isinstance(msg, m.Collision):
            if msg.count > 0:
                self._write_proto(f"{base}/log", Log(
                    timestamp=_stamp(t), level=Log.WARNING, name="collisions",
                    message=f"{msg.count} contact(s) at ({msg.x:.2f}, {msg.y:.2f}): {msg.bodies}"), wall, t)
        elif isinstance(msg, m.ServiceStats):
            try:
                rates: Any = json.loads(msg.rates_json or "{}")
            except ValueError:
                rates = {"unparsed": msg.rates_json}
            self._write_json(f"{base}/stats/{msg.service or 'unknown'}", {
                "service": msg.service, "instance": msg.instance, "impl": msg.impl, "pid": msg.pid,
                "cpu_s": msg.cpu_s, "decode_errors": msg.decode_errors, "rates": rates,
                "stamp_ns": msg.stamp_ns}, wall, t)

    # -- conversions ------------------------------------------------------------------------------
    def _odom(self, base: str, rel: str, msg: m.Odometry, wall: int) -> None:
        t = msg.stamp_ns
        pose = _pose(msg.x, msg.y, 0.0, msg.yaw)
        if rel.startswith("sim/ground_truth"):
            self._write_proto(f"{base}/ground_truth", PoseInFrame(timestamp=_stamp(t), frame_id=WORLD_FRAME,
                                                                  pose=pose), wall, t)
            return
        self._write_proto(f"{base}/pose", PoseInFrame(timestamp=_stamp(t), frame_id=WORLD_FRAME, pose=pose), wall, t)
        self._write_proto("/tf", FrameTransform(timestamp=_stamp(t), parent_frame_id=WORLD_FRAME,
                                                child_frame_id=BASE_FRAME, translation=pose.position,
                                                rotation=pose.orientation), wall, t)
        if base not in self._robot_scene_sent:
            self._robot_scene_sent.add(base)
            size = self.robot.base_size
            self._write_proto(f"{base}/scene/robot", SceneUpdate(entities=[SceneEntity(
                timestamp=_stamp(t), frame_id=BASE_FRAME, id="base", frame_locked=True, cubes=[CubePrimitive(
                    pose=_pose(z=self.robot.base_clearance + size[2] / 2),
                    size=Vector3(x=size[0], y=size[1], z=size[2]), color=_color(0.9, 0.47, 0.08))])]), wall, t)

    def _world(self, base: str, msg: m.WorldInfo, wall: int) -> None:
        boxes = np.asarray(msg.boxes, np.float64).reshape(-1, 6)
        digest = zlib.crc32(boxes.tobytes())
        if self._world_digest.get(base) == digest:
            return
        self._world_digest[base] = digest
        cubes = [CubePrimitive(pose=_pose(b[0], b[1], b[2]), size=Vector3(x=b[3], y=b[4], z=b[5]),
                               color=_color(0.6, 0.63, 0.7)) for b in boxes]
        self._write_proto(f"{base}/scene/walls", SceneUpdate(entities=[SceneEntity(
            timestamp=_stamp(msg.stamp_ns), frame_id=WORLD_FRAME, id="walls", cubes=cubes)]), wall, msg.stamp_ns)

    def _points(self, topic: str, msg: m.Points, wall: int) -> None:
        xyz = _as_xyz(msg.points, 0.05).astype(np.float32)
        values = np.asarray(msg.values, np.float32)
        if values.shape != (len(xyz),):
            values = np.zeros(len(xyz), np.float32)
        packed = np.column_stack([xyz, values]).astype("<f4")
        fields = [PackedElementField(name=n, offset=4 * i, type=PackedElementField.FLOAT32)
                  for i, n in enumerate(("x", "y", "z", "value"))]
        self._write_proto(topic, PointCloud(timestamp=_stamp(msg.stamp_ns), frame_id=WORLD_FRAME, pose=_pose(),
                                            point_stride=16, fields=fields, data=packed.tobytes()), wall, msg.stamp_ns)

    def _maybe_write_grid(self, robot: str, force: bool = False) -> None:
        ch = self._grids[robot]
        grid = ch.mirror
        if grid.version == ch.written_version or grid.empty:
            return
        if not force and ch.changed_wall_ns - ch.written_wall_ns < self.grid_period_ns:
            return
        grey = grid.grey()
        h, w = grey.shape
        cells = np.empty((h, w, 5), np.uint8)  # r, g, b, a, occupancy (int8)
        cells[..., 0] = cells[..., 1] = cells[..., 2] = grey
        cells[..., 3] = np.where(grid.data == -1, 90, 255)
        cells[..., 4] = grid.data.view(np.uint8)
        fields = [PackedElementField(name=n, offset=i, type=PackedElementField.UINT8)
                  for i, n in enumerate(("red", "green", "blue", "alpha"))]
        fields.append(PackedElementField(name="occupancy", offset=4, type=PackedElementField.INT8))
        self._write_proto(f"/{robot}/map", Grid(
            timestamp=_stamp(grid.stamp_ns), frame_id=WORLD_FRAME, pose=_pose(grid.origin_x, grid.origin_y),
            column_count=w, cell_size=Vector2(x=grid.resolution, y=grid.resolution), row_stride=5 * w,
            cell_stride=5, fields=fields, data=cells.tobytes()), ch.changed_wall_ns, grid.stamp_ns)
        ch.written_version, ch.written_wall_ns = grid.version, ch.changed_wall_ns

    # -- lifecycle --------------------------------------------------------------------------------
    def flush(self) -> None:
        """Write the grid throttling held back, close the current chunk and flush the file."""
        if self._closed:
            return
        for robot in self._grids:
            self._maybe_write_grid(robot, force=True)
        self._w.flush()

    def close(self) -> None:
        """Finish the file (summary, footer) and close it; idempotent."""
        if self._closed:
            return
        self.flush()
        self._closed = True
        self._w.finish()
        self._file.close()

    def __enter__(self) -> McapWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
