"""Repair a grid plan whose path a new obstacle blocks (Dynamic RRT in the running global planner).

A base controller that finds its path blocked (a person, another robot, a closed door) asks again; instead of
planning afresh, :func:`repair_on_grid` reuses the search of the robot's latest plan (Ferguson et al. 2006, the
same steps as the scripted experiment :func:`rrtcore.planners.plan_dynamic_rrt`, sharing its code):

1. What is kept of a successful plan (:func:`keep_plan` -> :class:`KeptPlan`): its search graph, the planner's
   living tree nodes and edges (``PlanResult.trees``, which the grid planners return, :data:`GRID_PLANNERS`), with
   the raw path's vertices as a chain of edges from its start to its end (so a planner that returned no tree, or
   the joined trees of an earlier repair, are kept the same way), and the goal it was asked for. Not the grid: the
   repair checks every kept edge against the new map, so the old map is not needed, only its resolution (a map
   rebuilt at another resolution is "very different").
2. Every kept edge is checked against the new map at the request's inflation in one batch; the blocked ones are cut.
3. The nodes still joined to the old path's end by free edges become the goal-rooted tree
   (:func:`~rrtcore.planners.dynamic_rrt.goal_rooted_tree`); a new tree is rooted where the robot is now (it has
   driven along the old path since), and the two are rejoined cheapest first
   (:func:`~rrtcore.planners.dynamic_rrt.rejoin_trees`: one free edge, a few RRT-Connect iterations, one or two
   random waypoints, RRT-Connect until they meet), within :data:`REPAIR_BUDGET` of the request's budget. Like a
   fresh grid plan, the regrowth samples around the grid wavefront's path (one Dijkstra pass, run only when the
   cheap stages failed; it also fails a repair at once when the new obstacle closed the only way).
4. The path is smoothed like :func:`~rrtcore.grid_planning.plan_on_grid`'s.

A repair that cannot be done says why (another goal, another resolution, the goal now blocked, no join within the
budget), and the caller plans afresh.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exploration.travel import travel_from_mask
from .grid import OccupancyGridChecker
from .grid_planning import GridPlan, GridPlanRequest, _nearest_unblocked, _snappable, _where, wavefront_guide
from .planners.base import Budget, as_rng, cpu_time_budgets, resolve_step
from .planners.dynamic_rrt import goal_rooted_tree, rejoin_trees, tree_edges
from .problem import Problem
from .result import PlanResult, path_length
from .smoothing import smooth_path
from .tree import Tree

__all__ = ["REPAIR_BUDGET", "REPAIR_GREEDY", "KeptPlan", "keep_plan", "repair_on_grid"]

REPAIR_BUDGET = 0.5
"""A repair may spend this fraction of the request's ``time_limit``: one that needs more is no cheaper than a
fresh plan (which the caller then makes), so a failed repair costs at most half a budget."""
REPAIR_GREEDY = 0.2
"""RRT-Connect's greedy parameter in the rejoin (:class:`~rrtcore.planners.DynamicRRTOptions`' default)."""
REPAIR_MAX_ITER = 200_000
"""Iteration budget of the rejoin (the time budget ends it first)."""


@dataclass(frozen=True, eq=False)
class KeptPlan:
    """What a repair needs of a successful grid plan (see the module docstring for why these).

    points: (n, 2) [m] the search graph's nodes; edges: (m, 2) node pairs (either direction); last: the node at
    the end of the plan's raw path (within the goal tolerance of the goal it planned to); path: (k, 2) the
    smoothed path the robot was given; goal: (2,) [m] the goal the plan was asked for; resolution [m/cell] of the
    map it was planned on; planner: the planner whose search this is (for the reply)."""

    points: NDArray[np.float64]
    edges: NDArray[np.intp]
    last: int
    path: NDArray[np.float64]
    goal: NDArray[np.float64]
    resolution: float
    planner: str

    @property
    def end(self) -> NDArray[np.float64]:
        """(2,) [m] where the plan's raw path ends."""
        return self.points[self.last]


def _graph(trees: tuple[Tree, ...], raw_path: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.intp],
                                                                              int]:
    """(points, edges, last): the trees' living nodes and edges, and the raw path as a chain of edges through
    them (a path vertex that is no tree node, like the leg into the goal ball or a bridge's waypoint, is added)."""
    pts, edges, off = [], [], 0
    for tree in trees:
        alive = np.flatnonzero(tree.alive[: tree.n])
        remap = np.full(tree.n, -1, dtype=np.intp)
        remap[alive] = off + np.arange(alive.size)
        pts.append(tree.points[alive])
        edges.append(remap[tree_edges(tree)])
        off += alive.size
    points = np.vstack(pts) if pts else np.empty((0, 2))
    chain = []
    extra = []
    for v in raw_path:
        hit = np.flatnonzero((points == v).all(axis=1)) if points.shape[0] else np.empty(0, dtype=np.intp)
        if hit.size:
            chain.append(int(hit[0]))
        else:
            chain.append(off + len(extra))
            extra.append(v)
    if extra:
        points = np.vstack([points, np.asarray(extra)])
    c = np.asarray(chain, dtype=np.intp)
    edges.append(np.column_stack([c[:-1], c[1:]]))
    return points, np.vstack(edges).astype(np.intp), int(c[-1])


def keep_plan(plan: GridPlan, request: GridPlanRequest, resolution: float) -> KeptPlan:
    """What a later repair of ``plan`` (successful, planned for ``request`` on a map of ``resolution``) needs."""
    if not plan.success:
        raise ValueError(f"keep_plan: only a successful plan can be repaired later, this one failed: {plan.error}")
    trees = plan.result.trees if plan.result is not None else ()
    points, edges, last = _graph(trees, plan.raw_path)
    return KeptPlan(points, edges, last, plan.path.copy(), np.asarray(request.goal, dtype=float).copy(),
                    float(resolution), plan.planner)


def _fail(text: str, elapsed: float) -> GridPlan:
    empty = np.empty((0, 2))
    return GridPlan(False, f"repair failed: {text}", empty, empty, float("inf"), float("inf"), elapsed)


def repair_on_grid(previous: KeptPlan, grid: ArrayLike, resolution: float, origin: ArrayLike, start: ArrayLike,
                   request: GridPlanRequest, rng: np.random.Generator | int | None = None) -> GridPlan:
    """Repair ``previous`` on the new map for a robot now at ``start`` (x, y) [m]; see the module docstring.

    ``request``: the new request (its goal must be within ``goal_snap``, or the goal tolerance, of the previous
    plan's; its inflation, budget, step, tolerance and CPU-budget rule apply). On success the :class:`GridPlan`'s
    path runs from ``start`` to the previous plan's end, ``plan_time_s`` is the whole repair's wall time [s] and
    ``result`` a ``dynamic_rrt`` :class:`PlanResult` (``repair_stage``, both trees in ``trees``, ``extra``: the
    edges cut and the nodes reused) that :func:`keep_plan` keeps for the next repair. On failure ``error`` starts
    with "repair failed:" and says why; the caller plans afresh."""
    t0 = time.perf_counter()
    goal = np.asarray(request.goal, dtype=float)
    shift = float(np.linalg.norm(goal - previous.goal))
    if shift > max(request.goal_snap, request.goal_tolerance):
        return _fail(f"the previous plan went to ({previous.goal[0]:.2f}, {previous.goal[1]:.2f}), {shift:.2f} m from "
                     f"this goal ({goal[0]:.2f}, {goal[1]:.2f})", time.perf_counter() - t0)
    if abs(resolution - previous.resolution) > 1e-9 * previous.resolution:
        return _fail(f"the map's resolution changed from {previous.resolution:g} to {resolution:g} m/cell since the "
                     "previous plan", time.perf_counter() - t0)
    checker = OccupancyGridChecker(grid, resolution, origin, inflation_radius=request.inflation,
                                   unknown_is_free=request.unknown_is_free)
    here = np.asarray(start, dtype=float).reshape(2)
    lead_in = None
    why = _where(checker, here, "start")
    if why and "inflation radius" in why:  # as plan_on_grid: leave the zone by the shortest free segment
        lead_in = _nearest_unblocked(checker, here, grid, resolution, origin)
        why = None if lead_in is not None else why
    if why:
        return _fail(why, time.perf_counter() - t0)
    end = previous.end
    snapped = False
    why = _where(checker, end, "goal")
    if why and request.goal_snap > 0 and _snappable(why):
        # as plan_on_grid: the map near the end changed (a wall seen closer); the nearest cell within goal_snap that
        # the end sees by a straight free segment is as good an end (the stack's most frequent repair failure
        # before: 37 of 64 blocked requests of a 3-robot campus run fell back to a fresh plan for it)
        moved = _nearest_unblocked(checker, end, grid, resolution, origin, reach=request.goal_snap)
        if moved is not None:  # the old end is blocked: the goal tree grows from the new one
            end, why, snapped = moved, None, True
    if why:
        return _fail(f"the previous plan's end is now blocked: {why}", time.perf_counter() - t0)
    plan_start = here if lead_in is None else lead_in
    rng = as_rng(rng)
    unreachable: list[str] = []

    def guided() -> Problem | None:
        # only when the cheap stages failed: one Dijkstra wavefront (about a fifth of a repair on the default
        # world), on the checker's own unblocked cells (the same cells, so the distance transform runs once). A goal
        # the robot can no longer reach then fails at once, not after the budget; the regrowth samples around the
        # new way
        cost = None if request.unknown_is_free else travel_from_mask(
            ~checker.blocked, resolution, origin, end, request.inflation + 2.0 * resolution)
        guide = wavefront_guide(grid, resolution, origin, plan_start, end, request.inflation, cost=cost)
        if guide is None:
            unreachable.append(f"the previous plan's end ({end[0]:.2f}, {end[1]:.2f}) cannot be reached from the "
                               f"start ({here[0]:.2f}, {here[1]:.2f}) on the new map: no known-free corridor at least "
                               f"{2 * request.inflation:g} m wide connects them")
            return None
        return Problem(checker, checker.bounds, plan_start, end, request.goal_tolerance, name="grid repair",
                       sampling_guide=guide)

    clock = cpu_time_budgets(request.wall_factor) if request.cpu_budget else contextlib.nullcontext()
    with clock:
        budget = Budget(REPAIR_MAX_ITER, REPAIR_BUDGET * request.time_limit).start()
        pts, edges = previous.points, previous.edges
        free = checker.segments_free(pts[edges[:, 0]], pts[edges[:, 1]]) if edges.shape[0] else np.empty(0, bool)
        goal_tree = goal_rooted_tree(pts, edges[free], previous.last, end, None if snapped else 0.0)
        start_tree = Tree(plan_start.copy())
        problem = Problem(checker, checker.bounds, plan_start, end, request.goal_tolerance, name="grid repair")
        step = resolve_step(request.step, problem)
        path, it, stage = rejoin_trees(start_tree, goal_tree, problem, step, REPAIR_GREEDY, rng, budget,
                                       REPAIR_MAX_ITER, regrow=guided)
    if unreachable:
        return _fail(unreachable[0], time.perf_counter() - t0)
    cut = int((~free).sum())
    if path is None:
        return _fail(f"the trees did not join within {REPAIR_BUDGET:g} x the budget ({budget.reason(it)}; {cut} of "
                     f"{edges.shape[0]} edges cut, {goal_tree.n} nodes kept)", time.perf_counter() - t0)
    smooth = smooth_path(path, checker, rng)
    raw = path
    if lead_in is not None:
        smooth, raw = np.vstack([here, smooth]), np.vstack([here, raw])
    elapsed = time.perf_counter() - t0
    note = (f"repaired ({stage}) after cutting {cut} of {edges.shape[0]} edges, reusing {goal_tree.n - 1} nodes "
            "as a goal tree")
    result = PlanResult("dynamic_rrt", True, f"solved; {note}", raw, elapsed, elapsed, it,
                        start_tree.n + goal_tree.n, replan_time_s=elapsed, final_path=raw, replan_needed=True,
                        repair_stage=stage, extra={"cut_edges": float(cut), "reused_nodes": float(goal_tree.n - 1)},
                        trees=(start_tree, goal_tree))
    return GridPlan(True, "", smooth, raw, path_length(smooth), path_length(raw), elapsed, result, previous.planner,
                    note)
