"""The base controller as a real process: follows a path, reports reached, stops when blocked."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from services.bus import Node
from services.bus import messages as m


@pytest.mark.slow
def test_follow_then_blocked_then_reached(bus_pair) -> None:
    server_cfg, client_cfg = bus_pair
    cmds: list[m.BaseCommand] = []
    states: list[dict] = []
    with Node("world", server_cfg, handle_signals=False) as node:
        ready = threading.Event()
        node._keep.append(node.session.liveliness().declare_subscriber(
            node.keys.alive("controller"), lambda s: ready.set(), history=True))
        node.subscribe("cmd_base", m.BaseCommand, cmds.append)
        node.subscribe("nav_status", m.JsonText, lambda msg: states.append(msg.data()))
        proc = subprocess.Popen([sys.executable, "-m", "services.controller", "--robot", client_cfg.robot,
                                 "--connect", client_cfg.connect[0], "--listen", "tcp/127.0.0.1:0"])
        try:
            assert ready.wait(30)
            time.sleep(0.3)
            node.publish("path", m.Path(kind="plan", points=np.array([[0.0, 0.0], [4.0, 0.0]])))
            t = [0]

            def odom(x: float) -> None:
                t[0] += 100_000_000
                node.publish("odom", m.Odometry(stamp_ns=t[0], x=x, y=0.0, yaw=0.0))
                time.sleep(0.05)

            for _ in range(5):
                odom(0.0)
            assert states and states[0]["state"] == "following"
            assert cmds and cmds[-1].vx > 0.1 and abs(cmds[-1].vy) < 1e-6  # drives along +x
            # an obstacle appears 1 m ahead, on the path
            node.publish("scan", m.LaserScan(angle_min=0.0, angle_increment=0.1, range_min=0.05, range_max=8.0,
                                             sensor_x=0.0, sensor_y=0.0, sensor_yaw=0.0,
                                             ranges=np.array([1.0], dtype=np.float32)))
            time.sleep(0.2)
            for _ in range(5):
                odom(0.0)
            assert states[-1]["state"] == "blocked" and "(1.00, 0.00)" in states[-1]["reason"]
            assert cmds[-1].vx == 0.0 and cmds[-1].vy == 0.0
            # a new path, the scan clear, and the robot at the goal
            node.publish("scan", m.LaserScan(range_max=8.0, ranges=np.zeros(0, dtype=np.float32)))
            node.publish("path", m.Path(kind="plan", points=np.array([[0.0, 0.0], [0.0, 3.0]])))
            time.sleep(0.2)
            for _ in range(3):
                odom(0.0)
            node.publish("odom", m.Odometry(stamp_ns=t[0] + 200_000_000, x=0.0, y=2.95, yaw=0.0))
            time.sleep(0.5)
            assert states[-1]["state"] == "reached", states
        finally:
            proc.terminate()
            proc.wait(10)
    assert json.dumps(states)  # every status is plain JSON
