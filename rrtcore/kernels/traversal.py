"""Compiled exact traversal of a straight segment through a 2D grid of cells (:mod:`rrtcore.traversal`'s
:func:`~rrtcore.traversal.segment_cells`, walked in a loop instead of sorted in arrays).

The reference gathers the segment's grid-line crossings, sorts them and takes the cell of each midpoint.
Here the crossings of the vertical lines and those of the horizontal lines are generated already in order
(``t = (k - ux) / dx`` is monotone in k: ascending k for dx > 0, descending for dx < 0) and merged, so the
same parameters come out in the same order and every midpoint, cell index and comparison is the same
floating-point operation as the reference's: the answers are equal bit for bit (a test checks it). A walk
can stop at the first cell that matters (:func:`first_flagged`), where the reference computes them all.

Grid coordinates: x in column units, y in row units; cell (row, col) covers ``[col, col + 1) x [row, row + 1)``;
flat index ``row * cols + col``. The segment must lie in the closed extent ``[0, cols] x [0, rows]`` (the
callers check it; a coordinate rounded just below 0 truncates to cell 0, one on the top/right edge is clamped
to the last row/column, as in the reference).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["cell_bound", "first_flagged", "segment_cells_into"]


@njit(cache=True, nogil=True)
def _line_range(u, e):  # pragma: no cover - compiled
    """Candidate grid lines between two coordinates: every integer from floor(min) to ceil(max)."""
    return math.floor(min(u, e)), math.ceil(max(u, e))


@njit(cache=True, nogil=True)
def _next_crossing(k, k_end, k_step, u, d, t_end):  # pragma: no cover - compiled
    """The first candidate line from k on (stepping by k_step up to k_end inclusive) crossed at 0 < t < t_end:
    (its t, the next k to look at); (inf, k) when none is left."""
    while (k_step > 0 and k <= k_end) or (k_step < 0 and k >= k_end):
        t = (float(k) - u) / d
        k += k_step
        if 0.0 < t < t_end:
            return t, k
    return math.inf, k


@njit(cache=True, nogil=True)
def _walk(ux, uy, dx, dy, rows, cols, t_end, flags, stop, out_t, out_flat):  # pragma: no cover - compiled
    """The traversal. With ``stop`` it returns (entry t, flat index) of the first cell whose ``flags`` entry (flat
    uint8) is non-zero, (inf, -1) when none is; else it fills ``out_t`` / ``out_flat`` (long enough for every
    cell, :func:`segment_cells_into`) and returns (count, -2)."""
    ex, ey = ux + t_end * dx, uy + t_end * dy
    # the crossings of the vertical (x) and horizontal (y) lines, each generated in order along the segment
    kx, kx_end, kx_step, tx = 0, -1, 1, math.inf
    if dx != 0.0:
        kx0, kx1 = _line_range(ux, ex)
        kx, kx_end, kx_step = (kx0, kx1, 1) if dx > 0.0 else (kx1, kx0, -1)
        tx, kx = _next_crossing(kx, kx_end, kx_step, ux, dx, t_end)
    ky, ky_end, ky_step, ty = 0, -1, 1, math.inf
    if dy != 0.0:
        ky0, ky1 = _line_range(uy, ey)
        ky, ky_end, ky_step = (ky0, ky1, 1) if dy > 0.0 else (ky1, ky0, -1)
        ty, ky = _next_crossing(ky, ky_end, ky_step, uy, dy, t_end)
    rmax, cmax = rows - 1, cols - 1
    prev = 0.0
    count = 0
    done = False
    while not done:  # merge the two sequences: the reference's sorted parameters, one interval at a time
        if tx <= ty:
            if tx == math.inf:  # both exhausted: the last interval ends at t_end
                t = t_end
                done = True
            else:
                t = tx
                tx, kx = _next_crossing(kx, kx_end, kx_step, ux, dx, t_end)
        else:
            t = ty
            ty, ky = _next_crossing(ky, ky_end, ky_step, uy, dy, t_end)
        m = prev + t
        m *= 0.5
        col = min(int(m * dx + ux), cmax)  # int() truncates, as the reference's astype
        row = min(int(m * dy + uy), rmax)
        flat = row * cols + col
        if stop:
            if flags[flat] != 0:
                return prev, flat
        else:
            out_t[count] = prev
            out_flat[count] = flat
            count += 1
        prev = t
    if stop:
        return math.inf, -1
    return float(count), -2


@njit(cache=True, nogil=True)
def segment_cells_into(ux, uy, dx, dy, rows, cols, t_end, out_t, out_flat):  # pragma: no cover - compiled
    """Every cell the segment ``u + t d``, t in [0, t_end], passes through, in order, into ``out_t`` (entry
    parameters, float64) and ``out_flat`` (flat indices, int64); returns how many. The buffers must hold one
    entry more than there are candidate lines (:func:`cell_bound`)."""
    n, _ = _walk(ux, uy, dx, dy, rows, cols, t_end, np.empty(0, np.uint8), False, out_t, out_flat)
    return int(n)


@njit(cache=True, nogil=True)
def cell_bound(ux, uy, dx, dy, t_end):  # pragma: no cover - compiled
    """An upper bound of the cells :func:`segment_cells_into` writes: the candidate lines plus one."""
    ex, ey = ux + t_end * dx, uy + t_end * dy
    n = 1
    if dx != 0.0:
        k0, k1 = _line_range(ux, ex)
        n += k1 - k0 + 1
    if dy != 0.0:
        k0, k1 = _line_range(uy, ey)
        n += k1 - k0 + 1
    return n


@njit(cache=True, nogil=True)
def first_flagged(ux, uy, dx, dy, rows, cols, t_end, flags):  # pragma: no cover - compiled
    """(entry t, flat index) of the first cell along the segment whose ``flags`` entry (flat uint8) is non-zero;
    (inf, -1) when none is. The same cells in the same order as :func:`segment_cells_into`."""
    empty_t = np.empty(0)
    empty_i = np.empty(0, np.int64)
    return _walk(ux, uy, dx, dy, rows, cols, t_end, flags, True, empty_t, empty_i)
