"""The mapper process: scans + poses in, occupancy grid out (full at a low rate, changed regions per scan).

    python -m services.mapper_service [--resolution 0.05] [--full-period 2] [--run-dir DIR] [--world NAME]

At exit it saves ``DIR/map.yaml`` + ``map.pgm`` (map_server format) and, given the world, its
accuracy against the ground truth in ``DIR/metrics/mapper.json``.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from pathlib import Path

import numpy as np

from sim.mapping import OccupancyMapper, map_accuracy
from sim.robot.constants import LIDAR_MAX_RANGE

from .bus import BusConfig, Node, add_bus_arguments, robot_names
from .bus import messages as m
from .bus.keys import KEYS
from .runinfo import write_service_metrics

__all__ = ["MapperService", "main"]


ROBOT_FILTER_RADIUS = 0.45
"""[m] in a fleet, a return this close to another robot's centre is that robot (its base's half diagonal is 0.32
m), not the building: the beam is left out of the map (the robots are not obstacles of the shared map, where
every robot would find the others' cells blocked around its own start; they see each other in their scans,
and their controllers stop for each other)."""


class MapperService:
    """Wires an :class:`OccupancyMapper` to the bus (the core has no idea there is one)."""

    def __init__(self, node: Node, mapper: OccupancyMapper, full_period_s: float) -> None:
        self.node = node
        self.robots: dict[str, tuple[float, float]] = {}  # a fleet's robots where their odometry last put them
        self.robot_returns = 0  # beams left out: they hit another robot
        self.mapper = mapper
        self.full_period_ns = int(full_period_s * 1e9)
        self._last_full_ns = -(1 << 62)
        self._angles: tuple[float, float, int, np.ndarray] | None = None
        self._lock = threading.Lock()
        self.scan_times: list[float] = []

    def _beam_angles(self, msg: m.LaserScan) -> np.ndarray:
        key = (msg.angle_min, msg.angle_increment, msg.ranges.shape[0])
        if self._angles is None or self._angles[:3] != key:
            self._angles = (*key, msg.angle_min + msg.angle_increment * np.arange(key[2]))
        return self._angles[3]

    def on_odom(self, robot: str, msg: m.Odometry) -> None:
        self.robots[robot] = (msg.x, msg.y)

    def without_robots(self, msg: m.LaserScan, angles: np.ndarray) -> np.ndarray:
        """The scan's ranges with every return near another robot of the fleet set to -inf (skipped)."""
        r = msg.ranges
        if len(self.robots) < 2:
            return r
        ok = np.isfinite(r)
        if not ok.any():
            return r
        a = angles + msg.sensor_yaw
        hits = np.column_stack([msg.sensor_x + r * np.cos(a), msg.sensor_y + r * np.sin(a)])
        others = np.array([p for p in self.robots.values()
                           if math.hypot(p[0] - msg.sensor_x, p[1] - msg.sensor_y) > ROBOT_FILTER_RADIUS])
        if others.size == 0:
            return r
        near = ok & (np.linalg.norm(hits[:, None, :] - others[None, :, :], axis=2).min(axis=1) < ROBOT_FILTER_RADIUS)
        if not near.any():
            return r
        self.robot_returns += int(near.sum())
        out = np.array(r, dtype=np.float32, copy=True)
        out[near] = -np.inf
        return out

    def on_scan(self, msg: m.LaserScan) -> None:
        with self._lock:
            t0 = time.perf_counter()
            angles = self._beam_angles(msg)
            info = self.mapper.integrate(self.without_robots(msg, angles), angles,
                                         (msg.sensor_x, msg.sensor_y, msg.sensor_yaw))  # REP 117 ranges
            self.scan_times.append(time.perf_counter() - t0)
            self.node.timing("integrate", self.scan_times[-1])
            meta = self.mapper.metadata
            if info.grew or msg.stamp_ns - self._last_full_ns >= self.full_period_ns:
                self._last_full_ns = msg.stamp_ns
                if info.grew:
                    self.node.info(f"map grew to {meta.width} x {meta.height} cells, origin {meta.origin}")
                self.node.publish("map", m.OccupancyGrid(stamp_ns=msg.stamp_ns, resolution=meta.resolution,
                                                         origin_x=meta.origin[0], origin_y=meta.origin[1],
                                                         data=self.mapper.to_ros_grid()))
            elif not info.bbox.empty:
                self.node.publish("map_update", m.GridUpdate(
                    stamp_ns=msg.stamp_ns, resolution=meta.resolution, origin_x=meta.origin[0],
                    origin_y=meta.origin[1], width=meta.width, height=meta.height, row0=info.bbox.row0,
                    col0=info.bbox.col0, data=self.mapper.region(info.bbox)))

    def on_map_request(self, _req: m.MapRequest) -> m.OccupancyGrid:
        """The whole current grid (``rpc/map``), for a service that starts late or restarts."""
        with self._lock:
            meta = self.mapper.metadata
            return m.OccupancyGrid(stamp_ns=self.node.now_ns(), resolution=meta.resolution, origin_x=meta.origin[0],
                                   origin_y=meta.origin[1], data=self.mapper.to_ros_grid())

    def finish(self, run_dir: Path | None, world: str | None) -> None:
        """Save the map and its metrics (called once, at exit)."""
        if run_dir is None:
            return
        with self._lock:
            grid = self.mapper.to_ros_grid()
            meta = self.mapper.metadata
            try:
                yaml_path, _ = self.mapper.save_map_server(run_dir / "map")
            except OSError as exc:  # a full disk: the map is in the recording; say so, never fail the stop
                self.node.error(f"cannot save the map to {run_dir / 'map.yaml'}: {exc.strerror or exc}")
                yaml_path = None
        data = {"scans": self.mapper.scans, "resolution": meta.resolution, "width": meta.width,
                "height": meta.height, "map_file": str(yaml_path) if yaml_path else None,
                "integrate_ms_median": float(np.median(self.scan_times) * 1e3) if self.scan_times else None,
                "observed_cells": int((grid >= 0).sum()), "robot_returns_left_out": self.robot_returns}
        if world:
            from sim.worlds import resolve_world

            w = resolve_world(world)
            data["map_accuracy"] = map_accuracy(grid, meta.origin, meta.resolution, w.occupied, w.origin,
                                                w.resolution)
        write_service_metrics(run_dir, "mapper", data)
        self.node.info(f"saved {yaml_path}; {data}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.mapper_service", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--resolution", type=float, default=0.05, help="cell size [m] (default 0.05)")
    p.add_argument("--size", default="30,30", metavar="W,H", help="initial grid size [m] (default 30,30)")
    p.add_argument("--full-period", type=float, default=2.0, help="sim seconds between full grids (default 2)")
    p.add_argument("--run-dir", type=Path, default=None, help="save map.yaml/map.pgm and metrics here at exit")
    p.add_argument("--world", default=None, help="world name/path, for the accuracy against ground truth")
    p.add_argument("--max-range", type=float, default=LIDAR_MAX_RANGE,
                   help=f"how far a beam with no return clears the map [m] (default {LIDAR_MAX_RANGE:g}: the lidar's "
                        "range, sim.robot.constants.LIDAR_MAX_RANGE)")
    p.add_argument("--robots", default="", metavar="NAME,NAME,...",
                   help="the fleet whose scans make the one map (default: the run's robot alone); the robots' start "
                        "poses are known to the sim, so their scans share one frame (no map merging)")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    w, h = (float(v) for v in args.size.split(","))
    with Node("mapper", BusConfig.from_args(args), impl="log-odds") as node:
        # the grid never outgrows what the bus carries (the map key's payload limit, one byte a cell)
        mapper = OccupancyMapper(resolution=args.resolution, size_m=(w, h), max_range=args.max_range,
                                 max_cells=node.limit_of(KEYS["map"]))
        service = MapperService(node, mapper, args.full_period)
        names = robot_names(args.robots, node.keys)
        for name in names:  # a fleet's scans all go into the one map
            node.subscribe(node.keys.member(name).scan, m.LaserScan, service.on_scan)
            if len(names) > 1:
                node.subscribe(node.keys.member(name).odom, m.Odometry, lambda msg, n=name: service.on_odom(n, msg))
        node.serve("map", service.on_map_request)
        node.ready()
        node.spin()
        service.finish(args.run_dir, args.world)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
