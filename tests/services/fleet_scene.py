"""A synthetic fleet run to look at: three robots exploring a two-room building, with movers and a closed door.

    python -m tests.services.fleet_scene OUT_DIR      # writes OUT_DIR/run.rrd and OUT_DIR/run-000.mcap
    /work/shared/tools/rerun-screenshot OUT_DIR/run.rrd fleet.png

What ``docs/fleet-recording.png`` shows. :func:`fleet_scene` is the bus messages in order, as the recorder would
receive them: the run's keys under ``sapling/robot0/``, each robot's under its own name.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from services.bus import Keys, wire
from services.bus import messages as m
from services.recording import RecordingSink

__all__ = ["ROBOTS", "fleet_scene", "write_scene"]

ROBOTS = ("robot0", "robot1", "robot2")
RES = 0.05  # [m] grid cell
SIZE = (12.0, 7.0)  # [m] the building, x by y
DT_NS = 100_000_000  # [ns] between odometry messages (sim and wall time)


def _walls() -> NDArray[np.float64]:
    """(n, 6) boxes (centre xyz, size xyz) [m]: the outer walls, a middle wall with two doorways, a partition."""
    w, h, t, z = SIZE[0], SIZE[1], 0.1, 1.0
    return np.array([
        [w / 2, 0.0, z / 2, w, t, z], [w / 2, h, z / 2, w, t, z],
        [0.0, h / 2, z / 2, t, h, z], [w, h / 2, z / 2, t, h, z],
        # the middle wall: open from y 3 to 4 (robot1's doorway) and from 5.5 to 6.5 (a door, closed below)
        [6.0, 1.5, z / 2, t, 3.0, z], [6.0, 4.75, z / 2, t, 1.5, z], [6.0, 6.75, z / 2, t, 0.5, z],
        [3.0, 5.75, z / 2, t, 2.5, z],  # a partition in the left room, open below y 4.5
    ])


def _trails() -> list[NDArray[np.float64]]:
    """(n, 2) [m] where each robot drove: robot0 round the left room, robot1 through the doorway, robot2 in the
    right room."""
    s = np.linspace(0.0, 1.0, 60)
    r0 = np.column_stack([1.0 + 4.0 * s, 1.0 + 1.6 * np.sin(np.pi * s)])
    r1 = np.column_stack([1.5 + 0.0 * s[:20], np.linspace(6.0, 3.5, 20)])
    r1 = np.vstack([r1, np.column_stack([np.linspace(1.5, 7.5, 40), 3.5 + 0.3 * np.sin(np.linspace(0, 3, 40))])])
    ang = np.linspace(0.0, 1.6 * np.pi, 60)
    r2 = np.column_stack([9.0 + 1.8 * np.cos(ang), 3.5 + 2.0 * np.sin(ang)])
    return [r0, r1, r2]


def _grid(walls: NDArray[np.float64], trails: list[NDArray[np.float64]]) -> NDArray[np.int8]:
    """The map so far: cells within 2.2 m of a trail known (free, or occupied on a wall), the rest unknown."""
    ny, nx = round(SIZE[1] / RES) + 1, round(SIZE[0] / RES) + 1
    ys, xs = (np.mgrid[0:ny, 0:nx] + 0.5) * RES
    known = np.zeros((ny, nx), bool)
    for trail in trails:
        for x, y in trail[::3]:
            known |= (xs - x) ** 2 + (ys - y) ** 2 < 2.2 ** 2
    wall = np.zeros((ny, nx), bool)
    for cx, cy, _, sx, sy, _ in walls:
        wall |= (np.abs(xs - cx) <= sx / 2 + RES / 2) & (np.abs(ys - cy) <= sy / 2 + RES / 2)
    grid = np.full((ny, nx), -1, np.int8)
    grid[known] = 0
    grid[known & wall] = 100
    return grid


def _scan(grid: NDArray[np.int8], x: float, y: float, n: int = 120, max_range: float = 4.0) -> NDArray[np.float32]:
    """(n,) [m] ranges of a lidar at (x, y) on the grid's walls (+inf: no return within ``max_range``)."""
    ranges = np.full(n, np.inf, np.float32)
    steps = np.arange(0.1, max_range, RES / 2)
    for i in range(n):
        a = -math.pi + i * 2 * math.pi / n
        cols = ((x + steps * math.cos(a)) / RES).astype(int)
        rows = ((y + steps * math.sin(a)) / RES).astype(int)
        inside = (rows >= 0) & (rows < grid.shape[0]) & (cols >= 0) & (cols < grid.shape[1])
        hit = np.flatnonzero(inside & (grid[rows.clip(0, grid.shape[0] - 1), cols.clip(0, grid.shape[1] - 1)] == 100))
        if hit.size:
            ranges[i] = steps[hit[0]]
    return ranges


def fleet_scene() -> list[tuple[str, m.Message]]:
    """(full key, message) in publishing order: the world, the map, three robots driving with their scans,
    paths, plans, goals and local frontiers, two movers, a closed door, the fleet's coverage."""
    keys = Keys(ROBOTS[0])
    walls, trails = _walls(), _trails()
    grid = _grid(walls, trails)
    out: list[tuple[str, m.Message]] = [
        (keys.world, m.WorldInfo(stamp_ns=1, name="two_rooms", boxes=walls)),
        (keys.map, m.OccupancyGrid(stamp_ns=2, resolution=RES, origin_x=0.0, origin_y=0.0, data=grid)),
    ]
    n = max(len(t) for t in trails)
    for j in range(n):
        t = (j + 1) * DT_NS
        out.append((keys.clock, m.Clock(stamp_ns=t)))
        for name, trail in zip(ROBOTS, trails, strict=True):
            x, y = trail[min(j, len(trail) - 1)]
            dx, dy = trail[min(j + 1, len(trail) - 1)] - trail[max(min(j, len(trail) - 1) - 1, 0)]
            out.append((keys.member(name).odom, m.Odometry(stamp_ns=t, x=float(x), y=float(y),
                                                           yaw=math.atan2(dy, dx), vx=0.3)))
    t = (n + 1) * DT_NS
    goals = [(5.2, 4.4), (10.8, 1.2), (7.2, 6.2)]
    for name, trail, (gx, gy) in zip(ROBOTS, trails, goals, strict=True):
        k = keys.member(name)
        x, y = trail[-1]
        mid = ((x + gx) / 2 + 0.4, (y + gy) / 2 - 0.3)
        out += [
            (k.scan, m.LaserScan(stamp_ns=t, angle_min=-math.pi, angle_increment=2 * math.pi / 120, sensor_x=float(x),
                                 sensor_y=float(y), ranges=_scan(grid, float(x), float(y)))),
            (k.planned, m.Path(stamp_ns=t, points=np.array([[x, y], mid, [gx, gy]]))),
            (k.path, m.Path(stamp_ns=t, points=np.array([[x, y], mid, [gx, gy]]))),
            (k.goal, m.Pose2D(stamp_ns=t, x=gx, y=gy)),
            (k.of("frontiers", "local"), m.Points(stamp_ns=t, points=np.array(
                [[gx + 0.3 * math.cos(a), gy + 0.3 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 6)]),
                values=np.linspace(0.2, 1.0, 6))),
            (k.nav_status, m.NavStatus(stamp_ns=t, state="following", path_seq=1, reason="new goal")),
            (k.joint_states, m.JointState(stamp_ns=t, position=np.array([0.0, -0.5, 1.0, 0.0, 0.6, 0.0]),
                                          velocity=np.zeros(6))),
        ]
    out += [
        (keys.movers, m.Points(stamp_ns=t, points=np.array([[4.2, 1.2], [8.3, 5.8]]), values=np.array([0.3, 0.3]))),
        (keys.doors, m.TreeEdges(stamp_ns=t, segments=np.array([[[6.0, 5.5], [6.0, 6.5]]]))),
        (keys.progress, m.Progress(stamp_ns=t, coverage=float(np.mean(grid >= 0)))),
    ]
    return out


def write_scene(out_dir: Path) -> RecordingSink:
    """Record :func:`fleet_scene` into ``out_dir`` (run.rrd and run-000.mcap), as the recorder of a three-robot
    fleet would; returns the closed sink."""
    def gate(key: str, payload: bytes, encoding: str | None, attachment: bytes | None) -> m.Message:
        return wire.decode(payload, encoding=encoding, attachment=attachment)

    with RecordingSink(out_dir, gate, robots=ROBOTS, run_name="fleet-scene") as sink:
        for seq, (key, msg) in enumerate(fleet_scene(), 1):
            payload, enc = wire.encode(msg)
            sink.submit(key, payload, enc, wire.header(seq, payload), wall_ns=1_800_000_000_000_000_000 + msg.stamp_ns)
    return sink


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.services.fleet_scene", description=__doc__.split("\n")[0])
    parser.add_argument("out", type=Path, metavar="OUT_DIR", help="where run.rrd and run-000.mcap are written")
    sink = write_scene(parser.parse_args(argv).out)
    print(f"wrote {sink.rrd_path} ({sink.counts.written} messages, {sink.counts.write_errors} write errors)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
