"""Exact traversal of straight segments through a 2D grid of cells: the one place where it is written.

Grid coordinates throughout: x in column units, y in row units; cell (row, col) covers
``[col, col + 1) x [row, row + 1)``. Nothing is sampled: the parameters t at which a segment crosses the
grid lines are computed in closed form. Plain numpy functions, so that they can be compiled as they are.

* :func:`segment_cells`: the cells one segment passes through, **in order**, with the parameter at which it
  enters each: the crossings are sorted and the cell holding the midpoint of each pair of consecutive
  parameters is the one crossed there. The occupancy-grid checker (:mod:`rrtcore.grid`, the base planners'
  collision check) and the RRT frontier detector (:mod:`rrtcore.exploration.frontier_detector`) take their
  first blocked / first non-free cell from it. (``OccupancyGridChecker`` also runs the same formulas as a
  float loop for short segments and across batches of segments; a test keeps them bit-identical.)
  This numpy version is the reference: :func:`segment_cells_compiled` and :func:`first_flagged` walk the same
  cells in the same order in compiled code (:mod:`rrtcore.kernels.traversal`: the two sorted sequences of
  crossings merged instead of sorted, the same float operations, the same answers bit for bit; the walk can
  stop at the first cell that matters), which is what the frontier detector and the grid checker's long
  segments run unless ``RRTCORE_BACKEND=reference``.
* :func:`traverse` and :func:`ray_cells`: every cell of many beams from one sensor, **as a set** (the
  mapper's inner loop, :meth:`sim.mapping.OccupancyMapper.integrate`): for each beam, the cell it enters at
  each grid-line crossing (vectorised over beams and crossings, padded to the longest beam, into reused
  buffers, :class:`Workspace`), plus the sensor's and the end point's cells; no sort is needed. The set is
  ``{cell holding p(t) : t in [0, 1]}`` up to float rounding of the crossing positions (~1e-13 of a cell),
  with one convention at exact grid corners: where the beam passes exactly through a corner, the cells it
  leaves and enters are taken (not the corner's own ``floor`` cell when only its corner point is touched).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import OptionsError

__all__ = [
    "Workspace",
    "first_flagged",
    "ray_cells",
    "segment_cells",
    "segment_cells_compiled",
    "traverse",
]

_ZERO_ONE = np.array([0.0, 1.0])
#: [cells] how far outside the grid's extent a segment's end may lie by rounding (``t_end`` stops it at the edge).
_EDGE_TOL = 1e-6


def _check_segment(what: str, u: ArrayLike, d: ArrayLike, rows: int, cols: int,
                   t_end: float) -> tuple[float, float, float, float, int, int, float]:
    """The segment as plain numbers, or OptionsError naming what is wrong (not finite, an empty grid, ``t_end``
    outside [0, 1], a start or end outside the grid's extent)."""
    try:
        ux, uy = (float(v) for v in np.asarray(u, dtype=float).reshape(2))
        dx, dy = (float(v) for v in np.asarray(d, dtype=float).reshape(2))
    except (TypeError, ValueError):
        raise OptionsError(f"{what}: u and d must be (x, y) pairs of numbers, got u={u!r}, d={d!r}") from None
    if not all(math.isfinite(v) for v in (ux, uy, dx, dy)):
        raise OptionsError(f"{what}: u and d must be finite, got u=({ux}, {uy}), d=({dx}, {dy})")
    if isinstance(rows, bool) or isinstance(cols, bool) or not (isinstance(rows, int | np.integer)
                                                                 and isinstance(cols, int | np.integer)):
        raise OptionsError(f"{what}: rows and cols must be integers, got {rows!r} and {cols!r}")
    if rows < 1 or cols < 1:
        raise OptionsError(f"{what}: the grid must have rows >= 1 and cols >= 1, got {rows} x {cols}")
    t = float(t_end)
    if not 0.0 <= t <= 1.0:
        raise OptionsError(f"{what}: t_end must be in [0, 1], got {t_end!r}")
    ex, ey = ux + t * dx, uy + t * dy
    for name, x, y in (("start u", ux, uy), ("end u + t_end d", ex, ey)):
        if not (-_EDGE_TOL <= x <= cols + _EDGE_TOL and -_EDGE_TOL <= y <= rows + _EDGE_TOL):
            raise OptionsError(f"{what}: the {name} = ({x:g}, {y:g}) lies outside the {rows} x {cols} grid's extent "
                               f"[0, {cols}] x [0, {rows}] (grid coordinates: x in columns, y in rows)")
    return ux, uy, dx, dy, int(rows), int(cols), t


def segment_cells(u: ArrayLike, d: ArrayLike, rows: int, cols: int,
                  t_end: float = 1.0) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """The cells of a ``rows`` x ``cols`` grid that the segment ``u + t d`` passes through for t in [0, t_end],
    in order along it.

    Args:
        u: (2,) the start, inside the grid (grid coordinates, see the module docstring).
        d: (2,) the segment's vector (its end ``u + d`` may lie outside the grid when ``t_end`` < 1 stops the
            segment at the grid's edge).
        rows, cols: the grid's size; a cell index beyond the top/right edge (a point on the outer edge, or
            rounding) is clamped to the last row/column, one just below 0 truncates to 0.
        t_end: [0, 1] the part of the segment traversed (0: the start's cell only).

    Returns:
        (t (k,), flat (k,)): the parameter at which the segment enters each cell (the first is 0) and the
        cell's flat index ``row * cols + col``. Consecutive entries may repeat a cell (a crossing exactly at a
        grid corner).

    Raises:
        OptionsError: u or d not finite, an empty grid, ``t_end`` outside [0, 1], or the segment outside the
            grid's extent (more than rounding).
    """
    ux, uy, dx, dy, rows, cols, t_end = _check_segment("segment_cells", u, d, rows, cols, t_end)
    ex, ey = ux + t_end * dx, uy + t_end * dy
    parts = [_ZERO_ONE if t_end == 1.0 else np.array([0.0, t_end])]
    if dx != 0.0:  # candidate lines: every integer between the ends (inclusive, against rounding)
        tx = (np.arange(math.floor(min(ux, ex)), math.ceil(max(ux, ex)) + 1, dtype=float) - ux) / dx
        parts.append(tx[(tx > 0.0) & (tx < t_end)])
    if dy != 0.0:
        ty = (np.arange(math.floor(min(uy, ey)), math.ceil(max(uy, ey)) + 1, dtype=float) - uy) / dy
        parts.append(ty[(ty > 0.0) & (ty < t_end)])
    p = np.concatenate(parts)  # (k + 1,) 0, t_end and the crossings
    p.sort()
    m = p[:-1] + p[1:]
    m *= 0.5
    # truncation is floor here (coordinates in [0, cols] x [0, rows]; one rounded just below 0 gives 0)
    col = (m * dx + ux).astype(np.intp)
    row = (m * dy + uy).astype(np.intp)
    np.minimum(col, cols - 1, out=col)
    np.minimum(row, rows - 1, out=row)
    row *= cols
    row += col
    return p[:-1], row


def segment_cells_compiled(u: ArrayLike, d: ArrayLike, rows: int, cols: int,
                           t_end: float = 1.0) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """:func:`segment_cells` computed by the compiled walk (:mod:`rrtcore.kernels.traversal`): the same arguments,
    errors and result, bit for bit."""
    from .kernels.traversal import cell_bound, segment_cells_into

    ux, uy, dx, dy, rows, cols, t_end = _check_segment("segment_cells_compiled", u, d, rows, cols, t_end)
    n = cell_bound(ux, uy, dx, dy, t_end)
    t, flat = np.empty(n), np.empty(n, dtype=np.intp)
    k = segment_cells_into(ux, uy, dx, dy, rows, cols, t_end, t, flat)
    return t[:k], flat[:k]


def first_flagged(u: ArrayLike, d: ArrayLike, flags: ArrayLike, t_end: float = 1.0) -> tuple[float, int]:
    """The first cell along ``u + t d`` (t in [0, t_end]) whose entry of ``flags`` is true, by the compiled walk:
    (the parameter at which the segment enters it, its flat index), or ``(inf, -1)`` when there is none.

    Args:
        u, d, t_end: the segment, as for :func:`segment_cells`.
        flags: (rows, cols) bool or uint8: the cells that stop the walk (e.g. blocked, or not free).

    The cells are :func:`segment_cells`' in its order (the end point's own cell is the last one only when the
    segment enters it before t_end); the walk stops at the first flagged one instead of listing them all.
    """
    from .kernels.traversal import first_flagged as walk

    f = np.asarray(flags)
    if f.ndim != 2 or f.dtype not in (np.bool_, np.uint8):
        raise OptionsError(f"first_flagged: flags must be a (rows, cols) bool or uint8 array, got shape {f.shape} "
                           f"and dtype {f.dtype}")
    rows, cols = f.shape
    ux, uy, dx, dy, rows, cols, t_end = _check_segment("first_flagged", u, d, rows, cols, t_end)
    flat = np.ascontiguousarray(f).reshape(-1).view(np.uint8)
    t, cell = walk(ux, uy, dx, dy, rows, cols, t_end, flat)
    return float(t), int(cell)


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
        raise OptionsError("ray_cells: start and ends must be finite")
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
