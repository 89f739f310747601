"""RRT-Connect (Kuffner & LaValle 2000; the report's Algorithm 2.2).

Two trees, rooted at the start and at the goal, take turns: the active tree extends one ``step``
toward a sample, then the other tree CONNECTs greedily toward the new node, repeating extensions until
it reaches the node (solved) or is blocked. The greedy connect is computed in one exact check: the
first obstacle contact along the segment tells how many whole steps are free, and those nodes are
added at once. ``greedy`` is the report's greedy parameter: the probability that the active tree's
sample is the other tree's root instead of a uniform point.

A blocked extension is not wasted: like the connect step, it knows where the first contact is, and it
adds a node ``partial`` of the way to it when that stretch is at least ``partial_min`` steps long
(``partial = 0`` is the classic EXTEND, which adds nothing). With OMPL's long default range most
extensions in clutter are blocked, so this cuts the iterations of cluttered_2d by about 6x and of
the maze and the 3D boxes by about 2x (``python -m rrtcore.bench.suite``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..collision import CollisionChecker
from ..errors import OptionsError
from ..events import OnTreeEvent
from ..kernels.backend import check_backend, resolve_backend
from ..problem import Problem
from ..result import PlanResult
from ..sampling import make_sampler
from ..tree import Tree
from .base import STEP_FRACTION_OF_EXTENT, Budget, as_rng, check_fraction, check_positive, resolve_step, steer

__all__ = ["PARTIAL", "PARTIAL_MIN", "RRTConnectOptions", "join_trees", "plan_rrt_connect"]

#: Defaults of the blocked-extension rule (tuned on held-out seeds of the four benchmark scenes).
PARTIAL = 0.7
PARTIAL_MIN = 0.12


@dataclass(frozen=True)
class RRTConnectOptions:
    """Options of :func:`plan_rrt_connect`.

    step: maximum edge length [m]; None = 0.2 x the extent of the space (OMPL's default range).
    greedy: probability in [0, 1] that the active tree samples the other tree's root (report: 0.2).
    max_iter: iteration budget (one iteration = one extend + one connect).
    time_limit: wall-time budget [s]; None = no limit.
    partial: a blocked extension adds a node this fraction of the way to the first contact, in [0, 1);
        0 = the classic EXTEND (a blocked extension adds nothing).
    partial_min: ... but only when that node is at least this many steps from its parent, in [0, 1].
    backend: ``"auto"`` (the compiled loop where the problem allows it, unless ``RRTCORE_BACKEND=reference``),
        ``"compiled"`` (an error where it cannot run) or ``"reference"`` (the numpy loop below).
    keep_trees: return both trees (start's, goal's) in ``PlanResult.trees`` (reference loop only).
    """

    step: float | None = None
    greedy: float = 0.2
    max_iter: int = 200_000
    time_limit: float | None = None
    partial: float = PARTIAL
    partial_min: float = PARTIAL_MIN
    backend: str = "auto"
    keep_trees: bool = False

    def __post_init__(self) -> None:
        check_backend(self.backend)
        check_positive("step", self.step)
        check_fraction("greedy", self.greedy)
        check_fraction("partial_min", self.partial_min)
        if not 0.0 <= self.partial < 1.0:
            raise OptionsError(f"partial must be in [0, 1), got {self.partial!r}")
        check_positive("max_iter", self.max_iter, allow_none=False)
        check_positive("time_limit", self.time_limit)


def _connect(tree: Tree, target: np.ndarray, step: float, checker) -> tuple[int, bool]:
    """Extend ``tree`` toward ``target`` until reached or blocked; returns (last node, reached)."""
    i_near, dist = tree.nearest_alive(target)
    if dist == 0.0:
        return i_near, True
    a = tree.points[i_near].copy()
    t_hit = checker.segment_first_hit(a, target)
    direction = (target - a) / dist
    reach = dist if t_hit > 1.0 else t_hit * dist  # free length along the segment
    # whole steps strictly before the first contact (a step ending on the contact is blocked)
    n_full = math.floor(reach / step) if t_hit > 1.0 else math.ceil(reach / step) - 1
    last = i_near
    for k in range(1, n_full + 1):
        s = k * step
        if s >= dist:
            break
        last = tree.add(a + direction * s, last, step)
    if t_hit > 1.0:
        prev = tree.points[last]
        last = tree.add(target.copy(), last, float(np.linalg.norm(target - prev)))
        return last, True
    return last, False


def join_trees(start_tree: Tree, goal_tree: Tree, problem: Problem, step: float, greedy: float,
               rng: np.random.Generator, budget: Budget, checker: CollisionChecker | None = None,
               max_iter: int = 200_000, partial: float = PARTIAL,
               partial_min: float = PARTIAL_MIN) -> tuple[NDArray[np.float64] | None, int]:
    """Alternate extend/connect between two trees until they meet; returns (path start -> goal root, or
    None when the budget ran out, iterations). ``partial``, ``partial_min``: see :class:`RRTConnectOptions`."""
    checker = checker or problem.checker
    trees = (start_tree, goal_tree)
    sample = make_sampler(problem.bounds, rng, problem.sampling_guide)
    first_hit = checker.segment_first_hit
    min_len = partial_min * step
    it = 0
    active = 0
    while it < max_iter:
        it += 1
        ta, tb = trees[active], trees[1 - active]
        ta.iteration = tb.iteration = it
        target = tb.points[0] if rng.random() < greedy else sample()
        i_near, _ = ta.nearest_alive(target)
        x_near = ta.points[i_near]
        x_new, dist = steer(x_near, target, step)
        if dist > 0.0:
            t_hit = first_hit(x_near, x_new)
            if t_hit <= 1.0:  # blocked: keep part of the free stretch, or nothing
                keep = partial * t_hit * dist
                if partial > 0.0 and keep >= min_len:
                    x_new = x_near + (x_new - x_near) * (keep / dist)
                    dist = keep
                else:
                    dist = 0.0
        if dist > 0.0:
            i_new = ta.add(x_new, i_near, dist)
            j, reached = _connect(tb, x_new, step, checker)
            if reached:
                # both trees end at x_new; join start-tree path with the reversed goal-tree path
                pa, pb = ta.path_to(i_new), tb.path_to(j)
                path = np.vstack([pa, pb[::-1][1:]]) if active == 0 else np.vstack([pb, pa[::-1][1:]])
                return path, it
        if (it & 63) == 0 and budget.out_of_time():
            break
        active = 1 - active
    return None, it


def plan_rrt_connect(problem: Problem, options: RRTConnectOptions | None = None,
                     rng: np.random.Generator | int | None = None,
                     on_event: OnTreeEvent | None = None) -> PlanResult:
    """Plan with RRT-Connect; stops at the first solution."""
    options = options or RRTConnectOptions()
    rng = as_rng(rng)
    if resolve_backend(options.backend, problem, on_event):
        return _plan_compiled(problem, options, rng)
    budget = Budget(options.max_iter, options.time_limit).start()
    step = resolve_step(options.step, problem)
    ts = Tree(problem.start.astype(float), tree_id=0, on_event=on_event)
    tg = Tree(problem.goal.astype(float), tree_id=1, on_event=on_event)
    path, it = join_trees(ts, tg, problem, step, options.greedy, rng, budget, max_iter=options.max_iter,
                          partial=options.partial, partial_min=options.partial_min)
    elapsed = budget.elapsed()
    if path is None:
        return PlanResult("rrt_connect", False, f"no solution: {budget.reason(it)}", np.empty((0, problem.dim)),
                          None, elapsed, it, ts.n + tg.n)
    return PlanResult("rrt_connect", True, "solved", path, elapsed, elapsed, it, ts.n + tg.n,
                      trees=(ts, tg) if options.keep_trees else ())


def _plan_compiled(problem: Problem, options: RRTConnectOptions, rng: np.random.Generator) -> PlanResult:
    """:func:`join_trees` as one compiled loop (:mod:`rrtcore.kernels.rrt_connect`); same draws, same path.
    Timed like the reference: from before the step is resolved to the path."""
    from ..kernels.rrt_connect import plan_connect, problem_constants

    budget = Budget(options.max_iter, options.time_limit).start()
    step = options.step if options.step is not None else STEP_FRACTION_OF_EXTENT * problem_constants(problem)[4]
    path, it, nodes = plan_connect(problem, rng, float(step), options.greedy, options.partial, options.partial_min,
                                   options.max_iter, budget.t0, options.time_limit)
    elapsed = budget.elapsed()
    if path is None:
        return PlanResult("rrt_connect", False, f"no solution: {budget.reason(it)}", np.empty((0, problem.dim)),
                          None, elapsed, it, nodes)
    return PlanResult("rrt_connect", True, "solved", path, elapsed, elapsed, it, nodes)
