"""The ``tour`` scenario: drive the base around the world's fixed tour of waypoints, then end the run.

A world without a tour of its own (a map_server file with no ``sapling_tour``) gets one generated over its
free space (:func:`sim.worlds.tour.generate_tour`).

    python -m services.tour --world NAME [--max-sim-time S] [--run-dir DIR]

It follows the sim clock: commands are sent on odometry (sim time), and the run ends (exit 0) when
the last waypoint is reached or ``--max-sim-time`` of sim time has passed, saying which.
"""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path

import numpy as np

from sim.control import WaypointFollower

from .bus import BusConfig, Node, add_bus_arguments
from .bus import messages as m
from .runinfo import write_service_metrics

__all__ = ["main"]

COMMAND_PERIOD_NS = 50_000_000  # 20 Hz in sim time
NO_ODOM_TIMEOUT_S = 60.0  # wall time to wait for the sim's first odometry


def parse_start(text: str | None) -> tuple[float, float, float] | None:
    """``X,Y,YAW`` -> a tuple (None for empty)."""
    if not text:
        return None
    x, y, yaw = (float(v) for v in text.split(","))
    return x, y, yaw


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.tour", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--world", default="default", help="world name or map_server YAML (default: default)")
    p.add_argument("--max-sim-time", type=float, default=600.0, help="end after this much sim time [s]")
    p.add_argument("--run-dir", type=Path, default=None, help="write metrics/tour.json here")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    from sim.worlds import resolve_world
    from sim.worlds.tour import tour_or_generated

    world = resolve_world(args.world)
    tour = tour_or_generated(world)
    follower = WaypointFollower(tour)
    done = threading.Event()
    reason: list[str] = []
    failure: list[str] = []
    with Node("tour", BusConfig.from_args(args), impl="waypoints") as node:
        last_cmd = [-(1 << 62)]
        tour_points = np.asarray(tour, dtype=float)
        if not world.tour:
            node.info(f"{world.name} has no tour of its own: generated one of {len(tour)} waypoints over the free "
                      "space the start reaches")

        def on_odom(msg: m.Odometry) -> None:
            if done.is_set():
                return
            if msg.stamp_ns / 1e9 >= args.max_sim_time:
                reason.append(f"max sim time {args.max_sim_time:g} s reached at waypoint {follower.index + 1}/"
                              f"{len(tour)}")
                failure.append(f"the sim time ran out at waypoint {follower.index + 1} of {len(tour)}")
                done.set()
                return
            if msg.stamp_ns - last_cmd[0] < COMMAND_PERIOD_NS:
                return
            last_cmd[0] = msg.stamp_ns
            before = follower.index
            vx, vy, wz = follower.command(msg.x, msg.y, msg.yaw)
            node.publish("cmd_base", m.BaseCommand(stamp_ns=msg.stamp_ns, vx=vx, vy=vy, wz=wz))
            if follower.index != before and not follower.done:
                node.info(f"waypoint {before + 1}/{len(tour)} reached at sim {msg.stamp_ns / 1e9:.1f} s; "
                          f"heading for {tuple(np.round(tour[follower.index], 2).tolist())}")
                node.publish("progress", m.Progress(
                    stamp_ns=msg.stamp_ns, phase="touring", goals_reached=follower.index,
                    goals_assigned=len(tour), distance_m=follower.distance,
                    detail=f"waypoint {follower.index + 1}/{len(tour)}"))
            if follower.done:
                reason.append(f"tour complete: {len(tour)} waypoints in {msg.stamp_ns / 1e9:.1f} s of sim time")
                done.set()

        node.subscribe("odom", m.Odometry, on_odom)
        node.ready()
        node.publish("tour", m.Path(points=tour_points))
        t0 = time.monotonic()
        while not done.is_set() and not node.stopping.is_set():
            if node.now_ns() == 0 and time.monotonic() - t0 > NO_ODOM_TIMEOUT_S:
                node.error(f"no odometry from the sim within {NO_ODOM_TIMEOUT_S:g} s of wall time")
                return 1
            node.publish("tour", m.Path(points=tour_points))
            done.wait(2.0)
        if not done.is_set():
            return 0  # stopped from outside
        node.publish("cmd_base", m.BaseCommand(vx=0.0, vy=0.0, wz=0.0))
        node.info(reason[0])
        node.publish("progress", m.Progress(phase="done", goals_reached=follower.index, goals_assigned=len(tour),
                                            distance_m=follower.distance, detail=reason[0]))
        write_service_metrics(args.run_dir, "tour", {"done_reason": reason[0], "distance_m": follower.distance,
                                                     "waypoints_reached": follower.index,
                                                     "waypoints": len(tour),
                                                     "outcome": "failed" if failure else "succeeded",
                                                     "failure": failure[0] if failure else ""})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
