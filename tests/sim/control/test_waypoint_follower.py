"""The waypoint follower drives the real MuJoCo base through a tour."""

from __future__ import annotations

import numpy as np
import pytest

from sim.control import FollowerOptions, WaypointFollower
from sim.robot.model import robot_spec
from sim.simulation import Simulation


def test_follower_visits_every_waypoint_in_mujoco() -> None:
    sim = Simulation(robot_spec(), (0.0, 0.0, 0.0))
    tour = np.array([[2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 0.0]])
    follower = WaypointFollower(tour)
    visited = []
    for _ in range(60 * 50):  # 60 s of sim time at a 50 Hz control rate
        x, y, yaw = sim.base_pose()
        before = follower.index
        sim.command_base(*follower.command(x, y, yaw))
        if follower.index != before:
            visited.append(follower.index)
        if follower.done:
            break
        sim.step(10)
    assert follower.done, f"stopped at waypoint {follower.index} after {sim.time:.1f} s"
    assert visited == [1, 2, 3, 4]
    assert np.linalg.norm(np.array(sim.base_pose()[:2]) - tour[-1]) <= 0.25
    assert 7.0 <= follower.distance <= 9.0  # an 8 m square, with corner cutting inside the tolerance


def test_command_stops_when_done_and_respects_limits() -> None:
    f = WaypointFollower([[1.0, 0.0]], FollowerOptions(speed=5.0))
    vx, vy, wz = f.command(0.0, 0.0, 0.0)
    assert 0 < vx <= 0.5 and abs(vy) < 1e-12 and wz == 0.0
    assert f.command(0.9, 0.0, 0.0) == pytest.approx(f.command(0.9, 0.0, 0.0))
    assert f.command(1.0, 0.0, 0.0) == (0.0, 0.0, 0.0) and f.done


def test_bad_options() -> None:
    with pytest.raises(ValueError, match=r"FollowerOptions.speed must be > 0, got -1"):
        FollowerOptions(speed=-1)
    with pytest.raises(ValueError, match="at least one waypoint"):
        WaypointFollower(np.zeros((0, 2)))
