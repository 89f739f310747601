"""A compiled incremental k-d tree for the planners' growing trees (no rebuilds, no Python per query).

Node i of the search tree is node i of the k-d tree: inserting a point descends from node 0 (the
root) comparing one coordinate per level (axis = depth mod d) and hangs the point below the leaf it
reaches. RRT-family trees insert points in a random order, so the expected depth is O(log n) and so is
an insertion; the queries are the classic branch-and-bound descents with an explicit stack.
Dead nodes (pruned, cut) stay in the structure as waypoints and are never returned.

Storage (all preallocated by the caller, grown by it): ``pts`` (cap, d), ``left``/``right`` (cap,)
int64 children (-1: none), ``axis`` (cap,) int64, ``alive`` (cap,) bool. Distances are Euclidean;
squared distances are summed axis by axis in order, like the reference index.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["kd_depth", "kd_insert", "kd_k_nearest", "kd_nearest", "kd_within"]


@njit(cache=True, nogil=True)
def _d2(pts, i, q):  # pragma: no cover - compiled
    s = 0.0
    for k in range(q.shape[0]):
        f = pts[i, k] - q[k]
        s += f * f
    return s


@njit(cache=True, nogil=True)
def kd_insert(pts, left, right, axis, i):  # pragma: no cover - compiled
    """Hang node i (its point already in ``pts[i]``) into the k-d tree rooted at node 0."""
    left[i] = -1
    right[i] = -1
    if i == 0:
        axis[0] = 0
        return
    d = pts.shape[1]
    cur = 0
    while True:
        ax = axis[cur]
        if pts[i, ax] < pts[cur, ax]:
            nxt = left[cur]
            if nxt < 0:
                left[cur] = i
                break
        else:
            nxt = right[cur]
            if nxt < 0:
                right[cur] = i
                break
        cur = nxt
    axis[i] = (axis[cur] + 1) % d


@njit(cache=True, nogil=True)
def kd_nearest(pts, left, right, axis, alive, q, stack, bounds):  # pragma: no cover - compiled
    """(index, squared distance) of the living node nearest q; (-1, inf) when none lives.

    ``stack`` (int64) and ``bounds`` (float64) are scratch arrays at least as long as the tree is deep
    plus one; the caller keeps them (and grows them with the tree). A subtree is entered only when the
    squared distance from q to its splitting plane (its lower bound) is below the best so far.
    """
    best = -1
    bd2 = math.inf
    stack[0] = 0
    bounds[0] = 0.0
    sp = 1
    while sp > 0:
        sp -= 1
        lb = bounds[sp]
        if lb >= bd2:
            continue
        node = stack[sp]
        # descend toward q, pushing the far sides
        while node >= 0:
            if alive[node]:
                s = _d2(pts, node, q)
                if s < bd2:
                    bd2 = s
                    best = node
            ax = axis[node]
            diff = q[ax] - pts[node, ax]
            if diff < 0.0:
                near, far = left[node], right[node]
            else:
                near, far = right[node], left[node]
            if far >= 0:
                fb = diff * diff
                fb = max(fb, lb)
                if fb < bd2:
                    stack[sp] = far
                    bounds[sp] = fb
                    sp += 1
            node = near
    return best, bd2


@njit(cache=True, nogil=True)
def kd_k_nearest(pts, left, right, axis, alive, q, k, out_i, out_d2, stack, bounds):  # pragma: no cover
    """The (up to) k living nodes nearest q into ``out_i``/``out_d2`` (a max-heap on the squared
    distance: unordered); returns how many. ``out_i``/``out_d2`` must hold k entries."""
    m = 0
    stack[0] = 0
    bounds[0] = 0.0
    sp = 1
    while sp > 0:
        sp -= 1
        lb = bounds[sp]
        if m == k and lb >= out_d2[0]:
            continue
        node = stack[sp]
        while node >= 0:
            if alive[node]:
                s = _d2(pts, node, q)
                if m < k:  # sift up into the max-heap
                    j = m
                    m += 1
                    while j > 0:
                        p = (j - 1) >> 1
                        if out_d2[p] >= s:
                            break
                        out_d2[j] = out_d2[p]
                        out_i[j] = out_i[p]
                        j = p
                    out_d2[j] = s
                    out_i[j] = node
                elif s < out_d2[0]:  # replace the farthest, sift down
                    j = 0
                    while True:
                        c = 2 * j + 1
                        if c >= m:
                            break
                        if c + 1 < m and out_d2[c + 1] > out_d2[c]:
                            c += 1
                        if out_d2[c] <= s:
                            break
                        out_d2[j] = out_d2[c]
                        out_i[j] = out_i[c]
                        j = c
                    out_d2[j] = s
                    out_i[j] = node
            ax = axis[node]
            diff = q[ax] - pts[node, ax]
            if diff < 0.0:
                near, far = left[node], right[node]
            else:
                near, far = right[node], left[node]
            if far >= 0:
                fb = diff * diff
                fb = max(fb, lb)
                if m < k or fb < out_d2[0]:
                    stack[sp] = far
                    bounds[sp] = fb
                    sp += 1
            node = near
    return m


@njit(cache=True, nogil=True)
def kd_within(pts, left, right, axis, alive, q, r2, out_i, stack):  # pragma: no cover - compiled
    """Living nodes within squared distance r2 of q (closed ball) into ``out_i``; returns how many
    (at most len(out_i): a caller that gets len(out_i) back grows it and asks again)."""
    m = 0
    cap = out_i.shape[0]
    sp = 1
    stack[0] = 0
    while sp > 0:
        sp -= 1
        node = stack[sp]
        if alive[node] and _d2(pts, node, q) <= r2:
            if m < cap:
                out_i[m] = node
            m += 1
        ax = axis[node]
        diff = q[ax] - pts[node, ax]
        if diff < 0.0:
            near, far = left[node], right[node]
        else:
            near, far = right[node], left[node]
        if far >= 0 and diff * diff <= r2:
            stack[sp] = far
            sp += 1
        if near >= 0:
            stack[sp] = near
            sp += 1
    return m


@njit(cache=True, nogil=True)
def kd_depth(left, right, n):  # pragma: no cover - compiled
    """Depth of the k-d tree over nodes [0, n) (for sizing scratch stacks and for tests)."""
    depth = np.zeros(n, dtype=np.int64)
    best = 0
    for i in range(n):
        for c in (left[i], right[i]):
            if c >= 0:
                depth[c] = depth[i] + 1
                best = max(best, depth[c])
    return best + 1
