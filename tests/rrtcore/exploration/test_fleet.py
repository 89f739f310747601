"""A fleet's lifecycles without processes: claims spread the robots, robots in each other's way yield."""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore.exploration.explorer_io import NavStatus
from rrtcore.exploration.fleet import BACK_OFF_M, MAX_YIELDS, YIELD_S, Fleet

from .test_explorer import FakePort, centre, corridor, explorer


def two_ends() -> np.ndarray:
    """The corridor with unknown at both ends (columns 0-19 and 60-99 unknown, walls around)."""
    g = corridor()
    g[1:-1, 1:20] = -1
    return g


def points() -> np.ndarray:
    return np.array([*(centre(r, 20) for r in range(10, 30, 2)), *(centre(r, 59) for r in range(10, 30, 2))])


def fleet(coordinated: bool) -> tuple[Fleet, list[FakePort]]:
    ports = [FakePort(two_ends()), FakePort(two_ends())]
    members = [explorer(p, gain_mode="area", info_radius=1.0, hysteresis_radius=0.0) for p in ports]
    members[0].set_pose(4.6, 2.0, 0.0)  # both nearer the right end
    members[1].set_pose(4.3, 2.0, 0.0)
    f = Fleet(members, ["robot0", "robot1"], coordinated)
    for m in members:
        m.add_points(points())
    return f, ports


def test_the_fleet_assigner_sends_two_robots_to_different_frontiers_and_the_baseline_does_not() -> None:
    f, _ = fleet(coordinated=True)
    f.cycle(1.0)
    g0, g1 = (m.goal for m in f.members)
    assert g0 is not None and g1 is not None
    assert g0[0] > 5.0 and g1[0] < 2.5, (g0, g1)  # right end, left end
    base, _ = fleet(coordinated=False)
    base.cycle(1.0)
    b0, b1 = (m.goal for m in base.members)
    assert b0[0] > 5.0 and b1[0] > 5.0, (b0, b1)  # both race to the nearer end


def on_their_way(a_x: float, b_x: float) -> tuple[Fleet, list[FakePort]]:
    """A coordinated fleet after its first decisions, robot0 at ``a_x`` and robot1 at ``b_x`` on y = 2 m."""
    f, ports = fleet(coordinated=True)
    f.cycle(1.0)
    f.members[0].set_pose(a_x, 2.0, 0.0)
    f.members[1].set_pose(b_x, 2.0, 0.0)
    return f, ports


def test_a_robot_stopped_by_another_waits_instead_of_replanning_then_goes_on() -> None:
    f, ports = on_their_way(3.6, 3.0)
    a, b = f.members
    requests = len(ports[0].requests)
    a.set_nav(NavStatus("blocked", a.path_seq, "an obstacle at (3.25, 2.00) is on the path ahead"))
    f.cycle(2.0)
    assert a.paused and len(ports[0].requests) == requests and not a.replanned
    assert "yielding: robot1 is in the way at (3.25, 2.00)" in ports[0].log
    sent = len(ports[0].paths)
    b.set_pose(1.5, 2.0, 0.0)  # robot1 moved on
    f.cycle(3.0)
    assert not a.paused and len(ports[0].paths) == sent + 1  # the rest of its path, from where it stands
    assert ports[0].paths[-1][0] == pytest.approx((3.6, 2.0))
    assert f.stats["yields"] == 1


def test_of_two_robots_blocking_each_other_the_later_backs_off_and_a_wait_ends_by_itself() -> None:
    f, ports = on_their_way(3.2, 2.6)
    a, b = f.members
    a.set_nav(NavStatus("blocked", a.path_seq, "an obstacle at (2.85, 2.00) is within 0.3 m of the base ahead"))
    b.set_nav(NavStatus("blocked", b.path_seq, "an obstacle at (2.95, 2.00) is within 0.3 m of the base ahead"))
    f.cycle(2.0)
    assert a.paused and b.paused and f.stats["back_offs"] == 1
    back = ports[1].paths[-1]  # robot1 came from (4.3, 2.0) heading left: it backs off to the right
    assert back[0] == pytest.approx((2.6, 2.0))
    assert back[-1] == pytest.approx((min(2.6 + BACK_OFF_M, 4.3), 2.0), abs=0.05)
    assert any(line.startswith("backing off") for line in ports[1].log)
    f.cycle(2.0 + YIELD_S + 0.5)  # nobody moved: the waits run out by themselves
    assert not a.paused and not b.paused


def test_a_robot_that_yielded_too_often_for_one_goal_handles_the_block_as_any_other() -> None:
    f, ports = on_their_way(3.6, 3.0)
    a = f.members[0]
    t = 2.0
    for _ in range(MAX_YIELDS):
        a.set_pose(3.6, 2.0, 0.0)
        a.set_nav(NavStatus("blocked", a.path_seq, "an obstacle at (3.25, 2.00) is on the path ahead"))
        f.cycle(t)
        assert a.paused
        t += YIELD_S + 0.5
        f.cycle(t)  # the wait runs out; the path is sent again
        t += 1.0
    requests = len(ports[0].requests)
    a.set_nav(NavStatus("blocked", a.path_seq, "an obstacle at (3.25, 2.00) is on the path ahead"))
    f.cycle(t)
    assert not a.paused and len(ports[0].requests) == requests + 1  # planned once more, as any block
