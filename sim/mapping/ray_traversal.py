"""Exact traversal of 2D rays through a grid of cells: the cells a laser beam passes through.

Every beam is traversed exactly: for each beam the grid-line parameters it crosses are computed in closed
form (vectorised over beams and crossings, padded to the longest beam), and the cell the beam enters at
each crossing is taken, plus the sensor's cell and the end point's cell. So the set of cells is
``{cell holding p(t) : t in [0, 1]}`` for the segment ``p(t)`` from the sensor to the end point, up to
float rounding of the crossing positions (~1e-13 of a cell) and with one convention at exact grid
corners: where the beam passes exactly through a corner, the cells the beam leaves and enters are taken
(not the corner's own ``floor`` cell when only its corner point is touched). No point sampling.

Crossings are computed in float64 into reused buffers (:class:`Workspace`). :func:`traverse` is the
mapper's inner loop (:meth:`sim.mapping.OccupancyMapper.integrate`); :func:`ray_cells` gives the same cells
as (beam, row, col) lists.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import MappingError

__all__ = [
    "Workspace",
    "ray_cells",
    "traverse",
]


class Workspace:
    """Reusable scratch arrays (large temporaries are page-faulted afresh on every allocation)."""

    def __init__(self) -> None:
        self._bufs: dict[str, NDArray[Any]] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type) -> NDArray[Any]:
        """A ``shape`` array of ``dtype`` for the scratch ``name``; its contents are undefined (reused)."""
        size = math.prod(shape)
        buf = self._bufs.get(name)
        if buf is None or buf.size < size:
            buf = np.empty(max(size, 2 * (0 if buf is None else buf.size)), dtype=dtype)
            self._bufs[name] = buf
        return buf[:size].reshape(shape)

    def arange(self, k: int) -> NDArray[np.float64]:
        """(k, 1) float 0, 1, ..., k - 1."""
        table = self._bufs.get("arange")
        if table is None or table.size < k:
            table = np.arange(max(k, 2 * (0 if table is None else table.size)), dtype=float)
            self._bufs["arange"] = table
        return table[:k, None]


_SUBNORMAL = 1e-300


def traverse(u: NDArray[np.float64], e: NDArray[np.float64], col0: int, row0: int, rows: int, cols: int,
             work: Workspace) -> NDArray[np.intp]:
    """Flat indices (in a box of cells) of the cells every beam enters at a grid-line crossing.

    Args:
        u: (2,) the sensor in grid coordinates (x = col units, y = row units).
        e: (n, 2) the beams' end points, same frame.
        col0, row0, rows, cols: the box of cells the indices refer to. It must hold the cells of u and e
            and one spare cell around them, so that crossings rounded across a grid line stay inside.
        work: scratch buffers; the result is one of them (valid until the next call).

    Returns:
        (K, 2n) intp flat indices ``(row - row0)*cols + (col - col0)``: column j < n holds beam j's
        crossings of vertical grid lines (x = k), column n + j its crossings of horizontal ones, in order
        along the beam. Each column is padded by repeating its last crossing; a column without crossings
        holds the sensor's cell. The sensor's and end points' own cells are not included otherwise.

    For the crossing axis a (x for vertical lines) and the other axis b: a beam with da > 0 crosses the
    lines k in (ua, ea) and enters column k there; with da < 0 it crosses k in (ea, ua] (a start exactly
    on a line counts: the beam leaves that cell at once) and enters column k - 1. The cell along b is the
    one the beam is in just after the crossing: ``floor(b)`` when db >= 0 and ``ceil(b) - 1 =
    -floor(-b) - 1`` when db < 0 (the negation is folded into the per-beam constants, and is exact). All
    the per-crossing arithmetic is on whole float64 arrays (integers stay exact below 2**53).
    """
    n = e.shape[0]
    ua = np.empty(2 * n)
    ua[:n], ua[n:] = u[0], u[1]
    ub = ua[::-1].copy()  # (2n,) the other coordinate of the start: y for x-crossings, x for y-crossings
    ea = np.concatenate((e[:, 0], e[:, 1]))
    eb = np.concatenate((e[:, 1], e[:, 0]))
    da = ea - ua
    db = eb - ub
    stride_a = np.empty(2 * n)
    stride_a[:n], stride_a[n:] = 1.0, cols
    stride_b = stride_a[::-1]
    lo_a = np.empty(2 * n)
    lo_a[:n], lo_a[n:] = col0, row0
    lo_b = lo_a[::-1]

    fa = np.floor(ua)
    neg = da < 0.0
    count = np.where(neg, fa - np.floor(ea), np.ceil(ea) - 1.0 - fa)  # lines crossed
    none = (da == 0.0) | (count <= 0.0)
    count[none] = 0.0
    k0 = np.where(neg, fa, fa + 1.0)  # first line crossed
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t0 = np.where(none, 0.0, (k0 - ua) / da)  # in [0, 1]: finite even for a tiny da
        step = np.where(count > 1.0, db / np.abs(da), 0.0)  # b per line; |da| >= 1 when count > 1
    b0 = ub + t0 * db  # (2n,) b at the first crossing
    nb = (db < 0.0) & ~none
    b_off = np.where(nb, -b0, b0)
    b_step = np.where(nb, -step, step)
    a_cell0 = np.where(none, fa, np.where(neg, k0 - 1.0, k0))  # first cell entered along a
    # flat = floor(b_off + m*b_step) * b_mul + base + m * a_mul, with m clamped to count - 1
    b_mul = np.where(nb, -stride_b, stride_b)
    base = (np.where(nb, -1.0, 0.0) - lo_b) * stride_b + (a_cell0 - lo_a) * stride_a
    a_mul = np.where(neg, -stride_a, stride_a)
    last = np.maximum(count - 1.0, 0.0)

    k = max(int(count.max()), 1)
    m = work.get("m", (k, 2 * n), np.float64)
    np.minimum(work.arange(k), last, out=m)
    b = work.get("b", (k, 2 * n), np.float64)
    np.multiply(m, b_step, out=b)
    b += b_off
    np.floor(b, out=b)
    b *= b_mul
    m *= a_mul
    m += base
    b += m
    flat = work.get("flat", (k, 2 * n), np.intp)
    np.copyto(flat, b, casting="unsafe")
    return flat


def ray_cells(start: ArrayLike, ends: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Every cell each segment from ``start`` to ``ends[i]`` passes through (the mapper's traversal).

    Args:
        start: (2,) the common start point, in grid coordinates (x in column units, y in row units; cell
            (row, col) covers ``[col, col+1) x [row, row+1)``).
        ends: (n, 2) end points, same frame.

    Returns:
        (beam, row, col), each (m,): the cells, sorted and unique per beam, including the start's and the
        end point's cells. Rows and columns may be negative (the frame is unbounded).
    """
    u = np.asarray(start, dtype=float).reshape(2)
    e = np.asarray(ends, dtype=float).reshape(-1, 2)
    # subnormal coordinates (|x| < 1e-300 cells) are flushed to 0: their crossing parameters underflow
    u = np.where(np.abs(u) < _SUBNORMAL, 0.0, u)
    e = np.where(np.abs(e) < _SUBNORMAL, 0.0, e)
    if not (np.isfinite(u).all() and np.isfinite(e).all()):
        raise MappingError("ray_cells: start and ends must be finite")
    n = e.shape[0]
    if n == 0:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty.copy(), empty.copy()
    lo = np.floor(np.minimum(u, e.min(axis=0))) - 1.0  # (2,) a box with one spare cell around it all
    hi = np.floor(np.maximum(u, e.max(axis=0))) + 2.0
    cols, rows = (int(v) for v in hi - lo)
    col0, row0 = int(lo[0]), int(lo[1])
    flat = traverse(u, e, col0, row0, rows, cols, Workspace())  # (K, 2n)
    beam = np.broadcast_to(np.tile(np.arange(n), 2), flat.shape)
    own = np.floor(np.concatenate((u[None, :], e))).astype(np.intp) - (col0, row0)  # (1 + n, 2) own cells
    own_flat = own[:, 1] * cols + own[:, 0]
    all_beam = np.concatenate((beam.ravel(), np.arange(n), np.arange(n)))
    all_flat = np.concatenate((flat.ravel(), np.full(n, own_flat[0]), own_flat[1:]))
    key = np.unique(all_beam * (rows * cols) + all_flat)
    beam_out, local = np.divmod(key, rows * cols)
    row, col = np.divmod(local, cols)
    return beam_out, row + row0, col + col0
