"""Compiled loops of the exploration assigner's decision cycle (:mod:`rrtcore.exploration`).

Each kernel computes what a numpy/scipy reference in :mod:`rrtcore.exploration` computes, with the same
answers (tests compare them on random and recorded maps):

- :func:`capped_sq_distance`: the squared distance [cells^2] from each cell to the nearest occupied cell, exact
  up to a cap (two sweeps per row, then a window of rows per cell); the inflation masks compare it with integer
  thresholds worked out from scipy's own distance formula (``rrtcore.exploration.fields``);
- :func:`grid_dijkstra`: path costs over the 8-connected grid without corner cutting, from weighted seeds
  (a binary heap on the grid itself: no graph is built). Dijkstra's result is the unique fixed point
  ``d[v] = min(seed[v], min_u d[u] + w(u, v))`` of the same float additions, so it equals
  ``scipy.sparse.csgraph.dijkstra`` on the reference's graph bit for bit;
- :func:`visible_counts`: the distinct unknown cells the precomputed rays of each point reach before an occupied
  cell or the grid's edge (:func:`rrtcore.exploration.visibility.visible_unknown`);
- :func:`snap_points`: the first good cell in a disk of offsets that sees the point, by the grid checker's exact
  first-hit rule (:func:`segment_first_hit`, :meth:`rrtcore.grid.OccupancyGridChecker.segment_first_hit`).

Grids are flat (rows * cols,) arrays, row-major, ROS values or uint8 flags.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .traversal import first_flagged

__all__ = ["capped_sq_distance", "grid_dijkstra", "segment_first_hit", "snap_points", "visible_counts"]


@njit(cache=True, nogil=True)
def capped_sq_distance(occ, rows, cols, k, out):  # pragma: no cover - compiled
    """Into ``out`` (rows * cols,) int64: the squared distance [cells^2] between each cell's centre and the nearest
    cell with ``occ`` (uint8) set, exact where it is at most ``k * k``; ``k * k + 1`` elsewhere.

    The nearest occupied cell of a cell that is not occupied has a 4-neighbour that is not occupied (else the
    neighbour towards the cell would be occupied and nearer), so only those boundary cells stamp the disk of
    radius k around them; when they are so many that stamping costs more than a window of 2k + 1 rows per
    cell, the separable form runs instead (per row the nearest occupied cell, then the rows of the window)."""
    far = k * k + 1
    n = rows * cols
    r_lo, r_hi, c_lo, c_hi = rows, -1, cols, -1  # the occupied cells' bounding box
    for r in range(rows):
        base = r * cols
        for c in range(cols):
            if occ[base + c]:
                out[base + c] = 0
                r_lo, r_hi = min(r_lo, r), max(r_hi, r)
                c_lo, c_hi = min(c_lo, c), max(c_hi, c)
            else:
                out[base + c] = far
    if r_hi < 0:
        return
    border = np.empty((r_hi - r_lo + 1) * (c_hi - c_lo + 1), dtype=np.int64)
    nb = 0
    for r in range(r_lo, r_hi + 1):
        for c in range(c_lo, c_hi + 1):
            i = r * cols + c
            if occ[i] and ((c > 0 and not occ[i - 1]) or (c + 1 < cols and not occ[i + 1])
                           or (r > 0 and not occ[i - cols]) or (r + 1 < rows and not occ[i + cols])):
                border[nb] = i
                nb += 1
    if nb * (2 * k + 1) * (2 * k + 1) <= n * (2 * k + 1):
        spans = np.empty(2 * k + 1, dtype=np.int64)  # per row offset, the disk's half width
        for dr in range(-k, k + 1):
            span = int(math.sqrt(float(k * k - dr * dr)))
            while (span + 1) * (span + 1) + dr * dr <= k * k:  # the integer square root, against rounding
                span += 1
            while span * span + dr * dr > k * k:
                span -= 1
            spans[dr + k] = span
        for b in range(nb):
            r0, c0 = border[b] // cols, border[b] % cols
            for dr in range(-k, k + 1):
                r = r0 + dr
                if r < 0 or r >= rows:
                    continue
                span = spans[dr + k]
                base = r * cols
                for c in range(max(0, c0 - span), min(cols, c0 + span + 1)):
                    v = dr * dr + (c - c0) * (c - c0)
                    out[base + c] = min(out[base + c], v)
        return
    big = k + 1
    h = np.empty(n, dtype=np.int64)  # per row: the distance to the nearest occupied cell, capped at big
    for r in range(rows):
        base = r * cols
        dist = big
        for c in range(cols):
            if occ[base + c]:
                dist = 0
            elif dist < big:
                dist += 1
            h[base + c] = dist
        dist = big
        for c in range(cols - 1, -1, -1):
            if occ[base + c]:
                dist = 0
            elif dist < big:
                dist += 1
            h[base + c] = min(h[base + c], dist)
    for r in range(rows):
        base = r * cols
        for dr in range(-k, k + 1):
            rr = r + dr
            if rr < 0 or rr >= rows:
                continue
            dd = dr * dr
            src = rr * cols
            for c in range(cols):
                hv = h[src + c]
                v = dd + hv * hv
                if hv < big and v < out[base + c]:
                    out[base + c] = v


@njit(cache=True, nogil=True)
def _push(hk, hv, size, key, val):  # pragma: no cover - compiled
    j = size
    while j > 0:
        p = (j - 1) >> 1
        if hk[p] <= key:
            break
        hk[j] = hk[p]
        hv[j] = hv[p]
        j = p
    hk[j] = key
    hv[j] = val
    return size + 1


@njit(cache=True, nogil=True)
def _pop(hk, hv, size):  # pragma: no cover - compiled
    key, val = hk[0], hv[0]
    size -= 1
    if size > 0:
        lk, lv = hk[size], hv[size]
        j = 0
        while True:
            c = 2 * j + 1
            if c >= size:
                break
            if c + 1 < size and hk[c + 1] < hk[c]:
                c += 1
            if hk[c] >= lk:
                break
            hk[j] = hk[c]
            hv[j] = hv[c]
            j = c
        hk[j] = lk
        hv[j] = lv
    return key, val, size


@njit(cache=True, nogil=True)
def grid_dijkstra(free, rows, cols, w_side, w_diag, seeds, seed_w, dist):  # pragma: no cover - compiled
    """Path costs into ``dist`` (rows * cols,) float64, preset to inf by the caller, from the flat ``seeds`` entered
    at ``seed_w``: over the cells with ``free`` (uint8) set, 8-connected, a side step costing ``w_side`` and a
    diagonal one ``w_diag`` when both cells beside it are free too."""
    cap = max(1024, 2 * seeds.shape[0])
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    size = 0
    for s in range(seeds.shape[0]):
        v, w = seeds[s], seed_w[s]
        if w < dist[v]:
            dist[v] = w
            if size == hk.shape[0]:
                hk, hv = np.concatenate((hk, np.empty(size))), np.concatenate((hv, np.empty(size, np.int64)))
            size = _push(hk, hv, size, w, v)
    while size > 0:
        d, u, size = _pop(hk, hv, size)
        if d > dist[u]:
            continue  # a stale entry: u was pushed again with a smaller cost (and settled with it)
        r, c = u // cols, u % cols
        for dr in range(-1, 2):
            rr = r + dr
            if rr < 0 or rr >= rows:
                continue
            for dc in range(-1, 2):
                cc = c + dc
                if (dr == 0 and dc == 0) or cc < 0 or cc >= cols:
                    continue
                v = rr * cols + cc
                if not free[v]:
                    continue
                if dr != 0 and dc != 0:
                    if not (free[r * cols + cc] and free[rr * cols + c]):
                        continue
                    nd = d + w_diag
                else:
                    nd = d + w_side
                if nd < dist[v]:
                    dist[v] = nd
                    if size == hk.shape[0]:
                        hk = np.concatenate((hk, np.empty(size)))
                        hv = np.concatenate((hv, np.empty(size, np.int64)))
                    size = _push(hk, hv, size, nd, v)


@njit(cache=True, nogil=True)
def visible_counts(grid, rows, cols, cells, off_r, off_c, near, threshold, out):  # pragma: no cover - compiled
    """Into ``out`` (k,) int64: per point of ``cells`` (k, 2) (row, col), the distinct unknown (-1) cells its rays
    reach, cell by cell along the (a, L) offsets, before the first cell >= ``threshold`` or off the grid, counting
    those where ``near`` is set. A point off the grid counts 0."""
    n_rays, length = off_r.shape
    reach = 0
    for a in range(n_rays):
        for j in range(length):
            reach = max(reach, abs(off_r[a, j]), abs(off_c[a, j]))
    width = 2 * reach + 1
    stamp = np.zeros(width * width, dtype=np.int64)  # per point's window: the cells counted (marked i + 1)
    for i in range(cells.shape[0]):
        r0, c0 = cells[i, 0], cells[i, 1]
        count = 0
        if 0 <= r0 < rows and 0 <= c0 < cols:
            mark = i + 1
            for a in range(n_rays):
                for j in range(length):
                    dr, dc = off_r[a, j], off_c[a, j]
                    r, c = r0 + dr, c0 + dc
                    if r < 0 or r >= rows or c < 0 or c >= cols:
                        break
                    v = grid[r * cols + c]
                    if v >= threshold:
                        break
                    w = (dr + reach) * width + dc + reach
                    if v == -1 and near[a, j] and stamp[w] != mark:
                        stamp[w] = mark
                        count += 1
        out[i] = count


@njit(cache=True, nogil=True)
def segment_first_hit(ax, ay, bx, by, flags, rows, cols, res, ox, oy):  # pragma: no cover - compiled
    """:meth:`rrtcore.grid.OccupancyGridChecker.segment_first_hit` over the blocked cells ``flags`` (uint8): the
    fraction along a->b [m] where it first enters a blocked cell, 0 when a is not free, where it leaves the grid
    when b is outside it, inf when free (the same formulas in the same order)."""
    cols_f, rows_f = float(cols), float(rows)
    xhi, yhi = ox + cols * res, oy + rows * res
    if not (ox <= ax <= xhi and oy <= ay <= yhi):
        return 0.0
    ux, uy = min((ax - ox) / res, cols_f), min((ay - oy) / res, rows_f)
    if flags[min(math.floor(uy), rows - 1) * cols + min(math.floor(ux), cols - 1)]:
        return 0.0
    b_in = ox <= bx <= xhi and oy <= by <= yhi
    if b_in:
        wx, wy = min((bx - ox) / res, cols_f), min((by - oy) / res, rows_f)
    else:
        wx, wy = (bx - ox) / res, (by - oy) / res
        if not (math.isfinite(wx) and math.isfinite(wy)):
            return 0.0
    dx, dy = wx - ux, wy - uy
    t_end = 1.0
    if not b_in:
        if dx > 0.0:
            t_end = min(t_end, (cols_f - ux) / dx)
        elif dx < 0.0:
            t_end = min(t_end, -ux / dx)
        if dy > 0.0:
            t_end = min(t_end, (rows_f - uy) / dy)
        elif dy < 0.0:
            t_end = min(t_end, -uy / dy)
    hit, _ = first_flagged(ux, uy, dx, dy, rows, cols, t_end, flags)
    if hit <= 1.0:
        return hit
    if not b_in:
        return t_end
    return 1.0 if flags[min(math.floor(wy), rows - 1) * cols + min(math.floor(wx), cols - 1)] else math.inf


@njit(cache=True, nogil=True)
def snap_points(good, flags, rows, cols, res, ox, oy, points, cells, dr, dc, out):  # pragma: no cover - compiled
    """Per point (n, 2) [m] with its cell ``cells`` (n, 2) (row, col) on the grid: the centre of the first cell of
    the offsets ``dr``/``dc`` (nearest first) around it that is ``good`` (uint8) and sees the point (the segment
    from that centre to the point enters no cell of ``flags`` before t = 1), into ``out`` (n, 2); rows of points
    without one are left as they are (NaN)."""
    for i in range(points.shape[0]):
        r0, c0 = cells[i, 0], cells[i, 1]
        if not (0 <= r0 < rows and 0 <= c0 < cols):
            continue
        px, py = points[i, 0], points[i, 1]
        for j in range(dr.shape[0]):
            r, c = r0 + dr[j], c0 + dc[j]
            if r < 0 or r >= rows or c < 0 or c >= cols or not good[r * cols + c]:
                continue
            cx, cy = ox + (c + 0.5) * res, oy + (r + 0.5) * res
            if segment_first_hit(cx, cy, px, py, flags, rows, cols, res, ox, oy) >= 1.0:
                out[i, 0] = cx
                out[i, 1] = cy
                break
