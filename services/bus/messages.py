"""Every message on the bus: typed, versioned dataclasses with one binary codec.

Wire format (little endian)::

    b"SPL1" | u16 type_id | u16 version | i64 stamp_ns | u32 seq | u32 meta_len | meta | array bytes...

``meta`` is a small JSON object with the scalar fields and, for each array field, its dtype and shape;
the arrays follow as raw bytes in field order (never JSON lists of numbers). ``stamp_ns`` is sim time
and ``seq`` a per-publisher sequence number. :func:`decode` raises :class:`DecodeError` (with a reason a
person can read) for anything malformed: a subscriber counts it and carries on.
"""

from __future__ import annotations

import dataclasses
import json
import struct
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MESSAGE_TYPES",
    "ArmTrajectory",
    "BaseCommand",
    "Clock",
    "Collision",
    "DecodeError",
    "ErrorReply",
    "GridUpdate",
    "JointState",
    "JsonText",
    "LaserScan",
    "LogLine",
    "Message",
    "OccupancyGrid",
    "Odometry",
    "Path",
    "PlanReply",
    "PlanRequest",
    "Points",
    "ServiceStats",
    "TreeEdges",
    "WorldInfo",
    "decode",
    "encode",
]

MAGIC = b"SPL1"
_HEADER = struct.Struct("<4sHHqII")
M = TypeVar("M", bound="Message")


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type."""


@dataclass
class Message:
    """Base of every message: a sim-time stamp [ns] and a sequence number."""

    TYPE_ID: ClassVar[int] = 0
    VERSION: ClassVar[int] = 1
    stamp_ns: int = 0
    seq: int = 0


@dataclass
class Clock(Message):
    """Sim time, published by the sim. ``speed``: real-time factor asked for (0 = as fast as possible)."""

    TYPE_ID: ClassVar[int] = 1
    speed: float = 1.0


@dataclass
class Odometry(Message):
    """Base pose in the world [m, m, rad] and its velocity in the body frame [m/s, m/s, rad/s]."""

    TYPE_ID: ClassVar[int] = 2
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0


@dataclass
class LaserScan(Message):
    """A planar scan; ``ranges`` (n,) float32 [m], inf for no return. The sensor's world pose at the
    scan is included so consumers need no transform lookup."""

    TYPE_ID: ClassVar[int] = 3
    angle_min: float = 0.0
    angle_increment: float = 0.0
    range_min: float = 0.0
    range_max: float = 8.0
    sensor_x: float = 0.0
    sensor_y: float = 0.0
    sensor_yaw: float = 0.0
    ranges: NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, np.float32))


@dataclass
class JointState(Message):
    """Arm joint positions [rad] and velocities [rad/s], (6,) each."""

    TYPE_ID: ClassVar[int] = 4
    position: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    velocity: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))


@dataclass
class BaseCommand(Message):
    """Body-frame base velocity command [m/s, m/s, rad/s]; the sim stops the base if none arrives for 0.5 s."""

    TYPE_ID: ClassVar[int] = 5
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0


@dataclass
class ArmTrajectory(Message):
    """A timed joint trajectory: ``t`` (n,) [s] from its start, ``q`` (n, 6) [rad], ``qd`` (n, 6) [rad/s]."""

    TYPE_ID: ClassVar[int] = 6
    t: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    q: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    qd: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))


@dataclass
class Collision(Message):
    """Contacts of the robot with the world at one instant; ``count`` contacts, ``bodies`` names them."""

    TYPE_ID: ClassVar[int] = 7
    count: int = 0
    bodies: str = ""
    x: float = 0.0
    y: float = 0.0


@dataclass
class OccupancyGrid(Message):
    """A whole grid in ROS convention: ``data`` (height, width) int8, -1 unknown, 0 free, 100 occupied;
    row = y, column = x; ``origin_x/y`` is the world position of cell (0, 0)'s lower-left corner [m]."""

    TYPE_ID: ClassVar[int] = 8
    resolution: float = 0.05
    origin_x: float = 0.0
    origin_y: float = 0.0
    data: NDArray[np.int8] = field(default_factory=lambda: np.zeros((0, 0), np.int8))


@dataclass
class GridUpdate(Message):
    """A changed region of the grid: ``data`` (h, w) placed at cell (row0, col0) of a grid whose
    metadata (resolution, origin, width, height) is included, so a receiver notices growth."""

    TYPE_ID: ClassVar[int] = 9
    resolution: float = 0.05
    origin_x: float = 0.0
    origin_y: float = 0.0
    width: int = 0
    height: int = 0
    row0: int = 0
    col0: int = 0
    data: NDArray[np.int8] = field(default_factory=lambda: np.zeros((0, 0), np.int8))


@dataclass
class Path(Message):
    """A polyline ``points`` (n, d) [m]; ``kind`` says what it is (e.g. "tour", "plan")."""

    TYPE_ID: ClassVar[int] = 10
    kind: str = ""
    points: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))


@dataclass
class Points(Message):
    """A set of points (n, d) [m] with an optional per-point value (n,), e.g. frontiers and their gain."""

    TYPE_ID: ClassVar[int] = 11
    kind: str = ""
    points: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    values: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))


@dataclass
class TreeEdges(Message):
    """Edges of a planner tree: ``segments`` (n, 2, d) [m] (parent point, child point)."""

    TYPE_ID: ClassVar[int] = 12
    kind: str = ""
    segments: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2, 2)))


@dataclass
class LogLine(Message):
    """A log record a person should be able to read in the recording."""

    TYPE_ID: ClassVar[int] = 13
    level: str = "info"
    service: str = ""
    text: str = ""


@dataclass
class ServiceStats(Message):
    """What a service says about itself once a second: message rates [Hz], decode errors, CPU [s]."""

    TYPE_ID: ClassVar[int] = 14
    service: str = ""
    instance: str = ""
    impl: str = ""
    pid: int = 0
    cpu_s: float = 0.0
    decode_errors: int = 0
    rates_json: str = "{}"


@dataclass
class ErrorReply(Message):
    """A request's reply when it failed: why, in words."""

    TYPE_ID: ClassVar[int] = 15
    reason: str = ""


@dataclass
class WorldInfo(Message):
    """The world's static geometry, published by the sim at start and every few seconds (for late joiners):
    ``boxes`` (n, 6) as centre x, y, z and full size sx, sy, sz [m], axis aligned; ``bounds`` (2, 2)
    [[xmin, xmax], [ymin, ymax]] of the ground truth raster."""

    TYPE_ID: ClassVar[int] = 16
    name: str = ""
    boxes: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    bounds: NDArray[np.float64] = field(default_factory=lambda: np.zeros((2, 2)))


@dataclass
class JsonText(Message):
    """A small JSON document (status reports, control requests like stop or swap)."""

    TYPE_ID: ClassVar[int] = 17
    text: str = "{}"

    def data(self) -> Any:
        """The decoded JSON (raises ValueError for bad JSON)."""
        return json.loads(self.text)


@dataclass
class PlanRequest(Message):
    """Ask the global planner for a base path from (start_x, start_y) to (goal_x, goal_y) [m] on the current
    map; ``planner`` "" = the service's default; ``time_limit`` [s] (0 = the service's default);
    ``map_stamp_ns``: the stamp of the newest map message the requester had applied when it judged the goal
    (0 = the planner's newest map): the planner waits, briefly, until its own copy is at least that recent, and
    plans on the map as of that stamp, so both judge the same map;
    ``inflation`` [m]: the robot's inflation for this request (0 = the service's; an explorer's escape from a
    pocket uses a smaller one)."""

    TYPE_ID: ClassVar[int] = 18
    start_x: float = 0.0
    start_y: float = 0.0
    goal_x: float = 0.0
    goal_y: float = 0.0
    planner: str = ""
    time_limit: float = 0.0
    map_stamp_ns: int = 0
    inflation: float = 0.0


@dataclass
class PlanReply(Message):
    """A planned path (k, 2) [m] (smoothed), its length [m], the raw planner path's length, and how long
    planning took [s]; failures come back as :class:`ErrorReply` with the reason."""

    TYPE_ID: ClassVar[int] = 19
    planner: str = ""
    length: float = 0.0
    raw_length: float = 0.0
    plan_time_s: float = 0.0
    path: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))


MESSAGE_TYPES: dict[int, type[Message]] = {
    cls.TYPE_ID: cls
    for cls in (Clock, Odometry, LaserScan, JointState, BaseCommand, ArmTrajectory, Collision, OccupancyGrid,
                GridUpdate, Path, Points, TreeEdges, LogLine, ServiceStats, ErrorReply, WorldInfo, JsonText,
                PlanRequest, PlanReply)
}


def register(cls: type[M]) -> type[M]:
    """Add a message type defined elsewhere (its TYPE_ID must be unused)."""
    if cls.TYPE_ID in MESSAGE_TYPES and MESSAGE_TYPES[cls.TYPE_ID] is not cls:
        raise ValueError(f"message type id {cls.TYPE_ID} of {cls.__name__} is taken by "
                         f"{MESSAGE_TYPES[cls.TYPE_ID].__name__}")
    MESSAGE_TYPES[cls.TYPE_ID] = cls
    _LAYOUT.pop(cls, None)
    return cls


_LAYOUT: dict[type, tuple[list[str], list[str], dict[str, type]]] = {}


def _layout(cls: type[Message]) -> tuple[list[str], list[str], dict[str, type]]:
    """(scalar field names, array field names, scalar types) of a message class, cached."""
    if cls not in _LAYOUT:
        sample = cls()
        scalars, arrays = [], []
        for f in dataclasses.fields(cls):
            if f.name in ("stamp_ns", "seq"):
                continue
            (arrays if isinstance(getattr(sample, f.name), np.ndarray) else scalars).append(f.name)
        _LAYOUT[cls] = (scalars, arrays, {k: type(getattr(sample, k)) for k in scalars})
    return _LAYOUT[cls]


def encode(msg: Message) -> bytes:
    """The wire bytes of a message."""
    cls = type(msg)
    scalars, arrays, _ = _layout(cls)
    blobs = []
    meta: dict[str, Any] = {"f": {k: getattr(msg, k) for k in scalars}, "a": []}
    for name in arrays:
        arr = np.ascontiguousarray(getattr(msg, name))
        meta["a"].append([name, arr.dtype.str, list(arr.shape)])
        blobs.append(arr.tobytes())
    meta_b = json.dumps(meta, separators=(",", ":")).encode()
    head = _HEADER.pack(MAGIC, cls.TYPE_ID, cls.VERSION, int(msg.stamp_ns), int(msg.seq) & 0xFFFFFFFF, len(meta_b))
    return b"".join([head, meta_b, *blobs])


def decode(payload: bytes | bytearray | memoryview, expected: type[M] | None = None) -> M:
    """Decode wire bytes; with ``expected`` the message must be of that type. Raises DecodeError."""
    buf = bytes(payload)
    if len(buf) < _HEADER.size:
        raise DecodeError(f"payload of {len(buf)} bytes is shorter than the {_HEADER.size}-byte header")
    magic, type_id, version, stamp, seq, meta_len = _HEADER.unpack_from(buf)
    if magic != MAGIC:
        raise DecodeError(f"not a Sapling message (magic {magic!r}, expected {MAGIC!r})")
    cls = MESSAGE_TYPES.get(type_id)
    if cls is None:
        raise DecodeError(f"unknown message type id {type_id}")
    if expected is not None and cls is not expected:
        raise DecodeError(f"expected {expected.__name__}, got {cls.__name__}")
    if version != cls.VERSION:
        raise DecodeError(f"{cls.__name__} version {version} is not the supported version {cls.VERSION}")
    end = _HEADER.size + meta_len
    if end > len(buf):
        raise DecodeError(f"{cls.__name__}: metadata of {meta_len} bytes runs past the payload")
    try:
        meta = json.loads(buf[_HEADER.size : end])
        fields_ = dict(meta["f"])
        specs = meta["a"]
    except (ValueError, KeyError, TypeError) as exc:
        raise DecodeError(f"{cls.__name__}: bad metadata: {exc}") from None
    scalars, arrays, types = _layout(cls)
    if set(fields_) != set(scalars) or [s[0] for s in specs] != arrays:
        raise DecodeError(f"{cls.__name__}: fields {sorted(fields_)} + {[s[0] for s in specs]} do not match "
                          f"{scalars} + {arrays}")
    offset = end
    for name, dtype, shape in specs:
        try:
            dt = np.dtype(dtype)
            count = int(np.prod(shape)) if shape else 1
            if any(int(s) < 0 for s in shape):
                raise ValueError("negative dimension")
        except (TypeError, ValueError) as exc:
            raise DecodeError(f"{cls.__name__}.{name}: bad array spec {dtype} {shape}: {exc}") from None
        nbytes = count * dt.itemsize
        if offset + nbytes > len(buf):
            raise DecodeError(f"{cls.__name__}.{name}: {nbytes} bytes of array data missing")
        fields_[name] = np.frombuffer(buf, dt, count, offset).reshape(shape).copy()
        offset += nbytes
    if offset != len(buf):
        raise DecodeError(f"{cls.__name__}: {len(buf) - offset} unexpected trailing bytes")
    for name in scalars:
        want, got = types[name], fields_[name]
        if want is float and isinstance(got, int) and not isinstance(got, bool):
            fields_[name] = float(got)
        elif not isinstance(got, want) or (want is not bool and isinstance(got, bool)):
            raise DecodeError(f"{cls.__name__}.{name}: expected {want.__name__}, got {type(got).__name__}")
    return cls(stamp_ns=stamp, seq=seq, **fields_)  # type: ignore[return-value]
