"""Plan a base path on an occupancy grid: the core of the global planner service.

Checks the request first and refuses it with a reason a person can read (start or goal off the map,
in an occupied or inflated cell, in unknown space), then plans with an rrtcore planner on an
:class:`~rrtcore.grid.OccupancyGridChecker` (exact traversal of every crossed cell), and smooths the
path (never longer, never colliding).

Before sampling it runs one Dijkstra wavefront from the goal over the inflated grid
(:func:`rrtcore.exploration.travel.travel_cost`): a goal the start cannot reach is refused at once with that reason,
and the wavefront's descent from the start becomes the planner's sampling guide
(:class:`~rrtcore.sampling.GuidedSampler`), so doors and corridors only a few cells wider than the robot
are found within the budget instead of by luck.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import OptionsError
from .exploration.travel import travel_cost
from .grid import OccupancyGridChecker
from .planners import get_planner
from .planners.base import as_rng, cpu_time_budgets
from .problem import Problem
from .result import PlanResult, path_length
from .smoothing import smooth_path

__all__ = ["GRID_PLANNERS", "GridPlan", "GridPlanRequest", "plan_on_grid", "wavefront_guide"]

#: Planners the global planner offers, with the options it uses for each (every one returns its search trees,
#: which :func:`rrtcore.grid_repair.keep_plan` keeps for a later repair).
GRID_PLANNERS: dict[str, dict[str, object]] = {
    "rrt_star": {"max_nodes": None, "keep_trees": True},  # with the request's time budget
    "rrt_connect": {"keep_trees": True},
    "informed_rrt_star": {"max_nodes": None, "keep_trees": True},
}


@dataclass(frozen=True)
class GridPlanRequest:
    """start, goal: (x, y) [m]; inflation: robot radius + margin [m]; time_limit: budget [s] (of wall time, or
    with ``cpu_budget`` of the planning thread's CPU time, capped at ``wall_factor`` x that of wall time: a
    loaded machine then buys the same work with the budget, instead of refusing plans it finds when quiet);
    step: maximum edge length [m] (None: the planner's default); goal_tolerance [m]; ``retries``: how often a
    search that ran out of budget is tried again (with a fresh random stream) before the request is refused."""

    start: tuple[float, float]
    goal: tuple[float, float]
    planner: str = "rrt_star"
    inflation: float = 0.35
    time_limit: float = 0.5
    step: float | None = 1.0
    goal_tolerance: float = 0.1
    unknown_is_free: bool = False
    guided: bool = True  # sample around the grid wavefront's path (False: uniform sampling only)
    # [m] a goal inside the inflation zone, or (guided) one the start cannot reach, moves to the nearest cell
    # this close that it sees and (guided) the start reaches; 0: refuse such goals
    goal_snap: float = 0.0
    fallback: bool = False  # when the planner's budget runs out, try rrt_connect for another budget
    cpu_budget: bool = False
    wall_factor: float = 10.0
    retries: int = 0

    def __post_init__(self) -> None:
        if self.planner not in GRID_PLANNERS:
            raise OptionsError(f"unknown planner {self.planner!r}; choose one of: {', '.join(GRID_PLANNERS)}")
        if not self.time_limit > 0:
            raise OptionsError(f"time_limit must be > 0 [s], got {self.time_limit!r}")
        if not self.inflation >= 0:
            raise OptionsError(f"inflation must be >= 0 [m], got {self.inflation!r}")
        if not self.wall_factor >= 1:
            raise OptionsError(f"wall_factor must be >= 1, got {self.wall_factor!r}")
        if not (isinstance(self.retries, int) and self.retries >= 0):
            raise OptionsError(f"retries must be a whole number >= 0, got {self.retries!r}")


@dataclass(frozen=True)
class GridPlan:
    """success: a path was found; path: (k, 2) smoothed; raw_path: as the planner returned it;
    error: why not, in words (empty on success)."""

    success: bool
    error: str
    path: NDArray[np.float64]
    raw_path: NDArray[np.float64]
    length: float
    raw_length: float
    plan_time_s: float
    result: PlanResult | None = None
    planner: str = ""  # the planner that produced the path ("rrt_connect" after a fallback)
    note: str = ""  # how the request was adapted (the goal moved by goal_snap, and why), empty if not


def _refuse(text: str) -> GridPlan:
    empty = np.empty((0, 2))
    return GridPlan(False, text, empty, empty, float("inf"), float("inf"), 0.0)


def _where(checker: OccupancyGridChecker, p: NDArray[np.float64], what: str) -> str | None:
    """Why point p cannot be a start/goal, or None when it can."""
    x, y = (float(v) for v in p)
    (xlo, xhi), (ylo, yhi) = checker.bounds.tolist()
    if not (xlo <= x <= xhi and ylo <= y <= yhi):
        return (f"{what} ({x:.2f}, {y:.2f}) is off the map, which spans x {xlo:.2f}..{xhi:.2f}, "
                f"y {ylo:.2f}..{yhi:.2f}")
    r, c = (int(v) for v in checker.cell_of(p[None])[0])
    value = int(checker.grid[r, c])
    if value >= checker.occupied_threshold:
        return f"{what} is inside an obstacle at ({x:.2f}, {y:.2f})"
    if value == -1 and not checker.unknown_is_free:
        return f"{what} is in unknown space at ({x:.2f}, {y:.2f})"
    if checker.blocked[r, c]:
        return (f"{what} is within the inflation radius {checker.inflation_radius:g} m of an obstacle at "
                f"({x:.2f}, {y:.2f})")
    return None


def _snappable(why: str) -> bool:
    """Whether a goal refused for ``why`` may be moved by the goal snap (not off the map, not in an obstacle)."""
    return "inflation radius" in why or "unknown space" in why


def plan_on_grid(grid: ArrayLike, resolution: float, origin: ArrayLike, request: GridPlanRequest,
                 rng: np.random.Generator | int | None = None) -> GridPlan:
    """Plan ``request`` on the grid; a refused or failed request comes back with ``error`` set."""
    checker = OccupancyGridChecker(grid, resolution, origin, inflation_radius=request.inflation,
                                   unknown_is_free=request.unknown_is_free)
    start = np.asarray(request.start, dtype=float)
    goal = np.asarray(request.goal, dtype=float)
    lead_in = None
    goal_cost = None  # (rows, cols) Dijkstra distance to the goal [m], computed once when needed
    why = _where(checker, start, "start")
    if why and "inflation radius" in why:
        # a robot that ended up inside the inflation zone (it is free, just close to a wall) leaves it along
        # the shortest free straight segment to the nearest cell outside the zone, as costmaps allow; with
        # the guide, the nearest such cell from which the goal can be reached (the nearest one may be a
        # pocket between furniture, which left the explorer with no reachable goal at all)
        reach_goal = None
        goal_why = _where(checker, goal, "goal")
        if request.guided and goal_why is None:
            goal_cost = travel_cost(grid, resolution, origin, goal, request.inflation)
            reach_goal = np.isfinite(goal_cost)
        elif request.guided and request.goal_snap > 0 and _snappable(goal_why):
            # the goal will move up to goal_snap: lead in toward a cell from which one of its places is
            # reached (the nearest free cell may be on the far side of a wall from all of them)
            reach_goal = np.isfinite(travel_cost(grid, resolution, origin, goal, request.inflation,
                                                 escape_radius=request.goal_snap))
        lead_in = _nearest_unblocked(checker, start, grid, resolution, origin, accept=reach_goal)
        if lead_in is None and reach_goal is not None:
            lead_in = _nearest_unblocked(checker, start, grid, resolution, origin)
        if lead_in is not None:
            why = None
    if why:
        return _refuse(why)
    plan_start = start if lead_in is None else lead_in
    why = _where(checker, goal, "goal")
    # a goal off the map or inside an obstacle is a mistake to report, not a place to move from
    snappable = request.goal_snap > 0 and (why is None or _snappable(why))
    asked = goal
    guide = None
    if request.guided and why is None:
        guide = wavefront_guide(grid, resolution, origin, plan_start, goal, request.inflation, cost=goal_cost)
        if guide is None:
            why = (f"goal ({goal[0]:.2f}, {goal[1]:.2f}) cannot be reached from the start "
                   f"({start[0]:.2f}, {start[1]:.2f}) on the inflated map: no known-free corridor at "
                   f"least {2 * request.inflation:g} m wide connects them")
    moved_why = ""
    if why and snappable:
        # the map near the goal changed since it was chosen (a wall seen closer, a gap seen to be narrower
        # than the robot): the nearest cell within goal_snap that the goal sees by a
        # straight free segment, and, with the guide, that the start can reach, is as good a goal; failing
        # that, the nearest such cell the start reaches (the goal's frontier is then seen from closer by)
        from_start = None  # (rows, cols) Dijkstra distance from the start [m]
        accept = None
        if request.guided:
            from_start = travel_cost(grid, resolution, origin, plan_start, request.inflation)
            accept = np.isfinite(from_start)
        moved = _nearest_unblocked(checker, goal, grid, resolution, origin, reach=request.goal_snap, accept=accept)
        if moved is None and accept is not None:
            moved = _nearest_unblocked(checker, goal, grid, resolution, origin, reach=request.goal_snap,
                                       accept=accept, see=False)
        if moved is not None:
            moved_why = why
            goal, why = moved, None
            if from_start is not None:  # the same grid graph both ways: descend from the goal, then reverse
                back = wavefront_guide(grid, resolution, origin, goal, plan_start, request.inflation, cost=from_start)
                guide = None if back is None else back[::-1].copy()
    if why or (request.guided and guide is None):
        return _refuse(why or f"goal ({goal[0]:.2f}, {goal[1]:.2f}) cannot be reached from the start")
    problem = Problem(checker, checker.bounds, plan_start, goal, request.goal_tolerance, name="grid",
                      sampling_guide=guide)
    spec = get_planner(request.planner)
    options = {**GRID_PLANNERS[request.planner], "time_limit": request.time_limit}
    if request.step is not None:
        options["step"] = request.step
    rng = as_rng(rng)
    used = request.planner
    clock = cpu_time_budgets(request.wall_factor) if request.cpu_budget else contextlib.nullcontext()
    with clock:
        for _attempt in range(1 + request.retries):
            result = spec.plan(problem, spec.make_options(**options), rng)
            if not result.success and request.fallback and request.planner != "rrt_connect":
                # the budget ran out (a long way through many doors): RRT-Connect finds a first path far sooner;
                # the reply still says which planner produced the path
                fallback = get_planner("rrt_connect")
                second = fallback.plan(problem, fallback.make_options(
                    time_limit=request.time_limit, **GRID_PLANNERS["rrt_connect"],
                    **({"step": request.step} if request.step else {})), rng)
                if second.success:
                    result, used = second, "rrt_connect"
            if result.success:
                break
    if not result.success:
        budget = f"{request.time_limit:g} s" + (" of CPU time" if request.cpu_budget else "")
        tries = f", {1 + request.retries} tries" if request.retries else ""
        return GridPlan(False, f"{request.planner} found no path within {budget}{tries} "
                        f"({result.message}; {result.nodes} nodes)", np.empty((0, 2)), np.empty((0, 2)),
                        float("inf"), float("inf"), result.elapsed_s, result)
    smooth = smooth_path(result.path, checker, rng)
    raw = result.path
    if lead_in is not None:
        smooth, raw = np.vstack([start, smooth]), np.vstack([start, raw])
    note = ""
    if moved_why:
        note = (f"goal moved {float(np.linalg.norm(goal - asked)):.2f} m from ({asked[0]:.2f}, {asked[1]:.2f}) to "
                f"({goal[0]:.2f}, {goal[1]:.2f}): {moved_why}")
    return GridPlan(True, "", smooth, raw, path_length(smooth), path_length(raw), result.elapsed_s, result, used,
                    note)


_NEIGHBOURS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=np.intp)


def wavefront_guide(grid: ArrayLike, resolution: float, origin: ArrayLike, start: ArrayLike, goal: ArrayLike,
                    inflation: float, every: int = 4, cost: NDArray[np.float64] | None = None
                    ) -> NDArray[np.float64] | None:
    """(k, 2) a coarse start -> goal path [m]: steepest descent of the Dijkstra distance to ``goal`` over
    the inflated grid, every ``every``-th cell centre; None when ``start`` cannot reach ``goal`` there.
    ``cost``: that distance field when the caller already has it (:func:`rrtcore.exploration.travel.travel_cost`)."""
    if inflation < 0:
        raise OptionsError(f"inflation must be >= 0 [m], got {inflation!r}")
    if cost is None:  # (rows, cols) [m] to the goal; callers that already ran the Dijkstra pass it in
        cost = travel_cost(grid, resolution, origin, goal, inflation)
    rows, cols = cost.shape
    org = np.asarray(origin, dtype=float).reshape(2)
    c, r = (int(v) for v in np.floor((np.asarray(start, dtype=float) - org) / resolution))
    if not (0 <= r < rows and 0 <= c < cols) or not np.isfinite(cost[r, c]):
        return None
    cells = [(r, c)]
    for _ in range(rows * cols):
        nb = _NEIGHBOURS + np.array([r, c])
        ok = (nb[:, 0] >= 0) & (nb[:, 0] < rows) & (nb[:, 1] >= 0) & (nb[:, 1] < cols)
        nb = nb[ok]
        k = int(np.argmin(cost[nb[:, 0], nb[:, 1]]))
        if not cost[nb[k, 0], nb[k, 1]] < cost[r, c]:
            break  # the goal's cell (or the cells the goal entered the graph at)
        r, c = int(nb[k, 0]), int(nb[k, 1])
        cells.append((r, c))
    idx = np.asarray([*cells[::every], cells[-1]], dtype=float)
    centres = org + (idx[:, ::-1] + 0.5) * resolution
    return np.vstack([np.asarray(start, dtype=float), centres, np.asarray(goal, dtype=float)])


def _nearest_unblocked(checker: OccupancyGridChecker, start: NDArray[np.float64], grid: ArrayLike,
                       resolution: float, origin: ArrayLike, reach: float | None = None,
                       accept: NDArray[np.bool_] | None = None, see: bool = True) -> NDArray[np.float64] | None:
    """Centre of the nearest cell outside the inflation zone that ``start`` reaches by a straight segment
    touching no occupied cell (``see=False``: any), within ``reach`` (default: the inflation radius plus two
    cells), and where ``accept`` (rows, cols) is True when given; None if none."""
    bare = OccupancyGridChecker(grid, resolution, origin, inflation_radius=0.0,
                                unknown_is_free=checker.unknown_is_free)
    reach = checker.inflation_radius + 2 * resolution if reach is None else reach
    r0, c0 = (int(v) for v in checker.cell_of(start[None])[0])
    n = int(np.ceil(reach / resolution)) + 1
    rows = np.arange(max(r0 - n, 0), min(r0 + n + 1, checker.rows))
    cols = np.arange(max(c0 - n, 0), min(c0 + n + 1, checker.cols))
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    ok = ~checker.blocked[rr, cc]
    if accept is not None:
        ok &= accept[rr, cc]
    centres = np.column_stack([checker.origin[0] + (cc[ok] + 0.5) * resolution,
                               checker.origin[1] + (rr[ok] + 0.5) * resolution])
    if centres.shape[0] == 0:
        return None
    dist = np.linalg.norm(centres - start, axis=1)
    if not see:
        i = int(dist.argmin())
        return centres[i] if dist[i] <= reach else None
    for i in np.argsort(dist)[:64].tolist():
        if dist[i] <= reach and bare.segment_free(start, centres[i]):
            return centres[i]
    return None
