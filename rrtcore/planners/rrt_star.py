"""RRT* (Karaman & Frazzoli 2011; the report's Algorithm 2.3), anytime, to a node or time budget.

Each new node takes the neighbour that gives it the cheapest cost-to-come as parent (ChooseParent),
then every neighbour that gets cheaper through the new node is rewired to it; the cost change reaches
all of the neighbour's descendants. Neighbours are the k nearest with k = k_rrt log n,
k_rrt = f (e + e/d), or those within r = min(step, gamma (log n / n)^(1/d)) with
gamma = f (2 (1 + 1/d) mu(X_free) / zeta_d)^(1/d), f = ``rewire_factor`` (OMPL's constants).

Edge checks are lazy (candidate parents in cost order, stopping at the first free one; rewiring only
where it pays) and skip the exact test when an edge is shorter than a node's clearance (exact
distance to the nearest obstacle), which proves it free.

The goal is the region within ``goal_tolerance`` of the goal point (as in OMPL's goal states with a
threshold): a solution's cost is its length to the nearest point of that ball. Every node within
``goal_tolerance + step`` of the goal whose straight leg into the ball is free is a candidate end, its
leg max(0, |x - goal| - tol); the returned path ends on the ball's boundary (or at the node when it
is inside already).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import OptionsError
from ..events import OnTreeEvent
from ..kernels.backend import check_backend, resolve_backend
from ..problem import Problem
from ..result import PlanResult
from ..sampling import InformedSampler, make_sampler, unit_ball_volume
from ..tree import Tree
from .base import Budget, as_rng, check_fraction, check_positive, resolve_step, steer

__all__ = ["NEIGHBOUR_RULES", "RRTStarOptions", "plan_rrt_star"]

NEIGHBOUR_RULES = ("k_nearest", "radius")


@dataclass(frozen=True)
class RRTStarOptions:
    """Options of :func:`plan_rrt_star`.

    step: maximum edge length [m]; None = 0.2 x the extent of the space (OMPL's default range).
    goal_bias: probability in [0, 1] that a sample is the goal.
    max_nodes: stop when the tree holds this many nodes (None: no node budget).
    time_limit: stop after this wall time [s] (None: no time budget).
    max_iter: iteration budget (always applies).
    neighbours: ``"k_nearest"`` or ``"radius"`` (the Karaman-Frazzoli rules).
    rewire_factor: multiplier f >= 1 on the rule's constant (OMPL uses 1.1; 1.5 measured shorter
        paths and faster runs on seed_2d: more rewiring per node, fewer wasted nodes).
    stop_at_first: stop at the first solution (for comparisons with non-optimising planners).
    backend: ``"auto"`` (the compiled loop where the problem allows it, unless ``RRTCORE_BACKEND=reference``),
        ``"compiled"`` (an error where it cannot run) or ``"reference"`` (the numpy loop).
    keep_trees: return the search tree in ``PlanResult.trees`` (reference loop only), for a later repair.
    """

    step: float | None = None
    goal_bias: float = 0.05
    max_nodes: int | None = 10_000
    time_limit: float | None = None
    max_iter: int = 2_000_000
    neighbours: str = "k_nearest"
    rewire_factor: float = 1.5
    stop_at_first: bool = False
    backend: str = "auto"
    keep_trees: bool = False

    def __post_init__(self) -> None:
        check_backend(self.backend)
        check_positive("step", self.step)
        check_fraction("goal_bias", self.goal_bias)
        check_positive("max_nodes", self.max_nodes)
        check_positive("time_limit", self.time_limit)
        check_positive("max_iter", self.max_iter, allow_none=False)
        if self.neighbours not in NEIGHBOUR_RULES:
            raise OptionsError(f"unknown neighbours rule {self.neighbours!r}; choose one of: "
                               + ", ".join(NEIGHBOUR_RULES))
        if not self.rewire_factor >= 1.0:
            raise OptionsError(f"rewire_factor must be >= 1, got {self.rewire_factor!r}")


def free_volume(problem: Problem, rng: np.random.Generator, samples: int = 4000) -> float:
    """Monte-Carlo estimate of mu(X_free) [m^d] (at least 1% of the bounds' volume)."""
    lo, hi = problem.bounds[:, 0], problem.bounds[:, 1]
    vol = float(np.prod(hi - lo))
    pts = lo + (hi - lo) * rng.random((samples, problem.dim))
    return vol * max(float(problem.checker.points_free(pts).mean()), 0.01)


class RRTStarSearch:
    """The RRT* loop; :mod:`informed_rrt_star` switches on informed sampling and pruning."""

    name = "rrt_star"

    def __init__(self, problem: Problem, options: RRTStarOptions, rng: np.random.Generator,
                 on_event: OnTreeEvent | None, *, informed: bool = False, prune_ratio: float = 0.0) -> None:
        self.problem = problem
        self.options = options
        self.compiled = resolve_backend(options.backend, problem, on_event)
        self.rng = rng
        self.informed = informed
        self.prune_ratio = prune_ratio
        self.checker = problem.checker
        # optional: checkers that know exact clearance let short edges skip the exact test
        clearance = getattr(self.checker, "clearance", None)
        self._clear_fn = clearance
        if not self.compiled:
            self.tree = Tree(problem.start.astype(float), on_event=on_event)
            self.clear = np.zeros(1024)
            if clearance is not None:
                self.clear[0] = clearance(problem.start)
        self.goal_nodes = np.empty(0, dtype=np.intp)
        self.goal_legs = np.empty(0)
        self._n_goal = 0
        self.best_cost = math.inf
        self.best_node = -1
        self.cost_curve: list[tuple[float, float]] = []
        self.time_to_first: float | None = None
        self.pruned = 0

    def _neighbours(self, x: NDArray[np.float64], n: int, step: float, d: int, k_rrt: float,
                    r_rrt: float) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Living neighbours of x by the options' rule, and their distances, in node-id order.

        The order is the rewiring order, and a rewire can lower a later neighbour's cost, so it is fixed
        (by id) rather than left to the index's internals: the compiled planner rewires in the same order.
        """
        index = self.tree.index
        if self.options.neighbours == "k_nearest":
            nb, dists = index.k_nearest_unsorted(x, math.ceil(k_rrt * math.log(n + 1)))
        else:
            r = min(step, r_rrt * (math.log(n + 1) / (n + 1)) ** (1.0 / d))
            nb = index.within(x, r)
            diff = index.points[nb] - x
            dists = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        if self.pruned:
            keep = self.tree.alive[nb]
            nb, dists = nb[keep], dists[keep]
        order = np.argsort(nb)
        return nb[order], dists[order]

    def _goal_leg(self, i: int, reach: float) -> float | None:
        """Length of node i's straight leg into the goal ball; None when it has none (too far, blocked)."""
        problem = self.problem
        x = self.tree.points[i]
        gap = float(np.linalg.norm(x - problem.goal))
        tol = problem.goal_tolerance
        if gap <= tol:
            return 0.0
        leg = gap - tol
        if leg > reach:
            return None
        if leg <= self.clear[i] or self.checker.segment_free(x, self._goal_entry(x, gap)):
            return leg
        return None

    def _goal_entry(self, x: NDArray[np.float64], gap: float) -> NDArray[np.float64]:
        """The point where the straight line from x to the goal enters the goal ball."""
        goal = self.problem.goal
        return goal + (x - goal) * (self.problem.goal_tolerance / gap)

    def _add_goal_node(self, i: int, leg: float) -> None:
        k = self._n_goal
        if k == self.goal_nodes.shape[0]:
            self.goal_nodes = np.resize(self.goal_nodes, max(64, 2 * k))
            self.goal_legs = np.resize(self.goal_legs, max(64, 2 * k))
        self.goal_nodes[k] = i
        self.goal_legs[k] = leg
        self._n_goal = k + 1

    def _update_best(self, now: float) -> None:
        k = self._n_goal
        nodes = self.goal_nodes[:k]
        totals = self.tree.cost[nodes] + self.goal_legs[:k]
        j = int(totals.argmin())
        if totals[j] < self.best_cost - 1e-12:
            if self.time_to_first is None:
                self.time_to_first = now
            self.best_cost = float(totals[j])
            self.best_node = int(nodes[j])
            self.cost_curve.append((now, self.best_cost))

    def _prune(self) -> None:
        """Drop every subtree whose root cannot lead to a better solution: cost + h(x) > c_best with
        h = max(0, |x - goal| - tol), the distance to the goal ball (descendants then cannot either,
        by the triangle inequality)."""
        tree, goal = self.tree, self.problem.goal
        n = tree.n
        alive = np.flatnonzero(tree.alive[:n])
        h = np.maximum(np.linalg.norm(tree.points[alive] - goal, axis=1) - self.problem.goal_tolerance, 0.0)
        doomed = alive[tree.cost[alive] + h > self.best_cost * (1 + 1e-9)]
        if doomed.size == 0:
            return
        doomed_set = set(doomed.tolist())
        # remove only subtree roots (a doomed node whose parent survives); the rest go with them
        for i in doomed.tolist():
            if tree.alive[i] and int(tree.parent[i]) not in doomed_set:
                self.pruned += len(tree.remove_subtree(i))
        k = self._n_goal
        keep = tree.alive[self.goal_nodes[:k]]
        m = int(keep.sum())
        self.goal_nodes[:m] = self.goal_nodes[:k][keep]
        self.goal_legs[:m] = self.goal_legs[:k][keep]
        self._n_goal = m

    def run(self) -> PlanResult:
        opts, problem, rng = self.options, self.problem, self.rng
        d = problem.dim
        step = resolve_step(opts.step, problem)
        k_rrt = opts.rewire_factor * (math.e + math.e / d)
        r_rrt = 0.0
        if opts.neighbours == "radius":
            mu = free_volume(problem, np.random.default_rng(0))
            r_rrt = opts.rewire_factor * (2 * (1 + 1 / d) * mu / unit_ball_volume(d)) ** (1 / d)
        if self.compiled:
            from ..kernels.rrt_star import run_star

            return run_star(self, step, k_rrt, r_rrt)
        tree = self.tree
        budget = Budget(opts.max_iter, opts.time_limit).start()
        uniform = make_sampler(problem.bounds, rng, problem.sampling_guide)
        informed = InformedSampler(problem.start, problem.goal, problem.bounds, rng) if self.informed else None
        goal, tol = problem.goal, problem.goal_tolerance
        seg_free = self.checker.segment_free
        clear_fn = self._clear_fn
        max_nodes = opts.max_nodes if opts.max_nodes is not None else math.inf
        # the shortest conceivable solution: straight to the goal ball
        c_min = max(float(np.linalg.norm(goal - problem.start)) - tol, 0.0)
        last_prune_cost = math.inf
        it = 0
        stop = ""
        while True:
            if it >= opts.max_iter:
                stop = f"iteration budget of {opts.max_iter} used up"
                break
            if tree.n >= max_nodes:
                stop = f"node budget of {opts.max_nodes} reached"
                break
            if (it & 31) == 0 and budget.out_of_time():
                stop = budget.reason(it)
                break
            it += 1
            tree.iteration = it
            if rng.random() < opts.goal_bias:
                x_rand = goal
            elif informed is not None and self.best_cost < math.inf:
                x_rand = informed()
            else:
                x_rand = uniform()
            i_near, _ = tree.nearest_alive(x_rand)
            pts = tree.points
            x_near = pts[i_near]
            x_new, dist = steer(x_near, x_rand, step)
            if dist <= 0.0:
                continue
            clear = self.clear
            if dist > clear[i_near] and not seg_free(x_near, x_new):
                continue
            nb, dists = self._neighbours(x_new, tree.n, step, d, k_rrt, r_rrt)
            through = tree.cost[nb] + dists
            parent, new_cost = i_near, float(tree.cost[i_near]) + dist
            parent_leg = dist
            if nb.size:
                for j in np.argsort(through).tolist():
                    c = float(through[j])
                    if c >= new_cost:
                        break
                    p = int(nb[j])
                    dj = float(dists[j])
                    if dj <= clear[p] or seg_free(pts[p], x_new):
                        parent, new_cost, parent_leg = p, c, dj
                        break
            i_new = tree.add(x_new, parent, parent_leg)
            if i_new >= clear.shape[0]:
                self.clear = clear = np.resize(clear, 2 * clear.shape[0])
            c_new = clear_fn(x_new) if clear_fn is not None else 0.0
            clear[i_new] = c_new
            if nb.size:
                better = np.flatnonzero(new_cost + dists < tree.cost[nb] - 1e-12)
                pts = tree.points
                for j in better.tolist():
                    p = int(nb[j])
                    if p == parent:
                        continue
                    dj = float(dists[j])
                    # costs may have dropped through an earlier rewire in this loop: re-test
                    if new_cost + dj >= tree.cost[p] - 1e-12:
                        continue
                    if dj <= max(c_new, clear[p]) or seg_free(x_new, pts[p]):
                        tree.rewire(p, i_new, dj)
            leg = self._goal_leg(i_new, step)
            if leg is not None:
                self._add_goal_node(i_new, leg)
            if self._n_goal:
                self._update_best(budget.elapsed())
                if opts.stop_at_first:
                    stop = "first solution found"
                    break
                if informed is not None:
                    # a path of cost c into the ball extends to the goal point within c + tol
                    informed.set_cost(self.best_cost + tol)
                    if self.best_cost <= c_min * (1 + 1e-9):
                        stop = "the straight line to the goal is free: optimal"
                        break
                    if self.prune_ratio and self.best_cost < last_prune_cost * (1 - self.prune_ratio):
                        self._prune()
                        last_prune_cost = self.best_cost
        return self._result(budget.elapsed(), it, stop)

    def _result(self, elapsed: float, it: int, stop: str) -> PlanResult:
        tree = self.tree
        result = self.result_from(tree.path_to, int(tree.alive[: tree.n].sum()), elapsed, it, stop)
        return dataclasses.replace(result, trees=(tree,)) if self.options.keep_trees else result

    def result_from(self, path_to: Callable[[int], NDArray[np.float64]], nodes: int, elapsed: float, it: int,
                    stop: str) -> PlanResult:
        """The PlanResult of a finished run (reference or compiled): ``path_to(i)`` gives node i's tree path,
        ``nodes`` the living nodes; the best node, cost curve and pruned count are this search's."""
        problem = self.problem
        extra = {"pruned": float(self.pruned)}
        if self.best_node < 0:
            return PlanResult(self.name, False, f"no solution: {stop}", np.empty((0, problem.dim)), None,
                              elapsed, it, nodes, extra=extra)
        path = path_to(self.best_node)
        gap = float(np.linalg.norm(path[-1] - problem.goal))
        if gap > problem.goal_tolerance:
            path = np.vstack([path, self._goal_entry(path[-1], gap)])
        return PlanResult(self.name, True, f"solved; {stop}", path, self.time_to_first, elapsed, it,
                          nodes, tuple(self.cost_curve), extra=extra)


def plan_rrt_star(problem: Problem, options: RRTStarOptions | None = None,
                  rng: np.random.Generator | int | None = None,
                  on_event: OnTreeEvent | None = None) -> PlanResult:
    """Plan with RRT*; runs to the node budget, time budget or iteration budget and returns the best path."""
    return RRTStarSearch(problem, options or RRTStarOptions(), as_rng(rng), on_event).run()
