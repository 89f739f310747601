"""The bus's wire format: each message is one protobuf message, its Zenoh encoding names the type, and a small
header in the sample's attachment carries the sequence number and the payload's CRC-32.

    payload, encoding = encode(msg)               # bytes, "application/protobuf;foxglove.LaserScan"
    attachment = header(seq, payload)             # sapling.v1.Header
    msg = decode(payload, LaserScan, encoding=..., attachment=...)   # checked; DecodeError otherwise

Types: a Foxglove well-known schema where one fits (:data:`FOXGLOVE`: scan, odometry, joint states, poses,
paths, point clouds, the grid, the world as a scene, logs), Sapling's own ``sapling.v1`` schema otherwise
(``services/bus/proto/sapling/v1/bus.proto``). The payload is exactly that protobuf message, so a recording
that stores payloads as they were published opens in Foxglove, and replays onto the bus byte for byte.

:func:`decode` rejects, with a :class:`~services.bus.messages.DecodeError` whose ``kind`` says why, in this
order: a missing or unreadable header (``header``), a CRC that does not match (``checksum``: cut short or
altered on the way), another type than the key's (``type``), bytes protobuf cannot parse (``parse``), a
required field missing (``missing``: a payload cut short at a field boundary parses, but lacks its last
fields), then everything :func:`services.bus.messages.check` checks (``nonfinite``, ``range``, ``shape``,
``value``, ``stamp``).
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.JointState_pb2 import JointState as FoxJointState
from foxglove_schemas_protobuf.JointStates_pb2 import JointStates
from foxglove_schemas_protobuf.KeyValuePair_pb2 import KeyValuePair
from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan as FoxLaserScan
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Odometry_pb2 import Odometry as FoxOdometry
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import DecodeError as ProtobufDecodeError
from google.protobuf.message import Message as Proto
from google.protobuf.timestamp_pb2 import Timestamp

from . import messages as m
from .proto.sapling.v1 import bus_pb2 as pb

__all__ = ["BASE_FRAME", "ENCODING_PREFIX", "FOXGLOVE", "WORLD_FRAME", "decode", "encode", "encoding_of", "header",
           "proto_type", "read_header"]

ENCODING_PREFIX = "application/protobuf;"
WORLD_FRAME = "world"
BASE_FRAME = "base_link"
MAX_HEADER_BYTES = 64
T = TypeVar("T", bound=m.Message)


# -- stamps and poses -----------------------------------------------------------------------------------
def _put_stamp(ts: Timestamp, stamp_ns: int) -> None:
    ts.seconds, ts.nanos = divmod(int(stamp_ns), 1_000_000_000)


def _stamp(proto: Proto, name: str) -> int:
    if not proto.HasField("timestamp"):
        raise m.DecodeError("missing", f"{name}: no timestamp")
    ts = proto.timestamp
    if ts.seconds < 0 or not 0 <= ts.nanos < 1_000_000_000:
        raise m.DecodeError("stamp", f"{name}: timestamp {ts.seconds} s {ts.nanos} ns is not a sim time")
    return ts.seconds * 1_000_000_000 + ts.nanos


def _require(proto: Proto, name: str, *fields: str) -> None:
    for f in fields:
        if not proto.HasField(f):
            raise m.DecodeError("missing", f"{name}: no {f} (a payload cut short?)")


def _put_pose(pose: Any, x: float, y: float, z: float, yaw: float) -> None:
    pose.position.x, pose.position.y, pose.position.z = x, y, z
    pose.orientation.z, pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)


def _yaw(pose: Any, name: str) -> float:
    """The heading of a pose whose orientation is a rotation about z (anything else is refused)."""
    q = pose.orientation
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if not math.isfinite(norm) or abs(norm - 1.0) > 1e-3 or abs(q.x) > 1e-3 or abs(q.y) > 1e-3:
        raise m.DecodeError("value", f"{name}: orientation ({q.x:g}, {q.y:g}, {q.z:g}, {q.w:g}) is not a unit "
                                     "rotation about z")
    return 2.0 * math.atan2(q.z, q.w)


def _vec3(points: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (n, 2|3); got {pts.shape}")
    return pts if pts.shape[1] == 3 else np.column_stack([pts, np.zeros(len(pts))])


def _f64(values: Any, name: str, width: int = 1) -> np.ndarray:
    """A repeated double field as an array of rows of ``width``."""
    arr = np.fromiter(values, np.float64, len(values))
    if width > 1:
        if arr.size % width:
            raise m.DecodeError("shape", f"{name} holds {arr.size} numbers, not a whole number of rows of {width}")
        arr = arr.reshape(-1, width)
    return arr


# -- a codec per type -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Codec:
    proto: type[Proto]
    to_proto: Callable[[Any], Proto]
    from_proto: Callable[[Any], dict[str, Any]]  # the dataclass fields (stamp_ns included)


_CODECS: dict[type[m.Message], _Codec] = {}


def proto_type(cls: type[m.Message]) -> type[Proto]:
    """The protobuf message class that carries ``cls`` on the wire."""
    return _CODECS[cls].proto


def encoding_of(cls: type[m.Message]) -> str:
    """The Zenoh encoding of ``cls``'s samples: ``application/protobuf;<full protobuf type name>``."""
    return ENCODING_PREFIX + _CODECS[cls].proto.DESCRIPTOR.full_name


# Sapling's own types: fields map by name; arrays are packed repeated doubles (or bytes for int8 grids) in
# row-major order, and an array's free trailing dimensions travel in the named uint32 fields.
_DIMS: dict[type[m.Message], dict[str, tuple[str, ...]]] = {
    m.ArmTrajectory: {"q": ("dof",), "qd": ("dof",)},
    m.ArmPlanReply: {"joint_waypoints": ("dof",), "q": ("dof",), "qd": ("dof",), "qdd": ("dof",)},
    m.TreeEdges: {"segments": ("dim",)},
    m.GridUpdate: {"data": ("rows", "cols")},
}


def _own(cls: type[m.Message], proto: type[Proto]) -> None:
    desc = proto.DESCRIPTOR
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name not in ("stamp_ns", "seq")}
    dims = _DIMS.get(cls, {})
    required = [f.name for f in desc.fields if f.has_presence and f.name != "timestamp"
                and f.name not in {d for ds in dims.values() for d in ds}]
    enums = {f.name: f.enum_type for f in desc.fields if f.enum_type is not None}
    maps = {f.name for f in desc.fields if f.message_type is not None and f.message_type.GetOptions().map_entry}
    missing = set(fields) - set(desc.fields_by_name)
    if missing:
        raise TypeError(f"{cls.__name__}: fields {sorted(missing)} are not in {desc.full_name}")

    def to_proto(msg: Any) -> Proto:
        out = proto()
        _put_stamp(out.timestamp, msg.stamp_ns)
        for name, f in fields.items():
            value = getattr(msg, name)
            if name in enums:
                setattr(out, name, enums[name].values_by_name[value.upper()].number)
            elif f.metadata.get("kind") == "array":
                arr = np.asarray(value)
                if name in dims:
                    trailing = arr.shape[arr.ndim - len(dims[name]):] if name != "data" else arr.shape
                    for dim_name, size in zip(dims[name], trailing, strict=True):
                        setattr(out, dim_name, int(size))
                if arr.dtype == np.int8:
                    setattr(out, name, np.ascontiguousarray(arr).tobytes())
                else:
                    getattr(out, name).extend(np.asarray(arr, np.float64).ravel().tolist())
            elif name in maps:
                getattr(out, name).update(value)
            elif name == "services":
                for row in value:
                    out.services.add(**{k: v for k, v in dataclasses.asdict(row).items() if v is not None})
            else:
                setattr(out, name, value)
        return out

    def from_proto(proto_msg: Any) -> dict[str, Any]:
        name_ = cls.__name__
        _require(proto_msg, name_, *required)
        out: dict[str, Any] = {"stamp_ns": _stamp(proto_msg, name_)}
        for name, f in fields.items():
            value = getattr(proto_msg, name)
            if name in enums:
                enum_value = enums[name].values_by_number.get(value)
                if enum_value is None or enum_value.number == 0:
                    raise m.DecodeError("value", f"{name_}.{name}: {value} is not a known state")
                out[name] = enum_value.name.lower()
            elif f.metadata.get("kind") == "array":
                out[name] = _array_from(proto_msg, name_, name, f.metadata, dims.get(name, ()))
            elif name in maps:
                out[name] = dict(value)
            elif name == "services":
                out[name] = [m.ServiceStatus(**{fd.name: getattr(row, fd.name) for fd in row.DESCRIPTOR.fields
                                                if fd.name != "exit_code"},
                                             exit_code=row.exit_code if row.HasField("exit_code") else None)
                             for row in value]
            else:
                out[name] = value
        return out

    _CODECS[cls] = _Codec(proto, to_proto, from_proto)


def _array_from(proto_msg: Any, cls_name: str, name: str, meta: dict[str, Any], dim_fields: tuple[str, ...]
                ) -> np.ndarray:
    """An array field: the named dimension fields fill the free dimensions from the end; the row count (the
    first free dimension, if still free) follows from the number of values."""
    shape = list(meta["shape"])
    free = [i for i, s in enumerate(shape) if s < 0]
    for i, dim_name in zip(free[len(free) - len(dim_fields):], dim_fields, strict=True):
        if not proto_msg.HasField(dim_name):
            raise m.DecodeError("missing", f"{cls_name}: no {dim_name} (a payload cut short?)")
        shape[i] = int(getattr(proto_msg, dim_name))
    raw = getattr(proto_msg, name)
    flat = np.frombuffer(raw, np.int8) if meta["dtype"] == np.int8 else np.fromiter(raw, np.float64, len(raw))
    if shape and shape[0] < 0:
        row = math.prod(shape[1:])
        if (row == 0 and flat.size) or (row and flat.size % row):
            raise m.DecodeError("shape", f"{cls_name}.{name}: {flat.size} values do not fill rows of shape "
                                         f"{tuple(shape[1:])}")
        shape[0] = flat.size // row if row else 0
    if math.prod(shape) != flat.size:
        raise m.DecodeError("shape", f"{cls_name}.{name}: {flat.size} values for shape {tuple(shape)}")
    return flat.reshape(shape).astype(meta["dtype"])  # a copy: never a view of the payload


for _cls, _proto in ((m.Clock, pb.Clock), (m.PaceHold, pb.PaceHold), (m.BaseCommand, pb.BaseCommand),
                     (m.ArmTrajectory, pb.ArmTrajectory), (m.ArmStatus, pb.ArmStatus), (m.Collision, pb.Collision),
                     (m.GridUpdate, pb.GridUpdate), (m.TreeEdges, pb.TreeEdges), (m.NavStatus, pb.NavStatus),
                     (m.PlanRequest, pb.PlanRequest), (m.PlanReply, pb.PlanReply), (m.MapRequest, pb.MapRequest),
                     (m.ArmPlanRequest, pb.ArmPlanRequest), (m.ArmPlanReply, pb.ArmPlanReply),
                     (m.RunState, pb.RunState), (m.Progress, pb.Progress), (m.ErrorReply, pb.ErrorReply),
                     (m.ServiceStats, pb.ServiceStats),
                     (m.Heartbeat, pb.Heartbeat), (m.RecordingStatus, pb.RecordingStatus),
                     (m.StatusRequest, pb.StatusRequest),
                     (m.StatusReply, pb.StatusReply), (m.StopRequest, pb.StopRequest), (m.StopReply, pb.StopReply),
                     (m.SwapRequest, pb.SwapRequest), (m.SwapReply, pb.SwapReply)):
    _own(_cls, _proto)


# -- Foxglove types -------------------------------------------------------------------------------------
def _foxglove(cls: type[m.Message], proto: type[Proto]):
    def register(pair: tuple[Callable[[Any], Proto], Callable[[Any], dict[str, Any]]]):
        _CODECS[cls] = _Codec(proto, *pair)
        return pair
    return register


def _odom_to(msg: m.Odometry) -> FoxOdometry:
    out = FoxOdometry(frame_id=WORLD_FRAME, body_frame_id=BASE_FRAME)
    _put_stamp(out.timestamp, msg.stamp_ns)
    _put_pose(out.pose, msg.x, msg.y, 0.0, msg.yaw)
    out.linear_velocity.x, out.linear_velocity.y = msg.vx, msg.vy
    out.angular_velocity.z = msg.wz
    return out


def _odom_from(p: FoxOdometry) -> dict[str, Any]:
    _require(p, "Odometry", "pose", "linear_velocity", "angular_velocity")
    return {"stamp_ns": _stamp(p, "Odometry"), "x": p.pose.position.x, "y": p.pose.position.y,
            "yaw": _yaw(p.pose, "Odometry"), "vx": p.linear_velocity.x, "vy": p.linear_velocity.y,
            "wz": p.angular_velocity.z}


_foxglove(m.Odometry, FoxOdometry)((_odom_to, _odom_from))


def _pose_to(msg: m.Pose2D) -> PoseInFrame:
    out = PoseInFrame(frame_id=WORLD_FRAME)
    _put_stamp(out.timestamp, msg.stamp_ns)
    _put_pose(out.pose, msg.x, msg.y, 0.0, msg.yaw)
    return out


def _pose_from(p: PoseInFrame) -> dict[str, Any]:
    _require(p, "Pose2D", "pose")
    return {"stamp_ns": _stamp(p, "Pose2D"), "x": p.pose.position.x, "y": p.pose.position.y,
            "yaw": _yaw(p.pose, "Pose2D")}


_foxglove(m.Pose2D, PoseInFrame)((_pose_to, _pose_from))


def _scan_to(msg: m.LaserScan) -> FoxLaserScan:
    n = int(np.asarray(msg.ranges).size)
    out = FoxLaserScan(frame_id=WORLD_FRAME, start_angle=msg.angle_min,
                       end_angle=msg.angle_min + msg.angle_increment * max(n - 1, 0))
    _put_stamp(out.timestamp, msg.stamp_ns)
    _put_pose(out.pose, msg.sensor_x, msg.sensor_y, 0.0, msg.sensor_yaw)
    out.ranges.extend(np.asarray(msg.ranges, np.float64).tolist())
    return out


def _scan_from(p: FoxLaserScan) -> dict[str, Any]:
    _require(p, "LaserScan", "pose")
    wide = np.fromiter(p.ranges, np.float64, len(p.ranges))
    finite = wide[np.isfinite(wide)]
    if finite.size and float(np.abs(finite).max()) > m.POSITION_LIMIT_M:  # before float32 would make it inf
        raise m.DecodeError("range", f"LaserScan.ranges holds {finite[np.abs(finite).argmax()]:g}, beyond "
                                     f"{m.POSITION_LIMIT_M:g} m")
    ranges = wide.astype(np.float32)
    n = ranges.size
    if n == 0:
        raise m.DecodeError("missing", "LaserScan: no ranges (a payload cut short?)")
    inc = (p.end_angle - p.start_angle) / (n - 1) if n > 1 else 0.0
    return {"stamp_ns": _stamp(p, "LaserScan"), "angle_min": p.start_angle, "angle_increment": inc,
            "sensor_x": p.pose.position.x, "sensor_y": p.pose.position.y, "sensor_yaw": _yaw(p.pose, "LaserScan"),
            "ranges": ranges}


_foxglove(m.LaserScan, FoxLaserScan)((_scan_to, _scan_from))


def _joints_to(msg: m.JointState) -> JointStates:
    out = JointStates()
    _put_stamp(out.timestamp, msg.stamp_ns)
    q, qd = np.asarray(msg.position, np.float64), np.asarray(msg.velocity, np.float64)
    if qd.shape != q.shape:
        raise ValueError(f"joint state velocities {qd.shape} do not match positions {q.shape}")
    out.joints.extend(FoxJointState(name=f"joint{i + 1}", position=float(a), velocity=float(b))
                      for i, (a, b) in enumerate(zip(q, qd, strict=True)))
    return out


def _joints_from(p: JointStates) -> dict[str, Any]:
    q = np.array([j.position for j in p.joints], np.float64)
    qd = np.array([j.velocity for j in p.joints], np.float64)
    return {"stamp_ns": _stamp(p, "JointState"), "position": q, "velocity": qd}


_foxglove(m.JointState, JointStates)((_joints_to, _joints_from))

_OCCUPANCY_FIELD = PackedElementField(name="occupancy", offset=0, type=PackedElementField.INT8)


def _grid_to(msg: m.OccupancyGrid) -> Grid:
    data = np.ascontiguousarray(msg.data, np.int8)
    if data.ndim != 2:
        raise ValueError(f"grid data must be 2D (height, width); got shape {data.shape}")
    w = data.shape[1]
    out = Grid(frame_id=WORLD_FRAME, column_count=w, row_stride=w, cell_stride=1, fields=[_OCCUPANCY_FIELD],
               data=data.tobytes())
    _put_stamp(out.timestamp, msg.stamp_ns)
    _put_pose(out.pose, msg.origin_x, msg.origin_y, 0.0, 0.0)
    out.cell_size.x = out.cell_size.y = msg.resolution
    return out


def _grid_from(p: Grid) -> dict[str, Any]:
    _require(p, "OccupancyGrid", "pose", "cell_size")
    if list(p.fields) != [_OCCUPANCY_FIELD] or p.cell_stride != 1:
        raise m.DecodeError("value", "OccupancyGrid: a bus grid has one int8 field 'occupancy', cell stride 1")
    w = p.column_count
    if w == 0 or p.row_stride != w or len(p.data) % w or not p.data:
        raise m.DecodeError("shape", f"OccupancyGrid: {len(p.data)} bytes do not make rows of {w} cells "
                                     f"(row stride {p.row_stride})")
    if p.cell_size.x != p.cell_size.y:
        raise m.DecodeError("value", f"OccupancyGrid: cells must be square, got {p.cell_size.x} x {p.cell_size.y}")
    if abs(_yaw(p.pose, "OccupancyGrid")) > 1e-9:
        raise m.DecodeError("value", "OccupancyGrid: a bus grid is axis aligned (no rotation)")
    data = np.frombuffer(p.data, np.int8).reshape(-1, w).copy()
    return {"stamp_ns": _stamp(p, "OccupancyGrid"), "resolution": p.cell_size.x, "origin_x": p.pose.position.x,
            "origin_y": p.pose.position.y, "data": data}


_foxglove(m.OccupancyGrid, Grid)((_grid_to, _grid_from))


def _path_to(msg: m.Path) -> PosesInFrame:
    out = PosesInFrame(frame_id=WORLD_FRAME)
    _put_stamp(out.timestamp, msg.stamp_ns)
    for x, y, z in _vec3(msg.points):
        pose = out.poses.add()
        pose.position.x, pose.position.y, pose.position.z = float(x), float(y), float(z)
        pose.orientation.w = 1.0
    return out


def _path_from(p: PosesInFrame) -> dict[str, Any]:
    pts = np.array([(q.position.x, q.position.y, q.position.z) for q in p.poses], np.float64).reshape(-1, 3)
    return {"stamp_ns": _stamp(p, "Path"), "points": pts}


_foxglove(m.Path, PosesInFrame)((_path_to, _path_from))

_CLOUD_FIELDS = [PackedElementField(name=n, offset=8 * i, type=PackedElementField.FLOAT64)
                 for i, n in enumerate(("x", "y", "z", "value"))]
"""x, y, z [m] and, when the points carry values, ``value``: float64 each (stride 24 or 32 bytes)."""


def _points_to(msg: m.Points) -> PointCloud:
    xyz = _vec3(msg.points)
    values = np.asarray(msg.values, np.float64)
    if values.size not in (0, len(xyz)):
        raise ValueError(f"{values.size} values for {len(xyz)} points")
    columns = 4 if values.size else 3
    packed = (np.column_stack([xyz, values]) if values.size else xyz).astype("<f8")
    out = PointCloud(frame_id=WORLD_FRAME, point_stride=8 * columns, fields=_CLOUD_FIELDS[:columns],
                     data=packed.tobytes())
    _put_stamp(out.timestamp, msg.stamp_ns)
    out.pose.orientation.w = 1.0
    return out


def _points_from(p: PointCloud) -> dict[str, Any]:
    columns = len(p.fields)
    if columns not in (3, 4) or list(p.fields) != _CLOUD_FIELDS[:columns] or p.point_stride != 8 * columns:
        raise m.DecodeError("value", "Points: a bus point cloud has float64 fields x, y, z (and value), packed")
    if len(p.data) % p.point_stride:
        raise m.DecodeError("shape", f"Points: {len(p.data)} bytes are not whole points of {p.point_stride} bytes")
    rows = np.frombuffer(p.data, "<f8").reshape(-1, columns)
    return {"stamp_ns": _stamp(p, "Points"), "points": rows[:, :3].copy(),
            "values": rows[:, 3].copy() if columns == 4 else np.zeros(0)}


_foxglove(m.Points, PointCloud)((_points_to, _points_from))

_LEVELS = {"debug": Log.DEBUG, "info": Log.INFO, "warn": Log.WARNING, "error": Log.ERROR, "fatal": Log.FATAL,
           "unknown": Log.UNKNOWN}
_LEVEL_NAMES = {v: k for k, v in _LEVELS.items()}


def _log_to(msg: m.LogLine) -> Log:
    out = Log(level=_LEVELS.get(msg.level, Log.UNKNOWN), message=msg.text, name=msg.service)
    _put_stamp(out.timestamp, msg.stamp_ns)
    return out


def _log_from(p: Log) -> dict[str, Any]:
    if p.level not in _LEVEL_NAMES:
        raise m.DecodeError("value", f"LogLine: level {p.level} is not a Foxglove log level")
    return {"stamp_ns": _stamp(p, "LogLine"), "level": _LEVEL_NAMES[p.level], "service": p.name, "text": p.message}


_foxglove(m.LogLine, Log)((_log_to, _log_from))


def _world_to(msg: m.WorldInfo) -> SceneUpdate:
    entity = SceneEntity(frame_id=WORLD_FRAME, id="walls", metadata=[KeyValuePair(key="world", value=msg.name)])
    _put_stamp(entity.timestamp, msg.stamp_ns)
    for b in np.asarray(msg.boxes, np.float64).reshape(-1, 6):
        cube = CubePrimitive()
        _put_pose(cube.pose, float(b[0]), float(b[1]), float(b[2]), 0.0)
        cube.size.x, cube.size.y, cube.size.z = float(b[3]), float(b[4]), float(b[5])
        cube.color.r, cube.color.g, cube.color.b, cube.color.a = 0.6, 0.63, 0.7, 1.0
        entity.cubes.append(cube)
    return SceneUpdate(entities=[entity])


def _world_from(p: SceneUpdate) -> dict[str, Any]:
    if len(p.entities) != 1 or p.entities[0].id != "walls":
        raise m.DecodeError("value", "WorldInfo: a world update has exactly one entity, 'walls'")
    e = p.entities[0]
    names = [kv.value for kv in e.metadata if kv.key == "world"]
    boxes = np.array([(c.pose.position.x, c.pose.position.y, c.pose.position.z, c.size.x, c.size.y, c.size.z)
                      for c in e.cubes], np.float64).reshape(-1, 6)
    if any(abs(_yaw(c.pose, "WorldInfo")) > 1e-9 for c in e.cubes):
        raise m.DecodeError("value", "WorldInfo: walls are axis aligned boxes")
    return {"stamp_ns": _stamp(e, "WorldInfo"), "name": names[0] if names else "", "boxes": boxes}


_foxglove(m.WorldInfo, SceneUpdate)((_world_to, _world_from))

FOXGLOVE = frozenset(cls for cls, codec in _CODECS.items() if codec.proto.DESCRIPTOR.full_name.startswith("foxglove."))
"""The message types that travel as Foxglove well-known schemas."""
_BY_ENCODING = {encoding_of(cls): cls for cls in _CODECS}

missing_codecs = set(m.MESSAGE_TYPES) - set(_CODECS)
if missing_codecs:  # pragma: no cover - a message type without a wire form is a bug here
    raise TypeError(f"no wire codec for {sorted(c.__name__ for c in missing_codecs)}")


# -- header, encode, decode -----------------------------------------------------------------------------
def header(seq: int, payload: bytes) -> bytes:
    """The attachment of a sample: its sequence number and the payload's CRC-32."""
    return pb.Header(seq=int(seq) & ((1 << 64) - 1), crc32=zlib.crc32(payload)).SerializeToString()


def read_header(attachment: bytes | None, payload: bytes) -> int:
    """The sequence number of a sample whose ``attachment`` is a valid header for ``payload``; raises
    DecodeError (``header`` or ``checksum``) otherwise."""
    if attachment is None:
        raise m.DecodeError("header", "no Sapling header (the sample has no attachment)")
    if len(attachment) > MAX_HEADER_BYTES:
        raise m.DecodeError("header", f"a header of {len(attachment)} bytes is not a Sapling header")
    head = pb.Header()
    try:
        head.ParseFromString(attachment)
    except ProtobufDecodeError:
        raise m.DecodeError("header", "the attachment is not a Sapling header") from None
    if not head.HasField("seq") or not head.HasField("crc32"):
        raise m.DecodeError("header", "the Sapling header lacks its sequence number or checksum")
    if head.crc32 != zlib.crc32(payload):
        raise m.DecodeError("checksum", f"the payload's CRC-32 does not match its header ({len(payload)} bytes: "
                                        "cut short or altered on the way)")
    return int(head.seq)


def encode(msg: m.Message, *, check: bool = True) -> tuple[bytes, str]:
    """The payload bytes and Zenoh encoding of ``msg``. With ``check`` (default) the message is checked first
    (:func:`services.bus.messages.check`): publishing an invalid message is a bug of the publisher, and raises
    :class:`~services.bus.messages.DecodeError` there instead of being dropped by every receiver."""
    cls = type(msg)
    codec = _CODECS.get(cls)
    if codec is None:
        raise TypeError(f"{cls.__name__} is not a bus message type")
    if check:
        m.check(msg)
    return codec.to_proto(msg).SerializeToString(), ENCODING_PREFIX + codec.proto.DESCRIPTOR.full_name


def decode(payload: bytes, expected: type[T] | None = None, *, encoding: str | None = None,
           attachment: bytes | None = None, verify_header: bool = True) -> T:
    """The checked message in ``payload``. ``expected``: the key's type (None: the type ``encoding`` names);
    ``encoding``: the sample's encoding (checked against ``expected`` when both are given); ``attachment``: the
    sample's header, verified unless ``verify_header`` is False (for payloads read back from a recording,
    whose integrity the file format guards). Raises :class:`~services.bus.messages.DecodeError`."""
    seq = read_header(attachment, payload) if verify_header else 0
    cls: type[m.Message] | None = expected
    if encoding is not None:
        named = _BY_ENCODING.get(encoding)
        if named is None:
            raise m.DecodeError("type", f"encoding {encoding!r} is not a Sapling bus type")
        if expected is not None and named is not expected:
            raise m.DecodeError("type", f"expected {expected.__name__} ({encoding_of(expected)}), got {encoding!r}")
        cls = named
    if cls is None:
        raise m.DecodeError("type", "the sample names no type (no encoding) and the key has none")
    codec = _CODECS[cls]
    proto = codec.proto()
    try:
        proto.ParseFromString(payload)
    except (ProtobufDecodeError, RuntimeError, ValueError) as exc:
        raise m.DecodeError("parse", f"{cls.__name__}: not a valid {codec.proto.DESCRIPTOR.full_name}: {exc}") from None
    _all_finite(proto, cls)
    values = codec.from_proto(proto)
    try:
        msg = cls(**values)
    except (TypeError, ValueError) as exc:  # pragma: no cover - from_proto builds exactly the fields
        raise m.DecodeError("value", f"{cls.__name__}: {exc}") from None
    msg.seq = seq
    return m.check(msg)  # type: ignore[return-value]


_FLOATS = (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT)
_INF_ALLOWED = {("foxglove.LaserScan", "ranges")}
"""(message type, field) pairs where +-inf is a value (REP 117: no return, too close); nan never is."""


def _all_finite(proto: Proto, cls: type[m.Message]) -> None:
    """Every float the payload carries is finite, those the dataclass ignores too (a nan in an odometry's
    unused z is still a broken message)."""
    for fd, value in proto.ListFields():
        kind = fd.type
        if kind in _FLOATS:
            inf_ok = (fd.containing_type.full_name, fd.name) in _INF_ALLOWED
            if not fd.is_repeated:
                ok = math.isfinite(value)
            elif len(value) > 16:
                arr = np.fromiter(value, np.float64, len(value))
                ok = not np.isnan(arr).any() if inf_ok else bool(np.isfinite(arr).all())
            else:
                ok = all((not math.isnan(v)) if inf_ok else math.isfinite(v) for v in value)
            if not ok:
                raise m.DecodeError("nonfinite", f"{cls.__name__}: {fd.containing_type.name}.{fd.name} holds a "
                                                 "non-finite number")
        elif kind == FieldDescriptor.TYPE_MESSAGE:
            if fd.message_type.GetOptions().map_entry:
                if fd.message_type.fields_by_name["value"].type in _FLOATS and not all(
                        math.isfinite(v) for v in value.values()):
                    raise m.DecodeError("nonfinite", f"{cls.__name__}: {fd.name} holds a non-finite value")
            elif fd.is_repeated:
                for item in value:
                    _all_finite(item, cls)
            else:
                _all_finite(value, cls)


def _field_types_agree() -> list[str]:
    """Mismatches between the dataclasses and Sapling's own protobuf types (for the tests)."""
    problems = []
    scalar = {FieldDescriptor.TYPE_DOUBLE: float, FieldDescriptor.TYPE_STRING: str, FieldDescriptor.TYPE_BOOL: bool,
              FieldDescriptor.TYPE_UINT32: int, FieldDescriptor.TYPE_UINT64: int, FieldDescriptor.TYPE_INT32: int}
    for cls, codec in _CODECS.items():
        if cls in FOXGLOVE:
            continue
        desc = codec.proto.DESCRIPTOR
        for f in dataclasses.fields(cls):
            if f.name in ("stamp_ns", "seq"):
                continue
            fd = desc.fields_by_name.get(f.name)
            if fd is None:
                problems.append(f"{cls.__name__}.{f.name} is not in {desc.full_name}")
            elif f.metadata.get("kind") == "array" and not (fd.is_repeated or fd.type == FieldDescriptor.TYPE_BYTES):
                problems.append(f"{cls.__name__}.{f.name} is an array but {desc.full_name}.{f.name} is not repeated")
            elif f.metadata.get("kind") in ("float", "int", "str") and fd.enum_type is None:
                want = {"float": float, "int": int, "str": str}[f.metadata["kind"]]
                if scalar.get(fd.type) is not want:
                    problems.append(f"{cls.__name__}.{f.name} ({want.__name__}) vs {desc.full_name}.{f.name}")
        names = {f.name for f in dataclasses.fields(cls)}
        for fd in desc.fields:
            dims = {d for ds in _DIMS.get(cls, {}).values() for d in ds}
            if fd.name not in names and fd.name != "timestamp" and fd.name not in dims:
                problems.append(f"{desc.full_name}.{fd.name} has no field in {cls.__name__}")
    return problems
