"""Goal-biased RRT with every iteration compiled: the reference's :func:`rrtcore.planners.rrt.grow_rrt`
(as ``plan_rrt`` calls it: no extra bias points, the default finish test) statement for statement,
drawing the caller's Generator stream (see :mod:`.rrt_connect` for how)."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numba import njit

from .geometry import first_hit
from .kdtree import kd_insert, kd_nearest
from .rng import handle, next_double
from .rrt_connect import SAMPLE_BLOCK, TIME_CHUNK, problem_constants

__all__ = ["plan_rrt_compiled", "rrt_loop"]

RRT_DONE, RRT_MORE = 0, 1


@njit(cache=True, nogil=True)
def rrt_loop(bitgen, pts, links, alive, state, buf, lo, span, goal, box_lo, box_hi, centres, r2, params, end,
             stack, bounds):  # pragma: no cover - compiled
    """Grow the tree until a node can finish the path (RRT_DONE), the tree is full or the iteration count
    reaches ``end`` (RRT_MORE). links (3, cap): parent, k-d left, k-d right, k-d axis (4 rows);
    state: [iterations, nodes, sample index in ``buf``, finishing node]; params: [step, goal bias,
    goal tolerance]; the finishing leg's length goes to params[3] (0: the node is within tolerance)."""
    step, bias, tol = params[0], params[1], params[2]
    d = lo.shape[0]
    cap = pts.shape[0]
    target = np.empty(d)
    x_new = np.empty(d)
    it, n, bi = state[0], state[1], state[2]
    status = RRT_MORE
    while it < end and n < cap:
        it += 1
        if next_double(bitgen) < bias:
            for k in range(d):
                target[k] = goal[k]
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
        i_near, _ = kd_nearest(pts, links[1], links[2], links[3], alive, target, stack, bounds)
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
        if dist <= 0.0 or first_hit(pts[i_near], x_new, box_lo, box_hi, centres, r2) <= 1.0:
            continue
        i = n
        for k in range(d):
            pts[i, k] = x_new[k]
        links[0, i] = i_near
        alive[i] = True
        kd_insert(pts, links[1], links[2], links[3], i)
        n += 1
        # the reference's goal_join: a free straight leg within one step, or already within tolerance
        g2 = 0.0
        for k in range(d):
            f = goal[k] - x_new[k]
            g2 += f * f
        gd = math.sqrt(g2)
        if gd <= step and first_hit(x_new, goal, box_lo, box_hi, centres, r2) > 1.0:
            params[3] = gd
            state[3] = i
            status = RRT_DONE
            break
        if gd <= tol:
            params[3] = 0.0
            state[3] = i
            status = RRT_DONE
            break
    state[0], state[1], state[2] = it, n, bi
    return status


def plan_rrt_compiled(problem: Any, rng: np.random.Generator, step: float, goal_bias: float, max_iter: int,
                      t0: float, time_limit: float | None) -> tuple[np.ndarray | None, int, int]:
    """A compiled RRT run: (path start -> goal, or None when a budget ran out; iterations; nodes)."""
    start, goal, lo, span, _, world = problem_constants(problem)
    _, _, box_lo, box_hi, centres, r2 = world
    d = start.shape[0]
    cap = 1024
    pts = np.empty((cap, d))
    links = np.empty((4, cap), dtype=np.int64)
    alive = np.ones(cap, dtype=np.bool_)
    pts[0] = start
    links[:, 0] = (-1, -1, -1, 0)
    state = np.array([0, 1, SAMPLE_BLOCK, -1], dtype=np.int64)
    params = np.array([step, goal_bias, float(problem.goal_tolerance), 0.0])
    buf = np.empty((SAMPLE_BLOCK, d))
    stack, bounds = np.empty(cap + 1, dtype=np.int64), np.empty(cap + 1)
    bitgen = handle(rng)
    status = RRT_MORE
    while status == RRT_MORE:
        it = int(state[0])
        if it >= max_iter or (time_limit is not None and it and time.perf_counter() - t0 >= time_limit):
            break
        if int(state[1]) == pts.shape[0]:
            cap = 2 * pts.shape[0]
            grown = np.empty((cap, d))
            grown[: pts.shape[0]] = pts
            more = np.empty((4, cap), dtype=np.int64)
            more[:, : links.shape[1]] = links
            pts, links = grown, more
            alive = np.ones(cap, dtype=np.bool_)
            stack, bounds = np.empty(cap + 1, dtype=np.int64), np.empty(cap + 1)
        end = max_iter if time_limit is None else min(max_iter, it + TIME_CHUNK)
        status = rrt_loop(bitgen, pts, links, alive, state, buf, lo, span, goal, box_lo, box_hi, centres, r2,
                          params, end, stack, bounds)
    n = int(state[1])
    if status != RRT_DONE:
        return None, int(state[0]), n
    chain = []
    i = int(state[3])
    while i >= 0:
        chain.append(i)
        i = int(links[0, i])
    path = pts[chain[::-1]]
    if params[3] > 0:
        path = np.vstack([path, goal])
    return path, int(state[0]), n
