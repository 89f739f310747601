"""BIT* (Gammell, Srinivasa & Barfoot 2015) compiled: the batch's edge queue processed without Python.

States (the tree's vertices and the unconnected samples) live in one set of arrays; each batch adds
informed samples (drawn in Python) and rebuilds a uniform grid of cell size r over the living states,
so that "the states within r of v" is a scan of 3^d cells. The vertex queue (key g_T(v) + h(v)) and
the edge queue (key g_T(v) + c^(v, x) + h(x)) are binary heaps with lazy deletion: an entry that no
longer applies is dropped when it reaches the top, and keys are the values when it was pushed (costs
only fall within a batch, so a stale key is an upper bound). The kernel returns after a chunk of edge
pops (for the clock) or at the end of the batch; :mod:`rrtcore.planners.bit_star` drives it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .geometry import first_hit

__all__ = ["batch_loop", "build_grid", "prune_states"]

# links rows: parent, first child, next sibling, previous sibling
PARENT, CHILD, NEXT, PREV = 0, 1, 2, 3
# int state: [pops, n states, qv size, qe size, batch number, curve entries, stop code, goal id]
I_POPS, I_N, I_QV, I_QE, I_BATCH, I_NCURVE, I_STOP, I_GOAL = range(8)
BATCH_DONE, CHUNK_END, NEED_ROOM = 1, 2, 3


@njit(cache=True, nogil=True)
def _dist(pts, i, j):  # pragma: no cover - compiled
    s = 0.0
    for k in range(pts.shape[1]):
        f = pts[i, k] - pts[j, k]
        s += f * f
    return math.sqrt(s)


@njit(cache=True, nogil=True)
def _push(keys, a, b, n, key, va, vb):  # pragma: no cover - compiled
    j = n
    while j > 0:
        p = (j - 1) >> 1
        if keys[p] <= key:
            break
        keys[j] = keys[p]
        a[j] = a[p]
        b[j] = b[p]
        j = p
    keys[j] = key
    a[j] = va
    b[j] = vb
    return n + 1


@njit(cache=True, nogil=True)
def _pop(keys, a, b, n):  # pragma: no cover - compiled
    """Remove the top of the min-heap (the caller read it); returns the new size."""
    n -= 1
    if n == 0:
        return 0
    key, va, vb = keys[n], a[n], b[n]
    j = 0
    while True:
        c = 2 * j + 1
        if c >= n:
            break
        if c + 1 < n and keys[c + 1] < keys[c]:
            c += 1
        if keys[c] >= key:
            break
        keys[j] = keys[c]
        a[j] = a[c]
        b[j] = b[c]
        j = c
    keys[j] = key
    a[j] = va
    b[j] = vb
    return n


@njit(cache=True, nogil=True)
def build_grid(pts, alive, n, lo, cell, dims, cell_start, cell_items):  # pragma: no cover - compiled
    """Counting-sort the living states [0, n) into grid cells of size ``cell`` (dims cells per axis)."""
    d = pts.shape[1]
    ncell = cell_start.shape[0] - 1
    for c in range(ncell + 1):
        cell_start[c] = 0
    for i in range(n):
        if alive[i]:
            cell_start[_cell_of(pts, i, lo, cell, dims, d) + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncell].copy()
    for i in range(n):
        if alive[i]:
            c = _cell_of(pts, i, lo, cell, dims, d)
            cell_items[fill[c]] = i
            fill[c] += 1


@njit(cache=True, nogil=True)
def _cell_of(pts, i, lo, cell, dims, d):  # pragma: no cover - compiled
    c = 0
    for k in range(d):
        q = int((pts[i, k] - lo[k]) / cell)
        q = min(max(q, 0), dims[k] - 1)
        c = c * dims[k] + q
    return c


@njit(cache=True, nogil=True)
def _near(pts, v, r, lo, cell, dims, cell_start, cell_items, out):  # pragma: no cover - compiled
    """States within r of state v (v excluded) into ``out``; returns how many (may exceed len(out):
    then only the count is valid)."""
    d = pts.shape[1]
    base = np.empty(d, dtype=np.int64)
    for k in range(d):
        q = int((pts[v, k] - lo[k]) / cell)
        base[k] = min(max(q, 0), dims[k] - 1)
    m = 0
    r2 = r * r
    total = 3**d
    for code in range(total):
        c = 0
        ok = True
        t = code
        for k in range(d):
            q = base[k] + (t % 3) - 1
            t //= 3
            if q < 0 or q >= dims[k]:
                ok = False
                break
            c = c * dims[k] + q
        if not ok:
            continue
        for s in range(cell_start[c], cell_start[c + 1]):
            x = cell_items[s]
            if x == v:
                continue
            s2 = 0.0
            for k in range(d):
                f = pts[x, k] - pts[v, k]
                s2 += f * f
            if s2 <= r2:
                if m < out.shape[0]:
                    out[m] = x
                m += 1
    return m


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
    links[PARENT, i] = -1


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
def _shift_subtree(links, g, i, delta, stack):  # pragma: no cover - compiled
    sp = 1
    stack[0] = i
    while sp > 0:
        sp -= 1
        j = stack[sp]
        g[j] += delta
        c = links[CHILD, j]
        while c >= 0:
            stack[sp] = c
            sp += 1
            c = links[NEXT, c]


@njit(cache=True, nogil=True)
def prune_states(links, g, gh, hh, alive, in_tree, n, c_best, stack, reach):  # pragma: no cover - compiled
    """BIT*'s Prune(c_best): samples with f^ >= c and vertices with f^ > c die; vertices cut off from the
    root by that become samples again. Returns how many states died."""
    dead = 0
    limit = c_best * (1 + 1e-9)  # rounding must not cut the best path's own vertices (f^ <= c on it)
    for i in range(n):
        if not alive[i]:
            continue
        f = gh[i] + hh[i]
        if (not in_tree[i] and f >= limit) or (in_tree[i] and f > limit):
            if in_tree[i] and i == 0:
                continue  # the root stays
            alive[i] = False
            dead += 1
    # which vertices still reach the root through living vertices
    for i in range(n):
        reach[i] = False
    sp = 1
    stack[0] = 0
    reach[0] = True
    while sp > 0:
        sp -= 1
        j = stack[sp]
        c = links[CHILD, j]
        while c >= 0:
            if alive[c]:
                reach[c] = True
                stack[sp] = c
                sp += 1
            c = links[NEXT, c]
    for i in range(1, n):
        if in_tree[i] and not reach[i]:
            in_tree[i] = False
            g[i] = math.inf
    for i in range(n):  # unlink the vertices that left the tree from their parents' lists (first:
        if in_tree[i]:  # the walk needs their sibling links)
            c = links[CHILD, i]
            prev = -1
            while c >= 0:  # drop the children that left the tree
                nxt = links[NEXT, c]
                if not in_tree[c]:
                    if prev >= 0:
                        links[NEXT, prev] = nxt
                    else:
                        links[CHILD, i] = nxt
                    if nxt >= 0:
                        links[PREV, nxt] = prev
                else:
                    prev = c
                c = nxt
    for i in range(1, n):  # then forget their links
        if not in_tree[i]:
            links[PARENT, i] = -1
            links[NEXT, i] = -1
            links[PREV, i] = -1
            links[CHILD, i] = -1
    return dead


@njit(cache=True, nogil=True)
def batch_loop(pts, links, g, gh, hh, alive, in_tree, in_old, expanded, qv_k, qv_a, qv_b, qe_k, qe_a, qe_b,
               state, r, lo, cell, dims, cell_start, cell_items, box_lo, box_hi, centres, r2, near, stack,
               curve_pops, curve_c, chunk):  # pragma: no cover - compiled
    """Process the batch's queues until the batch ends (state[I_STOP] = BATCH_DONE), ``chunk`` edge pops
    and vertex expansions (CHUNK_END) or a full edge queue or curve (NEED_ROOM; the vertex on top of Q_V
    is not yet expanded)."""
    goal = state[I_GOAL]
    batch = state[I_BATCH]
    nqv, nqe = state[I_QV], state[I_QE]
    pops = state[I_POPS]
    end = pops + chunk
    while True:
        # the best vertex: drop entries that no longer apply
        while nqv > 0:
            v = qv_a[0]
            if alive[v] and in_tree[v] and expanded[v] != batch:
                break
            nqv = _pop(qv_k, qv_a, qv_b, nqv)
        best_v = qv_k[0] if nqv > 0 else math.inf
        best_e = qe_k[0] if nqe > 0 else math.inf
        if nqv > 0 and best_v <= best_e:
            v = qv_a[0]
            m = _near(pts, v, r, lo, cell, dims, cell_start, cell_items, near)
            if m > near.shape[0] or nqe + m > qe_k.shape[0]:
                state[I_STOP] = NEED_ROOM
                break
            nqv = _pop(qv_k, qv_a, qv_b, nqv)
            expanded[v] = batch
            end -= 1  # an expansion counts as a pop toward the chunk (it costs about as much)
            cg = g[goal]
            for j in range(m):
                x = near[j]
                chat = _dist(pts, v, x)
                if not in_tree[x]:
                    if gh[v] + chat + hh[x] < cg:
                        nqe = _push(qe_k, qe_a, qe_b, nqe, g[v] + chat + hh[x], v, x)
                elif (not in_old[v] and links[PARENT, x] != v and links[PARENT, v] != x
                      and gh[v] + chat + hh[x] < cg and g[v] + chat < g[x]):
                    nqe = _push(qe_k, qe_a, qe_b, nqe, g[v] + chat + hh[x], v, x)
            continue
        if nqe == 0:
            nqv = 0
            state[I_STOP] = BATCH_DONE
            break
        if pops >= end:
            state[I_STOP] = CHUNK_END
            break
        if state[I_NCURVE] + 1 > curve_c.shape[0]:
            state[I_STOP] = NEED_ROOM
            break
        v, x = qe_a[0], qe_b[0]
        nqe = _pop(qe_k, qe_a, qe_b, nqe)
        pops += 1
        if not (alive[v] and in_tree[v] and alive[x]) or links[PARENT, x] == v:
            continue
        cg = g[goal]
        chat = _dist(pts, v, x)
        if g[v] + chat + hh[x] >= cg:  # nothing left in the queue can improve the solution
            nqe = 0
            nqv = 0
            state[I_STOP] = BATCH_DONE
            break
        if g[v] + chat >= g[x]:
            continue
        if gh[v] + chat + hh[x] >= cg:
            continue
        if first_hit(pts[v], pts[x], box_lo, box_hi, centres, r2) <= 1.0:
            continue
        new_g = g[v] + chat
        if in_tree[x]:  # rewire: x and its subtree get cheaper
            _detach(links, x)
            _attach(links, x, v)
            _shift_subtree(links, g, x, new_g - g[x], stack)
        else:
            in_tree[x] = True
            links[CHILD, x] = -1
            _attach(links, x, v)
            g[x] = new_g
            nqv = _push(qv_k, qv_a, qv_b, nqv, new_g + hh[x], x, 0)
        k = state[I_NCURVE]
        if g[goal] < cg and (k == 0 or g[goal] < curve_c[k - 1]):
            curve_pops[k] = pops
            curve_c[k] = g[goal]
            state[I_NCURVE] = k + 1
    state[I_QV], state[I_QE] = nqv, nqe
    state[I_POPS] = pops
