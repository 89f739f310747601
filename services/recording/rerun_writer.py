"""Bus messages -> a Rerun recording (``run.rrd``) with a blueprint: map, 3D scene, time series, text log.

Entity tree (``<src>`` is the message's key relative to ``sapling/<robot>/``, e.g. ``nav/path``)::

    map/                      origin of the 2D map view (Rerun's 2D views are y-down)
    map/world                 static Transform3D scale (1, -1, 1): children are world metres with +y up
    map/world/grid            Transform3D(translation=origin, scale=resolution) + Image (row 0 = min y)
    map/world/robot           Transform3D of the base pose; children: footprint and heading (static, robot frame)
    map/world/trail, map/world/scan, map/world/walls, map/world/ground_truth, map/world/collisions
    map/world/<src>           paths (LineStrips2D), points (Points2D), tree edges (LineStrips2D)
    map/world/movers          the people walking through the world (sim/movers): circles of their radii
    map/world/doors           the closed doors (sim/doors): thick red strips across the doorways
    world/                    3D view, z up: walls (Boxes3D), robot (Transform3D) with base box and arm strip,
                              movers (Cylinders3D), doors (Boxes3D)
    rates/<service>/<in|out>/<key>, timings/..., health/..., metrics/..., commands/base, arm/q|qd|qdd  time series
    metrics/coverage          the run's coverage (run/progress; "fleet coverage" in a fleet recording)
    log/<service>             TextLog

A fleet recording (``robots`` names two robots or more) draws each robot's keys (those of ``scope="robot"``:
odometry, scan, joints, commands, paths, goal, frontiers, trees, collisions) under ``robots/<name>/`` after
the view's frame, the run's own robot included, and its time series under ``fleet/<name>/``
(:mod:`services.recording.fleet`)::

    map/world/robots/<name>/robot, .../trail, .../scan, .../nav/path, .../nav/planned, .../nav/goal,
        .../explore/frontiers/local, ...          in the robot's colour
    world/robots/<name>/robot/base, .../robot/arm, .../scan, .../nav/path, ...
    fleet/<name>/distance_m, fleet/<name>/nav_state, fleet/<name>/commands/base, fleet/<name>/arm/q, ...
    log/<name>/nav/status     the robot's controller state changes

Timelines: ``sim_time`` (duration, from each message's ``stamp_ns``) and ``wall_time`` (timestamp, when the
recorder received it). The file is streamed: :meth:`RerunWriter.flush` pushes everything logged so far into
the file, so a recorder killed with SIGKILL leaves a file readable up to its last flush (without the footer,
which :meth:`RerunWriter.close` writes). Not thread-safe: call from one thread.
"""

from __future__ import annotations

import logging
import math
import time
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import ArrayLike, NDArray

from services.bus import messages as m
from services.bus.keys import relative, spec_of

from ..grid_mirror import GridMirror
from .fleet import MAP_FRAME, WORLD, FleetLayout, RobotLayout, robot_of
from .live import LiveStream

__all__ = ["ARM_REDRAW_RAD", "MAP", "MAP_FRAME", "WORLD", "ArmRedraw", "LiveStream", "RerunWriter", "RobotModel",
           "make_blueprint", "relative_key"]

MAP = "map"
"""Origin of the 2D map view."""

_log = logging.getLogger("sapling.recording")

_PALETTE = np.array([[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
                     [140, 86, 75], [227, 119, 194], [23, 190, 207], [188, 189, 34]], np.uint8)
_SCAN = (220, 30, 30)
_WALL = (150, 160, 180)
_DOOR = (220, 20, 20)
_MOVER = (150, 60, 190)
_MOVER_HEIGHT = 1.7  # [m] a person, in the 3D view
_NAV_STATES = ("idle", "following", "reached", "blocked")  # m.NavStatus.state, as the fleet/<name>/nav_state value
_TEXT_LEVELS = {"debug": "DEBUG", "info": "INFO", "warn": "WARN", "warning": "WARN", "error": "ERROR",
                "critical": "CRITICAL", "fatal": "CRITICAL", "trace": "TRACE"}
_FIXED_COLORS = {"plan": (20, 90, 230), "path": (20, 90, 230), "goal": (0, 200, 80), "frontier": (240, 200, 0),
                 "tour": (160, 40, 200), "tree": (120, 110, 210), "rrt": (120, 110, 210)}


relative_key = relative
"""``sapling/<robot>/a/b`` -> ``a/b`` (:func:`services.bus.keys.relative`)."""


def _entity(base: str, rel: str) -> str:
    parts = [rr.escape_entity_path_part(p) for p in rel.split("/") if p]
    return "/".join([base, *parts]) if parts else f"{base}/unnamed"


def _color(name: str) -> tuple[int, int, int]:
    leaf = name.rsplit("/", 1)[-1]
    for word, rgb in _FIXED_COLORS.items():
        if word in leaf:
            return rgb
    r, g, b = _PALETTE[zlib.crc32(name.encode()) % len(_PALETTE)]
    return int(r), int(g), int(b)


def _value_colors(values: NDArray[np.float64]) -> NDArray[np.uint8]:
    """(n,) values -> (n, 3) colours from dark purple (low) to yellow (high), a viridis-like ramp."""
    lo, hi = float(np.min(values)), float(np.max(values))
    t = (values - lo) / (hi - lo) if hi > lo else np.full(values.shape, 0.5)
    stops = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], float)
    x = t * (len(stops) - 1)
    i = np.clip(x.astype(int), 0, len(stops) - 2)
    f = (x - i)[:, None]
    return np.round(stops[i] * (1 - f) + stops[i + 1] * f).astype(np.uint8)


ARM_REDRAW_RAD = 1e-3
"""[rad] the arm's drawing is logged again once a joint has moved this far from where it was last drawn (about
1 mm at the tool): the sim publishes joint states at the physics rate, and during exploration the held arm
only trembles by a fraction of a milliradian, which made the arm's geometry a quarter of the recorder's work."""


class ArmRedraw:
    """Whether a joint state moved the arm enough to draw it again (the joint series are logged anyway)."""

    def __init__(self, tolerance_rad: float = ARM_REDRAW_RAD) -> None:
        self.tolerance_rad = tolerance_rad
        self._drawn: NDArray[np.float64] | None = None

    def due(self, q: NDArray[np.float64]) -> bool:
        """True (and remembered as drawn) for the first state and for one that moved by the tolerance."""
        q = np.asarray(q, np.float64)
        drawn = self._drawn
        if (drawn is not None and drawn.shape == q.shape
                and float(np.max(np.abs(q - drawn), initial=0.0)) < self.tolerance_rad):
            return False
        self._drawn = q.copy()
        return True


class RobotModel:
    """What the recorder draws of the robot: base box, lidar height, and the arm's forward kinematics.

    Reads ``sim.robot.constants`` and ``rrtcore.arm.mdh.fk_mdh`` when they import; otherwise it keeps default base
    sizes and ``arm_points`` returns None (the arm is then not drawn), with one warning saying why.
    """

    def __init__(self) -> None:
        self.base_size = np.array([0.5, 0.4, 0.28])  # [m] length, width, height of the base box
        self.base_clearance = 0.02  # [m] box bottom above the floor
        self.lidar_z = 0.33  # [m] lidar height above the floor
        self.mount_pos = np.array([0.1, 0.0, 0.30])  # [m] arm frame {0} in the base frame
        self.mount_yaw = 0.0  # [rad]
        self.arm_dof: int | None = None
        self.fk: Callable[[NDArray[np.float64]], Any] | None = None
        self.unavailable = ""
        self._last: tuple[bytes, NDArray[np.float64]] | None = None
        try:
            from sim.robot import constants as rc

            self.base_size = np.array([rc.BASE.length, rc.BASE.width, rc.BASE.height], float)
            self.base_clearance = float(rc.BASE.clearance)
            self.lidar_z = float(np.asarray(rc.LIDAR_MOUNT_POS)[2])
            self.mount_pos = np.asarray(rc.ARM_MOUNT_POS, float).copy()
            self.mount_yaw = float(rc.ARM_MOUNT_YAW)
            self.arm_dof = int(rc.ARM_DOF)
        except Exception as exc:  # another engineer's module, maybe mid-edit: draw default sizes, say so
            _log.warning(f"sim.robot.constants is not usable ({exc!r}); drawing a default-sized base")
        try:
            from rrtcore.arm.mdh import fk_mdh

            self.fk = fk_mdh
        except Exception as exc:  # same: the arm is skipped, not the recording
            self.unavailable = f"rrtcore.arm.mdh.fk_mdh is not importable ({exc!r})"
            _log.warning(f"{self.unavailable}; the arm will not be drawn")

    def arm_points(self, q: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """(k, 3) [m] the arm's joint frame origins in the base frame, from the mount to the tool; None
        without forward kinematics. Raises ValueError for a joint vector of the wrong size."""
        if self.fk is None:
            return None
        q = np.asarray(q, dtype=np.float64)
        if self.arm_dof is not None and q.shape != (self.arm_dof,):
            raise ValueError(f"joint state has {q.size} positions; the arm has {self.arm_dof} joints")
        key = q.tobytes()
        if self._last is not None and self._last[0] == key:  # both writers ask for the same joint state
            return self._last[1]
        result = self.fk(q)
        frames = getattr(result, "frames", result)
        mats = [np.asarray(t, float) for t in frames]
        ee = getattr(result, "ee", None)
        if ee is not None:
            mats.append(np.asarray(ee, float))
        stack = np.stack(mats)
        if stack.shape[-2:] != (4, 4):
            raise ValueError(f"fk_mdh returned frames of shape {stack.shape}; expected (n, 4, 4)")
        origins = np.vstack([np.zeros(3), stack[:, :3, 3]])  # frame {0} first
        keep = np.r_[True, np.linalg.norm(np.diff(origins, axis=0), axis=1) > 1e-9]
        c, s = math.cos(self.mount_yaw), math.sin(self.mount_yaw)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        pts = self.mount_pos + origins[keep] @ rz.T
        self._last = (key, pts)
        return pts


def make_blueprint(robots: Sequence[str] | None = None) -> rrb.Blueprint:
    """The default layout: 3D scene and time series (left), map with the text log below it (right).

    With ``robots`` naming a fleet (two or more), the time series tabs show each robot's distance, nav state,
    base command and arm joints (``fleet/<name>/...``); the map and 3D views show every robot (their whole
    subtrees, trails and paths included)."""
    map_view = rrb.Spatial2DView(origin=MAP, name="map")
    scene = rrb.Spatial3DView(origin=WORLD, name="3D scene")
    rates = rrb.TimeSeriesView(origin="rates", name="message rates [Hz]")
    names = list(dict.fromkeys(robots or ()))
    if len(names) > 1:
        def per_robot(path: str, title: str) -> rrb.TimeSeriesView:
            return rrb.TimeSeriesView(origin="fleet", name=title, contents=[f"+ /fleet/{n}/{path}" for n in names])

        robot_tabs = [per_robot("distance_m", "distance [m]"),
                      per_robot("nav_state", "nav state (0 idle, 1 following, 2 reached, 3 blocked)"),
                      per_robot("commands/base", "base command"), per_robot("arm/q", "arm q [rad]")]
    else:
        robot_tabs = [rrb.TimeSeriesView(origin="commands", name="base command"),
                      rrb.TimeSeriesView(origin="arm/q", name="arm q [rad]"),
                      rrb.TimeSeriesView(origin="arm/qd", name="arm q-dot [rad/s]"),
                      rrb.TimeSeriesView(origin="arm/qdd", name="arm q-ddot [rad/s^2]")]
    timings = rrb.Tabs(
        rrb.TimeSeriesView(origin="timings", name="timings"),
        rrb.TimeSeriesView(origin="metrics", name="fleet coverage" if len(names) > 1 else "coverage"),
        rrb.TimeSeriesView(origin="health", name="health"),
        *robot_tabs,
    )
    logs = rrb.TextLogView(origin="log", name="log")
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(scene, rates, timings, row_shares=[2, 1, 1]),
            rrb.Vertical(map_view, logs, row_shares=[3, 1]),
            column_shares=[1, 1],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline="sim_time", play_state="following"),
    )


class _Robot:
    """What the writer keeps of one robot between messages: its layout, trail, distance, arm drawing."""

    def __init__(self, layout: RobotLayout) -> None:
        self.layout = layout
        self.trail: list[tuple[float, float]] = []
        self.trail_dirty = False
        self.trail_last_log_ns = -(1 << 62)
        self.last_pose = (0, 0)  # (stamp, wall) of the latest odometry
        self.last_xy: tuple[float, float] | None = None
        self.distance_m = 0.0  # [m] driven, summed over odometry steps
        self.arm_redraw = ArmRedraw()
        self.last_joint_velocity: tuple[int, NDArray[np.float64]] | None = None


class _Columns:
    """Rows of one high-rate entity held for a single ``send_columns`` call at the next flush: one ``rr.log``
    per odometry or joint state message cost about 100 us each, most of the recorder's time at --speed max."""

    def __init__(self, make: Callable[[NDArray[np.float64]], Any]) -> None:
        self.make = make  # (n, k) rows -> the columns of one archetype
        self.sim_ns: list[int] = []
        self.wall_ns: list[int] = []
        self.rows: list[NDArray[np.float64]] = []

    def add(self, row: ArrayLike, sim_ns: int, wall_ns: int) -> None:
        self.rows.append(np.asarray(row, np.float64).ravel())
        self.sim_ns.append(int(sim_ns))
        self.wall_ns.append(int(wall_ns))

    def send(self, rec: rr.RecordingStream, entity: str) -> None:
        if not self.rows:
            return
        sim_ns, wall_ns, rows = self.sim_ns, self.wall_ns, self.rows
        self.sim_ns, self.wall_ns, self.rows = [], [], []  # a failure below loses this batch only
        indexes = [rr.TimeColumn("sim_time", duration=np.array(sim_ns, "timedelta64[ns]")),
                   rr.TimeColumn("wall_time", timestamp=np.array(wall_ns, "datetime64[ns]"))]
        rec.send_columns(entity, indexes=indexes, columns=self.make(np.vstack(rows)))


def _scalar_columns(rows: NDArray[np.float64]) -> Any:
    return rr.Scalars.columns(scalars=rows.ravel()).partition([rows.shape[1]] * rows.shape[0])


def _pose_columns(rows: NDArray[np.float64]) -> Any:  # rows: x, y, z, qx, qy, qz, qw
    return rr.Transform3D.columns(translation=rows[:, :3], quaternion=rows[:, 3:7])


def _arrow_columns(rows: NDArray[np.float64]) -> Any:  # rows: origin x, y, vector x, y
    return rr.Arrows2D.columns(origins=rows[:, :2], vectors=rows[:, 2:4])


class RerunWriter:
    """Writes bus messages to a streamed ``.rrd`` file. One ``log_*`` method per message type, and
    :meth:`record` to dispatch by type and key.

    ``path``: the ``.rrd`` file (its directory is created); ``run_name`` names the recording and is its
    recording id, so the parts of a run (a restarted recorder writes a new file) merge in the viewer.
    ``grid_period_s``: the grid image is re-logged at most this often [s of wall time]. ``robots``: the fleet's
    names, in order (None or one name: a one-robot recording; see the module docstring for where each is drawn).
    """

    def __init__(self, path: Path, app_id: str = "sapling", run_name: str | None = None, *,
                 grid_period_s: float = 0.5, trail_period_s: float = 1.0, robot: RobotModel | None = None,
                 live: LiveStream | None = None, robots: Sequence[str] | None = None) -> None:
        self.fleet = FleetLayout(robots)
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.run_name = run_name or self.path.parent.name
        self.grid_period_ns = int(grid_period_s * 1e9)
        self.trail_period_ns = int(trail_period_s * 1e9)
        self.robot = robot or RobotModel()
        self.grid = GridMirror()
        self.counts: dict[str, int] = {}
        self._rec = rr.RecordingStream(app_id, recording_id=self.run_name)
        self.live = live
        sinks: list[Any] = [rr.FileSink(str(self.path))]
        if live is not None:
            sinks.append(live.sink())
        # the file and the live view: one blueprint
        self._rec.set_sinks(*sinks, default_blueprint=make_blueprint(self.fleet.names))
        self._rec.set_log_time_enabled(False)  # our own wall_time timeline replaces log_time / log_tick
        self._rec.set_log_tick_enabled(False)
        self._rec.send_recording_name(self.run_name)
        self._closed = False
        self._grid_logged_version = 0
        self._grid_last_log_ns = -(1 << 62)
        self._grid_wall_ns = 0
        self._bots: dict[str, _Robot] = {}
        self._world_digest = 0
        self._wall_height = 0.0  # [m] the tallest wall's top: how tall a closed door is drawn
        self._cpu: dict[tuple[str, str], tuple[float, int]] = {}
        self._clock: tuple[int, int] | None = None
        self._series: set[str] = set()
        self._columns: dict[str, _Columns] = {}
        self._states: dict[str, str] = {}
        self._static_setup()

    # -- plumbing ---------------------------------------------------------------------------------
    def _static_setup(self) -> None:
        log = self._rec.log
        log(MAP_FRAME, rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for name in self.fleet.names or [""]:  # the announced robots are drawn from the start
            self._bot(name)

    def _bot(self, name: str | None) -> _Robot:
        """The state of robot ``name`` (None: the fleet's first), its static drawing logged the first time."""
        if name is None:
            name = self.fleet.names[0] if self.fleet.names else ""
        key = name if self.fleet.is_fleet else ""  # one robot: every namespace draws the one robot
        bot = self._bots.get(key)
        if bot is None:
            bot = self._bots[key] = _Robot(self.fleet.robot(name))
            self._setup_robot(bot.layout)
        return bot

    def _setup_robot(self, bot: RobotLayout) -> None:
        """A robot's footprint, heading, base box and the styles of its high-rate entities (static)."""
        log = self._rec.log
        mp, wd = bot.map, bot.world
        color = bot.color
        labels = {"labels": [bot.name], "show_labels": True} if bot.in_fleet else {}
        size = self.robot.base_size
        hx, hy = size[:2] / 2
        foot = [[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy], [hx, hy]]
        log(f"{mp}/robot/footprint", rr.LineStrips2D([foot], colors=[color], radii=0.02, draw_order=40, **labels),
            static=True)
        log(f"{mp}/robot/heading", rr.Arrows2D(origins=[[0.0, 0.0]], vectors=[[0.4, 0.0]], colors=[color],
                                               radii=0.025, draw_order=41), static=True)
        # Styles of the high-rate entities are logged once (static); each message then logs geometry only.
        scan = bot.rgba(170) if bot.in_fleet else _SCAN  # one red is the robot's scan; a fleet's differ
        log(f"{mp}/scan", rr.Points2D.from_fields(radii=0.03, colors=[scan], draw_order=30), static=True)
        log(f"{wd}/scan", rr.Points3D.from_fields(radii=0.02, colors=[scan]), static=True)
        log(f"{mp}/ground_truth", rr.Arrows2D.from_fields(colors=[(0, 170, 0)], radii=0.015, draw_order=40),
            static=True)
        if self.robot.fk is not None:
            log(f"{wd}/robot/arm", rr.LineStrips3D.from_fields(colors=[(60, 60, 70)], radii=0.03),
                rr.Points3D.from_fields(radii=0.04, colors=[(40, 40, 200)]), static=True)
        log(f"{wd}/robot/base", rr.Boxes3D(centers=[[0.0, 0.0, self.robot.base_clearance + size[2] / 2]],
                                           sizes=[size], colors=[color], fill_mode="solid", **labels), static=True)

    @staticmethod
    def _wall(wall_ns: int | None) -> int:
        return time.time_ns() if wall_ns is None else int(wall_ns)

    def _at(self, stamp_ns: int, wall_ns: int | None) -> int:
        """Set both timelines for the ``rr.log`` calls that follow; returns the wall time [ns]."""
        wall = self._wall(wall_ns)
        self._rec.set_time("sim_time", duration=np.timedelta64(int(stamp_ns), "ns"))
        self._rec.set_time("wall_time", timestamp=np.datetime64(wall, "ns"))
        return wall

    def _name_series(self, entity: str, names: str | list[str]) -> None:
        """Give a time series its readable line names (static), the first time it appears."""
        if entity not in self._series:
            self._series.add(entity)
            self._rec.log(entity, rr.SeriesLines(names=names), static=True)

    def _scalar(self, entity: str, value: float, label: str) -> None:
        """One time-series point."""
        self._name_series(entity, label)
        self._rec.log(entity, rr.Scalars(value))

    def _row(self, entity: str, make: Callable[[NDArray[np.float64]], Any], row: ArrayLike, sim_ns: int,
             wall_ns: int) -> None:
        """One row of a high-rate entity, sent with the others at the next flush (see :class:`_Columns`)."""
        cols = self._columns.get(entity)
        if cols is None:
            cols = self._columns[entity] = _Columns(make)
        cols.add(row, sim_ns, wall_ns)

    def _series_row(self, entity: str, values: ArrayLike, names: list[str], sim_ns: int, wall_ns: int) -> None:
        """One point of a multi-line time series, sent at the next flush."""
        self._name_series(entity, names)
        self._row(entity, _scalar_columns, values, sim_ns, wall_ns)

    def _count(self, kind: str) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + 1

    # -- dispatch ---------------------------------------------------------------------------------
    def record(self, key: str, msg: m.Message, wall_ns: int | None = None) -> bool:
        """Log ``msg`` received on ``key`` (full Zenoh key); False for a type this writer does not draw."""
        rel = relative_key(key)
        found = spec_of(key)
        spec = None if found is None else found.name
        robot = robot_of(key, found)  # None: one of the run's keys
        if isinstance(msg, m.Odometry):
            self.log_odom(msg, wall_ns, robot=robot)
        elif isinstance(msg, m.Pose2D):
            if spec == "ground_truth":
                self.log_odom(msg, wall_ns, role="ground_truth", robot=robot)
            else:
                self.log_points(m.Points(stamp_ns=msg.stamp_ns, points=np.array([[msg.x, msg.y]])), wall_ns,
                                source=rel, robot=robot)
        elif isinstance(msg, m.LaserScan):
            self.log_scan(msg, wall_ns, robot=robot)
        elif isinstance(msg, m.OccupancyGrid):
            self.log_grid(msg, wall_ns)
        elif isinstance(msg, m.GridUpdate):
            self.log_grid_update(msg, wall_ns)
        elif isinstance(msg, m.JointState):
            self.log_joint_state(msg, wall_ns, robot=robot)
        elif isinstance(msg, m.WorldInfo):
            self.log_world(msg, wall_ns)
        elif isinstance(msg, m.Path):
            self.log_path(msg, wall_ns, source=rel, robot=robot)
        elif isinstance(msg, m.Points) and spec == "movers":
            self.log_movers(msg, wall_ns)
        elif isinstance(msg, m.Points):
            self.log_points(msg, wall_ns, source=rel, robot=robot)
        elif isinstance(msg, m.TreeEdges) and spec == "doors":
            self.log_doors(msg, wall_ns)
        elif isinstance(msg, m.TreeEdges):
            self.log_tree(msg, wall_ns, source=rel, robot=robot)
        elif isinstance(msg, m.LogLine):
            self.log_log_line(msg, wall_ns)
        elif isinstance(msg, m.ServiceStats):
            self.log_stats(msg, wall_ns)
        elif isinstance(msg, m.Collision):
            self.log_collision(msg, wall_ns, robot=robot)
        elif isinstance(msg, m.Clock):
            self.log_clock(msg, wall_ns)
        elif isinstance(msg, m.BaseCommand):
            self.log_base_command(msg, wall_ns, robot=robot)
        elif isinstance(msg, m.ArmTrajectory):
            self.log_arm_trajectory(msg, wall_ns, robot=robot)
        elif isinstance(msg, m.Progress):
            self.log_progress(msg, wall_ns)
        elif isinstance(msg, m.ErrorReply):
            self._at(msg.stamp_ns, wall_ns)
            self._rec.log(_entity("log", rel), rr.TextLog(f"error reply on {rel}: {msg.reason}", level="ERROR"))
        elif isinstance(msg, m.Heartbeat | m.NavStatus | m.ArmStatus | m.RecordingStatus | m.RunState):
            self.log_state(msg, wall_ns, source=rel, robot=robot)
        elif isinstance(msg, m.PaceHold):
            self._count("pace")
        else:
            self._count("unhandled")
            return False
        return True

    # -- one method per message type -------------------------------------------------------------
    def log_scan(self, msg: m.LaserScan, wall_ns: int | None = None, *, robot: str | None = None) -> None:
        """Scan hits in world metres (2D map and 3D at the lidar height); no-return rays are left out."""
        base = self._bot(robot).layout
        self._at(msg.stamp_ns, wall_ns)
        r = np.asarray(msg.ranges, np.float64)  # (n,) REP 117: +inf no return, -inf too close
        ang = msg.sensor_yaw + msg.angle_min + np.arange(r.size) * msg.angle_increment
        ok = np.isfinite(r) & (r > 0.0)
        xy = np.column_stack([msg.sensor_x + r[ok] * np.cos(ang[ok]), msg.sensor_y + r[ok] * np.sin(ang[ok])])
        self._rec.log(f"{base.map}/scan", rr.Points2D(xy))  # style: static, see _setup_robot
        self._rec.log(f"{base.world}/scan", rr.Points3D(np.column_stack([xy, np.full(len(xy), self.robot.lidar_z)])))
        self._count("scan")

    def log_odom(self, msg: m.Odometry | m.Pose2D, wall_ns: int | None = None, *, role: str = "odom",
                 robot: str | None = None) -> None:
        """The base pose: footprint, heading arrow and trail in the map; the robot transform in 3D; in a fleet
        also the distance driven. ``role="ground_truth"`` draws only a thin arrow at ``<map>/ground_truth``.
        ``robot``: whose (None: the fleet's first robot)."""
        bot = self._bot(robot)
        base = bot.layout
        wall = self._wall(wall_ns)  # rows carry their own times (the trail sets the timelines itself)
        c, s = math.cos(msg.yaw), math.sin(msg.yaw)
        if role == "ground_truth":  # style: static, see _setup_robot
            self._row(f"{base.map}/ground_truth", _arrow_columns, [msg.x, msg.y, 0.3 * c, 0.3 * s], msg.stamp_ns,
                      wall)
            self._count("ground_truth")
            return
        # One transform per pose moves the footprint and arrow logged once (static) in the robot frame.
        pose = [msg.x, msg.y, 0.0, 0.0, 0.0, math.sin(msg.yaw / 2), math.cos(msg.yaw / 2)]  # xyz, quaternion xyzw
        self._row(f"{base.map}/robot", _pose_columns, pose, msg.stamp_ns, wall)
        self._row(f"{base.world}/robot", _pose_columns, pose, msg.stamp_ns, wall)
        if bot.last_xy is not None:
            bot.distance_m += math.hypot(msg.x - bot.last_xy[0], msg.y - bot.last_xy[1])
        bot.last_xy = (msg.x, msg.y)
        trail = bot.trail
        if not trail or math.hypot(msg.x - trail[-1][0], msg.y - trail[-1][1]) > 0.05:
            trail.append((msg.x, msg.y))
            if len(trail) > 4000:
                bot.trail = trail[::2]
            bot.trail_dirty = True
        bot.last_pose = (msg.stamp_ns, wall)
        if bot.trail_dirty and wall - bot.trail_last_log_ns >= self.trail_period_ns:
            self._log_trail(bot)
        self._count("odom")

    def _log_trail(self, bot: _Robot) -> None:
        """A robot's trail (throttled to ``trail_period_s``), and in a fleet its distance driven."""
        stamp, wall = bot.last_pose
        self._at(stamp, wall)
        base = bot.layout
        self._rec.log(f"{base.map}/trail", rr.LineStrips2D([bot.trail], colors=[base.rgba(120)],
                                                           radii=0.03 if base.in_fleet else 0.01, draw_order=25))
        if base.in_fleet:
            self._scalar(base.series_path("distance_m"), bot.distance_m, base.label("distance [m]"))
        bot.trail_dirty = False
        bot.trail_last_log_ns = wall

    def log_grid(self, msg: m.OccupancyGrid, wall_ns: int | None = None) -> None:
        """A whole grid: replaces the local copy; the image is re-logged at most every ``grid_period_s``."""
        self.grid.apply_full(msg)
        self._grid_changed(wall_ns)
        self._count("grid")

    def log_grid_update(self, msg: m.GridUpdate, wall_ns: int | None = None) -> None:
        """A grid region: applied to the local copy; the image is re-logged at most every ``grid_period_s``."""
        self.grid.apply_update(msg)
        self._grid_changed(wall_ns)
        self._count("grid_update")

    def _grid_changed(self, wall_ns: int | None) -> None:
        self._grid_wall_ns = time.time_ns() if wall_ns is None else int(wall_ns)
        if self._grid_wall_ns - self._grid_last_log_ns >= self.grid_period_ns:
            self._log_grid_image()

    def _log_grid_image(self) -> None:
        g = self.grid
        if g.version == self._grid_logged_version or g.empty:
            return
        self._at(g.stamp_ns, self._grid_wall_ns)
        # Row 0 of the grid is min y; with MAP_FRAME's y flip the image needs no flip of its own.
        place = rr.Transform3D(translation=[g.origin_x, g.origin_y, 0.0], scale=[g.resolution, g.resolution, 1.0])
        self._rec.log(f"{MAP_FRAME}/grid", place, rr.Image(g.grey(), color_model="L", draw_order=-100))
        self._scalar("metrics/known_area_m2", g.known_area_m2(), "known area [m²]")
        self._grid_logged_version = g.version
        self._grid_last_log_ns = self._grid_wall_ns

    def log_joint_state(self, msg: m.JointState, wall_ns: int | None = None, *, robot: str | None = None) -> None:
        """Joint angles as time series; the arm as a line strip through its joint frames (needs rrtcore.arm.mdh)."""
        bot = self._bot(robot)
        base = bot.layout
        wall = self._wall(wall_ns)
        t = msg.stamp_ns
        q = np.asarray(msg.position, np.float64)
        joints = range(1, len(q) + 1)
        # one entity, one series per joint
        self._series_row(base.series_path("arm/q"), q, [base.label(f"q{i}") for i in joints], t, wall)
        qd = np.asarray(msg.velocity, np.float64)
        if qd.shape == q.shape:  # q-dot, and q-ddot by finite differences (the report's Fig. 4.13)
            self._series_row(base.series_path("arm/qd"), qd, [base.label(f"qd{i}") for i in joints], t, wall)
            prev = bot.last_joint_velocity
            if prev is not None and t > prev[0] and prev[1].shape == qd.shape:
                self._series_row(base.series_path("arm/qdd"), (qd - prev[1]) / ((t - prev[0]) * 1e-9),
                                 [base.label(f"qdd{i}") for i in joints], t, wall)
            bot.last_joint_velocity = (t, qd)
        if bot.arm_redraw.due(q):
            pts = self.robot.arm_points(q)
            if pts is not None:
                self._at(t, wall)
                self._rec.log(f"{base.world}/robot/arm", rr.LineStrips3D([pts]), rr.Points3D(pts))
        self._count("joint_state")

    def log_world(self, msg: m.WorldInfo, wall_ns: int | None = None) -> None:
        """Walls as solid boxes in 3D and outlines in the map (static; re-logged only when they change)."""
        boxes = np.asarray(msg.boxes, np.float64).reshape(-1, 6)
        digest = zlib.crc32(boxes.tobytes() + msg.name.encode())
        self._count("world")
        if digest == self._world_digest:
            return
        self._world_digest = digest
        self._at(msg.stamp_ns, wall_ns)
        centers, sizes = boxes[:, :3], boxes[:, 3:]
        self._wall_height = float(np.max(centers[:, 2] + sizes[:, 2] / 2, initial=0.0))
        self._rec.log(f"{WORLD}/walls", rr.Boxes3D(centers=centers, sizes=sizes, colors=[_WALL], fill_mode="solid"),
                      static=True)
        self._rec.log(f"{MAP_FRAME}/walls", rr.Boxes2D(mins=centers[:, :2] - sizes[:, :2] / 2, sizes=sizes[:, :2],
                                                      colors=[(90, 120, 200, 160)], radii=0.01, draw_order=10),
                      static=True)
        self._rec.log("log/world", rr.TextLog(f"world {msg.name!r}: {len(boxes)} boxes", level="INFO"))

    def _drawn_as(self, robot: str | None, name: str) -> tuple[str, str, tuple[int, ...], RobotLayout | None]:
        """(2D base, 3D base, colour, robot layout) of a path, points or tree named ``name``: a fleet robot's
        draw in its colour under its subtree; the run's keys, and a one-robot recording's, as always."""
        if robot is None:
            return MAP_FRAME, WORLD, _color(name), None
        base = self._bot(robot).layout
        return base.map, base.world, (base.color if base.in_fleet else _color(name)), base

    def log_path(self, msg: m.Path, wall_ns: int | None = None, *, source: str = "", robot: str | None = None
                 ) -> None:
        """A polyline in the map and in 3D (at z = 2 cm for 2D paths); an empty path clears the old one.
        ``robot``: whose (None: one of the run's, e.g. the tour); a fleet's planned paths are drawn fainter
        than the path its robot follows."""
        self._at(msg.stamp_ns, wall_ns)
        name = source or "paths/path"
        mp, wd, color, bot = self._drawn_as(robot, name)
        pts = np.asarray(msg.points, np.float64)
        if pts.ndim != 2 or pts.shape[0] == 0:
            self._rec.log(_entity(mp, name), rr.Clear(recursive=False))
            self._rec.log(_entity(wd, name), rr.Clear(recursive=False))
            return
        radius, labels = 0.03, {"labels": [name.rsplit("/", 1)[-1]]}
        if bot is not None and bot.in_fleet:  # the robot's name on its footprint says whose: no label here
            labels = {}
            if "planned" in name:
                color, radius = bot.rgba(110), 0.05  # a wide faint band under the followed path
        self._rec.log(_entity(mp, name), rr.LineStrips2D([pts[:, :2]], colors=[color], radii=radius,
                                                         draw_order=35, **labels))
        flat = pts.shape[1] < 3 or not bool(np.any(pts[:, 2]))  # a base path lies on the floor: lift it to show
        xyz = np.column_stack([pts[:, :2], np.full(len(pts), 0.02)]) if flat else pts[:, :3]
        self._rec.log(_entity(wd, name), rr.LineStrips3D([xyz], colors=[color], radii=0.02))
        self._count("path")

    def log_points(self, msg: m.Points, wall_ns: int | None = None, *, source: str = "", robot: str | None = None
                   ) -> None:
        """Points (frontiers, goals) in the map and 3D, coloured by ``values`` when present (a fleet robot's: in
        its colour, so that each robot's frontiers and goal read as its own)."""
        self._at(msg.stamp_ns, wall_ns)
        name = source or "points/points"
        mp, wd, color, bot = self._drawn_as(robot, name)
        pts = np.asarray(msg.points, np.float64)
        if pts.ndim != 2 or pts.shape[1] < 2:
            raise ValueError(f"points on {name} must have shape (n, d >= 2); got {pts.shape}")
        values = np.asarray(msg.values, np.float64)
        in_fleet = bot is not None and bot.in_fleet
        by_value = not in_fleet and values.shape == (len(pts),) and len(pts)
        colors: Any = _value_colors(values) if by_value else [color]
        radius = 0.12 if "goal" in name else 0.06
        self._rec.log(_entity(mp, name), rr.Points2D(pts[:, :2], radii=radius, colors=colors, draw_order=45))
        flat = pts.shape[1] < 3 or not bool(np.any(pts[:, 2]))
        xyz = np.column_stack([pts[:, :2], np.full(len(pts), 0.05)]) if flat else pts[:, :3]
        self._rec.log(_entity(wd, name), rr.Points3D(xyz, radii=radius / 2, colors=colors))
        self._count("points")

    def log_tree(self, msg: m.TreeEdges, wall_ns: int | None = None, *, source: str = "", robot: str | None = None
                 ) -> None:
        """Planner tree edges as line segments in the map (and in 3D for 3D trees)."""
        self._at(msg.stamp_ns, wall_ns)
        name = source or "trees/tree"
        mp, wd, color, _ = self._drawn_as(robot, name)
        seg = np.asarray(msg.segments, np.float64)
        if seg.ndim != 3 or seg.shape[1] != 2:
            raise ValueError(f"tree edges on {name} must have shape (n, 2, d); got {seg.shape}")
        rgba = (*color[:3], 200)
        self._rec.log(_entity(mp, name), rr.LineStrips2D(seg[:, :, :2], colors=[rgba], radii=0.012,
                                                         draw_order=20))
        if seg.shape[2] >= 3:
            self._rec.log(_entity(wd, name), rr.LineStrips3D(seg[:, :, :3], colors=[rgba], radii=0.005))
        self._count("tree")

    def log_movers(self, msg: m.Points, wall_ns: int | None = None) -> None:
        """The people walking through the world (``sim/movers``, values = radii [m]): discs in the map,
        cylinders standing on the floor in 3D. An empty message clears them."""
        self._at(msg.stamp_ns, wall_ns)
        pts = np.asarray(msg.points, np.float64)  # (n, 2|3) [m]
        radii = np.asarray(msg.values, np.float64)
        if radii.shape != (len(pts),):
            radii = np.full(len(pts), 0.25)  # no radii sent: about a person's
        self._rec.log(f"{MAP_FRAME}/movers", rr.Points2D(pts[:, :2].reshape(-1, 2), radii=radii,
                                                         colors=[(*_MOVER, 170)], draw_order=44))
        centers = np.column_stack([pts[:, :2].reshape(-1, 2), np.full(len(pts), _MOVER_HEIGHT / 2)])
        self._rec.log(f"{WORLD}/movers", rr.Cylinders3D(lengths=np.full(len(pts), _MOVER_HEIGHT), radii=radii,
                                                        centers=centers, colors=[_MOVER], fill_mode="solid"))
        self._count("movers")

    def log_doors(self, msg: m.TreeEdges, wall_ns: int | None = None) -> None:
        """The doors closed now (``sim/doors``, one segment (2, 2) [m] across each doorway): thick red strips in
        the map, red slabs as tall as the walls in 3D. An empty message (every door open) clears them."""
        self._at(msg.stamp_ns, wall_ns)
        seg = np.asarray(msg.segments, np.float64)
        if seg.ndim != 3 or seg.shape[1] != 2 or seg.shape[2] < 2:
            raise ValueError(f"doors must have shape (n, 2, 2); got {seg.shape}")
        if len(seg) == 0:
            self._rec.log(f"{MAP_FRAME}/doors", rr.Clear(recursive=False))
            self._rec.log(f"{WORLD}/doors", rr.Clear(recursive=False))
            self._count("doors")
            return
        a, b = seg[:, 0, :2], seg[:, 1, :2]  # (n, 2) the doorway's ends
        self._rec.log(f"{MAP_FRAME}/doors", rr.LineStrips2D(seg[:, :, :2], colors=[_DOOR], radii=0.08,
                                                            draw_order=48))
        d = b - a
        yaw = np.arctan2(d[:, 1], d[:, 0])
        height = self._wall_height or 2.0
        centers = np.column_stack([(a + b) / 2, np.full(len(seg), height / 2)])
        sizes = np.column_stack([np.hypot(d[:, 0], d[:, 1]), np.full(len(seg), 0.08), np.full(len(seg), height)])
        quats = np.column_stack([np.zeros((len(seg), 2)), np.sin(yaw / 2), np.cos(yaw / 2)])  # xyzw about z
        self._rec.log(f"{WORLD}/doors", rr.Boxes3D(centers=centers, sizes=sizes, quaternions=quats, colors=[_DOOR],
                                                   fill_mode="solid"))
        self._count("doors")

    def log_progress(self, msg: m.Progress, wall_ns: int | None = None) -> None:
        """The run's coverage [0, 1] as a time series (``metrics/coverage``: the fleet's in a fleet recording)."""
        self._at(msg.stamp_ns, wall_ns)
        self._scalar("metrics/coverage", float(msg.coverage), "fleet coverage" if self.fleet.is_fleet else "coverage")
        self._count("progress")

    def log_log_line(self, msg: m.LogLine, wall_ns: int | None = None) -> None:
        """A readable log record at ``log/<service>``."""
        self._at(msg.stamp_ns, wall_ns)
        level = _TEXT_LEVELS.get(msg.level.lower(), "INFO")
        self._rec.log(_entity("log", msg.service or "unknown"), rr.TextLog(msg.text, level=level))
        self._count("log")

    def log_stats(self, msg: m.ServiceStats, wall_ns: int | None = None) -> None:
        """Message rates per key, timings, CPU use, rejected payloads and handler errors per service."""
        wall = self._at(msg.stamp_ns, wall_ns)
        service = msg.service or "unknown"
        part = _entity_part(service)
        for member, rates in (("in", msg.rate_in), ("out", msg.rate_out)):
            for key, hz in rates.items():
                self._scalar(_entity(f"rates/{part}/{member}", relative_key(key)), float(hz),
                             f"{service} {member} {relative_key(key)}")
        for name, ms in msg.timings_ms.items():
            self._scalar(_entity(f"timings/{part}", f"{name}_ms"), float(ms), f"{service} {name} [ms]")
        ident = (service, msg.instance)
        prev = self._cpu.get(ident)
        if prev is not None and wall > prev[1]:
            self._scalar(f"health/{part}/cpu_percent", 100.0 * (msg.cpu_s - prev[0]) / ((wall - prev[1]) / 1e9),
                         f"{service} CPU [%]")
        self._cpu[ident] = (msg.cpu_s, wall)
        self._scalar(f"health/{part}/rejected", float(sum(msg.rejected.values())), f"{service} rejected payloads")
        self._scalar(f"health/{part}/handler_errors", float(msg.handler_errors), f"{service} handler errors")
        self._count("stats")

    def log_state(self, msg: m.Message, wall_ns: int | None = None, *, source: str = "", robot: str | None = None
                  ) -> None:
        """A state message (a heartbeat, the controller's, the arm's, the recording's, the run's): a text log line
        when the state changes (heartbeats: when a service stops being ok, and when it is ok again). A fleet
        robot's lines go to ``log/<name>/<src>``, and its nav state also to the series ``fleet/<name>/nav_state``."""
        key = source or type(msg).__name__
        base = self._bot(robot).layout if robot is not None else None
        in_fleet = base is not None and base.in_fleet
        who = f"{base.name} " if in_fleet and base is not None else ""
        if isinstance(msg, m.Heartbeat):
            state, text = msg.state, f"{msg.service} is {msg.state}" + (f": {msg.reason}" if msg.reason else "")
        elif isinstance(msg, m.NavStatus):
            state, text = f"{msg.state}:{msg.path_seq}", f"{who}controller: {msg.state} ({msg.reason})"
            if in_fleet and base is not None and msg.state in _NAV_STATES:
                self._at(msg.stamp_ns, wall_ns)
                self._scalar(base.series_path("nav_state"), float(_NAV_STATES.index(msg.state)),
                             base.label("nav state"))
        elif isinstance(msg, m.ArmStatus):
            state, text = f"{msg.state}:{msg.trajectory_seq}", f"{who}arm: {msg.state}"
        elif isinstance(msg, m.RecordingStatus):
            state, text = msg.state, f"recording: {msg.state}" + (f" ({msg.reason})" if msg.reason else "")
        else:
            state, text = getattr(msg, "state", ""), f"{key}: {getattr(msg, 'state', '')}"
        log_base = base.log if in_fleet and base is not None else "log"
        ident = f"{log_base}/{key}"  # two robots' nav/status are two states
        if self._states.get(ident) != state and not (isinstance(msg, m.Heartbeat) and ident not in self._states
                                                     and state == "ok"):
            self._at(msg.stamp_ns, wall_ns)
            level = "INFO" if state in ("ok", "recording", "closed") or ":" in state else "WARN"
            self._rec.log(_entity(log_base, key.rsplit("/", 1)[-1] if isinstance(msg, m.Heartbeat) else key),
                          rr.TextLog(text, level=level))
        self._states[ident] = state
        self._count("state")

    def log_collision(self, msg: m.Collision, wall_ns: int | None = None, *, robot: str | None = None) -> None:
        """Contacts: a red mark in the map, a warning in the log, the count as a time series."""
        base = self._bot(robot).layout
        self._at(msg.stamp_ns, wall_ns)
        self._scalar(base.series_path("health/collisions"), float(msg.count), base.label("collisions"))
        if msg.count > 0:
            self._rec.log(f"{base.map}/collisions", rr.Points2D([[msg.x, msg.y]], radii=0.1, colors=[(255, 0, 0)],
                                                                draw_order=50))
            self._rec.log("log/collisions", rr.TextLog(f"{base.label('')}{msg.count} contact(s) at ({msg.x:.2f}, "
                                                       f"{msg.y:.2f}): {msg.bodies}", level="WARN"))
        self._count("collision")

    def log_clock(self, msg: m.Clock, wall_ns: int | None = None) -> None:
        """The sim's real-time factor (sim seconds per wall second, over windows of >= 1 s)."""
        wall = self._at(msg.stamp_ns, wall_ns)
        if self._clock is None or msg.stamp_ns < self._clock[0]:
            self._clock = (msg.stamp_ns, wall)
        elif wall - self._clock[1] >= 1_000_000_000:
            rtf = (msg.stamp_ns - self._clock[0]) / (wall - self._clock[1])
            self._scalar("health/sim/real_time_factor", rtf, "sim real-time factor")
            self._clock = (msg.stamp_ns, wall)
        self._count("clock")

    def log_base_command(self, msg: m.BaseCommand, wall_ns: int | None = None, *, robot: str | None = None
                         ) -> None:
        """Base velocity command [m/s, m/s, rad/s] as time series."""
        base = self._bot(robot).layout
        wall = self._wall(wall_ns)
        self._series_row(base.series_path("commands/base"), [msg.vx, msg.vy, msg.wz],
                         [base.label(n) for n in ("vx [m/s]", "vy [m/s]", "wz [rad/s]")], msg.stamp_ns, wall)
        self._count("base_command")

    def log_arm_trajectory(self, msg: m.ArmTrajectory, wall_ns: int | None = None, *, robot: str | None = None
                           ) -> None:
        """The planned tool path (forward kinematics of every waypoint) in the robot frame."""
        base = self._bot(robot).layout
        self._at(msg.stamp_ns, wall_ns)
        q = np.asarray(msg.q, np.float64)
        if q.ndim == 2 and len(q) and self.robot.fk is not None:
            tips = np.array([pts[-1] for pts in (self.robot.arm_points(row) for row in q) if pts is not None])
            self._rec.log(f"{base.world}/robot/arm_plan", rr.LineStrips3D([tips], colors=[(0, 160, 220)], radii=0.01))
        self._count("arm_trajectory")

    # -- lifecycle --------------------------------------------------------------------------------
    def flush(self, timeout_s: float = 10.0) -> None:
        """Log what throttling held back (grid image, trail) and push everything into the file."""
        if self._closed:
            return
        self._log_grid_image()
        for bot in self._bots.values():
            if bot.trail_dirty:
                self._log_trail(bot)
        for entity, cols in self._columns.items():
            cols.send(self._rec, entity)
        self._rec.flush(timeout_sec=timeout_s)

    def close(self) -> None:
        """Flush and finish the file (writes the footer); idempotent."""
        if self._closed:
            return
        self.flush()
        self._closed = True
        self._rec.disconnect()

    def __enter__(self) -> RerunWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _entity_part(text: str) -> str:
    return rr.escape_entity_path_part(text) if text else "unnamed"
