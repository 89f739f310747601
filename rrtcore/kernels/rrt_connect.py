"""RRT-Connect with every iteration compiled: sample, nearest, steer, exact check, add, greedy connect.

The loop is :func:`rrtcore.planners.rrt_connect.join_trees` (the reference) statement for statement:
the same draws from the same ``numpy.random.Generator`` (numba drives its bit generator, so the stream
is the caller's), the same uniform sampler blocks, the same floating-point operations. In 2D the
compiled planner returns the reference's path for the same seed bit for bit; in 3D the reference's
nearest-neighbour distances are sometimes summed in another order (numpy's einsum), which can move a
node by an ulp.

State lives in arrays the caller owns, so the kernel can return when a tree is full (the caller grows
the arrays and calls again) and resume where it stopped.
"""

from __future__ import annotations

import math
import time
import weakref
from typing import Any

import numpy as np
from numba import njit

from .geometry import first_hit
from .kdtree import kd_insert, kd_nearest
from .rng import handle, next_double

__all__ = ["CONNECT_DONE", "CONNECT_FULL", "CONNECT_OUT_OF_BUDGET", "TIME_CHUNK", "ConnectTrees", "connect_loop",
           "connect_solve", "plan_connect", "problem_constants", "run_connect"]

CONNECT_DONE = 0  # the trees met
CONNECT_FULL = 1  # a tree needs more room: grow the arrays and call again
CONNECT_OUT_OF_BUDGET = 2  # the iteration or time budget ran out
#: Uniform samples are drawn in blocks of this many points, as :class:`rrtcore.sampling.UniformSampler`.
SAMPLE_BLOCK = 256
#: With a time limit, the kernel returns after this many iterations so that Python can read the clock
#: (the reference reads it every 64; compiled code has no cheap clock, and a return costs about 2 us).
TIME_CHUNK = 512


@njit(cache=True, nogil=True)
def _add(pts, links, alive, n, t, x, par):  # pragma: no cover - compiled
    i = n[t]
    for k in range(x.shape[0]):
        pts[t, i, k] = x[k]
    links[t, 0, i] = par
    alive[t, i] = True
    kd_insert(pts[t], links[t, 1], links[t, 2], links[t, 3], i)
    n[t] = i + 1
    return i


@njit(cache=True, nogil=True)
def connect_loop(bitgen, pts, links, alive, n, state, buf, lo, span, box_lo, box_hi, centres, r2, params,
                 max_iter, per_iter, stack, bounds):  # pragma: no cover - compiled
    """Run RRT-Connect iterations on trees 0 (start) and 1 (goal) until they meet, a tree is full or the
    iteration count reaches ``max_iter``.

    bitgen: :func:`~rrtcore.kernels.rng.handle` of the Generator; pts (2, cap, d); links (2, 4, cap) int64
    rows parent, k-d left, k-d right, k-d axis; alive (2, cap) bool; n (2,) node counts; state (int64):
    [iterations, active tree, sample index in ``buf``, node of the active tree where they met, node of the
    other tree]; buf (SAMPLE_BLOCK, d) the current block of uniform samples (index SAMPLE_BLOCK: draw a new
    block); lo, span (d,) the bounds; params [step, greedy, partial, partial length]; ``per_iter``: most
    nodes one iteration adds to a tree. Returns CONNECT_DONE, CONNECT_FULL (a tree is full, or the
    iterations reached ``max_iter``: the caller tells which) .
    """
    step, greedy, partial, min_len = params[0], params[1], params[2], params[3]
    d = lo.shape[0]
    cap = pts.shape[1]
    target = np.empty(d)
    x_new = np.empty(d)
    a = np.empty(d)
    direction = np.empty(d)
    it = state[0]
    active = state[1]
    bi = state[2]
    while it < max_iter:
        if n[0] + per_iter > cap or n[1] + per_iter > cap:
            break
        it += 1
        ta = active
        tb = 1 - active
        if next_double(bitgen) < greedy:
            for k in range(d):
                target[k] = pts[tb, 0, k]
        else:
            if bi == SAMPLE_BLOCK:
                for r in range(SAMPLE_BLOCK):
                    for k in range(d):
                        buf[r, k] = next_double(bitgen)
                for r in range(SAMPLE_BLOCK):
                    for k in range(d):
                        buf[r, k] = lo[k] + span[k] * buf[r, k]
                bi = 0
            for k in range(d):
                target[k] = buf[bi, k]
            bi += 1
        i_near, _ = kd_nearest(pts[ta], links[ta, 1], links[ta, 2], links[ta, 3], alive[ta], target, stack, bounds)
        # steer
        s2 = 0.0
        for k in range(d):
            dk = target[k] - pts[ta, i_near, k]
            s2 += dk * dk
        dist = math.sqrt(s2)
        if dist <= step:
            for k in range(d):
                x_new[k] = target[k]
        else:
            f = step / dist
            for k in range(d):
                x_new[k] = pts[ta, i_near, k] + (target[k] - pts[ta, i_near, k]) * f
            dist = step
        if dist > 0.0:
            t_hit = first_hit(pts[ta, i_near], x_new, box_lo, box_hi, centres, r2)
            if t_hit <= 1.0:  # blocked: keep part of the free stretch, or nothing
                keep = partial * t_hit * dist
                if partial > 0.0 and keep >= min_len:
                    f = keep / dist
                    for k in range(d):
                        x_new[k] = pts[ta, i_near, k] + (x_new[k] - pts[ta, i_near, k]) * f
                    dist = keep
                else:
                    dist = 0.0
        if dist > 0.0:
            i_new = _add(pts, links, alive, n, ta, x_new, i_near)
            # greedy connect of the other tree toward x_new
            j, d2 = kd_nearest(pts[tb], links[tb, 1], links[tb, 2], links[tb, 3], alive[tb], x_new, stack, bounds)
            cdist = math.sqrt(d2)
            reached = False
            if cdist == 0.0:
                reached = True
            else:
                for k in range(d):
                    a[k] = pts[tb, j, k]
                th = first_hit(a, x_new, box_lo, box_hi, centres, r2)
                for k in range(d):
                    direction[k] = (x_new[k] - a[k]) / cdist
                reach = cdist if th > 1.0 else th * cdist
                n_full = math.floor(reach / step) if th > 1.0 else math.ceil(reach / step) - 1
                last = j
                for m in range(1, n_full + 1):
                    s = m * step
                    if s >= cdist:
                        break
                    for k in range(d):
                        target[k] = a[k] + direction[k] * s
                    last = _add(pts, links, alive, n, tb, target, last)
                if th > 1.0:
                    last = _add(pts, links, alive, n, tb, x_new, last)
                    reached = True
                j = last
            if reached:
                state[0] = it
                state[1] = active
                state[2] = bi
                state[3] = i_new
                state[4] = j
                return CONNECT_DONE
        active = 1 - active
    state[0] = it
    state[1] = active
    state[2] = bi
    return CONNECT_FULL


@njit(cache=True, nogil=True)
def _chain(parent, i, out):  # pragma: no cover - compiled
    """Node ids from i up to the root into ``out``; returns how many."""
    m = 0
    while i >= 0:
        out[m] = i
        m += 1
        i = parent[i]
    return m


@njit(cache=True, nogil=True)
def join_path(pts, links, active, i_new, j):  # pragma: no cover - compiled
    """(k, d) path start -> goal through node i_new of tree ``active`` and node j of the other tree, which
    stand on the same point (the active tree's root path, then the other tree's reversed, less one)."""
    cap = pts.shape[1]
    d = pts.shape[2]
    ca = np.empty(cap, dtype=np.int64)
    cb = np.empty(cap, dtype=np.int64)
    na = _chain(links[active, 0], i_new, ca)
    nb = _chain(links[1 - active, 0], j, cb)
    out = np.empty((na + nb - 1, d))
    # tree 0's chain runs start -> meeting point, tree 1's meeting point -> goal
    c0, n0, c1, n1 = (ca, na, cb, nb) if active == 0 else (cb, nb, ca, na)
    for r in range(n0):
        for k in range(d):
            out[r, k] = pts[0, c0[n0 - 1 - r], k]
    for r in range(1, n1):
        for k in range(d):
            out[n0 - 1 + r, k] = pts[1, c1[r], k]
    return out


@njit(cache=True, nogil=True)
def connect_solve(bitgen, start, goal, lo, span, box_lo, box_hi, centres, r2, params, max_iter,
                  per_iter):  # pragma: no cover - compiled
    """A whole RRT-Connect run without a time limit in one call: the trees are allocated and grown
    here. Returns (CONNECT_DONE or CONNECT_OUT_OF_BUDGET, iterations, nodes, path (k, d); (0, d) when
    the iteration budget ran out)."""
    d = start.shape[0]
    cap = 256
    pts = np.empty((2, cap, d))
    tl = np.empty((2, 4, cap), dtype=np.int64)
    alive = np.ones((2, cap), dtype=np.bool_)
    n = np.ones(2, dtype=np.int64)
    for k in range(d):
        pts[0, 0, k] = start[k]
        pts[1, 0, k] = goal[k]
    for t in range(2):
        tl[t, 0, 0] = -1
        tl[t, 1, 0] = -1
        tl[t, 2, 0] = -1
        tl[t, 3, 0] = 0
    state = np.zeros(5, dtype=np.int64)
    state[2] = SAMPLE_BLOCK
    buf = np.empty((SAMPLE_BLOCK, d))
    stack = np.empty(cap + 1, dtype=np.int64)
    bounds = np.empty(cap + 1)
    status = CONNECT_FULL
    while status == CONNECT_FULL and state[0] < max_iter:
        if max(n[0], n[1]) + per_iter > cap:
            cap *= 2
            pts2 = np.empty((2, cap, d))
            pts2[:, : pts.shape[1]] = pts
            tl2 = np.empty((2, 4, cap), dtype=np.int64)
            tl2[:, :, : tl.shape[2]] = tl
            pts, tl = pts2, tl2
            alive = np.ones((2, cap), dtype=np.bool_)
            stack = np.empty(cap + 1, dtype=np.int64)
            bounds = np.empty(cap + 1)
        status = connect_loop(bitgen, pts, tl, alive, n, state, buf, lo, span, box_lo, box_hi, centres, r2,
                              params, max_iter, per_iter, stack, bounds)
    nodes = n[0] + n[1]
    if status != CONNECT_DONE:
        return CONNECT_OUT_OF_BUDGET, state[0], nodes, np.empty((0, d))
    return CONNECT_DONE, state[0], nodes, join_path(pts, tl, state[1], state[3], state[4])


class ConnectTrees:
    """The two trees of a compiled RRT-Connect run, in arrays the kernel fills (grown by doubling).

    Rows at and beyond ``n`` are never read: the kernel writes every field of a node as it adds it.
    """

    def __init__(self, start: np.ndarray, goal: np.ndarray, capacity: int = 256) -> None:
        d = start.shape[0]
        self.pts = np.empty((2, capacity, d))
        self.pts[0, 0], self.pts[1, 0] = start, goal
        self.links = np.empty((2, 4, capacity), dtype=np.int64)  # parent, k-d left, k-d right, k-d axis
        self.links[:, :, 0] = (-1, -1, -1, 0)
        self.alive = np.ones((2, capacity), dtype=np.bool_)  # nothing is removed from these trees
        self.n = np.ones(2, dtype=np.int64)
        self.stack = np.empty(capacity + 1, dtype=np.int64)
        self.bounds = np.empty(capacity + 1)

    def grow(self) -> None:
        """Double the capacity, keeping every node."""
        cap = self.pts.shape[1]
        pts = np.empty((2, 2 * cap, self.pts.shape[2]))
        pts[:, :cap] = self.pts
        links = np.empty((2, 4, 2 * cap), dtype=np.int64)
        links[:, :, :cap] = self.links
        self.pts, self.links = pts, links
        self.alive = np.ones((2, 2 * cap), dtype=np.bool_)
        self.stack = np.empty(2 * cap + 1, dtype=np.int64)
        self.bounds = np.empty(2 * cap + 1)


def run_connect(trees: ConnectTrees, rng: np.random.Generator, world: tuple[np.ndarray, ...],
                bounds: np.ndarray, step: float, greedy: float, partial: float, partial_min: float,
                max_iter: int, t0: float, time_limit: float | None) -> tuple[np.ndarray | None, int]:
    """Run :func:`connect_loop` to the end (growing the trees as needed, reading the clock every
    :data:`TIME_CHUNK` iterations when there is a time limit); returns (path start -> goal, or None when
    a budget ran out, iterations)."""
    _, _, box_lo, box_hi, centres, r2 = world
    lo = bounds[:, 0].copy()
    span = bounds[:, 1] - lo
    params = np.array([step, greedy, partial, partial_min * step])
    # most nodes one iteration adds to a tree: the extension, the connect's whole steps, its last node
    per_iter = 3 + math.ceil(math.sqrt(float(span @ span)) / step)
    bitgen = handle(rng)
    state = np.array([0, 0, SAMPLE_BLOCK, -1, -1], dtype=np.int64)
    buf = np.empty((SAMPLE_BLOCK, lo.shape[0]))
    status = CONNECT_FULL
    while status == CONNECT_FULL:
        it = int(state[0])
        if it >= max_iter or (time_limit is not None and it and time.perf_counter() - t0 >= time_limit):
            break
        if int(trees.n.max()) + per_iter > trees.pts.shape[1]:
            trees.grow()
        end = max_iter if time_limit is None else min(max_iter, it + TIME_CHUNK)
        status = connect_loop(bitgen, trees.pts, trees.links, trees.alive, trees.n, state, buf, lo, span, box_lo,
                              box_hi, centres, r2, params, end, per_iter, trees.stack, trees.bounds)
    if status != CONNECT_DONE:
        return None, int(state[0])
    return join_path(trees.pts, trees.links, int(state[1]), int(state[3]), int(state[4])), int(state[0])


#: Per-problem constants of the compiled call (start, goal, bounds' low corner and span, diagonal, the
#: checker's arrays), so that a plan on a problem seen before costs one dictionary lookup to set up.
_CONSTANTS: weakref.WeakKeyDictionary[Any, tuple[Any, ...]] = weakref.WeakKeyDictionary()


def problem_constants(problem: Any) -> tuple[Any, ...]:
    """(start, goal, lo, span, diagonal, world arrays) of a problem with an ObstacleChecker, cached."""
    found = _CONSTANTS.get(problem)
    if found is None:
        from .checker import world_arrays

        lo = np.ascontiguousarray(problem.bounds[:, 0], dtype=float)
        span = np.ascontiguousarray(problem.bounds[:, 1], dtype=float) - lo
        found = (np.ascontiguousarray(problem.start, dtype=float), np.ascontiguousarray(problem.goal, dtype=float),
                 lo, span, math.sqrt(float(span @ span)), world_arrays(problem.checker))
        _CONSTANTS[problem] = found
    return found


def plan_connect(problem: Any, rng: np.random.Generator, step: float, greedy: float, partial: float,
                 partial_min: float, max_iter: int, t0: float,
                 time_limit: float | None) -> tuple[np.ndarray | None, int, int]:
    """A compiled RRT-Connect run on ``problem``: (path start -> goal or None, iterations, nodes)."""
    start, goal, lo, span, diag, world = problem_constants(problem)
    if time_limit is None:
        _, _, box_lo, box_hi, centres, r2 = world
        params = np.array([step, greedy, partial, partial_min * step])
        status, it, nodes, path = connect_solve(handle(rng), start, goal, lo, span, box_lo, box_hi, centres, r2,
                                                params, max_iter, 3 + math.ceil(diag / step))
        return (path if status == CONNECT_DONE else None), int(it), int(nodes)
    trees = ConnectTrees(start, goal)
    path, it = run_connect(trees, rng, world, problem.bounds, step, greedy, partial, partial_min, max_iter, t0,
                           time_limit)
    return path, it, int(trees.n.sum())
