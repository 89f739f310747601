"""Dynamic RRT: repair the tree when obstacles appear instead of replanning (Ferguson et al. 2006).

1. Plan with goal-biased RRT in the initial world.
2. Obstacles appear (``Problem.added_checker``: the new obstacles alone). Every tree edge is checked
   against them in one batch; each invalid edge cuts off its subtree, and the rest of the tree stays.
3. If the first path survived, it is kept. Otherwise the part of the old tree cut off beyond the last
   blocked edge of the path, which still reaches the goal along the old path, is re-rooted at the goal
   (Ferguson's goal-rooted tree), and the two trees are rejoined in the changed world
   (``Problem.changed_checker``), cheapest attempt first (:func:`rejoin_trees`):
   a. one free edge between them (one batched check over the node pairs, for coarse trees);
   b. ``PRE_JOIN`` RRT-Connect iterations (a local detour is often found in a few);
   c. one random waypoint that both trees see, or else two waypoints, one seen by each tree, joined by
      a free edge (one or two batched checks over ``VIA_WAYPOINTS`` uniform waypoints). When obstacles
      close a whole corridor, both trees still cover much of the space around the new route, and this
      finds it far more cheaply than regrowing (at the report's step of 0.5 m it cut the repair from a
      third of a fresh plan to a tenth on seed_2d_dynamic);
   d. RRT-Connect until the trees meet; the greedy parameter pulls each toward the other's root.
   Removed nodes leave the nearest-neighbour index, so queries cost what the living tree costs.
The result reports the repair time and, for comparison, the time of a fresh plan from scratch with
the same RRT options on the changed world.

The running global planner repairs with the same pieces (:func:`goal_rooted_tree`, :func:`rejoin_trees`) on
a changed occupancy grid: :mod:`rrtcore.grid_repair`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order
from scipy.spatial.distance import cdist

from ..errors import PlannerError
from ..events import OnTreeEvent
from ..problem import Problem
from ..result import PlanResult
from ..tree import Tree
from .base import Budget, as_rng, check_fraction, check_positive, resolve_step
from .rrt import RRTOptions, finish_path, grow_rrt
from .rrt_connect import join_trees

__all__ = ["DynamicRRTOptions", "goal_rooted_tree", "plan_dynamic_rrt", "rejoin_trees", "tree_edges"]

#: The repair regrows with the classic EXTEND (RRT-Connect's ``partial = 0``): nodes placed short of a
#: contact crowd the cut and slowed the regrowth (repair/fresh 0.31 vs 0.23 on seed_2d_dynamic at 1 m).
REPAIR_PARTIAL = 0.0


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
        # the repair runs the numpy planners, so the fresh plan it is compared with must run them too
        return RRTOptions(step=self.step, goal_bias=self.goal_bias, max_iter=self.max_iter,
                          time_limit=self.time_limit, backend="reference")


def _blocked_edges(tree: Tree, added) -> tuple[int, set[int]]:
    """Nodes whose edge from their parent the added obstacles block (one batch); (edges checked, nodes)."""
    n = tree.n
    child = np.flatnonzero(tree.alive[:n] & (tree.parent[:n] >= 0))
    pts = tree.points
    blocked = ~added.segments_free(pts[tree.parent[child]], pts[child])
    return int(child.size), set(child[blocked].tolist())


def tree_edges(tree: Tree, blocked: set[int] | None = None) -> NDArray[np.intp]:
    """(m, 2) the living tree's edges (parent, child), without those into ``blocked`` nodes."""
    child = np.flatnonzero(tree.alive[: tree.n] & (tree.parent[: tree.n] >= 0))
    if blocked:
        child = child[~np.isin(child, np.fromiter(blocked, dtype=np.intp, count=len(blocked)))]
    return np.column_stack([tree.parent[child], child]).astype(np.intp).reshape(-1, 2)


def goal_rooted_tree(points: NDArray[np.float64], edges: NDArray[np.intp], last: int, goal: NDArray[np.float64],
                     leg: float | None, on_event: OnTreeEvent | None = None) -> Tree:
    """The part of an old search graph that still reaches the goal, as a tree rooted at the goal.

    points: (n, d) the old nodes; edges: (m, 2) node pairs, the old edges the changed world leaves free (either
    direction; duplicates allowed); last: the old solution's last node. Every node joined to ``last`` by free
    edges is kept, re-rooted there breadth first, so a repair reuses the whole explored region that still
    reaches the goal, not only the path (the goal-rooted tree of Ferguson's DRRT). For a start-rooted tree
    whose solution is cut, that is the subtree below the last blocked edge on the path, without the branches
    below other blocked edges. ``leg``: length of the old path's last leg from ``last`` to ``goal`` (0: the
    path ends at that node, which is then the root); None when that leg is blocked (nothing of the old graph
    reaches the goal: the tree is the goal alone).
    """
    root = points[last] if leg == 0 else goal
    goal_tree = Tree(np.asarray(root, dtype=float).copy(), tree_id=1, on_event=on_event)
    if leg is None:
        return goal_tree
    n = points.shape[0]
    if edges.shape[0]:
        graph = coo_matrix((np.ones(edges.shape[0]), (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
        order, pred = breadth_first_order(graph, last, directed=False, return_predecessors=True)
    else:
        order, pred = np.array([last]), np.full(n, -1)
    new_id = np.full(n, -1, dtype=np.intp)
    new_id[last] = goal_tree.add(points[last].copy(), 0, leg) if leg > 0 else 0
    for i in order[1:].tolist():
        p = int(pred[i])
        new_id[i] = goal_tree.add(points[i].copy(), int(new_id[p]), math.dist(points[i], points[p]))
    return goal_tree


#: The direct bridge tries every pair of living start-tree and goal-tree nodes when there are at most this
#: many pairs (coarse trees, where one batch is cheaper than a regrowth iteration).
BRIDGE_PAIRS = 256
#: RRT-Connect iterations tried between the direct bridge and the via bridge (about 20 us each): a local
#: detour is often found in a few, cheaper than the via batch (about 0.3 ms). 8 balances the two shipped
#: cases: at 2, seed_2d_detour's repair/fresh median was 0.35-0.41 on two of four blocks of 100 seeds (its
#: medians sit between the direct edge and the via batch); at 8 it is 0.19-0.26, while seed_2d_dynamic,
#: whose closed corridors need the via batch, goes from 0.19-0.26 to 0.21-0.29.
PRE_JOIN = 8
#: The via bridge draws this many random waypoints and joins each to its ``VIA_NEAR`` nearest nodes of
#: each tree, in one batch; it runs when the two trees have at most ``VIA_MAX_NODES`` living nodes.
VIA_WAYPOINTS = 64
VIA_NEAR = 5
VIA_MAX_NODES = 2000
#: When no waypoint sees both trees, up to this many of the cheapest waypoint pairs (one seen by each
#: tree) are checked for a free edge between them: a path through two waypoints.
VIA_PAIRS = 512


def _path_through(start_tree: Tree, i: int, goal_tree: Tree, j: int,
                  *via: NDArray[np.float64]) -> NDArray[np.float64]:
    """Start-tree path to node i, then the ``via`` points, then the goal-tree path from node j to its root."""
    return np.vstack([start_tree.path_to(i), *(v[None] for v in via), goal_tree.path_to(j)[::-1]])


def _bridge(start_tree: Tree, goal_tree: Tree, checker) -> NDArray[np.float64] | None:
    """The shortest path through one free straight segment between the two trees, or None.

    After a cut both trees usually still cover most of the space; before any regrowth, one batched
    exact check over the node pairs finds whether a single edge rejoins them.
    """
    a = np.flatnonzero(start_tree.alive[: start_tree.n])
    nb = goal_tree.n
    if a.size * nb > BRIDGE_PAIRS:
        return None
    # pair k joins start node a[k // nb] to goal node k % nb
    free = np.flatnonzero(checker.segments_free(np.repeat(start_tree.points[a], nb, axis=0),
                                                np.tile(goal_tree.points, (a.size, 1))))
    if free.size == 0:
        return None
    ia, ib = a[free // nb], free % nb
    gap = goal_tree.points[ib] - start_tree.points[ia]
    total = start_tree.cost[ia] + np.sqrt(np.einsum("ij,ij->i", gap, gap)) + goal_tree.cost[ib]
    k = int(np.argmin(total))
    return _path_through(start_tree, int(ia[k]), goal_tree, int(ib[k]))


def _via_bridge(start_tree: Tree, goal_tree: Tree, checker, bounds: NDArray[np.float64],
                rng: np.random.Generator) -> NDArray[np.float64] | None:
    """The shortest path through one random free waypoint that both trees see, or None.

    When a corridor closes, no single edge rejoins the trees, but both still cover much of the space
    around the new route: ``VIA_WAYPOINTS`` uniform waypoints, each joined to its ``VIA_NEAR`` nearest
    nodes of either tree, are checked in one batch (about 3 us per waypoint with the batched test).
    """
    a = np.flatnonzero(start_tree.alive[: start_tree.n])  # the goal tree's nodes are all alive: ids 0..n-1
    nb = goal_tree.n
    if a.size + nb > VIA_MAX_NODES:
        return None
    w = bounds[:, 0] + (bounds[:, 1] - bounds[:, 0]) * rng.random((VIA_WAYPOINTS, bounds.shape[0]))
    w = w[checker.points_free(w)]
    k = w.shape[0]
    if k == 0:
        return None
    cols = np.arange(k)
    nodes = np.vstack([start_tree.points[a], goal_tree.points])  # both trees' living nodes, start first
    cost = np.concatenate([start_tree.cost[a], goal_tree.cost[:nb]])
    dist = cdist(nodes, w)  # (nodes, waypoints)
    rows = []  # per tree, (near, waypoints): the rows of ``nodes`` joined to each waypoint
    for lo, hi in ((0, a.size), (a.size, a.size + nb)):
        near = min(VIA_NEAR, hi - lo)
        rows.append(lo + np.argpartition(dist[lo:hi], near - 1, axis=0)[:near] if near < hi - lo
                    else np.repeat(np.arange(lo, hi)[:, None], k, axis=1))
    na = rows[0].shape[0]
    rows = np.vstack(rows)
    free = checker.segments_free(nodes[rows.ravel()], np.tile(w, (rows.shape[0], 1))).reshape(rows.shape)
    join = np.where(free, cost[rows] + dist[rows, cols], np.inf)  # cost to come through each free join
    ja, jb = join[:na].argmin(axis=0), na + join[na:].argmin(axis=0)
    best_a, best_b = join[ja, cols], join[jb, cols]  # (waypoints,): cheapest free join from each tree
    total = best_a + best_b
    c = int(np.argmin(total))
    if np.isfinite(total[c]):
        return _path_through(start_tree, int(a[rows[ja[c], c]]), goal_tree, int(rows[jb[c], c] - a.size), w[c])
    # no waypoint sees both trees: a free edge between a waypoint one tree sees and one the other sees
    sa, sb = np.flatnonzero(np.isfinite(best_a)), np.flatnonzero(np.isfinite(best_b))
    if VIA_PAIRS == 0 or sa.size == 0 or sb.size == 0:
        return None
    ia, ib = np.repeat(sa, sb.size), np.tile(sb, sa.size)
    gap = w[ib] - w[ia]
    total = best_a[ia] + np.sqrt(np.einsum("ij,ij->i", gap, gap)) + best_b[ib]
    order = np.argsort(total)[:VIA_PAIRS]
    free = checker.segments_free(w[ia[order]], w[ib[order]])
    if not free.any():
        return None
    k = order[int(np.argmax(free))]
    i, j = int(ia[k]), int(ib[k])
    return _path_through(start_tree, int(a[rows[ja[i], i]]), goal_tree, int(rows[jb[j], j] - a.size), w[i], w[j])


def rejoin_trees(start_tree: Tree, goal_tree: Tree, problem: Problem, step: float, greedy: float,
                 rng: np.random.Generator, budget: Budget, max_iter: int,
                 regrow: Callable[[], Problem | None] | None = None) -> tuple[NDArray[np.float64] | None, int, str]:
    """Join the cut start tree to the goal tree in the changed world; (path, RRT-Connect iterations, the
    stage that joined them: ``edge``, ``waypoint`` or ``regrowth``).

    Cheapest first: one free edge between the trees (:func:`_bridge`), ``PRE_JOIN`` RRT-Connect
    iterations, one free waypoint both trees see (:func:`_via_bridge`), then RRT-Connect until they meet.
    ``regrow``: called once, only when the cheap stages failed, for the problem the regrowth samples (None:
    give up there, unjoined); the grid repair computes its sampling guide only then.
    """
    checker = problem.checker
    path = _bridge(start_tree, goal_tree, checker)
    if path is not None:
        return path, 0, "edge"
    path, it = join_trees(start_tree, goal_tree, problem, step, greedy, rng, budget,
                          max_iter=min(PRE_JOIN, max_iter), partial=REPAIR_PARTIAL)
    if path is not None or it >= max_iter:
        return path, it, "regrowth"
    path = _via_bridge(start_tree, goal_tree, checker, problem.bounds, rng)
    if path is not None:
        return path, it, "waypoint"
    if regrow is not None:
        guided = regrow()
        if guided is None:
            return None, it, "regrowth"
        problem = guided
    path, more = join_trees(start_tree, goal_tree, problem, step, greedy, rng, budget,
                            max_iter=max_iter - it, partial=REPAIR_PARTIAL)
    return path, it + more, "regrowth"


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
    checked, blocked = _blocked_edges(tree, problem.added_checker)
    chain = []
    i = node
    while i >= 0:
        chain.append(i)
        i = int(tree.parent[i])
    chain.reverse()
    last_leg_ok = leg == 0 or problem.added_checker.segment_free(first_path[-2], first_path[-1])
    path_ok = last_leg_ok and not any(i in blocked for i in chain)
    it2 = 0
    removed: list[int] = []
    stage: str | None = None  # how the repair rejoined the trees (None: the first path survived)
    if path_ok:
        final_path = first_path
        repair_message = "first path still valid"
        for i in blocked:
            if tree.alive[i]:
                removed.extend(tree.remove_subtree(i))
    else:
        goal_tree = goal_rooted_tree(tree.points, tree_edges(tree, blocked), chain[-1], problem.goal,
                                     leg if last_leg_ok else None, tree.on_event)
        for i in blocked:
            if tree.alive[i]:
                removed.extend(tree.remove_subtree(i))
        repair_budget = Budget(options.max_iter, options.time_limit).start()
        changed_problem = Problem(changed, problem.bounds, problem.start, problem.goal, problem.goal_tolerance,
                                  name=problem.name)
        step = resolve_step(options.step, problem)
        final, it2, stage = rejoin_trees(tree, goal_tree, changed_problem, step, options.greedy, rng,
                                         repair_budget, options.max_iter)
        if final is None:
            elapsed = budget.elapsed()
            return PlanResult("dynamic_rrt", False, f"repair failed: {repair_budget.reason(it2)}", first_path,
                              t_first, elapsed, it1 + it2, int(tree.alive[: tree.n].sum()),
                              replan_time_s=time.perf_counter() - t0, replan_needed=True)
        final_path = final
        repair_message = (f"repaired ({stage}) after cutting {len(removed)} of {checked + 1} nodes, reusing "
                          f"{goal_tree.n - 1} of them as a goal tree")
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
                      replan_needed=not path_ok, repair_stage=stage,
                      extra={"removed_nodes": float(len(removed))})
