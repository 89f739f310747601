"""Repairing a grid plan when a new obstacle blocks it (rrtcore.grid_repair), and the goal-rooted tree it shares
with the scripted Dynamic RRT.

The repaired paths are checked by dense sampling against the obstacles written here (at the inflation), not only
by the checker the code used."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from rrtcore.grid import OccupancyGridChecker
from rrtcore.grid_planning import GridPlanRequest, plan_on_grid
from rrtcore.grid_repair import keep_plan, repair_on_grid
from rrtcore.planners.dynamic_rrt import goal_rooted_tree
from rrtcore.polyline import arc_lengths

RES = 0.1
INFLATION = 0.35
START, GOAL = (1.5, 3.0), (10.5, 3.0)


def corridor() -> np.ndarray:
    """12 x 6 m, walls around; between x 3 and 9 a corridor 3 m wide (y 1.5..4.5), solid above and below."""
    g = np.zeros((60, 120), dtype=np.int8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 100
    g[:15, 30:90] = 100
    g[45:, 30:90] = 100
    return g


def request(start: tuple[float, float] = START, goal: tuple[float, float] = GOAL) -> GridPlanRequest:
    return GridPlanRequest(start=start, goal=goal, inflation=INFLATION, time_limit=0.3, goal_snap=0.5)


def point_at(path: np.ndarray, s: float) -> np.ndarray:
    """The point of ``path`` at arc length s [m]."""
    cum = arc_lengths(path)
    k = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(path) - 2))
    t = (s - cum[k]) / (cum[k + 1] - cum[k])
    return path[k] + t * (path[k + 1] - path[k])


def with_box(g: np.ndarray, centre: np.ndarray, half: float) -> np.ndarray:
    out = g.copy()
    c0, r0 = (int(v) for v in np.floor((centre - half) / RES))
    c1, r1 = (int(v) for v in np.ceil((centre + half) / RES))
    out[r0:r1, c0:c1] = 100
    return out


def clear_of_box(path: np.ndarray, centre: np.ndarray, half: float, margin: float) -> bool:
    """Dense samples (1 cm) of every segment stay farther than ``margin`` from the closed box."""
    for a, b in itertools.pairwise(path):
        t = np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / 0.01) + 2))[:, None]
        p = a + t * (b - a)
        gap = np.maximum(np.abs(p - centre) - half, 0.0)
        if np.any(np.linalg.norm(gap, axis=1) <= margin):
            return False
    return True


@pytest.fixture(scope="module")
def planned():
    plan = plan_on_grid(corridor(), RES, (0.0, 0.0), request(), rng=1)
    assert plan.success, plan.error
    return plan


def test_a_blocked_corridor_path_is_repaired_from_where_the_robot_is(planned) -> None:
    kept = keep_plan(planned, request(), RES)
    assert kept.edges.shape[0] > 100  # the RRT* tree, not only the path
    length = float(arc_lengths(planned.path)[-1])
    obstacle = point_at(planned.path, 0.5 * length)  # in the middle of the corridor stretch
    robot = point_at(planned.path, 0.5 * length - 2.0)  # it drove along the path until it saw the obstacle
    new_map = with_box(corridor(), obstacle, 0.2)
    checker = OccupancyGridChecker(new_map, RES, (0.0, 0.0), inflation_radius=INFLATION)
    assert not checker.segments_free(planned.path[:-1], planned.path[1:]).all(), "the box must block the old path"
    plan = repair_on_grid(kept, new_map, RES, (0.0, 0.0), robot, request(tuple(robot)), rng=2)
    assert plan.success, plan.error
    np.testing.assert_allclose(plan.path[0], robot)
    assert np.linalg.norm(plan.path[-1] - np.array(GOAL)) <= request().goal_tolerance + 1e-9
    assert checker.segments_free(plan.path[:-1], plan.path[1:]).all()
    # independently: the path keeps the inflation from the box, less up to a cell and a half of rasterisation
    assert clear_of_box(plan.path, obstacle, 0.2, INFLATION - 1.5 * RES)
    assert plan.length <= plan.raw_length + 1e-9  # smoothed like a fresh plan
    assert plan.result is not None and plan.result.repair_stage in ("edge", "waypoint", "regrowth")
    assert plan.result.extra["reused_nodes"] > 0 and plan.result.extra["cut_edges"] > 0
    assert plan.note.startswith("repaired (")
    # the repaired plan is kept the same way and repairs again: a second box further on
    again = keep_plan(plan, request(tuple(robot)), RES)
    later = point_at(plan.path, 1.0)
    second = with_box(new_map, point_at(plan.path, 3.0), 0.2)
    replan = repair_on_grid(again, second, RES, (0.0, 0.0), later, request(tuple(later)), rng=3)
    assert replan.success, replan.error
    check2 = OccupancyGridChecker(second, RES, (0.0, 0.0), inflation_radius=INFLATION)
    assert check2.segments_free(replan.path[:-1], replan.path[1:]).all()


def test_a_plan_kept_without_its_tree_repairs_from_its_path(planned) -> None:
    bare = dataclasses.replace(planned, result=None)  # a planner that returned no tree: the path is the graph
    kept = keep_plan(bare, request(), RES)
    assert kept.edges.shape[0] == planned.raw_path.shape[0] - 1
    length = float(arc_lengths(planned.path)[-1])
    robot = point_at(planned.path, 0.5 * length - 2.0)
    new_map = with_box(corridor(), point_at(planned.path, 0.5 * length), 0.2)
    plan = repair_on_grid(kept, new_map, RES, (0.0, 0.0), robot, request(tuple(robot)), rng=4)
    assert plan.success, plan.error
    checker = OccupancyGridChecker(new_map, RES, (0.0, 0.0), inflation_radius=INFLATION)
    assert checker.segments_free(plan.path[:-1], plan.path[1:]).all()


def test_an_end_a_new_wall_puts_inside_the_inflation_moves_by_the_goal_snap(planned) -> None:
    kept = keep_plan(planned, request(), RES)
    robot = point_at(planned.path, 2.0)
    end = planned.raw_path[-1]
    near = with_box(corridor(), np.array([end[0] + 0.4, end[1]]), 0.1)  # a wall seen 0.3 m beyond the end
    checker = OccupancyGridChecker(near, RES, (0.0, 0.0), inflation_radius=INFLATION)
    assert not checker.point_free(end)  # the old end is in the new inflation
    plan = repair_on_grid(kept, near, RES, (0.0, 0.0), robot, request(tuple(robot)), rng=6)
    assert plan.success, plan.error
    assert checker.segments_free(plan.path[:-1], plan.path[1:]).all()
    assert np.linalg.norm(plan.path[-1] - end) <= request().goal_snap + 1e-9


def test_a_repair_fails_with_a_reason(planned) -> None:
    kept = keep_plan(planned, request(), RES)
    robot = point_at(planned.path, 2.0)
    blocked_goal = with_box(corridor(), np.array(GOAL), 0.3)  # something now stands on the goal
    plan = repair_on_grid(kept, blocked_goal, RES, (0.0, 0.0), robot, request(tuple(robot)), rng=5)
    assert not plan.success
    assert plan.error == "repair failed: the previous plan's end is now blocked: goal is inside an obstacle at " \
        f"({planned.raw_path[-1][0]:.2f}, {planned.raw_path[-1][1]:.2f})"
    other = repair_on_grid(kept, corridor(), RES, (0.0, 0.0), robot, request(tuple(robot), goal=(10.5, 1.0)), rng=5)
    assert not other.success and other.error.startswith("repair failed: the previous plan went to (10.50, 3.00), "
                                                         "2.00 m from this goal (10.50, 1.00)")
    shut = corridor()
    shut[15:45, 60] = 100  # a door closes across the corridor: the goal cannot be reached at all
    closed = repair_on_grid(kept, shut, RES, (0.0, 0.0), robot, request(tuple(robot)), rng=5)
    assert not closed.success and "cannot be reached from the start" in closed.error
    coarse = repair_on_grid(kept, corridor()[::2, ::2], 2 * RES, (0.0, 0.0), robot, request(tuple(robot)), rng=5)
    assert not coarse.success and "resolution changed from 0.1 to 0.2 m/cell" in coarse.error
    with pytest.raises(ValueError, match="only a successful plan"):
        keep_plan(closed, request(), RES)


def test_goal_rooted_tree_keeps_what_still_reaches_the_end() -> None:
    # a chain 0-1-2-3 (3: the path's end) with branches 1-4 and 2-5-6; the edge 1-2 is cut
    points = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [1, 1], [2, 1], [2, 2]], dtype=float)
    free = np.array([[0, 1], [2, 3], [1, 4], [2, 5], [5, 6]])
    tree = goal_rooted_tree(points, free, 3, np.array([3.5, 0.0]), 0.5)
    kept = {tuple(p) for p in tree.points.tolist()}
    assert kept == {(3.5, 0.0), (3.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 2.0)}
    np.testing.assert_allclose(tree.cost[: tree.n].max(), 0.5 + 1 + 1 + 1)  # root -> 3 -> 2 -> 5 -> 6
    assert goal_rooted_tree(points, free, 3, np.array([3.5, 0.0]), None).n == 1  # the last leg is blocked
    assert goal_rooted_tree(points, free, 3, points[3], 0.0).n == 4  # the path ends at its root
