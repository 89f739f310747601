"""RRT* (and Informed RRT*) with every iteration compiled: sample, nearest, steer, exact check,
choose-parent, add, rewire with cost propagation, goal legs, best-cost bookkeeping and pruning.

The loop is :meth:`rrtcore.planners.rrt_star.RRTStarSearch.run` (the reference) statement for
statement, drawing from the caller's Generator through :mod:`.rng`; the uniform sampler runs inside,
the informed sampler (and a sampling guide) stay in Python: the kernel returns when it needs their next
block, and Python refills it from the same Generator, so the stream is the reference's.
Children are kept as doubly linked sibling lists, so a rewire detaches a node in O(1) and the cost
change reaches its descendants by a walk of the subtree.

The kernel runs in chunks of iterations and returns between them; the caller stamps each chunk with
the clock, and each improvement of the best cost gets the time interpolated from its iteration.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .geometry import clearance, first_hit
from .kdtree import kd_insert, kd_k_nearest, kd_nearest, kd_within
from .rng import handle, next_double

if TYPE_CHECKING:
    from ..planners.rrt_star import RRTStarSearch
    from ..result import PlanResult

__all__ = ["StarArrays", "run_star", "star_loop"]

# links rows
PARENT, LEFT, RIGHT, AXIS, CHILD, NEXT, PREV = 0, 1, 2, 3, 4, 5, 6
# int state fields
S_IT, S_N, S_NGOAL, S_BEST, S_PENDING, S_UB, S_IB, S_IBN, S_NCURVE, S_PRUNED, S_STOP, S_NEWCOST = range(12)
# float state fields
F_BEST, F_LASTPRUNE, F_SETCOST = range(3)
#: Stop codes in state[S_STOP].
RUNNING, STOP_ITER, STOP_NODES, STOP_FIRST, STOP_OPTIMAL, NEED_SAMPLES, NEED_ROOM, CHUNK_END = range(8)
SAMPLE_BLOCK = 256  # as rrtcore.sampling.UniformSampler
#: Iterations per kernel call: the caller reads the clock between calls (time limit, cost-curve times).
CHUNK = 256


@njit(cache=True, nogil=True)
def _seg_free(a, b, box_lo, box_hi, centres, r2):  # pragma: no cover - compiled
    return first_hit(a, b, box_lo, box_hi, centres, r2) > 1.0


@njit(cache=True, nogil=True)
def _detach(links, i):  # pragma: no cover - compiled
    p = links[PARENT, i]
    nx, pv = links[NEXT, i], links[PREV, i]
    if pv >= 0:
        links[NEXT, pv] = nx
    elif p >= 0:
        links[CHILD, p] = nx
    if nx >= 0:
        links[PREV, nx] = pv
    links[NEXT, i] = -1
    links[PREV, i] = -1


@njit(cache=True, nogil=True)
def _attach(links, i, p):  # pragma: no cover - compiled
    links[PARENT, i] = p
    first = links[CHILD, p]
    links[NEXT, i] = first
    links[PREV, i] = -1
    if first >= 0:
        links[PREV, first] = i
    links[CHILD, p] = i


@njit(cache=True, nogil=True)
def _add_cost_to_subtree(links, cost, i, delta, stack):  # pragma: no cover - compiled
    sp = 1
    stack[0] = i
    while sp > 0:
        sp -= 1
        j = stack[sp]
        cost[j] += delta
        c = links[CHILD, j]
        while c >= 0:
            stack[sp] = c
            sp += 1
            c = links[NEXT, c]


@njit(cache=True, nogil=True)
def _remove_subtree(links, alive, i, stack):  # pragma: no cover - compiled
    """Detach node i and mark it and its descendants dead; returns how many."""
    _detach(links, i)
    sp = 1
    stack[0] = i
    count = 0
    while sp > 0:
        sp -= 1
        j = stack[sp]
        alive[j] = False
        count += 1
        c = links[CHILD, j]
        while c >= 0:
            stack[sp] = c
            sp += 1
            c = links[NEXT, c]
        links[CHILD, j] = -1
        links[PARENT, j] = -1
    return count


@njit(cache=True, nogil=True)
def _prune(pts, links, cost, alive, n, goal, tol, best, goal_nodes, goal_legs, state, mark, stack):
    """The reference's ``_prune``: drop each subtree whose root has cost + h > best (h: the distance to
    the goal ball), in id order, roots only; keep the goal nodes that live."""  # pragma: no cover
    d = pts.shape[1]
    limit = best * (1 + 1e-9)
    for i in range(n):
        mark[i] = False
        if alive[i]:
            s = 0.0
            for k in range(d):
                f = pts[i, k] - goal[k]
                s += f * f
            h = max(math.sqrt(s) - tol, 0.0)
            if cost[i] + h > limit:
                mark[i] = True
    pruned = 0
    for i in range(n):
        if mark[i] and alive[i]:
            p = links[PARENT, i]
            if p < 0 or not mark[p]:
                pruned += _remove_subtree(links, alive, i, stack)
    m = 0
    for j in range(state[S_NGOAL]):
        if alive[goal_nodes[j]]:
            goal_nodes[m] = goal_nodes[j]
            goal_legs[m] = goal_legs[j]
            m += 1
    state[S_NGOAL] = m
    state[S_PRUNED] += pruned


@njit(cache=True, nogil=True)
def star_loop(bitgen, pts, links, cost, clear, alive, goal_nodes, goal_legs, curve_it, curve_c, state, fstate,
              buf, ibuf, lo, span, goal, box_lo, box_hi, centres, r2, params, iparams, stack, bounds, nb_i,
              nb_d2, mark, x_new):  # pragma: no cover - compiled
    """Run RRT* iterations until a stop, a chunk end (``iparams[0]`` iterations), a full array or an
    empty informed buffer; state[S_STOP] says which (see the stop codes).

    params: [step, goal_bias, k_rrt, r_rrt, goal tolerance, c_min, prune_ratio, max_nodes (inf: none)];
    iparams: [chunk end iteration, max_iter, radius rule 0/1, informed 0/1, stop_at_first 0/1].
    Scratch arrays (``stack``, ``bounds``, ``nb_i``, ``nb_d2``, ``mark``) are as long as the tree's arrays.
    """
    step, goal_bias, k_rrt, r_rrt, tol, c_min, prune_ratio, max_nodes = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6], params[7])
    chunk_end, max_iter, radius_rule, informed, stop_first = iparams[0], iparams[1], iparams[2], iparams[3], iparams[4]
    d = pts.shape[1]
    cap = pts.shape[0]
    ccap = curve_it.shape[0]
    target = np.empty(d)
    entry = np.empty(d)
    it = state[S_IT]
    n = state[S_N]
    while True:
        if state[S_PENDING] == 0:
            if it >= max_iter:
                state[S_STOP] = STOP_ITER
                break
            if n >= max_nodes:
                state[S_STOP] = STOP_NODES
                break
            if it >= chunk_end:
                state[S_STOP] = CHUNK_END
                break
            if n + 1 > cap or state[S_NGOAL] + 1 > goal_nodes.shape[0] or state[S_NCURVE] + 1 > ccap:
                state[S_STOP] = NEED_ROOM
                break
            it += 1
            u = next_double(bitgen)
            if u < goal_bias:
                for k in range(d):
                    target[k] = goal[k]
            elif informed == 1 and fstate[F_BEST] < math.inf:
                if state[S_IB] >= state[S_IBN]:
                    state[S_PENDING] = 1
                    state[S_STOP] = NEED_SAMPLES
                    break
                for k in range(d):
                    target[k] = ibuf[state[S_IB], k]
                state[S_IB] += 1
            else:
                ub = state[S_UB]
                if ub == SAMPLE_BLOCK:
                    for r in range(SAMPLE_BLOCK):
                        for k in range(d):
                            buf[r, k] = next_double(bitgen)
                    for r in range(SAMPLE_BLOCK):
                        for k in range(d):
                            buf[r, k] = lo[k] + span[k] * buf[r, k]
                    ub = 0
                for k in range(d):
                    target[k] = buf[ub, k]
                state[S_UB] = ub + 1
        else:  # resumed after Python refilled the informed buffer
            state[S_PENDING] = 0
            for k in range(d):
                target[k] = ibuf[state[S_IB], k]
            state[S_IB] += 1
        i_near, _ = kd_nearest(pts, links[LEFT], links[RIGHT], links[AXIS], alive, target, stack, bounds)
        s2 = 0.0
        for k in range(d):
            dk = target[k] - pts[i_near, k]
            s2 += dk * dk
        dist = math.sqrt(s2)
        if dist <= step:
            for k in range(d):
                x_new[k] = target[k]
        else:
            f = step / dist
            for k in range(d):
                x_new[k] = pts[i_near, k] + (target[k] - pts[i_near, k]) * f
            dist = step
        if dist <= 0.0:
            continue
        if dist > clear[i_near] and not _seg_free(pts[i_near], x_new, box_lo, box_hi, centres, r2):
            continue
        # neighbours, in id order
        if radius_rule == 0:
            kk = math.ceil(k_rrt * math.log(n + 1))
            kk = min(kk, nb_i.shape[0])
            m = kd_k_nearest(pts, links[LEFT], links[RIGHT], links[AXIS], alive, x_new, kk, nb_i, nb_d2, stack,
                             bounds)
        else:
            r = min(step, r_rrt * (math.log(n + 1) / (n + 1)) ** (1.0 / d))
            m = kd_within(pts, links[LEFT], links[RIGHT], links[AXIS], alive, x_new, r * r, nb_i, stack)
            for j in range(m):
                nb_d2[j] = 0.0
                for k in range(d):
                    f = pts[nb_i[j], k] - x_new[k]
                    nb_d2[j] += f * f
        order = np.argsort(nb_i[:m])
        nb = nb_i[:m][order]
        dists = np.sqrt(nb_d2[:m][order])
        through = np.empty(m)
        for j in range(m):
            through[j] = cost[nb[j]] + dists[j]
        parent = i_near
        new_cost = cost[i_near] + dist
        parent_leg = dist
        if m:
            for j in np.argsort(through):
                c = through[j]
                if c >= new_cost:
                    break
                p = nb[j]
                dj = dists[j]
                if dj <= clear[p] or _seg_free(pts[p], x_new, box_lo, box_hi, centres, r2):
                    parent = p
                    new_cost = c
                    parent_leg = dj
                    break
        i_new = n
        for k in range(d):
            pts[i_new, k] = x_new[k]
        links[CHILD, i_new] = -1
        links[NEXT, i_new] = -1
        links[PREV, i_new] = -1
        _attach(links, i_new, parent)
        cost[i_new] = cost[parent] + parent_leg
        alive[i_new] = True
        kd_insert(pts, links[LEFT], links[RIGHT], links[AXIS], i_new)
        n += 1
        state[S_N] = n
        c_new = clearance(x_new, box_lo, box_hi, centres, r2)
        clear[i_new] = c_new
        if m:
            better = np.empty(m, dtype=np.bool_)
            for j in range(m):
                better[j] = new_cost + dists[j] < cost[nb[j]] - 1e-12
            for j in range(m):
                if not better[j]:
                    continue
                p = nb[j]
                if p == parent:
                    continue
                dj = dists[j]
                if new_cost + dj >= cost[p] - 1e-12:
                    continue
                if dj <= max(c_new, clear[p]) or _seg_free(x_new, pts[p], box_lo, box_hi, centres, r2):
                    _detach(links, p)
                    _attach(links, p, i_new)
                    delta = cost[i_new] + dj - cost[p]
                    _add_cost_to_subtree(links, cost, p, delta, stack)
        # the goal leg: straight into the goal ball
        s = 0.0
        for k in range(d):
            f = x_new[k] - goal[k]
            s += f * f
        gap = math.sqrt(s)
        leg = -1.0
        if gap <= tol:
            leg = 0.0
        elif gap - tol <= step:
            lg = gap - tol
            if lg <= clear[i_new]:
                leg = lg
            else:
                for k in range(d):
                    entry[k] = goal[k] + (x_new[k] - goal[k]) * (tol / gap)
                if _seg_free(x_new, entry, box_lo, box_hi, centres, r2):
                    leg = lg
        if leg >= 0.0:
            g = state[S_NGOAL]
            goal_nodes[g] = i_new
            goal_legs[g] = leg
            state[S_NGOAL] = g + 1
        if state[S_NGOAL]:
            bj = -1
            bt = math.inf
            for j in range(state[S_NGOAL]):
                t = cost[goal_nodes[j]] + goal_legs[j]
                if t < bt:
                    bt = t
                    bj = j
            if bt < fstate[F_BEST] - 1e-12:
                fstate[F_BEST] = bt
                state[S_BEST] = goal_nodes[bj]
                curve_it[state[S_NCURVE]] = it
                curve_c[state[S_NCURVE]] = bt
                state[S_NCURVE] += 1
            if stop_first == 1:
                state[S_STOP] = STOP_FIRST
                break
            if informed == 1:
                if fstate[F_BEST] + tol != fstate[F_SETCOST]:  # the ellipsoid shrank: drop its samples
                    fstate[F_SETCOST] = fstate[F_BEST] + tol
                    state[S_IB] = state[S_IBN]
                if fstate[F_BEST] <= c_min * (1 + 1e-9):
                    state[S_STOP] = STOP_OPTIMAL
                    break
                if prune_ratio > 0.0 and fstate[F_BEST] < fstate[F_LASTPRUNE] * (1 - prune_ratio):
                    _prune(pts, links, cost, alive, n, goal, tol, fstate[F_BEST], goal_nodes, goal_legs, state,
                           mark, stack)
                    fstate[F_LASTPRUNE] = fstate[F_BEST]
    state[S_IT] = it
    state[S_N] = n


def _doubled(a: np.ndarray, fill: float | bool) -> np.ndarray:
    """``a`` with twice the rows, the new ones set to ``fill``."""
    out = np.full((2 * a.shape[0], *a.shape[1:]), fill, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


class StarArrays:
    """The tree and scratch arrays of a compiled RRT* run (grown by doubling)."""

    def __init__(self, root: np.ndarray, capacity: int) -> None:
        d = root.shape[0]
        self.pts = np.empty((capacity, d))
        self.pts[0] = root
        self.links = np.empty((7, capacity), dtype=np.int64)
        self.links[:, 0] = (-1, -1, -1, 0, -1, -1, -1)
        self.cost = np.zeros(capacity)
        self.clear = np.zeros(capacity)
        self.alive = np.zeros(capacity, dtype=np.bool_)
        self.alive[0] = True
        self.goal_nodes = np.empty(64, dtype=np.int64)
        self.goal_legs = np.empty(64)
        self.curve_it = np.empty(64, dtype=np.int64)
        self.curve_c = np.empty(64)
        self.n = 1  # nodes ever added (set by run_star)
        self._scratch(capacity)

    def _scratch(self, cap: int) -> None:
        self.stack = np.empty(cap + 1, dtype=np.int64)
        self.bounds = np.empty(cap + 1)
        self.nb_i = np.empty(cap, dtype=np.int64)
        self.nb_d2 = np.empty(cap)
        self.mark = np.empty(cap, dtype=np.bool_)

    def make_room(self, n: int, n_goal: int, n_curve: int) -> None:
        """Double whatever is full: the node arrays (and the scratch arrays sized like them), the goal
        nodes, the cost curve."""
        cap = self.pts.shape[0]
        if n + 1 > cap:
            self.pts = _doubled(self.pts, 0.0)
            links = np.full((7, 2 * cap), -1, dtype=np.int64)
            links[:, :cap] = self.links
            self.links = links
            self.cost, self.clear = _doubled(self.cost, 0.0), _doubled(self.clear, 0.0)
            self.alive = _doubled(self.alive, False)
            self._scratch(2 * cap)
        if n_goal + 1 > self.goal_nodes.shape[0]:
            self.goal_nodes, self.goal_legs = _doubled(self.goal_nodes, -1), _doubled(self.goal_legs, 0.0)
        if n_curve + 1 > self.curve_it.shape[0]:
            self.curve_it, self.curve_c = _doubled(self.curve_it, 0), _doubled(self.curve_c, 0.0)

    @property
    def parent(self) -> np.ndarray:
        """(cap,) parent of each node (-1: the root, or removed)."""
        return self.links[PARENT]

    def path_to(self, i: int) -> np.ndarray:
        """(k, d) positions from the root to node i."""
        chain = []
        parent = self.links[PARENT]
        while i >= 0:
            chain.append(i)
            i = int(parent[i])
        return self.pts[chain[::-1]]


def run_star(search: RRTStarSearch, step: float, k_rrt: float, r_rrt: float) -> PlanResult:
    """:meth:`RRTStarSearch.run` by :func:`star_loop`, filling the search's result fields."""
    from ..planners.base import Budget
    from ..sampling import InformedSampler
    from .checker import world_arrays

    opts, problem, rng = search.options, search.problem, search.rng
    budget = Budget(opts.max_iter, opts.time_limit).start()
    t0 = budget.t0
    _, _, box_lo, box_hi, centres, r2 = world_arrays(problem.checker)
    d = problem.dim
    lo = np.ascontiguousarray(problem.bounds[:, 0], dtype=float)
    span = np.ascontiguousarray(problem.bounds[:, 1], dtype=float) - lo
    goal = np.ascontiguousarray(problem.goal, dtype=float)
    tol = float(problem.goal_tolerance)
    cap = 1024 if opts.max_nodes is None else min(int(opts.max_nodes) + 1, 1 << 20)
    arr = StarArrays(problem.start.astype(float), max(cap, 16))
    arr.clear[0] = clearance(np.ascontiguousarray(problem.start, dtype=float), box_lo, box_hi, centres, r2)
    informed = InformedSampler(problem.start, problem.goal, problem.bounds, rng) if search.informed else None
    ibuf = np.empty((informed.block if informed is not None else 1, d))
    c_min = max(float(np.linalg.norm(goal - problem.start)) - tol, 0.0)
    max_nodes = math.inf if opts.max_nodes is None else float(opts.max_nodes)
    params = np.array([step, opts.goal_bias, k_rrt, r_rrt, tol, c_min, search.prune_ratio, max_nodes])
    iparams = np.array([0, opts.max_iter, int(opts.neighbours == "radius"), int(informed is not None),
                        int(opts.stop_at_first)], dtype=np.int64)
    state = np.zeros(12, dtype=np.int64)
    state[S_N], state[S_BEST], state[S_UB] = 1, -1, SAMPLE_BLOCK
    fstate = np.array([math.inf, math.inf, math.inf])
    buf = np.empty((SAMPLE_BLOCK, d))
    x_new = np.empty(d)
    bitgen = handle(rng)
    stamps = [(0, 0.0)]  # (iteration, time) at each return
    stop = ""
    while True:
        it = int(state[S_IT])
        if state[S_PENDING] == 0 and opts.time_limit is not None and budget.out_of_time():
            stop = f"time limit of {opts.time_limit:g} s reached"
            break
        iparams[0] = it + CHUNK
        state[S_STOP] = RUNNING
        star_loop(bitgen, arr.pts, arr.links, arr.cost, arr.clear, arr.alive, arr.goal_nodes, arr.goal_legs,
                  arr.curve_it, arr.curve_c, state, fstate, buf, ibuf, lo, span, goal, box_lo, box_hi, centres, r2,
                  params, iparams, arr.stack, arr.bounds, arr.nb_i, arr.nb_d2, arr.mark, x_new)
        stamps.append((int(state[S_IT]), time.perf_counter() - t0))
        code = int(state[S_STOP])
        if code == NEED_ROOM:
            arr.make_room(int(state[S_N]), int(state[S_NGOAL]), int(state[S_NCURVE]))
        elif code == NEED_SAMPLES:
            assert informed is not None
            informed.set_cost(float(fstate[F_SETCOST]))
            block = informed.take_block()
            ibuf[: block.shape[0]] = block
            state[S_IB], state[S_IBN] = 0, block.shape[0]
        elif code == STOP_ITER:
            stop = f"iteration budget of {opts.max_iter} used up"
            break
        elif code == STOP_NODES:
            stop = f"node budget of {opts.max_nodes} reached"
            break
        elif code == STOP_FIRST:
            stop = "first solution found"
            break
        elif code == STOP_OPTIMAL:
            stop = "the straight line to the goal is free: optimal"
            break
    # each improvement's time, interpolated between the stamps of the call it happened in
    its = np.array([s[0] for s in stamps], dtype=float)
    times = np.array([s[1] for s in stamps])
    k = int(state[S_NCURVE])
    when = np.interp(arr.curve_it[:k].astype(float), its, times) if k else np.empty(0)
    search.cost_curve = [(float(t), float(c)) for t, c in zip(when, arr.curve_c[:k], strict=True)]
    search.time_to_first = float(when[0]) if k else None
    search.best_cost = float(fstate[F_BEST])
    search.best_node = int(state[S_BEST])
    search.pruned = int(state[S_PRUNED])
    n = arr.n = int(state[S_N])
    search.compiled_tree = arr
    return search.result_from(arr.path_to, int(arr.alive[:n].sum()), budget.elapsed(), int(state[S_IT]), stop)
