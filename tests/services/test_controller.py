"""The base controller as a real process: follows a path, reports reached, stops when blocked."""

from __future__ import annotations

import subprocess
import sys
import threading

import numpy as np
import pytest

from services.bus import Node
from services.bus import messages as m


@pytest.mark.slow
def test_follow_then_blocked_then_reached(bus_pair, wait_for, matching) -> None:
    server_cfg, client_cfg = bus_pair
    cmds: list[m.BaseCommand] = []
    states: list[m.NavStatus] = []
    with Node("world", server_cfg, handle_signals=False) as node:
        ready = threading.Event()
        node.subscribe_liveliness(node.keys.alive("controller"), lambda _k, present: present and ready.set())
        node.subscribe("cmd_base", m.BaseCommand, cmds.append)
        node.subscribe("nav_status", m.NavStatus, states.append)
        proc = subprocess.Popen([sys.executable, "-m", "services.controller", "--robot", client_cfg.robot,
                                 "--connect", client_cfg.connect[0], "--listen", "tcp/127.0.0.1:0"])
        try:
            assert ready.wait(30)
            assert matching(node, "path") and matching(node, "odom") and matching(node, "scan")
            node.publish("path", m.Path(points=np.array([[0.0, 0.0], [4.0, 0.0]])))
            path_seq = [1]
            t = [0]

            def odom(x: float, y: float = 0.0) -> None:
                t[0] += 100_000_000
                n = len(cmds)
                node.publish("odom", m.Odometry(stamp_ns=t[0], x=x, y=y, yaw=0.0))
                assert wait_for(lambda: len(cmds) > n)  # the controller answers each odometry (20 Hz of sim time)

            def drive_until(state: str, x: float = 0.0, y: float = 0.0, steps: int = 50) -> bool:
                """Odometry at (x, y) until the controller reports ``state``."""
                for _ in range(steps):
                    odom(x, y)
                    if states and states[-1].state == state:
                        return True
                return False

            assert wait_for(lambda: bool(states) and states[-1].state == "following")
            for _ in range(3):
                odom(0.0)
            assert states[0].path_seq == path_seq[0]
            assert cmds[-1].vx > 0.1 and abs(cmds[-1].vy) < 1e-6  # drives along +x
            # an obstacle appears 1 m ahead, on the path: the next command after the scan stops the base
            node.publish("scan", m.LaserScan(angle_min=0.0, angle_increment=0.1, ranges=np.array([1.0], np.float32)))
            assert drive_until("blocked")
            assert "(1.00, 0.00)" in states[-1].reason
            odom(0.0)
            assert cmds[-1].vx == 0.0 and cmds[-1].vy == 0.0
            # a new path, the scan clear (no returns), and the robot at the goal
            node.publish("scan", m.LaserScan(angle_increment=0.1, ranges=np.full(3, np.inf, np.float32)))
            node.publish("path", m.Path(points=np.array([[0.0, 0.0], [0.0, 3.0]])))
            assert wait_for(lambda: states[-1].state == "following" and states[-1].path_seq == 2)
            assert drive_until("reached", 0.0, 2.95), states
        finally:
            proc.terminate()
            proc.wait(10)
