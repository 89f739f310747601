"""The base controller process: follows the planned path, stops when the scan shows it blocked.

    python -m services.controller [--speed 0.45] [--clearance 0.25] [--lookahead 2.0]

It follows the latest ``nav/path`` with :class:`sim.control.path_follower.PathFollower`, sends body-frame commands
on ``cmd/base`` at 20 Hz of sim time (stamped with the odometry they answer), and reports its state on
``nav/status`` whenever it changes: following, reached, or blocked (with the obstacle's position), so the
explorer can ask for a new plan. A command it computes that is not finite is never sent (it stops the base
instead, and says so): the bus already refuses non-finite inputs, this is the second line.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from sim.control.path_follower import PathFollower, PathFollowerOptions

from .bus import BusConfig, Node, add_bus_arguments
from .bus import messages as m

__all__ = ["Controller", "main"]

COMMAND_PERIOD_NS = 50_000_000  # 20 Hz of sim time


class Controller:
    """Wires a :class:`PathFollower` to the bus."""

    def __init__(self, node: Node, options: PathFollowerOptions) -> None:
        self.node = node
        self.options = options
        self.follower: PathFollower | None = None
        self.path_seq = 0
        self.state = "idle"
        self.scan_points = np.zeros((0, 2))
        self._last_cmd = -(1 << 62)
        self.refused = 0  # commands not sent because they were not finite

    def on_path(self, msg: m.Path) -> None:
        """Follow a new path; an empty one means stop here (the explorer's end of run: only the controller
        and the tour may command the base)."""
        if msg.points.shape[0] < 1:
            self.follower = None
            self.path_seq = msg.seq
            self.node.publish("cmd_base", m.BaseCommand(stamp_ns=msg.stamp_ns))
            self._report("idle", "told to stop (an empty path)")
            return
        self.follower = PathFollower(msg.points[:, :2], self.options)
        self.path_seq = msg.seq
        self._report("following", f"new path of {msg.points.shape[0]} points, {self.follower.length:.2f} m")

    def on_scan(self, msg: m.LaserScan) -> None:
        r = msg.ranges.astype(float)
        ok = np.isfinite(r) & (r > 0.0)  # REP 117: +inf no return, -inf too close
        a = msg.angle_min + msg.angle_increment * np.flatnonzero(ok) + msg.sensor_yaw
        self.scan_points = np.column_stack([msg.sensor_x + r[ok] * np.cos(a), msg.sensor_y + r[ok] * np.sin(a)])

    def on_odom(self, msg: m.Odometry) -> None:
        if msg.stamp_ns - self._last_cmd < COMMAND_PERIOD_NS:
            return
        self._last_cmd = msg.stamp_ns
        if self.follower is None or self.state in ("reached", "blocked"):
            if self.state in ("reached", "blocked") or (self.follower is None and self.path_seq):
                self.node.publish("cmd_base", m.BaseCommand(stamp_ns=msg.stamp_ns))
            return
        out = self.follower.step(msg.x, msg.y, msg.yaw, self.scan_points)
        if not all(math.isfinite(v) for v in (out.vx, out.vy, out.wz)):
            self.refused += 1
            self.node.error(f"the path follower computed a non-finite command ({out.vx}, {out.vy}, {out.wz}) at "
                            f"({msg.x:.2f}, {msg.y:.2f}); stopping instead ({self.refused} so far)")
            self.node.publish("cmd_base", m.BaseCommand(stamp_ns=msg.stamp_ns))
            return
        self.node.publish("cmd_base", m.BaseCommand(stamp_ns=msg.stamp_ns, vx=out.vx, vy=out.vy, wz=out.wz))
        if out.state != self.state:
            self._report(out.state, out.reason)

    def _report(self, state: str, reason: str) -> None:
        self.state = state
        if state != "following" or "new path" in reason:
            self.node.info(f"{state}: {reason}")
        self.node.publish("nav_status", m.NavStatus(state=state, path_seq=self.path_seq, reason=reason))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.controller", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--speed", type=float, default=0.45, help="cruise speed [m/s] (default 0.45)")
    p.add_argument("--clearance", type=float, default=0.25,
                   help="a scan point this close to the path ahead blocks it [m] (default 0.25: half the base's "
                        "width plus 5 cm)")
    p.add_argument("--lookahead", type=float, default=2.0, help="watched part of the path ahead [m] (default 2)")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    options = PathFollowerOptions(speed=args.speed, clearance=args.clearance, lookahead=args.lookahead)
    if not math.isfinite(args.speed):
        raise SystemExit("controller: --speed must be finite")
    with Node("controller", BusConfig.from_args(args), impl="pure-pursuit") as node:
        ctl = Controller(node, options)
        node.subscribe("path", m.Path, ctl.on_path)
        node.subscribe("scan", m.LaserScan, ctl.on_scan)
        node.subscribe("odom", m.Odometry, ctl.on_odom)
        node.ready()
        node.spin()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
