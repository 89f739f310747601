"""Every message on the bus as a typed dataclass, with the limits that make it valid.

These are what services handle: numpy arrays with checked shapes, plain floats and strings. On the wire each
one is a protobuf message (a Foxglove well-known schema where one fits, Sapling's own ``sapling.v1`` schema
otherwise); :mod:`services.bus.wire` converts, and :func:`services.bus.wire.decode` checks every decoded
message with :func:`check` before any handler sees it:

* every float finite (``nan`` never; ``inf`` only where a field says so, like a scan's no-return beams),
* every number within its physical range (``lo``/``hi`` in the field's metadata: positions within 100 km,
  speeds within 100 m/s, joint angles within 4 pi, ...),
* array shapes consistent (a trajectory's q has one row per time, 6 columns for this arm, ...),
* enumerated strings one of their values.

A message that fails raises :class:`DecodeError` whose ``kind`` names the reason class (``nonfinite``,
``range``, ``shape``, ``missing``, ...) that the receiving node counts per key. Limits here are sanity bounds
(what no real message can exceed); a service may apply tighter ones of its own (the sim clamps a base command
to the base's limits and counts it).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MESSAGE_TYPES",
    "ArmPlanReply",
    "ArmPlanRequest",
    "ArmStatus",
    "ArmTrajectory",
    "BaseCommand",
    "Clock",
    "Collision",
    "DecodeError",
    "ErrorReply",
    "GridUpdate",
    "Heartbeat",
    "JointState",
    "LaserScan",
    "LogLine",
    "MapRequest",
    "Message",
    "NavStatus",
    "OccupancyGrid",
    "Odometry",
    "PaceHold",
    "Path",
    "PlanReply",
    "PlanRequest",
    "Points",
    "Pose2D",
    "Progress",
    "RecordingStatus",
    "RunState",
    "ServiceStats",
    "ServiceStatus",
    "StatusReply",
    "StatusRequest",
    "StopReply",
    "StopRequest",
    "SwapReply",
    "SwapRequest",
    "TreeEdges",
    "WorldInfo",
    "check",
]

M = TypeVar("M", bound="Message")

POSITION_LIMIT_M = 1e5
"""[m] no coordinate of a world point, pose or path lies farther from the origin (100 km)."""
SPEED_LIMIT = 100.0
"""[m/s or rad/s] sanity bound of any velocity on the bus (the sim clamps commands to the base's own limits)."""
JOINT_LIMIT_RAD = 4 * math.pi
"""[rad] sanity bound of a joint angle."""
JOINT_RATE_LIMIT = 1e3
"""[rad/s, rad/s^2] sanity bound of a joint velocity or acceleration."""
DURATION_LIMIT_S = 1e7
"""[s] sanity bound of a duration or sim time (about 116 days)."""
MAX_POINTS = 2_000_000
"""Rows of any point or edge array (a grid's cells are bounded by the key's payload limit instead)."""
MAX_DOF = 64
"""Joints of any arm."""


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected type. ``kind`` is the reason class, counted per
    key by the receiving node: ``too_large``, ``header``, ``checksum``, ``type``, ``parse``, ``missing``,
    ``nonfinite``, ``range``, ``shape``, ``value`` or ``stamp``."""

    def __init__(self, kind: str, text: str) -> None:
        super().__init__(text)
        self.kind = kind


# -- field declarations ---------------------------------------------------------------------------------
def num(default: float = 0.0, lo: float = -POSITION_LIMIT_M, hi: float = POSITION_LIMIT_M, unit: str = "") -> Any:
    """A float field: finite, within [lo, hi]."""
    return field(default=default, metadata={"kind": "float", "lo": lo, "hi": hi, "unit": unit})


def integer(default: int = 0, lo: int = 0, hi: int = (1 << 63) - 1) -> Any:
    """An int field within [lo, hi]."""
    return field(default=default, metadata={"kind": "int", "lo": lo, "hi": hi})


def string(default: str = "", choices: tuple[str, ...] = (), max_len: int = 1 << 20) -> Any:
    """A string field (one of ``choices`` when given)."""
    return field(default=default, metadata={"kind": "str", "choices": choices, "max_len": max_len})


def array(shape: tuple[int, ...], dtype: Any = np.float64, lo: float = -POSITION_LIMIT_M,
          hi: float = POSITION_LIMIT_M, allow_inf: bool = False) -> Any:
    """An array field of ``shape`` (-1: any length, checked by the message's own rules) and ``dtype``; every
    element within [lo, hi] (``allow_inf``: +-inf also allowed; nan never)."""
    empty = tuple(0 if s < 0 else s for s in shape)
    return field(default_factory=lambda: np.zeros(empty, dtype),
                 metadata={"kind": "array", "shape": shape, "dtype": np.dtype(dtype), "lo": lo, "hi": hi,
                           "allow_inf": allow_inf})


# -- the messages ---------------------------------------------------------------------------------------
@dataclass
class Message:
    """Base of every message: a sim-time stamp [ns] and the publisher's sequence number on its key."""

    stamp_ns: int = 0
    seq: int = 0

    def rules(self) -> None:
        """Checks that involve more than one field (raise :class:`DecodeError`); the base has none."""


@dataclass
class Clock(Message):
    """Sim time, published by the sim. ``speed``: real-time factor asked for (0 = as fast as possible)."""

    speed: float = num(1.0, 0.0, 1e6)


@dataclass
class PaceHold(Message):
    """A slow decider's hold on the sim (run/pace/<service>): the sim may not pass ``stamp_ns + lead_s``."""

    lead_s: float = num(1.0, 0.0, DURATION_LIMIT_S, "s")


@dataclass
class Odometry(Message):
    """Base pose in the world [m, m, rad] and its velocity in the body frame [m/s, m/s, rad/s]."""

    x: float = num()
    y: float = num()
    yaw: float = num(0.0, -4 * math.pi, 4 * math.pi, "rad")
    vx: float = num(0.0, -SPEED_LIMIT, SPEED_LIMIT, "m/s")
    vy: float = num(0.0, -SPEED_LIMIT, SPEED_LIMIT, "m/s")
    wz: float = num(0.0, -SPEED_LIMIT, SPEED_LIMIT, "rad/s")


@dataclass
class Pose2D(Message):
    """A pose in the world [m, m, rad] (the true base pose, a goal)."""

    x: float = num()
    y: float = num()
    yaw: float = num(0.0, -4 * math.pi, 4 * math.pi, "rad")


@dataclass
class LaserScan(Message):
    """A planar scan in ROS REP 117 form: ``ranges`` (n,) [m] a return's distance, ``+inf`` no return within
    the sensor's range, ``-inf`` closer than its minimum; the sensor's world pose at the scan is included."""

    angle_min: float = num(0.0, -4 * math.pi, 4 * math.pi, "rad")
    angle_increment: float = num(0.0, -math.pi, math.pi, "rad")
    sensor_x: float = num()
    sensor_y: float = num()
    sensor_yaw: float = num(0.0, -4 * math.pi, 4 * math.pi, "rad")
    ranges: NDArray[np.float32] = array((-1,), np.float32, 0.0, POSITION_LIMIT_M, allow_inf=True)

    def rules(self) -> None:
        r = self.ranges
        if not 1 <= r.size <= 100_000:
            raise DecodeError("shape", f"a scan needs 1 to 100000 beams, got {r.size}")
        if r.size > 1 and self.angle_increment == 0.0:
            raise DecodeError("value", f"a scan of {r.size} beams needs a non-zero angle increment")


@dataclass
class JointState(Message):
    """Arm joint positions [rad] and velocities [rad/s], (dof,) each."""

    position: NDArray[np.float64] = array((-1,), lo=-JOINT_LIMIT_RAD, hi=JOINT_LIMIT_RAD)
    velocity: NDArray[np.float64] = array((-1,), lo=-JOINT_RATE_LIMIT, hi=JOINT_RATE_LIMIT)

    def rules(self) -> None:
        if not 1 <= self.position.size <= MAX_DOF or self.velocity.shape != self.position.shape:
            raise DecodeError("shape", f"joint state needs 1 to {MAX_DOF} positions and as many velocities, got "
                                       f"{self.position.size} and {self.velocity.size}")


@dataclass
class BaseCommand(Message):
    """Body-frame base velocity command [m/s, m/s, rad/s]; the sim stops the base if none arrives for 0.5 s."""

    vx: float = num(0.0, -SPEED_LIMIT, SPEED_LIMIT, "m/s")
    vy: float = num(0.0, -SPEED_LIMIT, SPEED_LIMIT, "m/s")
    wz: float = num(0.0, -SPEED_LIMIT, SPEED_LIMIT, "rad/s")


@dataclass
class ArmTrajectory(Message):
    """A timed joint trajectory: ``t`` (n,) [s] from its start, ``q`` (n, dof) [rad], ``qd`` (n, dof) [rad/s]."""

    t: NDArray[np.float64] = array((-1,), lo=0.0, hi=DURATION_LIMIT_S)
    q: NDArray[np.float64] = array((-1, -1), lo=-JOINT_LIMIT_RAD, hi=JOINT_LIMIT_RAD)
    qd: NDArray[np.float64] = array((-1, -1), lo=-JOINT_RATE_LIMIT, hi=JOINT_RATE_LIMIT)

    def rules(self) -> None:
        n = self.t.size
        if not 1 <= n <= MAX_POINTS or self.q.shape[0] != n or not 1 <= self.q.shape[1] <= MAX_DOF:
            raise DecodeError("shape", f"a trajectory needs t (n,) and q (n, dof); got {self.t.shape} and "
                                       f"{self.q.shape}")
        if self.qd.size and self.qd.shape != self.q.shape:
            raise DecodeError("shape", f"qd must be empty or shaped like q {self.q.shape}; got {self.qd.shape}")
        if n > 1 and bool(np.any(np.diff(self.t) < 0)):
            raise DecodeError("value", "trajectory times must not decrease")


@dataclass
class ArmStatus(Message):
    """The arm's execution state: ``executing`` a trajectory (its ``trajectory_seq``) or ``done`` with the
    tracking errors [rad]."""

    state: str = string("executing", ("executing", "done"))
    trajectory_seq: int = integer()
    duration_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    tracking_error_max_rad: float = num(0.0, 0.0, 1e3, "rad")
    tracking_error_rms_rad: float = num(0.0, 0.0, 1e3, "rad")
    final_error_rad: float = num(0.0, 0.0, 1e3, "rad")


@dataclass
class Collision(Message):
    """Contacts of the robot with the world at one instant; ``count`` contacts, ``bodies`` names the new ones;
    ``kind`` what it touched: "world" (walls, furniture), "robot" (another robot of the fleet), "mover" (a
    person walking) or "door" ("" from an older sim: the world)."""

    count: int = integer(0, 0, 1 << 20)
    bodies: str = string()
    x: float = num()
    y: float = num()
    kind: str = string("", choices=("", "world", "robot", "mover", "door"))


@dataclass
class OccupancyGrid(Message):
    """A whole grid in ROS convention: ``data`` (height, width) int8, -1 unknown, 0 free, 100 occupied;
    row = y, column = x; ``origin_x/y`` is the world position of cell (0, 0)'s lower-left corner [m]."""

    resolution: float = num(0.05, 1e-4, 1e3, "m")
    origin_x: float = num()
    origin_y: float = num()
    data: NDArray[np.int8] = array((-1, -1), np.int8, -1, 100)

    def rules(self) -> None:
        if self.data.size == 0:
            raise DecodeError("shape", f"a grid needs at least one cell; got shape {self.data.shape}")


@dataclass
class GridUpdate(Message):
    """A changed region of the grid: ``data`` (h, w) placed at cell (row0, col0) of a grid whose
    metadata (resolution, origin, width, height) is included, so a receiver notices growth."""

    resolution: float = num(0.05, 1e-4, 1e3, "m")
    origin_x: float = num()
    origin_y: float = num()
    width: int = integer(0, 1, 1 << 20)
    height: int = integer(0, 1, 1 << 20)
    row0: int = integer(0, 0, 1 << 20)
    col0: int = integer(0, 0, 1 << 20)
    data: NDArray[np.int8] = array((-1, -1), np.int8, -1, 100)

    def rules(self) -> None:
        h, w = self.data.shape
        if h == 0 or w == 0 or self.row0 + h > self.height or self.col0 + w > self.width:
            raise DecodeError("shape", f"a grid update of {h}x{w} cells at row {self.row0}, column {self.col0} "
                                       f"does not fit the {self.height}x{self.width} grid it describes")


@dataclass
class Path(Message):
    """A polyline ``points`` (n, 2) or (n, 3) [m] in the world (received paths are (n, 3), z = 0 for a base
    path). The key says what it is: ``nav/path`` the one to follow, ``nav/planned`` a planner's, ..."""

    points: NDArray[np.float64] = array((-1, -1))

    def rules(self) -> None:
        if self.points.shape[0] > MAX_POINTS or self.points.shape[1] not in (2, 3):
            raise DecodeError("shape", f"a path needs (n, 2|3) points; got {self.points.shape}")


@dataclass
class Points(Message):
    """A set of points (n, 2|3) [m] with an optional per-point value (n,), e.g. frontiers and their gain."""

    points: NDArray[np.float64] = array((-1, -1))
    values: NDArray[np.float64] = array((-1,), lo=-1e12, hi=1e12)

    def rules(self) -> None:
        n = self.points.shape[0]
        if n > MAX_POINTS or self.points.shape[1] not in (2, 3):
            raise DecodeError("shape", f"points need shape (n, 2|3); got {self.points.shape}")
        if self.values.size not in (0, n):
            raise DecodeError("shape", f"{self.values.size} values for {n} points")


@dataclass
class TreeEdges(Message):
    """Edges of a planner tree: ``segments`` (n, 2, d) [m] (parent point, child point)."""

    segments: NDArray[np.float64] = array((-1, 2, -1))

    def rules(self) -> None:
        if self.segments.shape[0] > MAX_POINTS or self.segments.shape[2] not in (2, 3):
            raise DecodeError("shape", f"tree edges need shape (n, 2, 2|3); got {self.segments.shape}")


@dataclass
class NavStatus(Message):
    """The base controller's state for the path it follows (``path_seq``: that path's sequence number)."""

    state: str = string("idle", ("idle", "following", "reached", "blocked"))
    path_seq: int = integer()
    reason: str = string()


@dataclass
class LogLine(Message):
    """A log record a person should be able to read in the recording."""

    level: str = string("info", ("debug", "info", "warn", "error", "fatal", "unknown"))
    service: str = string("", max_len=256)
    text: str = string()


@dataclass
class ServiceStats(Message):
    """What a service says about itself once a second: message rates per key [Hz] in and out, timings [ms]
    (medians over the last period), CPU [s], payloads rejected per ``"key|reason"``, handler errors and
    messages dropped from full queues."""

    service: str = string("", max_len=256)
    instance: str = string("", max_len=256)
    impl: str = string("", max_len=256)
    pid: int = integer(0, 0, 1 << 31)
    cpu_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    rate_in: dict[str, float] = field(default_factory=dict)
    rate_out: dict[str, float] = field(default_factory=dict)
    timings_ms: dict[str, float] = field(default_factory=dict)
    rejected: dict[str, int] = field(default_factory=dict)
    handler_errors: int = integer()
    dropped: int = integer()

    def rules(self) -> None:
        for name in ("rate_in", "rate_out", "timings_ms"):
            bad = [k for k, v in getattr(self, name).items() if not (math.isfinite(v) and abs(v) <= 1e12)]
            if bad:
                raise DecodeError("nonfinite", f"{name}[{bad[0]!r}] is not a finite number")


@dataclass
class Heartbeat(Message):
    """A service's heartbeat: it is alive (published twice a second of wall time) and works (``handled``
    messages and requests so far, the sim stamp of the newest); ``state`` "unhealthy" while one of its
    worker threads is dead, being restarted or stuck in one message, "failing" while its handlers raise;
    ``reason`` says which. ``wall_ns``: when it was sent (the sender's clock)."""

    service: str = string("", max_len=256)
    instance: str = string("", max_len=256)
    pid: int = integer(0, 0, 1 << 31)
    state: str = string("ok", ("ok", "unhealthy", "failing"))
    reason: str = string()
    handled: int = integer()
    last_handled_stamp_ns: int = integer()
    rejected: int = integer()
    handler_errors: int = integer()
    wall_ns: int = integer()


@dataclass
class WorldInfo(Message):
    """The world's static geometry, published by the sim at start and every few seconds (for late joiners):
    ``boxes`` (n, 6) as centre x, y, z and full size sx, sy, sz [m], axis aligned."""

    name: str = string("", max_len=1024)
    boxes: NDArray[np.float64] = array((-1, 6))

    def rules(self) -> None:
        if self.boxes.shape[0] > MAX_POINTS:
            raise DecodeError("shape", f"{self.boxes.shape[0]} boxes is more than {MAX_POINTS}")
        if self.boxes.size and bool(np.any(self.boxes[:, 3:] <= 0)):
            raise DecodeError("value", "every box needs a positive size")


@dataclass
class Progress(Message):
    """How the scenario is doing, once per decision cycle: ``phase`` (exploring, returning, arm task, touring,
    done), coverage [0, 1], goals, plan requests and failures, distance driven [m], a line of ``detail``."""

    phase: str = string("exploring", ("exploring", "returning", "arm task", "touring", "done"))
    coverage: float = num(0.0, 0.0, 1.0)
    goals_reached: int = integer(0, 0, 1 << 31)
    goals_assigned: int = integer(0, 0, 1 << 31)
    plan_requests: int = integer(0, 0, 1 << 31)
    plan_failures: int = integer(0, 0, 1 << 31)
    distance_m: float = num(0.0, 0.0, 1e7, "m")
    detail: str = string("", max_len=4096)


@dataclass
class RunState(Message):
    """The supervisor's run state: the sim steps only while ``running``."""

    state: str = string("starting", ("starting", "running", "stopping"))


@dataclass
class ErrorReply(Message):
    """A request's reply when it failed: why, in words."""

    reason: str = string()


@dataclass
class PlanRequest(Message):
    """Ask the global planner for a base path from (start_x, start_y) to (goal_x, goal_y) [m] on the current
    map; ``planner`` "" = the service's default; ``time_limit`` [s] (0 = the service's budget);
    ``map_stamp_ns``: the stamp of the newest map message the requester had applied when it judged the goal
    (0 = the planner's newest map): the planner waits, briefly, until its own copy is at least that recent, and
    plans on the map as of that stamp, so both judge the same map;
    ``inflation`` [m]: the robot's inflation for this request (0 = the service's; an explorer's escape from a
    pocket uses a smaller one);
    ``robot``: who asks (a fleet's robots share one planner, which keeps each robot's latest plan to repair);
    ``repair``: the robot's path is blocked: repair its latest plan (Dynamic RRT: cut what the new map
    invalidates, rejoin) instead of planning afresh, falling back to a fresh plan when the repair fails."""

    start_x: float = num()
    start_y: float = num()
    goal_x: float = num()
    goal_y: float = num()
    planner: str = string("", max_len=64)
    time_limit: float = num(0.0, 0.0, 3600.0, "s")
    map_stamp_ns: int = integer()
    inflation: float = num(0.0, 0.0, 100.0, "m")
    robot: str = string("", max_len=64)
    repair: bool = False


@dataclass
class PlanReply(Message):
    """A planned path (k, 2) [m] (smoothed), its length [m], the raw planner path's length, and how long
    planning took [s]; failures come back as :class:`ErrorReply` with the reason. ``repaired``: the path is
    the robot's previous plan repaired (a repair request), not a fresh one; ``fresh_plan_time_s`` [s]: what a
    fresh plan of the same request took, when the planner measured it for comparison (0: not measured)."""

    planner: str = string("", max_len=64)
    length: float = num(0.0, 0.0, 1e7, "m")
    raw_length: float = num(0.0, 0.0, 1e7, "m")
    plan_time_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    path: NDArray[np.float64] = array((-1, 2))
    repaired: bool = False
    fresh_plan_time_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")

    def rules(self) -> None:
        if not 1 <= self.path.shape[0] <= MAX_POINTS:
            raise DecodeError("shape", f"a plan needs 1 to {MAX_POINTS} points, got {self.path.shape[0]}")


@dataclass
class MapRequest(Message):
    """Ask the mapper for its whole current grid (the reply is an :class:`OccupancyGrid`)."""


@dataclass
class ArmPlanRequest(Message):
    """Ask the arm planner for a motion: ``scene`` a shipped arm scene's name, or ``scene_json`` a scene document
    (the arm scene file format); ``planner``/``retime`` "" = the service's; ``execute``: send it to the sim;
    ``from_q`` (dof,) [rad] where the arm is now (empty: start from the scene's start)."""

    scene: str = string("", max_len=256)
    scene_json: str = string("", max_len=1 << 20)
    planner: str = string("", max_len=64)
    retime: str = string("", max_len=64)
    seed: int = integer(0, 0, (1 << 63) - 1)
    execute: bool = False
    from_q: NDArray[np.float64] = array((-1,), lo=-JOINT_LIMIT_RAD, hi=JOINT_LIMIT_RAD)

    def rules(self) -> None:
        if self.from_q.size > MAX_DOF:
            raise DecodeError("shape", f"from_q has {self.from_q.size} joints, more than {MAX_DOF}")


@dataclass
class ArmPlanReply(Message):
    """A planned arm motion: the planner and retiming used, planning time [s] and its stages, the trajectory's
    duration [s] and smallest clearance [m]; task waypoints (n, 3) [m] raw and shortcut, the joint polyline
    (k, dof) that was retimed, the timed samples t (s,) [s], q/qd/qdd (s, dof); ``executing_seq`` the sequence
    number of the ``cmd/arm`` trajectory when it was sent for execution (0 = not sent); an approach from the
    arm's current pose when one was planned first (``approach_*``)."""

    planner: str = string("", max_len=64)
    retime: str = string("", max_len=64)
    plan_time_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    duration_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    min_clearance_m: float = num(0.0, -1e3, 1e3, "m")
    ik_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    search_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    smooth_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    retime_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    task_waypoints_raw: NDArray[np.float64] = array((-1, 3))
    task_waypoints: NDArray[np.float64] = array((-1, 3))
    joint_waypoints: NDArray[np.float64] = array((-1, -1), lo=-JOINT_LIMIT_RAD, hi=JOINT_LIMIT_RAD)
    t: NDArray[np.float64] = array((-1,), lo=0.0, hi=DURATION_LIMIT_S)
    q: NDArray[np.float64] = array((-1, -1), lo=-JOINT_LIMIT_RAD, hi=JOINT_LIMIT_RAD)
    qd: NDArray[np.float64] = array((-1, -1), lo=-JOINT_RATE_LIMIT, hi=JOINT_RATE_LIMIT)
    qdd: NDArray[np.float64] = array((-1, -1), lo=-1e6, hi=1e6)
    executing_seq: int = integer()
    approach_planner: str = string("", max_len=64)
    approach_plan_time_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    approach_duration_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")

    def rules(self) -> None:
        n = self.t.size
        if not 1 <= n <= MAX_POINTS or any(a.shape[0] != n for a in (self.q, self.qd, self.qdd)):
            raise DecodeError("shape", f"the trajectory needs t (n,) and q/qd/qdd (n, dof); got {self.t.shape}, "
                                       f"{self.q.shape}, {self.qd.shape}, {self.qdd.shape}")
        dof = self.q.shape[1]
        if any(a.shape[1] != dof for a in (self.qd, self.qdd, self.joint_waypoints)) or not 1 <= dof <= MAX_DOF:
            raise DecodeError("shape", "q, qd, qdd and the joint waypoints need the same number of joints")

    def to_dict(self) -> dict[str, Any]:
        """The plan as JSON-ready lists (the ``sapling arm-plan --json`` form of the same fields)."""
        doc: dict[str, Any] = {
            "success": True, "error": "", "planner": self.planner, "retime": self.retime,
            "plan_time_s": self.plan_time_s,
            "timings": {"ik_s": self.ik_s, "search_s": self.search_s, "smooth_s": self.smooth_s,
                        "retime_s": self.retime_s},
            "task_waypoints_raw": self.task_waypoints_raw.tolist(), "task_waypoints": self.task_waypoints.tolist(),
            "joint_waypoints": self.joint_waypoints.tolist(),
            "trajectory": {"t": self.t.tolist(), "q": self.q.tolist(), "qd": self.qd.tolist(),
                           "qdd": self.qdd.tolist()},
            "duration_s": self.duration_s, "min_clearance_m": self.min_clearance_m,
            "executing_seq": self.executing_seq or None,
        }
        if self.approach_planner:
            doc["approach"] = {"planner": self.approach_planner, "plan_time_s": self.approach_plan_time_s,
                               "duration_s": self.approach_duration_s}
        return doc


@dataclass
class RecordingStatus(Message):
    """The recorder's state: ``recording``, ``truncated`` when it had to stop writing (``reason``: a full or
    failing disk), with the sim stamp of the last message it wrote, or ``closed``; its counts and segments."""

    state: str = string("recording", ("recording", "truncated", "closed"))
    reason: str = string()
    last_written_stamp_ns: int = integer()
    written: int = integer()
    rejected: int = integer()
    dropped: int = integer()
    write_errors: int = integer()
    segments: int = integer(0, 0, 1 << 31)
    directory: str = string("", max_len=4096)


@dataclass
class StatusRequest(Message):
    """Ask the supervisor for every service's state."""


@dataclass
class ServiceStatus:
    """One service as the supervisor sees it (a row of ``sapling status``)."""

    name: str = ""
    state: str = ""
    pid: int = 0
    restarts: int = 0
    swaps: int = 0
    uptime_s: float = 0.0
    exit_code: int | None = None
    last_reason: str = ""
    impl: str = ""
    instance: str = ""
    cpu_s: float = 0.0
    rejected: int = 0
    handler_errors: int = 0
    health: str = ""
    heartbeat_age_s: float = 0.0
    host: str = ""
    rate_out_hz: float = 0.0
    handled: int = 0


@dataclass
class StatusReply(Message):
    """The supervisor's view of the run: its name and folder, uptime [s], every service, the recording's state."""

    run: str = string("", max_len=256)
    run_dir: str = string("", max_len=4096)
    uptime_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")
    services: list[ServiceStatus] = field(default_factory=list)
    recording: str = string("", max_len=4096)
    foreign_tokens: int = integer()

    def to_dict(self) -> dict[str, Any]:
        """The ``sapling status --json`` document."""
        return {"run": self.run, "run_dir": self.run_dir, "uptime_s": self.uptime_s, "recording": self.recording,
                "foreign_tokens": self.foreign_tokens, "services": [dataclasses.asdict(s) for s in self.services]}


@dataclass
class StopRequest(Message):
    """Ask the supervisor to end the run (``reason`` for its log)."""

    reason: str = string("", max_len=1024)


@dataclass
class StopReply(Message):
    """The supervisor is stopping the run."""

    stopping: bool = True


@dataclass
class SwapRequest(Message):
    """Replace ``service``'s implementation by ``impl``."""

    service: str = string("", max_len=256)
    impl: str = string("", max_len=256)


@dataclass
class SwapReply(Message):
    """What a swap did: the implementation before and after, the new pid, whether the old instance answered
    everything it had (``drained``), and how long the swap took [s]."""

    service: str = string("", max_len=256)
    impl: str = string("", max_len=256)
    previous: str = string("", max_len=256)
    changed: bool = False
    pid: int = integer(0, 0, 1 << 31)
    drained: bool = True
    swap_s: float = num(0.0, 0.0, DURATION_LIMIT_S, "s")


MAX_ARGS = 256
"""The most command-line arguments (and environment variables) an agent is asked to start a process with."""
MAX_FILE_BYTES = 4 << 20
"""[bytes] the largest file an agent sends back at the end of a run (a log's end beyond it is cut)."""


@dataclass
class AgentStart(Message):
    """Ask an agent to start one service process (see bus.proto: the agent puts its own Python and run folder
    where ``python`` and ``run_dir`` appear in ``argv``, and its own bus settings in ``env``)."""

    run_id: str = string("", max_len=256)
    handle: str = string("", max_len=256)
    service: str = string("", max_len=256)
    argv: list[str] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=dict)
    python: str = string("", max_len=4096)
    run_dir: str = string("", max_len=4096)
    grace_s: float = num(5.0, 0.0, 3600.0, "s")

    def rules(self) -> None:
        if not self.argv:
            raise DecodeError("value", "AgentStart.argv is empty: nothing to run")
        if len(self.argv) > MAX_ARGS or len(self.env) > MAX_ARGS:
            raise DecodeError("range", f"AgentStart: {len(self.argv)} arguments and {len(self.env)} environment "
                                       f"variables; at most {MAX_ARGS} of each")
        if any(len(a) > 65536 for a in (*self.argv, *self.env, *self.env.values())):
            raise DecodeError("range", "AgentStart: an argument or environment entry is longer than 65536 characters")


@dataclass
class AgentStarted(Message):
    """The process an agent started: its pid on the agent's host."""

    handle: str = string("", max_len=256)
    pid: int = integer(0, 0, 1 << 31)
    host: str = string("", max_len=256)


@dataclass
class AgentStop(Message):
    """Stop (``kill``: SIGKILL at once) one process of an agent, or all of the run's when ``handle`` is ""."""

    handle: str = string("", max_len=256)
    kill: bool = False


@dataclass
class AgentStopped(Message):
    """How the stopped process ended (``known`` False: the agent did not know it)."""

    handle: str = string("", max_len=256)
    exit_code: int = integer(0, -(1 << 31), (1 << 31) - 1)
    known: bool = False
    killed: bool = False


@dataclass
class AgentFilesRequest(Message):
    """Ask an agent for the end of one process's log (``handle``) or, with ``handle`` "", the run folder's
    metrics and logs."""

    handle: str = string("", max_len=256)
    tail_lines: int = integer(15, 0, 100_000)


@dataclass
class AgentFiles(Message):
    """Files of an agent's run folder by their path in it (``map.yaml``, ``metrics/explore.json``,
    ``logs/explorer.log``), or the ``tail`` of one log."""

    files: dict[str, bytes] = field(default_factory=dict)
    tail: str = string("", max_len=1 << 20)

    def rules(self) -> None:
        for name, data in self.files.items():
            parts = name.split("/")
            if (any(p in ("", ".", "..") or p.startswith(".") for p in parts) or len(parts) > 2
                    or (len(parts) == 2 and parts[0] not in ("metrics", "logs"))):
                raise DecodeError("value", f"AgentFiles: {name!r} is not NAME, metrics/NAME or logs/NAME")
            if len(data) > MAX_FILE_BYTES:
                raise DecodeError("range", f"AgentFiles: {name} is {len(data)} bytes, more than {MAX_FILE_BYTES}")


@dataclass
class AgentProcess:
    """One row of an agent's process table (``exit_code`` None while it runs)."""

    handle: str = ""
    service: str = ""
    pid: int = 0
    exit_code: int | None = None


@dataclass
class AgentStatus(Message):
    """An agent's process table, twice a second and whenever a process ends."""

    host: str = string("", max_len=256)
    run_id: str = string("", max_len=256)
    processes: list[AgentProcess] = field(default_factory=list)
    instance: str = string("", max_len=256)


MESSAGE_TYPES: tuple[type[Message], ...] = (
    Clock, PaceHold, Odometry, Pose2D, LaserScan, JointState, BaseCommand, ArmTrajectory, ArmStatus, Collision,
    OccupancyGrid, GridUpdate, Path, Points, TreeEdges, NavStatus, LogLine, ServiceStats, Heartbeat, WorldInfo,
    Progress, RunState, ErrorReply, PlanRequest, PlanReply, MapRequest, ArmPlanRequest, ArmPlanReply, RecordingStatus,
    StatusRequest,
    StatusReply, StopRequest, StopReply, SwapRequest, SwapReply, AgentStart, AgentStarted, AgentStop, AgentStopped,
    AgentFilesRequest, AgentFiles, AgentStatus)
"""Every message type of the bus."""


# -- checking -------------------------------------------------------------------------------------------
_FIELDS: dict[type, list[dataclasses.Field]] = {}


def _declared(cls: type) -> list[dataclasses.Field]:
    if cls not in _FIELDS:
        _FIELDS[cls] = [f for f in dataclasses.fields(cls) if "kind" in f.metadata]
    return _FIELDS[cls]


def check(msg: M) -> M:
    """``msg`` if every field is within its declared limits and the message's own rules hold; raises
    :class:`DecodeError` naming the field and value otherwise."""
    name = type(msg).__name__
    if not 0 <= msg.stamp_ns <= DURATION_LIMIT_S * 1e9:
        raise DecodeError("stamp", f"{name}: stamp {msg.stamp_ns} ns is not a sim time")
    for f in _declared(type(msg)):
        meta, value = f.metadata, getattr(msg, f.name)
        kind = meta["kind"]
        if kind == "float":
            if not math.isfinite(value):
                raise DecodeError("nonfinite", f"{name}.{f.name} is {value}")
            if not meta["lo"] <= value <= meta["hi"]:
                raise DecodeError("range", f"{name}.{f.name} = {value:g} is outside [{meta['lo']:g}, "
                                           f"{meta['hi']:g}] {meta['unit']}".rstrip())
        elif kind == "int":
            if not meta["lo"] <= value <= meta["hi"]:
                raise DecodeError("range", f"{name}.{f.name} = {value} is outside [{meta['lo']}, {meta['hi']}]")
        elif kind == "str":
            if meta["choices"] and value not in meta["choices"]:
                raise DecodeError("value", f"{name}.{f.name} = {value!r} is not one of {', '.join(meta['choices'])}")
            if len(value) > meta["max_len"]:
                raise DecodeError("range", f"{name}.{f.name} is {len(value)} characters, more than {meta['max_len']}")
        else:
            _check_array(name, f.name, value, meta)
    msg.rules()
    return msg


def _check_array(name: str, field_name: str, value: NDArray[Any], meta: dict[str, Any]) -> None:
    shape = meta["shape"]
    if value.ndim != len(shape) or any(s >= 0 and d != s for s, d in zip(shape, value.shape, strict=True)):
        raise DecodeError("shape", f"{name}.{field_name} has shape {value.shape}; expected "
                                   f"{tuple('n' if s < 0 else s for s in shape)}")
    if value.size == 0:
        return
    if value.dtype.kind == "f":
        if bool(np.isnan(value).any()):
            raise DecodeError("nonfinite", f"{name}.{field_name} holds nan")
        finite = value if not meta["allow_inf"] else value[np.isfinite(value)]
        if not meta["allow_inf"] and not bool(np.isfinite(value).all()):
            raise DecodeError("nonfinite", f"{name}.{field_name} holds inf")
    else:
        finite = value
    if finite.size and (float(finite.min()) < meta["lo"] or float(finite.max()) > meta["hi"]):
        bad = finite[(finite < meta["lo"]) | (finite > meta["hi"])].flat[0]
        raise DecodeError("range", f"{name}.{field_name} holds {bad:g}, outside [{meta['lo']:g}, {meta['hi']:g}]")
