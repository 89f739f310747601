"""Dynamic RRT: repair the tree when obstacles appear instead of replanning (Ferguson et al. 2006).

1. Plan with goal-biased RRT in the initial world.
2. Obstacles appear (``Problem.added_checker``: the new obstacles alone). Every tree edge is checked
   against them in one batch; each invalid edge cuts off its subtree, and the rest of the tree stays.
3. If the first path survived, it is kept. Otherwise the remaining tree regrows in the changed world
   (``Problem.changed_checker``), with samples biased toward the goal and toward the surviving
   waypoints of the old path (the waypoint cache of ERRT/DRRT), until it reaches the goal again.
The result reports the repair time and, for comparison, the time of a fresh plan from scratch with
the same RRT options on the changed world.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import PlannerError
from ..events import OnTreeEvent
from ..problem import Problem
from ..result import PlanResult
from ..tree import Tree
from .base import Budget, as_rng, check_fraction, check_positive, resolve_step
from .rrt import RRTOptions, finish_path, grow_rrt
from .rrt_connect import join_trees

__all__ = ["DynamicRRTOptions", "plan_dynamic_rrt"]


@dataclass(frozen=True)
class DynamicRRTOptions:
    """Options of :func:`plan_dynamic_rrt`.

    step, goal_bias, max_iter, time_limit: as :class:`RRTOptions` (apply to each phase).
    greedy: RRT-Connect's greedy parameter for the repair (see :class:`RRTConnectOptions`).
    measure_scratch: also time a fresh plan on the changed world (for the repair/fresh ratio).
    """

    step: float | None = None
    goal_bias: float = 0.05
    max_iter: int = 200_000
    time_limit: float | None = None
    greedy: float = 0.2
    measure_scratch: bool = True

    def __post_init__(self) -> None:
        check_positive("step", self.step)
        check_fraction("goal_bias", self.goal_bias)
        check_fraction("greedy", self.greedy)
        check_positive("max_iter", self.max_iter, allow_none=False)
        check_positive("time_limit", self.time_limit)

    def rrt(self) -> RRTOptions:
        return RRTOptions(step=self.step, goal_bias=self.goal_bias, max_iter=self.max_iter,
                          time_limit=self.time_limit)


def _invalidate(tree: Tree, added) -> tuple[int, list[int]]:
    """Cut every subtree hanging from an edge that the added obstacles block; returns (edges checked,
    removed nodes)."""
    n = tree.n
    child = np.flatnonzero(tree.alive[:n] & (tree.parent[:n] >= 0))
    pts = tree.points
    blocked = ~added.segments_free(pts[tree.parent[child]], pts[child])
    removed: list[int] = []
    for i in child[blocked].tolist():
        if tree.alive[i]:
            removed.extend(tree.remove_subtree(i))
    return int(child.size), removed


def plan_dynamic_rrt(problem: Problem, options: DynamicRRTOptions | None = None,
                     rng: np.random.Generator | int | None = None,
                     on_event: OnTreeEvent | None = None) -> PlanResult:
    """Plan, let the dynamic obstacles appear, repair; see the module docstring."""
    options = options or DynamicRRTOptions()
    if problem.changed_checker is None or problem.added_checker is None:
        raise PlannerError("dynamic_rrt needs a scene with a 'dynamic' section (obstacles that appear after "
                           "the first solution)")
    rng = as_rng(rng)
    scratch_rng = np.random.default_rng(rng.integers(2**63))
    rrt_opts = options.rrt()
    budget = Budget(options.max_iter, options.time_limit).start()
    tree = Tree(problem.start.astype(float), on_event=on_event)
    node, leg, it1 = grow_rrt(tree, problem, rrt_opts, rng, budget)
    leg = leg or 0.0
    t_first = budget.elapsed()
    dim = problem.dim
    if node < 0:
        return PlanResult("dynamic_rrt", False, f"no first solution: {budget.reason(it1)}", np.empty((0, dim)),
                          None, t_first, it1, tree.n)
    first_path = finish_path(tree, node, leg, problem.goal)
    changed = problem.changed_checker

    # -- the world changes: repair -------------------------------------------------------------
    t0 = time.perf_counter()
    checked, removed = _invalidate(tree, problem.added_checker)
    edge_ok = problem.added_checker.segments_free(first_path[:-1], first_path[1:])
    path_ok = bool(edge_ok.all())
    it2 = 0
    if path_ok:
        final_path = first_path
        repair_message = "first path still valid"
    else:
        # the old path after its last blocked edge is still valid: reaching any of its waypoints
        # finishes the repair (the role of the goal-rooted tree in Ferguson's DRRT)
        tail = first_path[int(np.flatnonzero(~edge_ok)[-1]) + 1 :].copy()
        # a goal tree made of the valid tail, joined to the surviving tree RRT-Connect style
        goal_tree = Tree(tail[-1], tree_id=1, on_event=tree.on_event)
        prev = 0
        for p in tail[-2::-1]:
            prev = goal_tree.add(p, prev, float(np.linalg.norm(p - goal_tree.points[prev])))
        repair_budget = Budget(options.max_iter, options.time_limit).start()
        changed_problem = Problem(changed, problem.bounds, problem.start, problem.goal, problem.goal_tolerance,
                                  name=problem.name)
        step = resolve_step(options.step, problem)
        final, it2 = join_trees(tree, goal_tree, changed_problem, step, options.greedy, rng, repair_budget,
                                max_iter=options.max_iter)
        if final is None:
            elapsed = budget.elapsed()
            return PlanResult("dynamic_rrt", False, f"repair failed: {repair_budget.reason(it2)}", first_path,
                              t_first, elapsed, it1 + it2, int(tree.alive[: tree.n].sum()),
                              replan_time_s=time.perf_counter() - t0, replan_needed=True)
        final_path = final
        repair_message = (f"repaired after cutting {len(removed)} of {checked + 1} nodes, "
                          f"rejoining the {tail.shape[0]} still-valid last waypoints of the old path")
    replan_time = time.perf_counter() - t0

    # -- for comparison: a fresh plan on the changed world -------------------------------------
    scratch_time = None
    if options.measure_scratch:
        from .rrt import plan_rrt

        fresh = plan_rrt(Problem(changed, problem.bounds, problem.start, problem.goal, problem.goal_tolerance,
                                 name=problem.name), rrt_opts, scratch_rng)
        scratch_time = fresh.elapsed_s if fresh.success else None
    return PlanResult("dynamic_rrt", True, f"solved; {repair_message}", first_path, t_first,
                      budget.elapsed(), it1 + it2, int(tree.alive[: tree.n].sum()),
                      replan_time_s=replan_time, scratch_time_s=scratch_time, final_path=final_path,
                      replan_needed=not path_ok, extra={"removed_nodes": float(len(removed))})
