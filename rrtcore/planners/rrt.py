"""Classic and goal-biased RRT (LaValle 1998; the report's Algorithms 1.1 and 2.1).

With probability ``goal_bias`` the sample is the goal, otherwise uniform in the bounds (P = 0 is the
classic algorithm). The nearest node steers toward the sample by at most ``step``; the new node is kept
when the edge is free (exact check). The run stops at the first node that can finish the path: within
``step`` of the goal with a free straight leg to it (the leg is added), or within the goal tolerance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..collision import CollisionChecker
from ..events import OnTreeEvent
from ..kernels.backend import check_backend, resolve_backend
from ..problem import Problem
from ..result import PlanResult
from ..sampling import make_sampler
from ..tree import Tree
from .base import Budget, as_rng, check_fraction, check_positive, goal_join, resolve_step, steer

__all__ = ["RRTOptions", "plan_rrt"]


@dataclass(frozen=True)
class RRTOptions:
    """Options of :func:`plan_rrt`.

    step: maximum edge length [m]; None = 0.2 x the extent of the space (OMPL's default range).
    goal_bias: probability P in [0, 1] that a sample is the goal (0 = classic RRT).
    max_iter: iteration budget.
    time_limit: wall-time budget [s]; None = no limit.
    backend: ``"auto"`` (the compiled loop where the problem allows it, unless ``RRTCORE_BACKEND=reference``),
        ``"compiled"`` (an error where it cannot run) or ``"reference"`` (the numpy loop below).
    """

    step: float | None = None
    goal_bias: float = 0.05
    max_iter: int = 200_000
    time_limit: float | None = None
    backend: str = "auto"

    def __post_init__(self) -> None:
        check_backend(self.backend)
        check_positive("step", self.step)
        check_fraction("goal_bias", self.goal_bias)
        check_positive("max_iter", self.max_iter, allow_none=False)
        check_positive("time_limit", self.time_limit)


def grow_rrt(tree: Tree, problem: Problem, options: RRTOptions, rng: np.random.Generator,
             budget: Budget, *, checker: CollisionChecker | None = None,
             finish: Callable[[NDArray[np.float64]], Any] | None = None,
             bias_points: NDArray[np.float64] | None = None, bias_prob: float = 0.0) -> tuple[int, Any, int]:
    """Grow ``tree`` until a new node can finish the path; returns (node, what ``finish`` said, iterations),
    node -1 when the budget ran out.

    finish(x) returns None when x cannot finish, anything else when it can; by default it is
    :func:`goal_join` (the length of the last leg to the goal). ``bias_points``/``bias_prob``: extra
    sampling of given points (a waypoint cache).
    """
    checker = checker or problem.checker
    step = resolve_step(options.step, problem)
    if finish is None:
        def finish(x: NDArray[np.float64]) -> float | None:
            return goal_join(x, problem, checker, step)
    sample = make_sampler(problem.bounds, rng, problem.sampling_guide)
    goal = problem.goal
    bias = options.goal_bias
    seg_free = checker.segment_free
    n_bias = 0 if bias_points is None else len(bias_points)
    it = 0
    while it < options.max_iter:
        it += 1
        tree.iteration = it
        u = rng.random()
        if u < bias:
            target = goal
        elif n_bias and u < bias + bias_prob:
            target = bias_points[int(rng.integers(n_bias))]
        else:
            target = sample()
        i_near, _ = tree.nearest_alive(target)
        x_near = tree.points[i_near]
        x_new, dist = steer(x_near, target, step)
        if dist <= 0.0 or not seg_free(x_near, x_new):
            if (it & 63) == 0 and budget.out_of_time():
                break
            continue
        i_new = tree.add(x_new, i_near, dist)
        done = finish(x_new)
        if done is not None:
            return i_new, done, it
        if (it & 63) == 0 and budget.out_of_time():
            break
    return -1, None, it


def finish_path(tree: Tree, node: int, leg: float, goal: np.ndarray) -> np.ndarray:
    """Tree path to ``node``, plus the goal when the last leg has length."""
    path = tree.path_to(node)
    return np.vstack([path, goal]) if leg > 0 else path


def plan_rrt(problem: Problem, options: RRTOptions | None = None, rng: np.random.Generator | int | None = None,
             on_event: OnTreeEvent | None = None) -> PlanResult:
    """Plan with goal-biased RRT; stops at the first solution."""
    options = options or RRTOptions()
    rng = as_rng(rng)
    if resolve_backend(options.backend, problem, on_event):
        return _plan_compiled(problem, options, rng)
    budget = Budget(options.max_iter, options.time_limit).start()
    tree = Tree(problem.start.astype(float), on_event=on_event)
    node, leg, it = grow_rrt(tree, problem, options, rng, budget)
    elapsed = budget.elapsed()
    if node < 0:
        return PlanResult("rrt", False, f"no solution: {budget.reason(it)}", np.empty((0, problem.dim)),
                          None, elapsed, it, tree.n)
    path = finish_path(tree, node, leg, problem.goal)
    return PlanResult("rrt", True, "solved", path, elapsed, elapsed, it, tree.n)


def _plan_compiled(problem: Problem, options: RRTOptions, rng: np.random.Generator) -> PlanResult:
    """:func:`grow_rrt` as one compiled loop (:mod:`rrtcore.kernels.rrt`); same draws, same path."""
    from ..kernels.rrt import plan_rrt_compiled

    budget = Budget(options.max_iter, options.time_limit).start()
    step = resolve_step(options.step, problem)
    path, it, nodes = plan_rrt_compiled(problem, rng, step, options.goal_bias, options.max_iter, budget.t0,
                                        options.time_limit)
    elapsed = budget.elapsed()
    if path is None:
        return PlanResult("rrt", False, f"no solution: {budget.reason(it)}", np.empty((0, problem.dim)),
                          None, elapsed, it, nodes)
    return PlanResult("rrt", True, "solved", path, elapsed, elapsed, it, nodes)
