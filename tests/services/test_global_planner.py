"""The global planner as a real process: plans on the published map, and every refusal says why."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from rrtcore.grid import OccupancyGridChecker
from services.bus import Node, RequestError
from services.bus import messages as m

from .conftest import wait_matching


def settle(node: Node, stamp_ns: int) -> None:
    """Wait until the planner has applied the map message stamped ``stamp_ns``: a request that names it waits
    for it there (PlanRequest.map_stamp_ns), and says so when it did not come."""
    for _ in range(20):
        try:
            node.request("plan", m.PlanRequest(start_x=1.0, start_y=1.0, goal_x=1.2, goal_y=1.0, time_limit=0.05,
                                               map_stamp_ns=stamp_ns), timeout_s=10)
            return
        except RequestError as exc:
            if "older than the requester's" not in str(exc) and "no map yet" not in str(exc):
                return
    raise AssertionError(f"the planner never applied the map stamped {stamp_ns}")


def room() -> np.ndarray:
    g = np.zeros((60, 100), dtype=np.int8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 100
    g[:, 50] = 100
    g[40:50, 50] = 0  # a door in the inner wall
    return g


@contextlib.contextmanager
def running_planner(bus_pair, *extra: str) -> Iterator[Node]:
    """A client node and a global planner process (``extra``: more of its arguments) on loopback."""
    server_cfg, client_cfg = bus_pair
    with Node("client", server_cfg, handle_signals=False) as node:
        ready = threading.Event()
        node.subscribe_liveliness(node.keys.alive("global_planner"), lambda _k, present: present and ready.set())
        proc = subprocess.Popen([sys.executable, "-m", "services.global_planner", "--robot", client_cfg.robot,
                                 "--connect", client_cfg.connect[0], "--listen", "tcp/127.0.0.1:0",
                                 "--time-limit", "0.5", *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
        try:
            assert ready.wait(30), "the global planner did not come up"
            assert wait_matching(node.session, node.keys.map) and wait_matching(node.session, node.keys.map_update)
            yield node
        finally:
            proc.terminate()
            proc.wait(10)


@pytest.fixture
def planner(bus_pair):
    with running_planner(bus_pair) as node:
        yield node


@pytest.mark.slow
def test_plans_and_refuses_with_reasons(planner: Node) -> None:
    req = m.PlanRequest(start_x=1.0, start_y=1.0, goal_x=8.0, goal_y=1.0)
    with pytest.raises(RequestError, match="no map yet"):
        planner.request("plan", req, timeout_s=10)
    grid = room()
    planner.publish("map", m.OccupancyGrid(stamp_ns=1_000_000_000, resolution=0.1, origin_x=0.0, origin_y=0.0,
                                           data=grid))
    settle(planner, 1_000_000_000)
    reply = planner.request("plan", req, timeout_s=10)
    assert reply.planner == "rrt_star" and reply.length <= reply.raw_length + 1e-9
    checker = OccupancyGridChecker(grid, 0.1, (0.0, 0.0), inflation_radius=0.35)
    assert checker.segments_free(reply.path[:-1], reply.path[1:]).all()
    np.testing.assert_allclose(reply.path[0], [1.0, 1.0])
    fast = planner.request("plan", m.PlanRequest(start_x=1.0, start_y=1.0, goal_x=8.0, goal_y=1.0,
                                                  planner="rrt_connect"), timeout_s=10)
    assert fast.planner == "rrt_connect" and fast.path.shape[0] >= 2
    with pytest.raises(RequestError, match=r"goal is inside an obstacle at \(5.02, 1.00\)"):
        planner.request("plan", m.PlanRequest(start_x=1.0, start_y=1.0, goal_x=5.02, goal_y=1.0))
    with pytest.raises(RequestError, match="unknown planner 'dijkstra'"):
        planner.request("plan", m.PlanRequest(goal_x=8.0, goal_y=1.0, start_x=1.0, start_y=1.0, planner="dijkstra"))
    with pytest.raises(RequestError, match=r"bad request: expected PlanRequest .*foxglove.Odometry"):
        planner.request("plan", m.Odometry())
    # a region update closing the door makes the goal unreachable
    closed = grid.copy()
    closed[40:50, 50] = 100
    planner.publish("map_update", m.GridUpdate(stamp_ns=2_000_000_000, resolution=0.1, width=100, height=60, row0=0,
                                               col0=0, data=closed))
    settle(planner, 2_000_000_000)
    with pytest.raises(RequestError, match=r"goal \(8.00, 1.00\) cannot be reached from the start \(1.00, 1.00\)"):
        planner.request("plan", m.PlanRequest(start_x=1.0, start_y=1.0, goal_x=8.0, goal_y=1.0, time_limit=0.3),
                        timeout_s=10)


@pytest.mark.slow
def test_a_request_waits_for_the_requesters_map(planner: Node) -> None:
    """PlanRequest.map_stamp_ns: the planner judges the request on a map at least as new as the explorer's."""
    grid = room()
    closed = grid.copy()
    closed[40:50, 50] = 100
    planner.publish("map", m.OccupancyGrid(stamp_ns=1_000_000_000, resolution=0.1, data=closed))
    settle(planner, 1_000_000_000)
    req = m.PlanRequest(start_x=1.0, start_y=1.0, goal_x=8.0, goal_y=1.0, time_limit=0.3)
    with pytest.raises(RequestError, match="cannot be reached"):
        planner.request("plan", req, timeout_s=10)

    def reopen() -> None:  # the update that opens the door arrives after the request
        time.sleep(0.4)
        planner.publish("map_update", m.GridUpdate(stamp_ns=2_000_000_000, resolution=0.1, width=100, height=60,
                                                   data=grid))

    threading.Thread(target=reopen, daemon=True).start()
    req.map_stamp_ns = 2_000_000_000
    reply = planner.request("plan", req, timeout_s=10)
    assert reply.path.shape[0] >= 2
    # a map that never catches up: judged on what the planner has, and the refusal says so
    planner.publish("map_update", m.GridUpdate(stamp_ns=3_000_000_000, resolution=0.1, width=100, height=60,
                                               data=closed))
    settle(planner, 3_000_000_000)
    req.map_stamp_ns = 9_000_000_000
    with pytest.raises(RequestError, match=r"cannot be reached.*older than the requester's"):
        planner.request("plan", req, timeout_s=10)


@pytest.mark.slow
def test_a_request_is_judged_on_the_requesters_map(planner: Node) -> None:
    """The planner plans on the map as of the requester's stamp, not on a scan that arrived in between."""
    grid = room()
    closed = grid.copy()
    closed[40:50, 50] = 100
    planner.publish("map", m.OccupancyGrid(stamp_ns=1_000_000_000, resolution=0.1, data=grid))
    # two keys, no order between them: had the update overtaken the whole map, the older map would have
    # replaced it on arrival and the planner would see the door open at every stamp
    settle(planner, 1_000_000_000)
    planner.publish("map_update", m.GridUpdate(stamp_ns=2_000_000_000, resolution=0.1, width=100, height=60,
                                               data=closed))
    settle(planner, 2_000_000_000)
    req = m.PlanRequest(start_x=1.0, start_y=1.0, goal_x=8.0, goal_y=1.0, time_limit=0.3,
                        map_stamp_ns=1_000_000_000)
    reply = planner.request("plan", req, timeout_s=10)  # the requester saw the door open
    assert reply.path.shape[0] >= 2
    checker = OccupancyGridChecker(grid, 0.1, (0.0, 0.0), inflation_radius=0.35)
    assert checker.segments_free(reply.path[:-1], reply.path[1:]).all()
    for stamp in (2_000_000_000, 0):  # the requester saw it shut, or did not say: the newest map
        req.map_stamp_ns = stamp
        with pytest.raises(RequestError, match="cannot be reached"):
            planner.request("plan", req, timeout_s=10)


@pytest.mark.slow
def test_a_request_may_plan_at_a_smaller_inflation(planner: Node) -> None:
    """PlanRequest.inflation: an explorer's escape from a pocket plans through a gap too narrow for the default."""
    grid = room()
    grid[40:50, 50] = 100
    grid[41:49, 50] = 0  # an 0.8 m door: 0.9 m between the jambs' cell centres, shut at 0.45 m, open at 0.30 m
    planner.publish("map", m.OccupancyGrid(stamp_ns=1_000_000_000, resolution=0.1, data=grid))
    settle(planner, 1_000_000_000)
    req = m.PlanRequest(start_x=1.0, start_y=4.5, goal_x=8.0, goal_y=4.5, time_limit=0.5)
    with pytest.raises(RequestError, match="cannot be reached"):
        planner.request("plan", req, timeout_s=10)
    req.inflation = 0.30
    reply = planner.request("plan", req, timeout_s=10)
    checker = OccupancyGridChecker(grid, 0.1, (0.0, 0.0), inflation_radius=0.30)
    assert checker.segments_free(reply.path[:-1], reply.path[1:]).all()


@pytest.mark.slow
def test_a_blocked_robot_gets_its_plan_repaired(bus_pair, tmp_path: Path, wait_for) -> None:
    """PlanRequest.repair: the robot's latest plan is repaired on the blocked map (PlanReply.repaired), a fresh
    plan is timed beside it (fresh_plan_time_s), the path shows on the robot's own key, and the counts reach
    metrics/global_planner.json at exit."""
    grid = room()
    with running_planner(bus_pair, "--run-dir", str(tmp_path)) as planner:
        shown = []
        planner.subscribe(planner.keys.member("r1").planned, m.Path, shown.append)
        planner.publish("map", m.OccupancyGrid(stamp_ns=1_000_000_000, resolution=0.1, data=grid))
        settle(planner, 1_000_000_000)
        first = planner.request("plan", m.PlanRequest(start_x=1.0, start_y=1.0, goal_x=8.0, goal_y=1.0, robot="r1"),
                                timeout_s=10)
        assert not first.repaired and first.fresh_plan_time_s == 0.0
        path = np.asarray(first.path)
        # a person steps onto the path 1.5 m ahead of where the robot has got to
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        robot, person = (np.array([np.interp(s, cum, path[:, 0]), np.interp(s, cum, path[:, 1])]) for s in (1.0, 2.5))
        blocked = grid.copy()
        c, r = (int(v) for v in person / 0.1)
        blocked[r - 2:r + 3, c - 2:c + 3] = 100
        planner.publish("map_update", m.GridUpdate(stamp_ns=2_000_000_000, resolution=0.1, width=100, height=60,
                                                   data=blocked))
        settle(planner, 2_000_000_000)
        checker = OccupancyGridChecker(blocked, 0.1, (0.0, 0.0), inflation_radius=0.45)
        assert not checker.segments_free(path[:-1], path[1:]).all(), "the person must block the first path"
        ask = m.PlanRequest(start_x=float(robot[0]), start_y=float(robot[1]), goal_x=8.0, goal_y=1.0, robot="r1",
                            repair=True, map_stamp_ns=2_000_000_000)
        reply = planner.request("plan", ask, timeout_s=20)
        assert reply.repaired and reply.fresh_plan_time_s > 0.0
        assert checker.segments_free(reply.path[:-1], reply.path[1:]).all()
        np.testing.assert_allclose(reply.path[0], robot)
        assert np.linalg.norm(reply.path[-1] - [8.0, 1.0]) <= 0.1 + 1e-9
        # another robot has no plan to repair: a fresh one, and it says so
        ask.robot = "r2"
        other = planner.request("plan", ask, timeout_s=20)
        assert not other.repaired and other.path.shape[0] >= 2
        wait_for(lambda: len(shown) >= 2, 5.0)
        assert len(shown) == 2  # r1's two plans on r1's key; r2's went to r2's
    metrics = json.loads((tmp_path / "metrics" / "global_planner.json").read_text())
    assert metrics["repair_requests"] == 2 and metrics["plan_repairs"] == 1 and metrics["repair_failures"] == 1
    assert metrics["repair_time_median_s"] > 0 and metrics["fresh_plan_time_median_s"] > 0
    # settle's probes count too (and are refused while the map has not arrived)
    assert metrics["plan_requests"] >= 4 and metrics["plan_failures"] <= metrics["plan_requests"] - 4
