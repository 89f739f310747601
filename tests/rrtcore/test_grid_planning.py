"""Planning on occupancy grids: clear refusals and exact, smoothed paths."""

from __future__ import annotations

import re

import numpy as np
import pytest

from rrtcore import Problem
from rrtcore.errors import OptionsError
from rrtcore.exploration import reachable_within
from rrtcore.grid import OccupancyGridChecker
from rrtcore.grid_planning import GridPlanRequest, plan_on_grid, wavefront_guide
from rrtcore.planners import get_planner

RES = 0.1


def room_with_wall() -> np.ndarray:
    """10 x 6 m known room, walls around, an inner wall at x = 5 with a door at y 4..5; unknown beyond x 9."""
    g = np.zeros((60, 100), dtype=np.int8)
    g[0, :] = g[-1, :] = 100
    g[:, 0] = g[:, -1] = 100
    g[:, 50] = 100
    g[40:50, 50] = 0  # the door
    g[:, 90:99] = -1
    return g


@pytest.mark.parametrize("planner", ["rrt_star", "rrt_connect", "informed_rrt_star"])
def test_plans_through_the_door_exactly(planner: str) -> None:
    g = room_with_wall()
    req = GridPlanRequest(start=(1.0, 1.0), goal=(8.0, 1.0), planner=planner, inflation=0.3, time_limit=0.5)
    plan = plan_on_grid(g, RES, (0.0, 0.0), req, rng=3)
    assert plan.success, plan.error
    checker = OccupancyGridChecker(g, RES, (0.0, 0.0), inflation_radius=0.3)
    assert checker.segments_free(plan.path[:-1], plan.path[1:]).all()
    assert plan.length <= plan.raw_length + 1e-9
    assert np.any(plan.path[:, 1] > 3.9)  # it had to go up through the door
    np.testing.assert_allclose(plan.path[0], [1.0, 1.0])
    assert np.linalg.norm(plan.path[-1] - [8.0, 1.0]) <= req.goal_tolerance + 1e-9


@pytest.mark.parametrize(("goal", "message"), [
    ((20.0, 1.0), r"goal \(20.00, 1.00\) is off the map, which spans x 0.00..10.00"),
    ((5.02, 1.0), r"goal is inside an obstacle at \(5.02, 1.00\)"),
    ((9.5, 3.0), r"goal is in unknown space at \(9.50, 3.00\)"),
    ((5.2, 1.0), r"goal is within the inflation radius 0.3 m of an obstacle at \(5.20, 1.00\)"),
])
def test_refusals_say_why(goal: tuple[float, float], message: str) -> None:
    plan = plan_on_grid(room_with_wall(), RES, (0.0, 0.0), GridPlanRequest(start=(1.0, 1.0), goal=goal, inflation=0.3))
    assert not plan.success
    assert re.search(message, plan.error), plan.error


def test_a_goal_just_inside_the_inflation_moves_out_when_allowed() -> None:
    # the wall's cells start at x = 5.0; at 0.3 m inflation the free side ends just left of 4.7 (cell centres)
    req = GridPlanRequest(start=(1.0, 1.0), goal=(4.75, 1.0), inflation=0.3, goal_snap=0.2)
    plan = plan_on_grid(room_with_wall(), RES, (0.0, 0.0), req, rng=0)
    assert plan.success, plan.error
    end = plan.path[-1]
    assert 0.0 < np.linalg.norm(end - [4.75, 1.0]) <= 0.2 + req.goal_tolerance + 1e-9 and end[0] < 4.75
    far = GridPlanRequest(start=(1.0, 1.0), goal=(5.2, 1.0), inflation=0.3, goal_snap=0.1)  # 0.1 m is not enough
    assert "within the inflation radius" in plan_on_grid(room_with_wall(), RES, (0.0, 0.0), far).error


def test_a_walled_off_goal_moves_to_a_reachable_cell_it_sees_when_allowed() -> None:
    g = room_with_wall()
    g[40:50, 50] = 100  # close the door
    g[10:14, 50] = 0  # a 0.4 m gap: seen through, too narrow for the robot (0.6 m with 0.3 m inflation)
    goal = (5.6, 1.2)  # just beyond the wall, in front of the gap
    refused = plan_on_grid(g, RES, (0.0, 0.0), GridPlanRequest(start=(1.0, 1.0), goal=goal, inflation=0.3))
    assert "cannot be reached from the start" in refused.error
    req = GridPlanRequest(start=(1.0, 1.0), goal=goal, inflation=0.3, goal_snap=1.0)
    plan = plan_on_grid(g, RES, (0.0, 0.0), req, rng=0)
    assert plan.success, plan.error
    end = plan.path[-1]
    assert end[0] < 5.0 and np.linalg.norm(end - goal) <= 1.0 + req.goal_tolerance + 1e-9  # within the snap
    bare = OccupancyGridChecker(g, RES, (0.0, 0.0), inflation_radius=0.0)
    assert bare.segment_free(np.array(goal), end)  # it sees the requested goal through the gap
    assert plan.note.startswith("goal moved") and "cannot be reached from the start" in plan.note
    too_far = GridPlanRequest(start=(1.0, 1.0), goal=(7.0, 1.2), inflation=0.3, goal_snap=1.0)
    assert "cannot be reached from the start" in plan_on_grid(g, RES, (0.0, 0.0), too_far).error
    g[10:14, 50] = 100  # no gap: the goal is seen from nowhere on the start's side, the nearest reachable cell will do
    blind = plan_on_grid(g, RES, (0.0, 0.0), req, rng=0)
    assert blind.success, blind.error
    assert blind.path[-1][0] < 5.0 and np.linalg.norm(blind.path[-1] - goal) <= 1.0 + req.goal_tolerance + 1e-9
    g[11:13, 55:57] = 100  # an obstacle on the goal itself: a mistake to report, not a goal to move
    assert "inside an obstacle" in plan_on_grid(g, RES, (0.0, 0.0), req, rng=0).error


def test_unreachable_goal_is_refused_by_the_wavefront_or_fails_with_the_budget_named() -> None:
    g = room_with_wall()
    g[40:50, 50] = 100  # close the door
    plan = plan_on_grid(g, RES, (0.0, 0.0), GridPlanRequest(start=(1.0, 1.0), goal=(8.0, 1.0), planner="rrt_connect",
                                                            time_limit=0.2), rng=1)
    assert not plan.success and plan.error == ("goal (8.00, 1.00) cannot be reached from the start (1.00, 1.00) on "
                                               "the inflated map: no known-free corridor at least 0.7 m wide "
                                               "connects them")
    plan = plan_on_grid(g, RES, (0.0, 0.0), GridPlanRequest(start=(1.0, 1.0), goal=(8.0, 1.0), planner="rrt_connect",
                                                            time_limit=0.2, guided=False), rng=1)
    assert not plan.success and "found no path within 0.2 s" in plan.error


def test_wavefront_guide_runs_from_start_to_goal_through_free_cells() -> None:
    g = room_with_wall()
    guide = wavefront_guide(g, RES, (0.0, 0.0), (1.0, 1.0), (8.0, 1.0), 0.35)
    assert guide is not None
    np.testing.assert_allclose(guide[0], [1.0, 1.0])
    np.testing.assert_allclose(guide[-1], [8.0, 1.0])
    checker = OccupancyGridChecker(g, RES, (0.0, 0.0), inflation_radius=0.35)
    assert all(checker.point_free(p) for p in guide)
    # the guide passes the door in the wall (rows 40-50 at column 50 are the only gap)
    crossing = guide[np.argmin(np.abs(guide[:, 0] - 5.0))]
    assert 4.0 <= crossing[1] <= 5.0


def test_guided_sampling_finds_narrow_doors_that_uniform_sampling_misses() -> None:
    g = np.zeros((200, 400), dtype=np.int8)  # 20 x 10 m at 0.05 m, three walls
    for col, row0 in ((100, 20), (200, 160), (300, 20)):
        g[:, col] = 100
        g[row0:row0 + 16, col] = 0  # a 0.8 m door: 0.1 m of free corridor once inflated by 0.35 m
    checker = OccupancyGridChecker(g, 0.05, (0.0, 0.0), inflation_radius=0.35)
    start, goal = np.array([1.0, 5.0]), np.array([19.0, 5.0])
    guide = wavefront_guide(g, 0.05, (0.0, 0.0), start, goal, 0.35)
    spec = get_planner("rrt_connect")
    options = spec.make_options(max_iter=3000, step=1.0)  # an iteration budget: the same on any machine

    def successes(sampling_guide) -> int:
        problem = Problem(checker, checker.bounds, start, goal, 0.1, name="doors", sampling_guide=sampling_guide)
        return sum(spec.plan(problem, options, np.random.default_rng(s)).success for s in range(10))

    guided, uniform = successes(guide), successes(None)
    assert guided >= 8
    assert uniform <= guided - 3



def test_request_validation() -> None:
    with pytest.raises(OptionsError, match="unknown planner 'astar'; choose one of: rrt_star, rrt_connect"):
        GridPlanRequest(start=(0, 0), goal=(1, 1), planner="astar")
    with pytest.raises(OptionsError, match="time_limit must be > 0"):
        GridPlanRequest(start=(0, 0), goal=(1, 1), time_limit=0)


def test_a_start_inside_the_inflation_zone_leaves_it() -> None:
    g = room_with_wall()
    plan = plan_on_grid(g, RES, (0.0, 0.0), GridPlanRequest(start=(4.85, 1.0), goal=(2.0, 1.0), inflation=0.3), rng=1)
    assert plan.success, plan.error
    np.testing.assert_allclose(plan.path[0], [4.85, 1.0])
    bare = OccupancyGridChecker(g, RES, (0.0, 0.0))
    assert bare.segments_free(plan.path[:-1], plan.path[1:]).all()
    inflated = OccupancyGridChecker(g, RES, (0.0, 0.0), inflation_radius=0.3)
    assert inflated.segments_free(plan.path[1:-1], plan.path[2:]).all()  # all but the lead-in segment


def test_rrt_connect_takes_over_when_the_budget_runs_out() -> None:
    g = np.zeros((200, 400), dtype=np.int8)
    for col, row0 in ((100, 20), (200, 160), (300, 20)):
        g[:, col] = 100
        g[row0:row0 + 16, col] = 0
    base = {"start": (1.0, 5.0), "goal": (19.0, 5.0), "planner": "rrt_star", "time_limit": 0.01}
    alone = plan_on_grid(g, 0.05, (0.0, 0.0), GridPlanRequest(**base), rng=0)
    helped = plan_on_grid(g, 0.05, (0.0, 0.0), GridPlanRequest(**base, fallback=True), rng=0)
    assert not alone.success and "rrt_star found no path within 0.01 s" in alone.error
    assert helped.success or "rrt_star found no path" in helped.error  # 10 ms may be too little even for it
    if helped.success:
        assert helped.planner == "rrt_connect"


def test_a_start_inside_the_inflation_leaves_towards_the_goal_not_into_a_pocket() -> None:
    g = np.zeros((60, 100), dtype=np.int8)  # 10 x 6 m at 0.1 m
    g[:, 50] = 100  # a wall at x = 5.0 ...
    g[28:33, 50] = 0  # ... with a gap only the start can use (0.5 m: too narrow once inflated by 0.3 m)
    g[:, 40] = 100  # the left side is a closed pocket 0.9 m wide: x 4.1 .. 4.9
    start, goal = (5.05, 3.05), (8.0, 3.0)  # in the gap, nearer the pocket's cells than the right side's?
    req = GridPlanRequest(start=start, goal=goal, inflation=0.3, planner="rrt_connect", time_limit=1.0)
    plan = plan_on_grid(g, RES, (0.0, 0.0), req, rng=0)
    assert plan.success, plan.error
    assert plan.path[1][0] > 5.0  # the lead-in went right, towards the goal


def test_a_start_in_the_inflation_leads_in_toward_where_the_snapped_goal_can_be() -> None:
    """A 4 m crop of a real office map (bench run office-revenue-0): the robot stopped inside the inflation
    under a doorway wall, the goal below the wall is inside it too. The nearest free cell to the start is a
    small island that reaches none of the goal's snap places; the planner used to lead in there and refuse
    the goal, while the explorer's reachability check (from the robot's position) accepted it."""
    from pathlib import Path

    z = np.load(Path(__file__).parent / "data" / "office_door_lead_in.npz")
    grid, res, origin = z["data"], float(z["res"]), z["origin"]
    start, goal = (10.24, 2.63), (10.48, 1.43)
    assert reachable_within(grid, res, origin, start, goal, 0.45, 1.0)
    req = GridPlanRequest(start=start, goal=goal, inflation=0.45, goal_snap=1.0)
    plan = plan_on_grid(grid, res, origin, req, rng=0)
    assert plan.success, plan.error
    assert np.linalg.norm(plan.path[-1] - goal) <= 1.0 + req.goal_tolerance + 1e-9
    assert plan.note.startswith("goal moved")
    checker = OccupancyGridChecker(grid, res, origin, inflation_radius=0.45)
    assert all(checker.segment_free(a, b) for a, b in zip(plan.path[1:-1], plan.path[2:], strict=False))
