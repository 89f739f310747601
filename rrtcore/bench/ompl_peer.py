"""OMPL's counterpart of each rrtcore planner, run on the same :class:`~rrtcore.problem.Problem`.

The peer plans in an ``ob.RealVectorStateSpace`` over the problem's bounds, with a Python state validity
callback that calls ``problem.checker.point_free`` (so both libraries see the same inflated obstacles), a
``GoalState`` at ``problem.goal`` with threshold ``problem.goal_tolerance`` and the path-length objective.
Range and goal bias are set from the arguments; every other planner parameter keeps OMPL's default (RRT*
is OMPL's k-nearest variant with ``delayCC``; Informed RRT* prunes its tree).

Differences from rrtcore that matter when reading the figures:

- OMPL checks a motion by sampling states along it at its validity checking resolution (default 1 % of
  the space's maximum extent, left unchanged here), not exactly: its edges may clip the corner of an
  inflated obstacle by less than that resolution.
- Every validity check crosses from C++ into Python (about 8 us per state on ``seed_2d``, nearly all of it
  ``point_free`` itself), so OMPL is slower here than with a native checker.
- ``nodes`` counts the vertices in OMPL's planner data at the end (both trees for RRT-Connect; pruned
  vertices of Informed RRT* are gone), not nodes ever added.

Seeding: OMPL draws every RNG's seed from one global generator. ``RNG.setSeed`` reseeds it (logging a
spurious "random number generation already started" error, silenced here) and is called before anything
of the trial is built, so the trial's RNGs get the same seeds each time. OMPL ignores seed 0, so the
OMPL seed is ``seed + 1``.

Requires the optional ``ompl`` package (``pip install -e ".[peers]"``); it is imported lazily.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import OptionsError, PlannerError
from ..planners.base import check_fraction, check_positive
from ..problem import Problem
from ..result import path_length

__all__ = ["OMPL_PLANNERS", "OmplTrial", "ompl_available", "run_ompl"]

#: rrtcore planner name -> OMPL geometric planner class (OMPL has no dynamic RRT: ``dynamic_rrt`` runs
#: OMPL's RRT for the initial plan only).
OMPL_PLANNERS: dict[str, str] = {
    "rrt": "RRT",
    "rrt_connect": "RRTConnect",
    "rrt_star": "RRTstar",
    "informed_rrt_star": "InformedRRTstar",
    "dynamic_rrt": "RRT",
    "bit_star": "BITstar",
}

_OPTIMISING = frozenset({"rrt_star", "informed_rrt_star", "bit_star"})
_RANGED = frozenset({"rrt", "rrt_connect", "rrt_star", "informed_rrt_star", "dynamic_rrt"})  # BIT* has no range
_GOAL_BIASED = frozenset({"rrt", "rrt_star", "informed_rrt_star", "dynamic_rrt"})
_INSTALL_HINT = 'OMPL is not installed; install the peers extra: pip install -e ".[peers]"'
_MAX_SEED = 2**32 - 2  # OMPL seeds are 32-bit and must be > 0; the OMPL seed is seed + 1


@dataclass(frozen=True, eq=False)
class OmplTrial:
    """Outcome of one OMPL run.

    success: OMPL found an exact solution (an approximate one does not count).
    exact: OMPL reported an exact solution (same as ``success``; kept apart for readability).
    time_s: wall time to the first exact solution [s]; None when none was found. For RRT and RRT-Connect
        the ``solve()`` wall time; for RRT*/Informed RRT* the time at which the planner's best cost first
        became finite (observed once per iteration, so late by at most one iteration).
    elapsed_s: wall time of the whole ``solve()`` [s].
    path: (k, d) OMPL's raw (unsimplified) solution path; when not exact, the approximate path OMPL
        returned, or (0, d) when it returned none. Filter on ``success`` before comparing lengths.
    path_length: length of ``path`` (``inf`` when it is empty).
    nodes: vertices in the planner data after the run.
    cost_curve: (t [s], best cost) each time the best cost improved (optimising planners with
        ``record_cost_curve``), plus the final cost; () otherwise.
    status: OMPL's planner status in words ("Exact solution", "Timeout", ...).
    """

    success: bool
    exact: bool
    time_s: float | None
    elapsed_s: float
    path: NDArray[np.float64]  # (k, d)
    path_length: float
    nodes: int
    cost_curve: tuple[tuple[float, float], ...] = ()
    status: str = ""


def _import_ompl() -> tuple[ModuleType, ModuleType, ModuleType]:
    """(ompl.base, ompl.geometric, ompl.util), or PlannerError with the install hint."""
    try:
        from ompl import base as ob  # optional dependency: imported lazily
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:
        raise PlannerError(f"{_INSTALL_HINT} ({exc})") from exc
    return ob, og, ou


def ompl_available() -> bool:
    """True when the OMPL Python bindings import."""
    try:
        _import_ompl()
    except PlannerError:
        return False
    return True


def _validity_fn(point_free: Callable[[NDArray[np.float64]], bool], d: int) -> Callable[[Any], bool]:
    """OMPL state validity callback over ``point_free``.

    The coordinates are copied into one preallocated (d,) buffer by item assignment: of the variants
    measured (``np.array(s[0:d])``, ``np.array([s[0], s[1]])``, slice assignment, ``np.fromiter``, a
    ``StateValidityChecker`` subclass) this is the fastest. Safe because ``point_free`` does not keep its
    argument and OMPL's planners here check states from one thread.
    """
    buf = np.empty(d)  # (d,)
    if d == 2:
        def valid(s: Any) -> bool:
            buf[0] = s[0]
            buf[1] = s[1]
            return point_free(buf)
    elif d == 3:
        def valid(s: Any) -> bool:
            buf[0] = s[0]
            buf[1] = s[1]
            buf[2] = s[2]
            return point_free(buf)
    else:
        axes = range(d)

        def valid(s: Any) -> bool:
            for i in axes:
                buf[i] = s[i]
            return point_free(buf)
    return valid


def _check_args(planner: str, *, seed: int, step: float, goal_bias: float, time_limit: float,
                max_nodes: int | None) -> None:
    """Raise PlannerError/OptionsError for a bad planner name or option."""
    if planner not in OMPL_PLANNERS:
        raise PlannerError(f"no OMPL peer for planner {planner!r}; valid choices: {', '.join(OMPL_PLANNERS)}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed <= _MAX_SEED:
        raise OptionsError(f"seed must be an integer in [0, {_MAX_SEED}], got {seed!r}")
    check_positive("step", step, allow_none=False)
    check_fraction("goal_bias", goal_bias)
    check_positive("time_limit", time_limit, allow_none=False)
    if max_nodes is not None and (isinstance(max_nodes, bool) or not isinstance(max_nodes, int | np.integer)
                                  or max_nodes < 1):
        raise OptionsError(f"max_nodes must be a positive integer or None, got {max_nodes!r}")


def run_ompl(
    problem: Problem,
    planner: str,
    *,
    seed: int,
    step: float,
    goal_bias: float = 0.05,
    time_limit: float = 5.0,
    max_nodes: int | None = None,
    record_cost_curve: bool = False,
    validity_resolution: float | None = None,
) -> OmplTrial:
    """Run OMPL's counterpart of ``planner`` (a key of :data:`OMPL_PLANNERS`) once on ``problem``.

    step: OMPL's range (maximum motion length) [m]; goal_bias: probability of sampling the goal (RRT,
    RRT*, Informed RRT*; RRT-Connect has none). RRT and RRT-Connect stop at the first solution, with
    ``time_limit`` [s] as a cap; RRT* and Informed RRT* refine until ``time_limit``. ``max_nodes`` also
    stops any planner once its planner data holds that many vertices (checked before each iteration, so
    RRT-Connect may overshoot by one iteration's growth). OMPL's console output is at warning level during
    the run and the previous log level is restored afterwards. ``validity_resolution``: OMPL's state
    validity checking resolution as a fraction of the space's maximum extent (None: OMPL's default, 0.01).

    Raises PlannerError for an unknown planner or when OMPL is not installed, OptionsError for bad options.
    """
    _check_args(planner, seed=seed, step=step, goal_bias=goal_bias, time_limit=time_limit, max_nodes=max_nodes)
    if validity_resolution is not None:
        check_positive("validity_resolution", validity_resolution)
        check_fraction("validity_resolution", validity_resolution)
    ob, og, ou = _import_ompl()
    previous_level = ou.getLogLevel()
    try:
        ou.setLogLevel(ou.LogLevel.LOG_NONE)  # setSeed logs a misleading error after the first trial
        ou.RNG.setSeed(int(seed) + 1)
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
        return _run(ob, og, problem, planner, step=step, goal_bias=goal_bias, time_limit=time_limit,
                    max_nodes=max_nodes, record_cost_curve=record_cost_curve, resolution=validity_resolution)
    finally:
        ou.setLogLevel(previous_level)


def _run(ob: ModuleType, og: ModuleType, problem: Problem, planner: str, *, step: float, goal_bias: float,
         time_limit: float, max_nodes: int | None, record_cost_curve: bool, resolution: float | None) -> OmplTrial:
    """Build the OMPL problem, solve it and read back the result (the seed is already set)."""
    d = problem.dim
    space = ob.RealVectorStateSpace(d)
    bounds = ob.RealVectorBounds(d)
    for i, (lo, hi) in enumerate(problem.bounds.tolist()):
        bounds.setLow(i, lo)
        bounds.setHigh(i, hi)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(_validity_fn(problem.checker.point_free, d))
    start, goal = space.allocState(), space.allocState()
    for i in range(d):  # explicit indices: OMPL does not check them, and s[:] is not supported
        start[i] = float(problem.start[i])
        goal[i] = float(problem.goal[i])
    ss.setStartAndGoalStates(start, goal, float(problem.goal_tolerance))
    si = ss.getSpaceInformation()
    if resolution is not None:
        si.setStateValidityCheckingResolution(float(resolution))
    pl = getattr(og, OMPL_PLANNERS[planner])(si)
    if planner in _RANGED:
        pl.setRange(float(step))
    if planner in _GOAL_BIASED:
        pl.setGoalBias(float(goal_bias))
    ss.setPlanner(pl)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setup()  # outside the timed solve (solve() would do it otherwise)

    optimising = planner in _OPTIMISING
    count_vertices = _vertex_counter(ob, ss, si)
    # Vertices one iteration can add: 1, except RRT-Connect (one extension, a connect of at most
    # extent/range steps, and one sampled goal root).
    per_iter = 2 + math.ceil(si.getMaximumExtent() / step) if planner == "rrt_connect" else 1
    curve: list[tuple[float, float]] = []
    first = [math.inf]  # time of the first finite best cost
    best = [math.inf]
    calls = [0]
    next_count = [max_nodes if max_nodes is not None else 0]  # vertices <= 1 + per_iter * (calls - 1)
    perf = time.perf_counter
    t0 = 0.0  # set just before solve()

    def stop() -> bool:
        """Termination condition, evaluated by the planner before each iteration."""
        now = perf()
        calls[0] += 1
        if optimising:
            c = pl.bestCost().value()
            if c < best[0]:
                best[0] = c
                if first[0] == math.inf:
                    first[0] = now - t0
                if record_cost_curve:
                    curve.append((now - t0, c))
        if now - t0 >= time_limit:
            return True
        if max_nodes is not None and 1 + per_iter * (calls[0] - 1) >= next_count[0]:
            n = count_vertices()
            if n >= max_nodes:
                return True
            next_count[0] = 1 + per_iter * (calls[0] - 1) + (max_nodes - n)
        return False

    # A Python condition only when needed. Otherwise OMPL's non-threaded timed condition: solve(seconds)
    # would, for a limit >= 1 s, poll the clock from a helper thread whose join adds ~0.4 ms to each run.
    t0 = perf()
    if optimising or max_nodes is not None:
        status = ss.solve(ob.PlannerTerminationCondition(stop))
    else:
        status = ss.solve(ob.timedPlannerTerminationCondition(float(time_limit)))
    elapsed = perf() - t0

    exact = status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    if optimising and exact:
        c = pl.bestCost().value()
        if c < best[0]:  # improved in the last iteration, after the last check
            best[0] = c
            if first[0] == math.inf:
                first[0] = elapsed
            if record_cost_curve:
                curve.append((elapsed, c))
    if ss.haveSolutionPath():
        states = ss.getSolutionPath().getStates()
        path = np.array([s[0:d] for s in states], dtype=float).reshape(-1, d)  # (k, d)
    else:
        path = np.empty((0, d))
    if not exact:
        time_s = None
    elif optimising:
        time_s = first[0] if math.isfinite(first[0]) else elapsed
    else:
        time_s = elapsed
    return OmplTrial(
        success=exact,
        exact=exact,
        time_s=time_s,
        elapsed_s=elapsed,
        path=path,
        path_length=path_length(path),
        nodes=count_vertices(),
        cost_curve=tuple(curve),
        status=status.asString(),
    )


def _vertex_counter(ob: ModuleType, ss: Any, si: Any) -> Callable[[], int]:
    """A function returning the number of vertices in the planner's data (O(vertices) per call)."""

    def count() -> int:
        data = ob.PlannerData(si)
        ss.getPlannerData(data)
        return int(data.numVertices())

    return count
