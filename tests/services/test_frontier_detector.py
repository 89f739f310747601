"""Both frontier detectors as real processes: a map and a pose in, frontier points and trees out."""

from __future__ import annotations

import itertools
import subprocess
import sys
import threading

import numpy as np
import pytest

from services.bus import Node
from services.bus import messages as m


def half_known_room() -> np.ndarray:
    """10 x 6 m at 0.1 m: walls around, known free on the left half, unknown on the right half."""
    g = np.zeros((60, 100), dtype=np.int8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 100
    g[1:-1, 50:-1] = -1
    return g


@pytest.mark.parametrize("mode", ["global", "local"])
def test_detector_publishes_frontiers_on_the_known_unknown_border(bus_pair, mode: str, matching, wait_for) -> None:
    server_cfg, client_cfg = bus_pair
    points: list[np.ndarray] = []
    trees: list[m.TreeEdges] = []
    with Node("world", server_cfg, handle_signals=False) as node:
        ready = threading.Event()
        node.subscribe_liveliness(node.keys.alive(f"frontier_{mode}"), lambda _k, present: present and ready.set())
        node.subscribe(node.keys.of("frontiers", mode), m.Points, lambda msg: points.append(msg.points))
        node.subscribe(node.keys.of("trees", mode), m.TreeEdges, trees.append)
        proc = subprocess.Popen([sys.executable, "-m", "services.frontier_detector", "--mode", mode, "--robot",
                                 client_cfg.robot, "--connect", client_cfg.connect[0], "--listen", "tcp/127.0.0.1:0",
                                 "--period", "0.1", "--tree-period", "0.1"])
        try:
            assert ready.wait(30)
            grid = half_known_room()
            assert matching(node, "map") and matching(node, "odom")
            node.publish("map", m.OccupancyGrid(resolution=0.1, data=grid))
            for k in range(1, 200):  # an odometry whenever the last one was answered (or after a while)
                before = len(points) + len(trees)
                node.publish("odom", m.Odometry(stamp_ns=k * 200_000_000, x=2.0, y=3.0))
                wait_for(lambda before=before: len(points) + len(trees) > before, timeout=0.2)
                if len(points) >= 3 and trees:
                    break
            assert points, "no frontier points were published"
            pts = np.vstack(points)
            # on the border: the first unknown column (x in [5.0, 5.1)), inside the room
            assert np.all((pts[:, 0] >= 5.0 - 1e-9) & (pts[:, 0] <= 5.1 + 1e-9)), pts
            assert np.all((pts[:, 1] > 0.1) & (pts[:, 1] < 5.9))
            assert trees and trees[-1].segments.shape[1:] == (2, 2)
        finally:
            proc.terminate()
            proc.wait(10)


@pytest.mark.slow
def test_a_large_tree_goes_out_less_often(bus_pair, wait_for, matching) -> None:
    """A tree of n edges is published every max(1, n / --tree-edges) tree periods (sim time)."""
    server_cfg, client_cfg = bus_pair
    trees: list[m.TreeEdges] = []
    with Node("world", server_cfg, handle_signals=False) as node:
        ready = threading.Event()
        node.subscribe_liveliness(node.keys.alive("frontier_global"), lambda _k, present: present and ready.set())
        node.subscribe(node.keys.of("trees", "global"), m.TreeEdges, trees.append)
        proc = subprocess.Popen([sys.executable, "-m", "services.frontier_detector", "--mode", "global", "--robot",
                                 client_cfg.robot, "--connect", client_cfg.connect[0], "--listen", "tcp/127.0.0.1:0",
                                 "--period", "0.1", "--tree-period", "0.1", "--tree-edges", "20", "--step", "0.5"])
        try:
            assert ready.wait(30)
            assert matching(node, "map") and matching(node, "odom")
            node.publish("map", m.OccupancyGrid(resolution=0.1, data=half_known_room()))
            for k in range(1, 200):  # 100 ms of sim time per odometry message
                node.publish("odom", m.Odometry(stamp_ns=k * 100_000_000, x=2.0, y=3.0))
                if k % 20 == 0:
                    wait_for(lambda k=k: bool(trees) and trees[-1].stamp_ns >= (k - 20) * 100_000_000, timeout=2.0)
            assert wait_for(lambda: len(trees) >= 3)
        finally:
            proc.terminate()
            proc.wait(10)
    sizes = [t.segments.shape[0] for t in trees]
    assert sizes[-1] > 60, sizes  # the tree outgrew 20 edges several times over
    for prev, nxt in itertools.pairwise(trees):
        gap = nxt.stamp_ns - prev.stamp_ns
        assert gap >= 100_000_000 * max(1.0, prev.segments.shape[0] / 20) - 1, (gap, prev.segments.shape[0])
