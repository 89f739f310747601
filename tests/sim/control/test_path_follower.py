"""The path follower drives the real MuJoCo base along a path and stops for a new obstacle."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sim.control.path_follower import PathFollower, PathFollowerOptions, points_near_path
from sim.robot.lidar import Lidar
from sim.simulation import Simulation
from sim.worlds import resolve_world, world_spec


def test_points_near_path_against_brute_force() -> None:
    rng = np.random.default_rng(0)
    path = rng.random((6, 2)) * 10
    pts = rng.random((300, 2)) * 10
    near = points_near_path(pts, path, 0.7)
    dense = np.vstack([a + np.linspace(0, 1, 2000)[:, None] * (b - a) for a, b in itertools.pairwise(path)])
    brute = np.linalg.norm(pts[:, None, :] - dense[None], axis=2).min(axis=1) <= 0.7
    margin = np.abs(np.linalg.norm(pts[:, None, :] - dense[None], axis=2).min(axis=1) - 0.7) > 0.01
    assert np.array_equal(near[margin], brute[margin])


def test_follows_the_default_worlds_tour_as_a_path_in_mujoco() -> None:
    world = resolve_world("default")
    sim = Simulation(world_spec(world), world.start, lambda model, _idx: Lidar(model))
    path = np.vstack([np.array(world.start[:2]), np.asarray(world.tour[:12])])
    follower = PathFollower(path)
    state = None
    for _ in range(int(90 / 0.05)):
        x, y, yaw = sim.base_pose()
        state = follower.step(x, y, yaw)
        if state.state == "reached":
            break
        sim.command_base(state.vx, state.vy, state.wz)
        sim.step(int(0.05 / sim.dt))
        assert not sim.contacts(), f"collision at {sim.base_pose()}"
    assert state is not None and state.state == "reached", f"stopped at {sim.base_pose()}, progress {follower.progress}"


def test_blocked_when_a_scan_point_lies_on_the_path_ahead() -> None:
    f = PathFollower([[0.0, 0.0], [5.0, 0.0]], PathFollowerOptions(lookahead=2.0, clearance=0.3))
    assert f.step(0.0, 0.0, 0.0, np.array([[3.0, 0.1]])).state == "following"  # beyond the lookahead
    blocked = f.step(0.0, 0.0, 0.0, np.array([[1.5, 0.1], [9.0, 9.0]]))
    assert blocked.state == "blocked" and "(1.50, 0.10)" in blocked.reason
    assert f.step(0.0, 0.0, 0.0, np.array([[1.5, 1.0]])).state == "following"  # beside the path
    assert f.step(4.9, 0.0, 0.0).state == "reached"


def test_a_wall_beside_the_robot_does_not_block_a_path_leaving_it() -> None:
    f = PathFollower([[0.0, 0.0], [0.0, 3.0]], PathFollowerOptions(clearance=0.25, ignore_near=0.3))
    wall = np.column_stack([np.full(5, 0.2), np.linspace(-0.3, 0.0, 5)])  # 0.2 m to the side, where it stands
    assert f.step(0.0, 0.0, 0.0, wall).state == "following"
    ahead = np.array([[0.1, 1.0]])  # but a point further on still blocks
    assert f.step(0.0, 0.0, 0.0, np.vstack([wall, ahead])).state == "blocked"


def test_stops_before_an_obstacle_right_in_front() -> None:
    # the path-ahead check skips the first ignore_near metres (a wall the robot stands beside is not news);
    # this guard is what stops it there
    f = PathFollower([[0.0, 0.0], [3.0, 0.0]], PathFollowerOptions(ignore_near=0.6))
    wall = np.array([[0.28, -0.1], [0.28, 0.0], [0.28, 0.1]])  # 0.28 m ahead: the front is 0.25 m out
    blocked = f.step(0.0, 0.0, 0.0, wall)
    assert blocked.state == "blocked" and "within 0.04 m of the base ahead" in blocked.reason
    assert f.step(0.0, 0.0, math.pi, wall).state == "blocked"  # facing away, driving toward it: still stops
    # the box, not a circle: driving sideways, the side (0.2 m out) leads; 0.28 m off there is room left
    assert f.step(0.0, 0.0, math.pi / 2, wall).state == "following"
    assert f.step(0.0, 0.0, math.pi / 2, wall - [0.05, 0.0]).state == "blocked"  # 0.03 m from the side
    # turned 33 deg, driving along a wall 0.315 m to its left: the rear corner is 0.01 m from it (the default
    # world's bench collision); a circle of 0.30 m around the centre missed it
    along = np.column_stack([np.linspace(-1.0, -0.05, 20), np.full(20, 0.315)])  # ends beside the centre
    way = np.array([math.cos(0.59), math.sin(0.59)])  # 34 deg
    g = PathFollower([[0.0, 0.0], 3.0 * way])
    corner = g.step(0.0, 0.0, -0.57, along)
    assert corner.state == "blocked" and "of the base ahead" in corner.reason
    assert g.step(0.0, 0.0, 0.59, along).state == "following"  # facing the way it drives: the side is clear
    assert f.step(0.0, 0.0, 0.0, wall - [0.56, 0.0]).state == "following"  # behind it, driving away
    beside = np.column_stack([np.linspace(-0.5, 0.5, 21), np.full(21, 0.27)])  # a wall along the way, 0.27 m off
    assert f.step(0.0, 0.0, 0.0, beside).state == "following"
    near_end = PathFollower([[0.0, 0.0], [0.55, 0.0]], PathFollowerOptions(ignore_near=0.6))
    late = near_end.step(0.0, 0.0, 0.0, wall)  # a wall seen late next to the goal: close enough
    assert late.state == "reached" and "short of the goal" in late.reason


def test_slows_to_stop_short_of_what_is_ahead() -> None:
    """At 0.45 m/s the base needs about 0.15 m to stop: the speed falls as the box closes in on a scan point
    ahead, so that the guard's stop 0.04 m short of it holds."""
    speeds = []
    for gap in (1.0, 0.3, 0.15, 0.08):
        f = PathFollower([[0.0, 0.0], [5.0, 0.0]], PathFollowerOptions(ignore_near=2.0))
        wall = np.array([[0.25 + gap, -0.1], [0.25 + gap, 0.0], [0.25 + gap, 0.1]])
        out = f.step(0.0, 0.0, 0.0, wall)
        assert out.state == "following"
        speeds.append(out.vx)
        assert out.vx <= math.sqrt(2 * 0.8 * (gap - 0.04)) + 1e-9
    assert speeds[0] == pytest.approx(0.45) and speeds == sorted(speeds, reverse=True) and speeds[-1] < 0.26
    # a point as near but 50 deg off the way it drives closes in at cos(50 deg) of the speed: faster allowed
    off = np.array([[0.25 + 0.08 * math.cos(math.radians(50)), 0.2 + 0.08 * math.sin(math.radians(50))]])
    slanted = PathFollower([[0.0, 0.0], [5.0, 0.0]], PathFollowerOptions(ignore_near=2.0)).step(0.0, 0.0, 0.0, off)
    assert slanted.vx > speeds[-1] * 1.3
    # along a wall at the planner's inflation (0.45 m from the centre): full speed
    beside = np.column_stack([np.linspace(-0.5, 1.0, 31), np.full(31, 0.45)])
    assert PathFollower([[0.0, 0.0], [5.0, 0.0]]).step(0.0, 0.0, 0.0, beside).vx == pytest.approx(0.45)


def test_turns_first_where_there_is_room_and_not_at_all_where_there_is_not() -> None:
    f = PathFollower([[0.0, 0.0], [5.0, 0.0]])
    along = f.step(0.0, 0.0, 0.0)
    assert along.vx == pytest.approx(0.45) and abs(along.vy) < 1e-9
    back = f.step(0.0, 0.0, math.pi)  # facing away from the path, open space: turn on the spot
    assert math.hypot(back.vx, back.vy) < 1e-9 and abs(back.wz) > 1.0
    side = f.step(0.0, 0.0, math.radians(70))  # beyond turn_first: slower while it turns
    assert 0.0 < math.hypot(side.vx, side.vy) < 0.45 * 0.6 and side.wz < 0
    slight = f.step(0.0, 0.0, math.radians(30))  # within turn_first: full speed
    assert math.hypot(slight.vx, slight.vy) == pytest.approx(0.45)
    wall = np.column_stack([np.linspace(-0.3, 0.3, 13), np.full(13, 0.3)])  # 0.3 m beside: no room to turn
    tight = f.step(0.0, 0.0, math.pi, wall)
    assert tight.vx == pytest.approx(-0.45) and tight.wz == 0.0  # drives off backwards, without turning
    # 0.47 m off: half the room it needs, half the rate, and it drives off meanwhile (slowing it to turn first
    # at a crawling turn rate stalled it for the whole of an escape's time budget)
    near = f.step(0.0, 0.0, math.pi, wall + np.array([0.0, 0.17]))
    assert near.vx == pytest.approx(-0.45) and abs(near.wz) == pytest.approx(0.75, rel=0.02)
    edge = f.step(0.0, 0.0, math.pi, wall + np.array([0.0, 0.121]))  # 0.421 m: hardly any turn, still drives
    assert edge.vx == pytest.approx(-0.45) and abs(edge.wz) < 0.05
    roomy = f.step(0.0, 0.0, math.pi, wall + np.array([0.0, 0.3]))  # 0.6 m off: turns on the spot at the full rate
    assert math.hypot(roomy.vx, roomy.vy) < 1e-9 and abs(roomy.wz) == pytest.approx(1.5)


def test_bad_options() -> None:
    with pytest.raises(ValueError, match=r"PathFollowerOptions.clearance must be > 0, got 0"):
        PathFollowerOptions(clearance=0)


def _scan_points(sim: Simulation) -> np.ndarray:
    r = sim.scan().astype(float)
    ok = np.isfinite(r)
    sx, sy, syaw = sim.lidar_pose()
    a = sim.lidar.angles[ok] + syaw
    return np.column_stack([sx + r[ok] * np.cos(a), sy + r[ok] * np.sin(a)])


def _drive(sim: Simulation, follower: PathFollower, seconds: float, switch=None):
    """Run ``follower`` in the loop as the stack does: commands at 20 Hz, each applied 0.1 s late (the sim
    may run up to 0.15 s ahead of the controller), scans at 10 Hz; ``switch(x, y)`` may return a new follower
    (a new path). Returns (the last state, every contact)."""
    contacts, pending, scan, out = [], [(0.0, 0.0, 0.0)] * 2, None, None
    for k in range(round(seconds / 0.05)):
        x, y, yaw = sim.base_pose()
        if switch is not None and (new := switch(x, y)) is not None:
            follower = new
        if k % 2 == 0:
            scan = _scan_points(sim)
        out = follower.step(x, y, yaw, scan)
        pending.append((out.vx, out.vy, out.wz))
        sim.command_base(*pending.pop(0))
        for _ in range(round(0.05 / sim.dt)):
            sim.step()
            contacts += sim.contacts()
        if out.state != "following":
            break
    return out, contacts


def test_a_path_that_turns_back_in_a_doorway_does_not_swing_a_corner_into_the_jamb() -> None:
    """The office bench's one collision, replayed: the base drives south through a 1.19 m door 0.39 m from
    its west jamb; at the door a new path sends it back north-west. Turning at the full rate while it drove
    back out of the doorway swung a corner into the jamb (wall_13, whose end is at x = 21.655)."""
    world = resolve_world("office")
    sim = Simulation(world_spec(world), (22.02, 6.8, -1.26), lambda model, _idx: Lidar(model))
    follower = PathFollower([[22.02, 6.8], [22.05, 5.0], [22.1, 4.0]])
    new_path = [[22.08, 6.23], [21.86, 6.46], [18.3, 7.59], [18.15, 7.73], [17.65, 8.39]]
    switched = []

    def switch(x: float, y: float) -> PathFollower | None:
        if not switched and y <= 6.16:  # in the doorway, at cruise speed
            switched.append((x, y))
            return PathFollower([[x, y], *new_path])
        return None

    out, contacts = _drive(sim, follower, 8.0, switch)
    assert switched
    assert not contacts, contacts[0]
    assert out.state != "blocked", out.reason
    assert math.dist(sim.base_pose()[:2], new_path[2]) < 3.0  # it went on along the new path


LATE_FURNITURE = {
    # the default world's bench collisions with furniture (wall_22: 13.55-14.35 x 6.05-7.25) that the map did
    # not know of when the path was planned next to it
    "sideways to a goal": ((10.83, 7.96, -0.745), [
        [10.83, 7.96], [13.373, 5.622], [13.512, 5.594], [14.109, 5.59], [14.242, 5.621], [14.367, 5.653],
        [14.553, 5.847], [14.619, 5.942]]),
    "past its corner at cruise speed": ((14.235, 7.702, 0.857), [
        [14.235, 7.702], [14.375, 7.725], [14.522, 7.717], [14.579, 7.694], [14.801, 7.458], [14.854, 7.293],
        [14.808, 6.152], [14.754, 5.951], [14.539, 5.737], [12.884, 4.683], [12.804, 4.61], [12.651, 4.457]]),
}


@pytest.mark.parametrize("case", sorted(LATE_FURNITURE))
def test_the_base_stops_before_it_touches_furniture_seen_late(case: str) -> None:
    """Replays of the default world's bench collisions. In the first, the base drove at an angle to its
    heading, and its rear corner touched what a 0.30 m circle around the centre did not see coming (the box
    does). In the second, the guard stopped it 5 cm short of the box at 0.45 m/s, too late to stop (the speed
    limit from the gap ahead slows it first)."""
    start, path = LATE_FURNITURE[case]
    world = resolve_world("default")
    sim = Simulation(world_spec(world), start, lambda model, _idx: Lidar(model))
    out, contacts = _drive(sim, PathFollower(path), 15.0)
    assert not contacts, contacts[0]
    assert out is not None and out.state in ("reached", "blocked"), out
    assert math.dist(sim.base_pose()[:2], start[:2]) > 1.5  # it drove most of the way there
