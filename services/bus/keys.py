"""The one registry of key expressions. Every key lives under ``sapling/<robot>/`` so robots can share a bus.

    keys = Keys("robot0")
    keys.scan            -> "sapling/robot0/sim/scan"
    keys.alive("mapper") -> "sapling/robot0/alive/mapper/<instance>"

A fleet (several robots in one run) is one run namespace, named after its first robot, and one namespace per
robot: a key of ``scope="robot"`` (a robot's odometry, scan, commands, path, goal, nav status) lives under its
robot's name, every other key (the clock, the shared map, the plan endpoint, the supervisor's) under the run's::

    keys = Keys("robot0", member="robot1")   # a process of robot1 in the run robot0 (SAPLING_MEMBER=robot1)
    keys.scan            -> "sapling/robot1/sim/scan"
    keys.clock           -> "sapling/robot0/sim/clock"
    keys.member("robot2").odom -> "sapling/robot2/sim/odom"

A one-robot run is the fleet of one: run and robot are the same name, every key as before.
"""

from __future__ import annotations

import os
import re
import uuid
from dataclasses import dataclass

from . import messages as m

__all__ = ["GRID_MAX_BYTES", "KEYS", "QUERIES", "KeySpec", "Keys", "relative", "robot_names", "spec_of",
           "valid_robot_name"]

ROOT = "sapling"


KIB = 1 << 10
MIB = 1 << 20
SMALL = 64 * KIB
"""[bytes] the default payload limit of a key: every message but grids, trees, paths and arm plans is far smaller."""
GRID_MAX_BYTES = 16 * MIB
"""[bytes] a whole occupancy grid, the largest legitimate message: 16 M cells (a 200 x 200 m building at 5 cm)."""


@dataclass(frozen=True)
class KeySpec:
    """One key: its path under the robot prefix, its message type (a query's request type, with ``reply``
    the type of its answer), who publishes it, how often, and the largest payload [bytes] a receiver
    accepts on it (``max_bytes``; bigger ones are dropped unread and counted)."""

    name: str
    path: str
    message: type[m.Message]
    publisher: str
    kind: str = "topic"  # "topic" | "query"
    rate_hz: float | None = None
    description: str = ""
    reply: type[m.Message] | None = None
    max_bytes: int = SMALL
    scope: str = "run"  # "run": one for the run (shared by a fleet) | "robot": one per robot, under its name


KEYS: dict[str, KeySpec] = {
    s.name: s
    for s in (
        KeySpec("clock", "sim/clock", m.Clock, "sim", rate_hz=50, description="sim time"),
        KeySpec("odom", "sim/odom", m.Odometry, "sim", scope="robot", rate_hz=50, description="base pose and velocity"),
        KeySpec("scan", "sim/scan", m.LaserScan, "sim", scope="robot", rate_hz=10, max_bytes=2 * MIB,
                description="2D lidar scan (REP 117: +inf no return, -inf too close)"),
        KeySpec("joint_states", "sim/joint_states", m.JointState, "sim", scope="robot", rate_hz=50,
                description="arm joints"),
        KeySpec("ground_truth", "sim/ground_truth", m.Pose2D, "sim", scope="robot", rate_hz=10,
                description="true base pose (metrics only)"),
        KeySpec("world", "sim/world", m.WorldInfo, "sim", rate_hz=0.5, max_bytes=8 * MIB,
                description="static world geometry"),
        KeySpec("collisions", "sim/collisions", m.Collision, "sim", scope="robot", description="robot-world contacts"),
        KeySpec("movers", "sim/movers", m.Points, "sim", rate_hz=10,
                description="the people walking through the world (sim --movers): positions (n, 2) [m], values = "
                            "their radii [m] (ground truth, for the recording and metrics only)"),
        KeySpec("doors", "sim/doors", m.TreeEdges, "sim", rate_hz=1,
                description="the doors closed now (sim --doors): one segment (2, 2) [m] across each doorway"),
        KeySpec("cmd_base", "cmd/base", m.BaseCommand, "controller", scope="robot", rate_hz=20,
                description="body-frame base velocity command (also the explorer's and the tour's stop)"),
        KeySpec("cmd_arm", "cmd/arm", m.ArmTrajectory, "arm_planner", scope="robot", max_bytes=8 * MIB,
                description="timed arm trajectory"),
        KeySpec("arm_status", "sim/arm_status", m.ArmStatus, "sim", scope="robot",
                description="the arm's execution state: executing, or done with the tracking errors"),
        KeySpec("arm_obstacles", "sim/arm_obstacles", m.TreeEdges, "sim", scope="robot", rate_hz=0.5,
                description="the arm task's obstacles, placed in the world when the task starts: edges (n, 2, 3) [m]"),
        KeySpec("arm_tree", "arm/tree", m.TreeEdges, "arm_planner", scope="robot", max_bytes=16 * MIB,
                description="the arm planner's task-space tree"),
        KeySpec("arm_path", "arm/path", m.Path, "arm_planner", scope="robot", max_bytes=8 * MIB,
                description="the planned end-effector path (n, 3) [m] in the world frame"),
        KeySpec("map", "map/full", m.OccupancyGrid, "mapper", rate_hz=0.5, max_bytes=GRID_MAX_BYTES,
                description="whole occupancy grid"),
        KeySpec("map_update", "map/update", m.GridUpdate, "mapper", rate_hz=10, max_bytes=GRID_MAX_BYTES,
                description="changed grid region"),
        KeySpec("path", "nav/path", m.Path, "explorer", scope="robot", max_bytes=8 * MIB,
                description="the path the base controller follows"),
        KeySpec("planned", "nav/planned", m.Path, "global_planner", scope="robot", max_bytes=8 * MIB,
                description="the global planner's latest plan, for the recording (the explorer decides what is "
                            "followed)"),
        KeySpec("tour", "nav/tour", m.Path, "tour", max_bytes=8 * MIB, description="the tour scenario's waypoints"),
        KeySpec("goal", "nav/goal", m.Pose2D, "explorer", scope="robot", description="the current exploration goal"),
        KeySpec("progress", "run/progress", m.Progress, "explorer", rate_hz=1,
                description="how the scenario is doing: phase, coverage, goals, plans (the explorer or the tour)"),
        KeySpec("run_state", "run/state", m.RunState, "supervisor", rate_hz=1,
                description="starting, running or stopping: the sim steps only while running"),
        KeySpec("frontiers", "explore/frontiers", m.Points, "frontier_detector", scope="robot", rate_hz=2,
                max_bytes=16 * MIB,
                description="frontier points, per detector: explore/frontiers/<global|local>"),
        KeySpec("clusters", "explore/clusters", m.Points, "explorer", scope="robot", max_bytes=16 * MIB,
                description="the assigner's filtered cluster centres, values = information gain [m^2]"),
        KeySpec("trees", "explore/tree", m.TreeEdges, "frontier_detector", scope="robot", rate_hz=0.5,
                max_bytes=GRID_MAX_BYTES,
                description="a detector's tree, throttled: explore/tree/<global|local>"),
        KeySpec("nav_status", "nav/status", m.NavStatus, "controller", scope="robot",
                description="the base controller's state for the path it follows: idle, following, reached or "
                            "blocked, with the path's sequence number and a reason"),
        KeySpec("pace", "run/pace", m.PaceHold, "any",
                description="run/pace/<service>: the sim time a slow decider has caught up with (stamp) and the "
                            "lead it allows [s]; the sim waits for it at --speed max"),
        KeySpec("log", "log", m.LogLine, "any", description="readable log lines of every service: log/<service>"),
        KeySpec("stats", "stats", m.ServiceStats, "any", rate_hz=1,
                description="rates, errors, CPU per service: stats/<service>"),
        KeySpec("health", "health", m.Heartbeat, "any", rate_hz=2,
                description="heartbeats with progress, per service: health/<service>"),
        KeySpec("recording", "rec/status", m.RecordingStatus, "recorder", rate_hz=1,
                description="the recorder's state: recording, truncated (why, and the last stamp written) or closed"),
        # request/reply endpoints (Zenoh queries) under rpc/<name>
        KeySpec("plan", "rpc/plan", m.PlanRequest, "global_planner", kind="query", reply=m.PlanReply,
                max_bytes=8 * MIB,
                description="a base path on the current map: PlanReply or ErrorReply (routed by the supervisor)"),
        KeySpec("map_query", "rpc/map", m.MapRequest, "mapper", kind="query", reply=m.OccupancyGrid,
                max_bytes=GRID_MAX_BYTES,
                description="the whole current occupancy grid, for a service that joins late"),
        KeySpec("arm_plan", "rpc/arm_plan", m.ArmPlanRequest, "arm_planner", kind="query", reply=m.ArmPlanReply,
                max_bytes=16 * MIB,
                description="an arm motion: ArmPlanReply or ErrorReply (routed by the supervisor)"),
        KeySpec("status", "rpc/status", m.StatusRequest, "supervisor", kind="query", reply=m.StatusReply,
                max_bytes=4 * MIB, description="every service's state"),
        KeySpec("stop", "rpc/stop", m.StopRequest, "supervisor", kind="query", reply=m.StopReply,
                description="end the run"),
        KeySpec("swap", "rpc/swap", m.SwapRequest, "supervisor", kind="query", reply=m.SwapReply,
                description="replace a service by another implementation without a dropped request"),
        # the process managers on other hosts (sapling agent), driven by the supervisor: <host>/<agent instance> last
        KeySpec("agent_start", "rpc/agent/start", m.AgentStart, "agent", kind="query", reply=m.AgentStarted,
                description="rpc/agent/start/<host>/<instance>: start a service process on that host"),
        KeySpec("agent_stop", "rpc/agent/stop", m.AgentStop, "agent", kind="query", reply=m.AgentStopped,
                description="rpc/agent/stop/<host>/<instance>: stop or kill one of its processes, or all of them"),
        KeySpec("agent_files", "rpc/agent/files", m.AgentFilesRequest, "agent", kind="query", reply=m.AgentFiles,
                max_bytes=32 * MIB, description="rpc/agent/files/<host>/<instance>: its run folder's metrics and logs"),
        KeySpec("agent_status", "agent/procs", m.AgentStatus, "agent", rate_hz=2,
                description="agent/procs/<host>: the agent's process table"),
    )
}
QUERIES = {spec.path.removeprefix("rpc/"): spec for spec in KEYS.values() if spec.kind == "query"}
"""The query endpoints by their rpc name (``plan``, ``map``, ``status``, ...)."""

_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")


def valid_robot_name(name: str) -> bool:
    """A robot or service name usable as one key chunk (letters, digits, _ and -)."""
    return bool(_NAME.match(name))


class Keys:
    """Full key expressions of one run, seen from one of its robots (``member``; default: the run's own, a
    one-robot run). Attribute access gives a registered key's full expression: a ``scope="robot"`` key under
    the member's name, every other under the run's."""

    def __init__(self, robot: str = "robot0", member: str | None = None) -> None:
        for what, name in (("robot", robot), ("member", member or robot)):
            if not valid_robot_name(name):
                raise ValueError(f"{what} name {name!r} must be letters, digits, '_' or '-'")
        self.robot = robot
        self.member_name = member or robot
        self.prefix = f"{ROOT}/{robot}"
        self.robot_prefix = f"{ROOT}/{self.member_name}"

    def __getattr__(self, name: str) -> str:
        try:
            spec = KEYS[name]
        except KeyError:
            raise AttributeError(f"no key {name!r}; registered keys: {', '.join(KEYS)}") from None
        return f"{self.robot_prefix if spec.scope == 'robot' else self.prefix}/{spec.path}"

    def member(self, name: str) -> Keys:
        """The same run's keys seen from its robot ``name``."""
        return Keys(self.robot, name)

    def spec_of(self, key: str) -> KeySpec | None:
        """The registered spec of ``key`` (any robot's; per-service suffixes of log/stats included)."""
        return spec_of(key)

    def of(self, name: str, *suffix: str) -> str:
        """A registered key with extra chunks, e.g. ``of("log", "mapper")``."""
        return "/".join([getattr(self, name), *suffix])

    def alive(self, service: str, instance: str | None = None) -> str:
        """Liveliness token key of a service instance (``*`` matches every instance)."""
        return f"{self.prefix}/alive/{service}/{instance or '*'}"

    def query(self, name: str) -> str:
        """Key of a registered request/reply endpoint (plan, arm_plan, map, swap, status, stop, agent/start,
        ...)."""
        if name not in QUERIES:
            raise AttributeError(f"no query endpoint {name!r}; registered: {', '.join(QUERIES)}")
        return f"{self.prefix}/rpc/{name}"

    def instance_query(self, instance: str, name: str) -> str:
        """Where one instance of a routed service answers ``rpc/<name>`` (the supervisor forwards to it)."""
        return f"{self.prefix}/inst/{instance}/rpc/{name}"

    @property
    def everything(self) -> str:
        """Wildcard over every key of the run's namespace (the recorder subscribes to it and to each fleet robot's
        ``member(name).everything``)."""
        return f"{self.prefix}/**"


def robot_names(text: str, keys: Keys | None = None) -> list[str]:
    """A fleet's robot names from ``"robot0,robot1"`` (a service's ``--robots``), each checked; empty text: the
    run's own robot alone (``keys.robot``). Raises ValueError naming a bad name."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    for n in names:
        if not valid_robot_name(n):
            raise ValueError(f"robot name {n!r} must be letters, digits, '_' or '-'")
    if len(set(names)) != len(names):
        raise ValueError(f"a robot appears twice in {text!r}")
    return names or [keys.robot if keys is not None else "robot0"]


def relative(key: str) -> str:
    """``sapling/<robot>/a/b`` -> ``a/b`` (other keys are returned unchanged)."""
    parts = key.split("/", 2)
    return parts[2] if len(parts) == 3 and parts[0] == ROOT else key


def spec_of(key: str) -> KeySpec | None:
    """The registered spec of a full key of any robot (per-service suffixes of log/stats included)."""
    rel = relative(key)
    for spec in KEYS.values():
        if rel == spec.path or rel.startswith(spec.path + "/"):
            return spec
    return None


def new_instance_id() -> str:
    """A short unique id for one running service instance."""
    return f"{os.getpid()}-{uuid.uuid4().hex[:6]}"
