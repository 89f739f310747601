"""The arm's path planners: p-RRT and p-RRT* on the tool position at a fixed orientation, RRT-Connect in joint space.

The course report (section 4.2) plans the tool *position* in 3D with goal-biased RRT ("p-RRT") and with RRT*'s
choose-parent and rewire ("p-RRT*"), the orientation held at R at every waypoint, and solves IK per waypoint.
Here every tree node stores the configuration (6,) [rad] it was reached with, and a tree edge is valid only if
the IK follows it continuously on one branch, within the limits and collision-free
(:meth:`rrtcore.arm.task_space.TaskSpace.check_segment`). Hence:

* :func:`p_rrt`: sample the goal with probability ``goal_bias``, else uniformly in the sampling box; steer from
  the nearest node by at most ``step_size`` [m]; add the node if the segment is valid; the goal is reached
  exactly (a final edge to the goal point), so the tool ends on the goal pose (IK exact to 1e-9). A node whose
  step towards the goal was invalid is not stepped towards the goal again (the check would fail the same way).
* :func:`p_rrt_star`: the same, plus ChooseParent (among the nodes within ``rewire_radius``, the cheapest valid
  one by cost-to-come + distance, the cost being the tool path length [m]) and Rewire (a neighbour is re-parented
  through the new node when cheaper *and* the IK along the new edge ends on the neighbour's stored configuration
  within 1e-6 rad, i.e. on the same branch; otherwise its subtree's configurations would be wrong). It keeps
  iterating ``refine_iterations`` after the first solution (asymptotically optimal in the limit).
* :func:`rrt_connect_joint`: RRT-Connect (Kuffner & LaValle) in joint space from the start configuration to a
  goal configuration (the caller's: MoveIt-style, the collision-free closed-form branch nearest the start):
  rrtcore's own planner loop (:func:`rrtcore.planners.rrt_connect.join_trees`, two rrtcore trees with their
  nearest index) through :class:`rrtcore.arm.config_space.JointSpaceChecker`, joint lines checked with the
  collision model's ``edge_free`` sampling. It does **not** hold the orientation between waypoints (a straight
  joint-space line turns the tool): ``holds_orientation`` is False on its result.

The task-space trees are rrtcore :class:`~rrtcore.tree.Tree` objects too (nearest-neighbour index, rewiring
with the cost change propagated), each node's configuration stored beside it.

:func:`shortcut_task_path` and :func:`shortcut_joint_path` then shorten a path greedily (from each kept point,
the farthest later point it reaches by one valid edge; for task paths that edge must end on the stored
configuration there, as for rewiring). Every planner returns a :class:`PathPlanResult` with the tree edges
(E, 2, 3) [m] of tool positions for recording.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..planners.base import Budget
from ..planners.rrt_connect import join_trees
from ..problem import Problem
from ..smoothing import farthest_first, greedy_shortcut_indices
from ..tree import Tree
from ..validate import check_integer, check_number
from .config_space import JointSpaceChecker
from .constants import ARM_DOF
from .errors import ArmError
from .pieper import ARM_GEOMETRY
from .task_space import EdgeStats, TaskSpace, tool_poses

__all__ = [
    "PLANNERS",
    "SAME_BRANCH_TOL",
    "PathPlanResult",
    "TaskPlannerOptions",
    "p_rrt",
    "p_rrt_star",
    "rrt_connect_joint",
    "sampling_box",
    "shortcut_joint_path",
    "shortcut_task_path",
]

PLANNERS: tuple[str, ...] = ("p_rrt", "p_rrt_star", "rrt_connect_joint")
"""The planner names :func:`rrtcore.arm.pipeline.plan_arm` accepts."""
SAME_BRANCH_TOL = 1e-6
"""[rad] an edge that should end on a stored configuration must end within this of it (max abs per joint)."""


@dataclass(frozen=True)
class TaskPlannerOptions:
    """Options of the three planners (each uses the fields its docstring names).

    step_size [m]: p-RRT(*) steer distance. goal_bias: probability of sampling the goal (p-RRT(*) and the joint
    planner). rewire_radius [m]: p-RRT* neighbourhood. refine_iterations: p-RRT* iterations after the first
    solution. sample_margin [m]: the sampling box is the box around start and goal grown by this, clipped to the
    tool's reach at the held orientation (:func:`sampling_box`); bounds: an explicit box ((3,), (3,)) [m] instead.
    joint_step [rad]: RRT-Connect steer distance (Euclidean in joint space). max_iterations, max_time_s [s]: the
    search budget (sampling iterations, wall time); exceeded without a path, the planner fails.
    """

    step_size: float = 0.08
    goal_bias: float = 0.25
    rewire_radius: float = 0.13
    refine_iterations: int = 20
    sample_margin: float = 0.2
    bounds: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    joint_step: float = 0.4
    max_iterations: int = 5000
    max_time_s: float = 5.0

    def __post_init__(self) -> None:
        def number(name: str, **rule: object) -> None:
            check_number(getattr(self, name), f"TaskPlannerOptions: {name}", got="; got", error=ArmError,
                         **rule)  # type: ignore[arg-type]

        for name in ("step_size", "rewire_radius", "joint_step", "max_time_s"):
            number(name, low=0.0, strict=True)
        number("sample_margin", low=0.0)
        number("goal_bias", low=0.0, high=1.0, strict_high=True)
        for name, low in (("refine_iterations", 0), ("max_iterations", 1)):
            check_integer(getattr(self, name), f"TaskPlannerOptions: {name}", low=low, got="; got", error=ArmError)
        if self.bounds is not None:
            lo, hi = (np.asarray(b, dtype=np.float64) for b in self.bounds)
            if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo) & np.isfinite(hi)) or not np.all(
                    lo < hi):
                raise ArmError(f"TaskPlannerOptions: bounds must be ((3,), (3,)) finite with lo < hi; got "
                               f"{self.bounds!r}")


@dataclass(frozen=True, eq=False)
class PathPlanResult:
    """Outcome of one planner run.

    positions (n, 3) [m]: the tool positions of the path from start to goal ((0, 3) on failure); q (n, 6) [rad]:
    the configurations there; tree_edges (E, 2, 3) [m]: every tree edge as (parent, child) tool positions (for
    the joint planner: of both trees, by FK); holds_orientation: whether the tool keeps the orientation between
    waypoints (False for ``rrt_connect_joint``); cost [m] the tool path length (joint planner: [rad] the joint
    path length); time_to_first_s, elapsed_s [s]; iterations; nodes; cost_curve: (time [s], best cost) at each
    improvement; edge_stats: the segment checks of the search (counts, failure kinds, IK and collision time).
    """

    planner: str
    success: bool
    message: str
    positions: NDArray[np.float64]
    q: NDArray[np.float64]
    tree_edges: NDArray[np.float64]
    holds_orientation: bool
    cost: float
    time_to_first_s: float | None
    elapsed_s: float
    iterations: int
    nodes: int
    cost_curve: tuple[tuple[float, float], ...] = ()
    edge_stats: EdgeStats = field(default_factory=EdgeStats)


def sampling_box(start: ArrayLike, goal: ArrayLike, margin: float,
                 rotation: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(lo (3,), hi (3,)) [m]: the box around start and goal (3,) [m] grown by ``margin`` [m], clipped to the
    box of tool positions whose wrist centre the arm can reach with the tool at ``rotation`` (3, 3)."""
    g = ARM_GEOMETRY
    rot = np.asarray(rotation, dtype=np.float64)
    wrist_to_tool = g.d6 * rot[:, 2]  # tool origin = wrist centre + this (TOOL_TRANSFORM is the identity)
    centre = g.shoulder + wrist_to_tool
    pts = np.vstack([start, goal])
    lo = np.maximum(pts.min(axis=0) - margin, centre - g.wrist_reach)
    hi = np.minimum(pts.max(axis=0) + margin, centre + g.wrist_reach)
    return lo, np.maximum(hi, lo + 1e-6)


class _Tree:
    """rrtcore's :class:`~rrtcore.tree.Tree` of tool positions (its parents, costs-to-come, children and
    nearest-neighbour index) with each node's configuration (n, 6) [rad] beside it."""

    def __init__(self, p: NDArray[np.float64], q: NDArray[np.float64]) -> None:
        self.tree = Tree(np.array(p, dtype=np.float64), capacity=256)
        self.q = np.empty((256, ARM_DOF))
        self.q[0] = q

    @property
    def n(self) -> int:
        return self.tree.n

    @property
    def p(self) -> NDArray[np.float64]:
        return self.tree.points

    @property
    def cost(self) -> NDArray[np.float64]:
        return self.tree.cost

    @property
    def parent(self) -> NDArray[np.intp]:
        return self.tree.parent

    def add(self, p: NDArray[np.float64], q: NDArray[np.float64], parent: int, edge: float) -> int:
        """Add p (reached with q) under ``parent`` by an edge of length ``edge`` [m]; returns its index."""
        i = self.tree.add(p, parent, edge)
        if i >= self.q.shape[0]:
            self.q = np.vstack([self.q, np.empty_like(self.q)])
        self.q[i] = q
        return i

    def nearest(self, x: NDArray[np.float64]) -> int:
        return self.tree.nearest_alive(x)[0]

    def within(self, x: NDArray[np.float64], radius: float) -> NDArray[np.intp]:
        """The nodes within ``radius`` of x, in index order (so that ties keep their order)."""
        return np.sort(self.tree.index.within(x, radius))

    def reparent(self, i: int, parent: int, edge: float) -> None:
        self.tree.rewire(i, parent, edge)

    def branch(self, i: int) -> list[int]:
        out = [i]
        while self.parent[out[-1]] >= 0:
            out.append(int(self.parent[out[-1]]))
        return out[::-1]

    def edges(self) -> NDArray[np.float64]:
        """(n - 1, 2, 3) (parent, child) rows."""
        return _tree_edges(self.tree)


def _tree_edges(tree: Tree) -> NDArray[np.float64]:
    """(n - 1, 2, d) the (parent, child) rows of an rrtcore tree."""
    child = np.flatnonzero(tree.parent[:tree.n] >= 0)
    return np.stack([tree.points[tree.parent[child]], tree.points[child]], axis=1)


def _steer(a: NDArray[np.float64], b: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    d = float(np.linalg.norm(b - a))
    return b.copy() if d <= step else a + (b - a) * (step / d)


def _task_result(name: str, tree: _Tree, goal_node: int, space: TaskSpace, t0: float, first: float | None,
                 iterations: int, curve: list[tuple[float, float]], message: str) -> PathPlanResult:
    stats = space.stats
    if goal_node >= 0:
        idx = tree.branch(goal_node)
        positions, q, cost, ok = tree.p[idx].copy(), tree.q[idx].copy(), float(tree.cost[goal_node]), True
    else:
        positions, q, cost, ok = np.empty((0, 3)), np.empty((0, ARM_DOF)), math.inf, False
    return PathPlanResult(name, ok, message, positions, q, tree.edges(), True, cost, first,
                          time.perf_counter() - t0, iterations, tree.n, tuple(curve), stats.copy())


def _budget_message(name: str, iterations: int, nodes: int, elapsed: float, opt: TaskPlannerOptions) -> str:
    return (f"{name}: search budget exceeded without reaching the goal: {iterations} iterations, {nodes} nodes, "
            f"{elapsed:.3f} s (budget max_iterations={opt.max_iterations}, max_time_s={opt.max_time_s:g})")


def _check_task_inputs(space: TaskSpace, start: ArrayLike, q_start: ArrayLike,
                       goal: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    ps, qs, pg = (np.asarray(v, dtype=np.float64) for v in (start, q_start, goal))
    if ps.shape != (3,) or pg.shape != (3,) or qs.shape != (ARM_DOF,):
        raise ArmError(f"start and goal must be (3,) positions [m] and q_start ({ARM_DOF},); got shapes {ps.shape}, "
                       f"{pg.shape}, {qs.shape}")
    return ps, qs, pg


def p_rrt(space: TaskSpace, start: ArrayLike, q_start: ArrayLike, goal: ArrayLike, rng: np.random.Generator,
          options: TaskPlannerOptions | None = None) -> PathPlanResult:
    """Goal-biased RRT on the tool position (3,) [m] from ``start`` (reached with ``q_start`` (6,) [rad]) to
    ``goal``, the orientation held at ``space.rotation``; ``rng`` draws the samples. See the module docstring."""
    return _task_rrt("p_rrt", space, start, q_start, goal, rng, options, star=False)


def p_rrt_star(space: TaskSpace, start: ArrayLike, q_start: ArrayLike, goal: ArrayLike, rng: np.random.Generator,
               options: TaskPlannerOptions | None = None) -> PathPlanResult:
    """Goal-biased RRT* (choose-parent, rewire on the same branch) on the tool position; as :func:`p_rrt`."""
    return _task_rrt("p_rrt_star", space, start, q_start, goal, rng, options, star=True)


def _task_rrt(name: str, space: TaskSpace, start: ArrayLike, q_start: ArrayLike, goal: ArrayLike,
              rng: np.random.Generator, options: TaskPlannerOptions | None, *, star: bool) -> PathPlanResult:
    opt = TaskPlannerOptions() if options is None else options
    ps, qs, pg = _check_task_inputs(space, start, q_start, goal)
    t0 = time.perf_counter()
    lo, hi = ((np.asarray(opt.bounds[0]), np.asarray(opt.bounds[1])) if opt.bounds is not None
              else sampling_box(ps, pg, opt.sample_margin, space.rotation))
    tree = _Tree(ps, qs)
    goal_node = -1
    first: float | None = None
    curve: list[tuple[float, float]] = []
    refine = 0
    it = 0
    step = opt.step_size
    blocked_to_goal: set[int] = set()  # nodes whose steer towards the goal was invalid
    while it < opt.max_iterations:
        if time.perf_counter() - t0 > opt.max_time_s:
            break
        if goal_node >= 0:
            if not star or refine >= opt.refine_iterations:
                break
            refine += 1
        it += 1
        to_goal = goal_node < 0 and rng.random() < opt.goal_bias
        x_rand = pg if to_goal else rng.uniform(lo, hi)
        near = tree.nearest(x_rand)
        if to_goal and near in blocked_to_goal:
            continue  # this node's step towards the goal failed before: the same check would fail again
        x_new = _steer(tree.p[near], x_rand, step)
        if float(np.linalg.norm(x_new - tree.p[near])) < 1e-9:
            continue
        if star:
            new = _choose_parent_and_add(tree, space, x_new, near, opt.rewire_radius)
        else:
            res = space.check_segment(tree.p[near], tree.q[near], x_new)
            new = -1 if not res.ok else tree.add(x_new, res.q_end, near, float(np.linalg.norm(x_new - tree.p[near])))
        if new < 0:
            if to_goal:
                blocked_to_goal.add(near)
            continue
        if star:
            _rewire(tree, space, new, opt.rewire_radius)
        if goal_node < 0:
            if float(np.linalg.norm(x_new - pg)) <= 1e-12:
                goal_node = new
            elif float(np.linalg.norm(x_new - pg)) <= step:
                if star:
                    goal_node = _choose_parent_and_add(tree, space, pg.copy(), new, opt.rewire_radius)
                else:
                    res = space.check_segment(x_new, tree.q[new], pg)
                    if res.ok:
                        goal_node = tree.add(pg.copy(), res.q_end, new, float(np.linalg.norm(pg - x_new)))
            if goal_node >= 0:
                first = time.perf_counter() - t0
                curve.append((first, float(tree.cost[goal_node])))
        elif star and tree.cost[goal_node] < curve[-1][1] - 1e-12:
            curve.append((time.perf_counter() - t0, float(tree.cost[goal_node])))
    elapsed = time.perf_counter() - t0
    if goal_node < 0:
        return _task_result(name, tree, -1, space, t0, None, it, curve,
                            _budget_message(name, it, tree.n, elapsed, opt))
    return _task_result(name, tree, goal_node, space, t0, first, it, curve,
                        f"{name}: reached the goal after {it} iterations, {tree.n} nodes")


def _choose_parent_and_add(tree: _Tree, space: TaskSpace, x_new: NDArray[np.float64], near: int,
                           radius: float) -> int:
    """Extend from ``near`` to x_new, then ChooseParent: among the nodes within ``radius`` of x_new whose
    cost-to-come + distance beats ``near``'s, the cheapest with a valid segment to x_new; add x_new under it.
    Returns the new node, or -1 when the segment from ``near`` is invalid (then x_new is dropped, as in RRT*:
    one check rejects a sample) or x_new is already a node."""
    d_near = float(np.linalg.norm(tree.p[near] - x_new))
    if d_near < 1e-9:
        return -1
    res = space.check_segment(tree.p[near], tree.q[near], x_new)
    if not res.ok:
        return -1
    best, best_cost, best_q, best_edge = near, float(tree.cost[near]) + d_near, res.q_end, d_near
    cand = tree.within(x_new, radius)
    dist = np.linalg.norm(tree.p[cand] - x_new, axis=1)
    total = tree.cost[cand] + dist
    for k in np.argsort(total, kind="stable").tolist():
        if total[k] >= best_cost - 1e-12:
            break
        i = int(cand[k])
        if dist[k] < 1e-9:
            return -1  # x_new is already a node
        res = space.check_segment(tree.p[i], tree.q[i], x_new)
        if res.ok:
            best, best_cost, best_q, best_edge = i, float(total[k]), res.q_end, float(dist[k])
            break
    return tree.add(x_new, best_q, best, best_edge)


def _rewire(tree: _Tree, space: TaskSpace, new: int, radius: float) -> None:
    """Rewire: re-parent each neighbour through ``new`` when that is cheaper and the IK along the edge ends on the
    neighbour's stored configuration (same branch, within SAME_BRANCH_TOL)."""
    x = tree.p[new]
    for i in tree.within(x, radius).tolist():
        if i == new or i == tree.parent[new]:
            continue
        d = float(np.linalg.norm(tree.p[i] - x))
        c = tree.cost[new] + d
        if c >= tree.cost[i] - 1e-9:
            continue
        res = space.check_segment(x, tree.q[new], tree.p[i])
        if res.ok and float(np.abs(res.q_end - tree.q[i]).max()) <= SAME_BRANCH_TOL:
            tree.reparent(i, new, d)


def shortcut_task_path(space: TaskSpace, positions: ArrayLike, q: ArrayLike,
                       deadline: float | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Greedy shortcut of a task path (n, 3) [m] with configurations (n, 6) [rad]: from each kept point, the farthest
    later point reached by one valid segment ending on its stored configuration. Returns the kept (m, 3) and
    (m, 6), m <= n, start and goal kept. ``deadline`` (a ``time.perf_counter`` value): stop shortening then."""
    pos = np.asarray(positions, dtype=np.float64)
    qs = np.asarray(q, dtype=np.float64)

    def joins(i: int, j: int) -> bool:
        res = space.check_segment(pos[i], qs[i], pos[j])
        return res.ok and float(np.abs(res.q_end - qs[j]).max()) <= SAME_BRANCH_TOL

    keep = greedy_shortcut_indices(pos.shape[0], farthest_first(joins, deadline))
    return pos[keep].copy(), qs[keep].copy()


def shortcut_joint_path(space: TaskSpace, q: ArrayLike,
                        deadline: float | None = None) -> NDArray[np.float64]:
    """Greedy shortcut of a joint path (n, 6) [rad]: from each kept point, the farthest later one joined by a
    collision-free line (``edge_free`` sampling). Returns the kept (m, 6), m <= n."""
    qs = np.asarray(q, dtype=np.float64)
    keep = greedy_shortcut_indices(qs.shape[0], farthest_first(lambda i, j: space.polyline_free(qs[[i, j]]), deadline))
    return qs[keep].copy()


def rrt_connect_joint(space: TaskSpace, q_start: ArrayLike, q_goal: ArrayLike, rng: np.random.Generator,
                      options: TaskPlannerOptions | None = None) -> PathPlanResult:
    """RRT-Connect in joint space from q_start to q_goal (6,) [rad], both collision-free and within the scene's
    limits: rrtcore's :func:`~rrtcore.planners.rrt_connect.join_trees` on two rrtcore trees, through the
    :class:`~rrtcore.arm.config_space.JointSpaceChecker` of ``space`` (samples uniform within the limits, the
    other tree's root with probability ``goal_bias``, steer ``joint_step`` [rad], greedy connect, lines checked
    like ``edge_free``). The path found is checked once more line by line (:meth:`TaskSpace.polyline_collision`).
    The tool orientation is **not** held between waypoints."""
    opt = TaskPlannerOptions() if options is None else options
    q0, q1 = (np.asarray(v, dtype=np.float64) for v in (q_start, q_goal))
    if q0.shape != (ARM_DOF,) or q1.shape != (ARM_DOF,):
        raise ArmError(f"q_start and q_goal must be ({ARM_DOF},); got shapes {q0.shape}, {q1.shape}")
    t0 = time.perf_counter()
    checker = JointSpaceChecker(space)
    problem = Problem(checker, checker.bounds, q0, q1, goal_tolerance=0.0, name="arm joint space")  # type: ignore[arg-type]
    trees = (Tree(q0.copy(), tree_id=0, capacity=256), Tree(q1.copy(), tree_id=1, capacity=256))
    budget = Budget(opt.max_iterations, opt.max_time_s).start()
    path, it = join_trees(trees[0], trees[1], problem, opt.joint_step, opt.goal_bias, rng, budget,
                          checker=checker, max_iter=opt.max_iterations)  # type: ignore[arg-type]
    elapsed = time.perf_counter() - t0
    edges = np.vstack([_tree_edges(t) for t in trees]) if sum(t.n for t in trees) > 2 else np.empty((0, 2, ARM_DOF))
    tree_edges = (tool_poses(edges.reshape(-1, ARM_DOF))[:, :3, 3].reshape(-1, 2, 3) if edges.shape[0]
                  else np.empty((0, 2, 3)))
    nodes = trees[0].n + trees[1].n
    stats = space.stats
    message = ""
    if path is not None:
        bad = space.polyline_collision(path)
        if bad >= 0:  # a node between two free samples of its segment, whose own line is not: rare
            message = (f"rrt_connect_joint: the trees met after {it} iterations, but the path's line {bad} collides "
                       "when checked on its own (sampling between the search's samples)")
            path = None
    if path is None:
        return PathPlanResult("rrt_connect_joint", False,
                              message or _budget_message("rrt_connect_joint", it, nodes, elapsed, opt),
                              np.empty((0, 3)), np.empty((0, ARM_DOF)), tree_edges, False, math.inf, None, elapsed,
                              it, nodes, (), stats.copy())
    cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return PathPlanResult("rrt_connect_joint", True, f"rrt_connect_joint: trees met after {it} iterations, "
                          f"{nodes} nodes", tool_poses(path)[:, :3, 3], path, tree_edges, False, cost, elapsed,
                          elapsed, it, nodes, ((elapsed, cost),), stats.copy())
