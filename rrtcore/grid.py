"""Exact collision checking against a 2D occupancy grid (ROS ``nav_msgs/OccupancyGrid`` convention).

The mobile base plans on a map, not on boxes and balls: :class:`OccupancyGridChecker` implements the
:class:`~rrtcore.collision.CollisionChecker` protocol over a grid of cells.

Conventions (the ROS ones):

* ``grid[row, col]``: ``row`` indexes y and ``col`` indexes x; ``origin`` is the world position [m] of the
  lower-left corner of cell (0, 0); cell (row, col) covers
  ``[ox + col*res, ox + (col+1)*res) x [oy + row*res, oy + (row+1)*res)``.
* Values: -1 unknown, 0..100 occupancy probability in percent; a value >= ``occupied_threshold`` is
  occupied.
* A point belongs to the cell given by ``floor`` of its grid coordinates (half-open cells, as in
  costmap_2d's ``worldToMap``); the top and right outer edges belong to the last row / column, so the
  grid's extent ``bounds`` is a closed rectangle like :class:`~rrtcore.collision.ObstacleChecker`'s.
  Points outside ``bounds`` are not free.

Blocked cells: occupied cells, unknown cells (unless ``unknown_is_free``), and every cell whose centre is
within ``inflation_radius`` of the centre of an occupied cell (one Euclidean distance transform at
construction; unknown cells are not inflated).

Segments are checked exactly, not by point sampling: the segment's parameters t at which it crosses the
vertical and horizontal grid lines are computed, sorted, and the cell holding the midpoint of each pair
of consecutive parameters is looked up, so every cell whose interior the segment passes through is
checked (plus the cells of the two end points and, where the segment passes exactly through a grid
corner, the cell holding the corner). The first-hit fraction is the parameter at which the segment
enters its first blocked cell; a part of the segment outside the grid counts as blocked from where it
leaves the grid. A segment lying exactly on a grid line is checked against the cells that own that line
under the ``floor`` rule. In short: ``segment_free(a, b)`` holds exactly when every point of the closed
segment is ``point_free`` (up to float rounding of the crossing parameters, ~1e-15 of a cell).

One-segment queries crossing at most ``SCALAR_MAX_CROSSINGS`` grid lines run the same formulas as a
plain float loop (a few microseconds), longer ones by the compiled walk
(:func:`rrtcore.kernels.traversal.first_flagged`, which stops at the first blocked cell) or, with
``RRTCORE_BACKEND=reference``, by numpy (:func:`rrtcore.traversal.segment_cells`, ~20 us for 10 m on a 5 cm
grid); batches are vectorised across segments too. All paths give bit-identical results (a test checks it).

:func:`rasterize` turns an :class:`~rrtcore.collision.ObstacleChecker` world into such a grid (for tests
and for comparing planners on the same world).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt

from .collision import ObstacleChecker
from .errors import OptionsError
from .kernels.backend import default_backend
from .traversal import segment_cells
from .validate import check_integer, check_number

__all__ = ["OccupancyGridChecker", "rasterize"]

#: ROS occupancy values: -1 unknown, 0 free, 100 occupied.
UNKNOWN = -1
FREE = 0
OCCUPIED = 100
#: Up to this many grid-line crossings a one-segment query runs as a plain float loop; above, with numpy.
SCALAR_MAX_CROSSINGS = 64
# Batched queries pad every segment's crossings to the batch's largest count; this many array elements
# (segments x crossings) at most are processed at once, to bound memory.
_BATCH_ELEMENTS = 1 << 20
# Relative tolerance of the inflation test: a cell centre exactly inflation_radius away is inflated even
# when the distance transform's square root rounds up by an ulp.
_INFLATION_RTOL = 1e-9


class OccupancyGridChecker:
    """Points and straight segments against the blocked cells of a 2D occupancy grid.

    Args:
        grid: (rows, cols) integer occupancy, ROS convention: -1 unknown, 0..100 occupancy [%];
            ``grid[row, col]`` with row = y index, col = x index. Copied.
        resolution: cell edge length [m/cell], > 0.
        origin: (x, y) world position [m] of the lower-left corner of cell (0, 0).
        inflation_radius: [m], >= 0; cells whose centre is within this distance of an occupied cell's
            centre are blocked too.
        unknown_is_free: treat unknown (-1) cells as free instead of blocked.
        occupied_threshold: values >= this (1..100) are occupied.

    Attributes:
        dim: 2.
        bounds: (2, 2) the grid's extent [[x_min, x_max], [y_min, y_max]] [m].
        blocked: (rows, cols) bool, read-only: the cells no point may be in.
        distance: (rows, cols) distance [m] from each cell centre to the nearest occupied cell centre.

    Raises:
        OptionsError: an argument is invalid; the message names it and its value.
    """

    dim: int = 2

    def __init__(
        self,
        grid: ArrayLike,
        resolution: float,
        origin: ArrayLike,
        inflation_radius: float = 0.0,
        unknown_is_free: bool = False,
        occupied_threshold: int = 50,
    ) -> None:
        g = np.array(grid, copy=True)
        if g.ndim != 2 or g.shape[0] == 0 or g.shape[1] == 0:
            raise OptionsError(f"OccupancyGridChecker: grid must be a non-empty 2D (rows, cols) array, got shape "
                               f"{g.shape}")
        if not np.issubdtype(g.dtype, np.integer):
            raise OptionsError(f"OccupancyGridChecker: grid must hold integers (ROS int8 occupancy: -1 unknown, "
                               f"0..100), got dtype {g.dtype}")
        bad = (g != UNKNOWN) & ((g < FREE) | (g > OCCUPIED))
        if bad.any():
            r, c = (int(i) for i in np.argwhere(bad)[0])
            raise OptionsError(f"OccupancyGridChecker: grid values must be -1 (unknown) or 0..100, got {g[r, c]} "
                               f"at grid[{r}, {c}] ({int(bad.sum())} bad cell(s))")
        res = check_number(resolution, "OccupancyGridChecker: resolution", low=0.0, strict=True, unit=" [m/cell]")
        o = np.asarray(origin, dtype=object).reshape(-1) if np.ndim(origin) else None
        if o is None or o.shape[0] != 2:
            raise OptionsError(f"OccupancyGridChecker: origin must be (x, y) [m], got {origin!r}")
        ox, oy = (check_number(v, f"OccupancyGridChecker: origin[{i}]", unit=" [m]") for i, v in enumerate(o))
        infl = check_number(inflation_radius, "OccupancyGridChecker: inflation_radius", low=0.0, unit=" [m]")
        if not isinstance(unknown_is_free, bool | np.bool_):
            raise OptionsError(f"OccupancyGridChecker: unknown_is_free must be a bool, got {unknown_is_free!r}")
        check_integer(occupied_threshold, "OccupancyGridChecker: occupied_threshold", low=1, high=OCCUPIED)

        g.flags.writeable = False
        self.grid: NDArray[np.integer] = g
        self.rows, self.cols = (int(n) for n in g.shape)
        self.resolution = res
        self.origin = np.array([ox, oy])
        self.inflation_radius = infl
        self.unknown_is_free = bool(unknown_is_free)
        self.occupied_threshold = int(occupied_threshold)
        self.bounds = np.array([[ox, ox + self.cols * res], [oy, oy + self.rows * res]])

        self._occupied = g >= self.occupied_threshold
        self._distance: NDArray[np.float64] | None = None
        blocked = self._occupied.copy()
        if infl > 0.0:
            blocked |= self.distance <= infl * (1.0 + _INFLATION_RTOL)
        if not self.unknown_is_free:
            blocked |= g == UNKNOWN
        blocked.flags.writeable = False
        self.blocked: NDArray[np.bool_] = blocked
        self._flat = blocked.reshape(-1)
        self._flags = self._flat.view(np.uint8)  # the compiled walk's stop cells
        self._compiled = default_backend() == "compiled"
        self._bytes = blocked.astype(np.uint8).tobytes()  # fastest per-cell lookup from Python ints
        self._ox, self._oy = ox, oy
        self._cols_f, self._rows_f = float(self.cols), float(self.rows)
        self._ext = np.array([self._cols_f, self._rows_f])
        (self._xlo, self._xhi), (self._ylo, self._yhi) = self.bounds.tolist()

    @property
    def distance(self) -> NDArray[np.float64]:
        """(rows, cols) distance [m] from each cell centre to the nearest occupied cell centre, read-only.

        0 on occupied cells, ``inf`` everywhere when no cell is occupied. One Euclidean distance transform,
        computed at construction when ``inflation_radius`` > 0, else on first use.
        """
        if self._distance is None:
            if self._occupied.any():
                dist = distance_transform_edt(~self._occupied, sampling=self.resolution)
            else:
                dist = np.full(self._occupied.shape, np.inf)
            dist.flags.writeable = False
            self._distance = dist
        return self._distance

    def clear_of(self, radius: float) -> NDArray[np.bool_]:
        """(rows, cols) True where a cell is farther than ``radius`` [m] from every occupied cell: the cells
        that an inflation radius of ``radius`` would leave unblocked by obstacles (one distance field for
        several radii)."""
        if radius <= 0.0:
            return ~self._occupied
        return self.distance > radius * (1.0 + _INFLATION_RTOL)

    def __repr__(self) -> str:
        return (f"OccupancyGridChecker({self.rows}x{self.cols} cells at {self.resolution:g} m, origin "
                f"({self._ox:g}, {self._oy:g}), inflation_radius={self.inflation_radius:g}, "
                f"unknown_is_free={self.unknown_is_free}, {int(self.blocked.sum())} blocked)")

    # -- coordinates ----------------------------------------------------------------------------
    def world_to_grid(self, points: ArrayLike) -> NDArray[np.float64]:
        """(n, 2) continuous grid coordinates (col, row units) of world points (n, 2) [m]."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return (p - self.origin) / self.resolution

    def cell_of(self, points: ArrayLike) -> NDArray[np.intp]:
        """(n, 2) integer (row, col) of the cell holding each world point (n, 2); (-1, -1) outside the grid."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        inside, col, row = self._locate(p)
        return np.where(inside[:, None], np.stack([row, col], axis=1), -1)

    def cell_centers(self) -> NDArray[np.float64]:
        """(rows, cols, 2) world (x, y) of every cell centre [m]."""
        xs = self._ox + (np.arange(self.cols) + 0.5) * self.resolution
        ys = self._oy + (np.arange(self.rows) + 0.5) * self.resolution
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx, gy], axis=2)

    def _inside(self, p: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) closed-extent test of world points (n, 2) against ``bounds`` (False for NaN)."""
        b = self.bounds
        return np.all((p >= b[:, 0]) & (p <= b[:, 1]), axis=1)

    def _grid_clamped(self, p: NDArray[np.float64], inside: NDArray[np.bool_]) -> NDArray[np.float64]:
        """(n, 2) grid coordinates; inside points are clamped into [0, cols] x [0, rows] (rounding at the
        top/right bound), outside ones are left as they are, non-finite ones become 0."""
        with np.errstate(over="ignore"):  # far-away points: inf grid units, masked by the callers
            u = (np.where(np.isfinite(p), p, 0.0) - self.origin) / self.resolution
        return np.where(inside[:, None], np.minimum(u, self._ext), u)

    def _cells(self, gx: NDArray[np.float64], gy: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(col, row) by the floor rule of grid coordinates in [0, cols] x [0, rows] (up to rounding);
        the outer top/right edge goes to the last cell. Truncation is floor here: a value rounded just
        below 0 truncates to 0, which is the cell a clip would give."""
        col = gx.astype(np.intp)
        row = gy.astype(np.intp)
        np.minimum(col, self.cols - 1, out=col)
        np.minimum(row, self.rows - 1, out=row)
        return col, row

    def _locate(self, p: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.intp], NDArray[np.intp]]:
        """(inside, col, row) of world points (n, 2); col and row are 0 where not inside."""
        inside = self._inside(p)
        u = np.where(inside[:, None], self._grid_clamped(p, inside), 0.0)
        col, row = self._cells(u[:, 0], u[:, 1])
        return inside, col, row

    def _to_grid(self, x: float, y: float) -> tuple[float, float] | None:
        """Scalar: grid coordinates of an inside world point (clamped like :meth:`_grid_clamped`), else None."""
        if not (self._xlo <= x <= self._xhi and self._ylo <= y <= self._yhi):
            return None
        return min((x - self._ox) / self.resolution, self._cols_f), min((y - self._oy) / self.resolution, self._rows_f)

    def _blocked_at(self, gx: float, gy: float) -> bool:
        """Scalar: is the cell holding grid point (gx, gy) (in [0, cols] x [0, rows]) blocked (floor rule)."""
        col = min(math.floor(gx), self.cols - 1)
        row = min(math.floor(gy), self.rows - 1)
        return bool(self._bytes[row * self.cols + col])

    # -- points ---------------------------------------------------------------------------------
    def points_free(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) True where a point of (n, 2) [m] is inside ``bounds`` and its cell is not blocked."""
        inside, col, row = self._locate(np.asarray(points, dtype=float).reshape(-1, 2))
        return inside & ~self._flat[row * self.cols + col]

    def point_free(self, p: NDArray[np.float64]) -> bool:
        """True when one point (2,) [m] is inside ``bounds`` and its cell is not blocked."""
        x, y = np.asarray(p, dtype=float).reshape(2).tolist()
        g = self._to_grid(x, y)
        return g is not None and not self._blocked_at(*g)

    # -- segments -------------------------------------------------------------------------------
    def segment_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        """Fraction t in [0, 1] along a->b [m, (2,)] at which it first enters a blocked cell; ``inf`` if free.

        0 when a is not free (outside the grid or in a blocked cell); the fraction at which the segment
        leaves the grid when b is outside it; 1 when only b's own cell is blocked. Non-finite end points
        give 0.
        """
        ax, ay = np.asarray(a, dtype=float).reshape(2).tolist()
        bx, by = np.asarray(b, dtype=float).reshape(2).tolist()
        ga = self._to_grid(ax, ay)
        if ga is None or self._blocked_at(*ga):
            return 0.0
        ux, uy = ga
        gb = self._to_grid(bx, by)
        if gb is None:
            wx, wy = (bx - self._ox) / self.resolution, (by - self._oy) / self.resolution
            if not (math.isfinite(wx) and math.isfinite(wy)):
                return 0.0  # NaN, or so far away that grid units overflow
        else:
            wx, wy = gb
        dx, dy = wx - ux, wy - uy
        t_end = 1.0  # the segment is inside the (convex, closed) grid for t in [0, t_end]
        if gb is None:  # b is outside: the segment leaves the grid at t_end
            if dx > 0.0:
                t_end = min(t_end, (self._cols_f - ux) / dx)
            elif dx < 0.0:
                t_end = min(t_end, -ux / dx)
            if dy > 0.0:
                t_end = min(t_end, (self._rows_f - uy) / dy)
            elif dy < 0.0:
                t_end = min(t_end, -uy / dy)
        # candidate grid lines: every integer between the ends (inclusive, against rounding)
        if dx != 0.0:
            ex = ux + t_end * dx
            kx0, kx1 = math.floor(min(ux, ex)), math.ceil(max(ux, ex))
        else:
            kx0, kx1 = 0, -1
        if dy != 0.0:
            ey = uy + t_end * dy
            ky0, ky1 = math.floor(min(uy, ey)), math.ceil(max(uy, ey))
        else:
            ky0, ky1 = 0, -1
        if (kx1 - kx0) + (ky1 - ky0) + 2 <= SCALAR_MAX_CROSSINGS:
            hit = self._first_hit_scalar(ux, uy, dx, dy, t_end, kx0, kx1, ky0, ky1)
        else:
            hit = self._first_hit_numpy(ux, uy, dx, dy, t_end)
        if hit <= 1.0:
            return hit
        if gb is None:
            return t_end  # leaves the grid (t_end == 1 only when b is outside by a rounding error)
        return 1.0 if self._blocked_at(wx, wy) else math.inf

    def _first_hit_scalar(self, ux: float, uy: float, dx: float, dy: float, t_end: float,
                          kx0: int, kx1: int, ky0: int, ky1: int) -> float:
        """Float-loop twin of :meth:`_first_hit_numpy` (same formulas) for segments over few cells."""
        ts = [0.0, t_end]
        for k in range(kx0, kx1 + 1):
            t = (k - ux) / dx
            if 0.0 < t < t_end:
                ts.append(t)
        for k in range(ky0, ky1 + 1):
            t = (k - uy) / dy
            if 0.0 < t < t_end:
                ts.append(t)
        ts.sort()
        cols, rmax, cmax, cells = self.cols, self.rows - 1, self.cols - 1, self._bytes
        prev = 0.0
        for t in ts[1:]:
            m = 0.5 * (prev + t)
            col = math.floor(ux + m * dx)
            row = math.floor(uy + m * dy)
            col = 0 if col < 0 else (cmax if col > cmax else col)
            row = 0 if row < 0 else (rmax if row > rmax else row)
            if cells[row * cols + col]:
                return prev
            prev = t
        return math.inf

    def _first_hit_numpy(self, ux: float, uy: float, dx: float, dy: float, t_end: float) -> float:
        """Entry parameter of the first blocked cell crossed in t in [0, t_end]; ``inf`` if none
        (:func:`rrtcore.traversal.segment_cells`, or the compiled walk that stops at that cell)."""
        if self._compiled:
            from .kernels.traversal import first_flagged

            return float(first_flagged(ux, uy, dx, dy, self.rows, self.cols, t_end, self._flags)[0])
        t, flat = segment_cells((ux, uy), (dx, dy), self.rows, self.cols, t_end)
        hit = self._flat[flat]
        i = int(hit.argmax())
        return float(t[i]) if hit[i] else math.inf

    def segment_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
        """True when no point of the closed segment a->b [m] is outside the grid or in a blocked cell."""
        return self.segment_first_hit(a, b) > 1.0

    def segments_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n,) first-hit fraction of each segment a[i]->b[i] (a, b: (n, 2) [m]); ``inf`` where free.

        Same result as :meth:`segment_first_hit` per segment, vectorised across segments: each segment's
        grid-line crossings are padded with ``inf`` to the largest count in the batch.
        """
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        if a.shape != b.shape:
            raise ValueError(f"a {a.shape} and b {b.shape} differ in shape")
        a_in, col, row = self._locate(a)
        with np.errstate(over="ignore", invalid="ignore"):
            b_finite = np.isfinite((b - self.origin) / self.resolution).all(axis=1)
        ok = a_in & ~self._flat[row * self.cols + col] & b_finite
        out = np.zeros(a.shape[0])
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return out
        u = self._grid_clamped(a[idx], np.ones(idx.size, dtype=bool))
        b_in, b_col, b_row = self._locate(b[idx])
        w = self._grid_clamped(b[idx], b_in)
        d = w - u
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t_exit = np.where(d > 0.0, (self._ext - u) / d, np.where(d < 0.0, -u / d, np.inf))  # (n, 2)
        t_end = np.where(b_in, 1.0, np.minimum(t_exit.min(axis=1), 1.0))  # (n,)
        e = u + t_end[:, None] * d
        k0 = np.floor(np.minimum(u, e))
        k1 = np.where(d != 0.0, np.ceil(np.maximum(u, e)), k0 - 1.0)  # no candidate lines when d == 0
        count = (k1 - k0 + 1.0).astype(np.intp)  # (n, 2) candidate lines per axis
        kmax = count.max(axis=0)  # (2,)
        width = int(kmax.sum()) + 2
        step = max(1, _BATCH_ELEMENTS // width)
        hit = np.empty(idx.size)
        for s in range(0, idx.size, step):  # chunks bound memory; one chunk for ordinary batches
            sl = slice(s, s + step)
            hit[sl] = self._batch_hits(u[sl], d[sl], t_end[sl], k0[sl], count[sl], kmax)
        b_blocked = self._flat[b_row * self.cols + b_col]
        last = np.where(b_in, np.where(b_blocked, 1.0, np.inf), t_end)
        out[idx] = np.minimum(hit, last)
        return out

    def _batch_hits(self, u: NDArray[np.float64], d: NDArray[np.float64], t_end: NDArray[np.float64],
                    k0: NDArray[np.float64], count: NDArray[np.intp], kmax: NDArray[np.intp]) -> NDArray[np.float64]:
        """(n,) entry parameter of the first blocked cell crossed in [0, t_end] per segment; ``inf`` if none."""
        n = u.shape[0]
        cols = [np.zeros((n, 1)), t_end[:, None]]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for ax in (0, 1):
                j = np.arange(int(kmax[ax]))
                t = (k0[:, ax, None] + j - u[:, ax, None]) / d[:, ax, None]  # (n, kmax)
                keep = (j < count[:, ax, None]) & (t > 0.0) & (t < t_end[:, None])
                cols.append(np.where(keep, t, np.inf))
        p = np.sort(np.concatenate(cols, axis=1), axis=1)  # (n, width): 0, crossings, t_end, inf padding
        lo, hi = p[:, :-1], p[:, 1:]
        # padding intervals get the midpoint 0, i.e. the start point's cell, which is known to be free
        m = np.where(hi < np.inf, lo + hi, 0.0)
        m *= 0.5
        col, row = self._cells(m * d[:, 0, None] + u[:, 0, None], m * d[:, 1, None] + u[:, 1, None])
        row *= self.cols
        row += col
        blocked = self._flat[row]
        first = blocked.argmax(axis=1)  # lo is sorted: the first blocked interval is the earliest
        k = np.arange(n)
        return np.where(blocked[k, first], lo[k, first], np.inf)

    def segments_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) True where segment a[i]->b[i] [m] has no point outside the grid or in a blocked cell."""
        return self.segments_first_hit(a, b) > 1.0


def rasterize(checker: ObstacleChecker, resolution: float) -> tuple[NDArray[np.int8], tuple[float, float]]:
    """Rasterise a 2D obstacle world: a cell is occupied (100) when its centre is not free, else free (0).

    Args:
        checker: a 2D :class:`~rrtcore.collision.ObstacleChecker`; its bounds give the grid's extent.
        resolution: cell edge length [m/cell], > 0.

    Returns:
        (grid, origin): grid (rows, cols) int8 with rows along y, cols along x, covering the bounds (the last
        row/column may stick out when the extent is not a multiple of ``resolution``; a centre outside the
        bounds is not free, so such a cell is occupied); origin (x, y) [m], the bounds' lower-left corner.
        ``OccupancyGridChecker(grid, resolution, origin)`` then checks against the rasterised world.
    """
    if getattr(checker, "dim", None) != 2:
        raise OptionsError(f"rasterize: checker must be 2D, got dim {getattr(checker, 'dim', None)!r}")
    res = check_number(resolution, "rasterize: resolution", low=0.0, strict=True, unit=" [m/cell]")
    lo, hi = checker.bounds[:, 0], checker.bounds[:, 1]
    # a tiny slack so that an extent that is a multiple of resolution up to rounding gets no extra cell
    cols, rows = (max(1, math.ceil((hi[i] - lo[i]) / res - 1e-9)) for i in (0, 1))
    xs = lo[0] + (np.arange(cols) + 0.5) * res
    grid = np.empty((rows, cols), dtype=np.int8)
    chunk = max(1, (1 << 16) // cols)  # rows per points_free call, to bound the (n, m, d) temporaries
    for r0 in range(0, rows, chunk):
        ys = lo[1] + (np.arange(r0, min(rows, r0 + chunk)) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        free = checker.points_free(np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(gx.shape)
        grid[r0:r0 + ys.size] = np.where(free, FREE, OCCUPIED)
    return grid, (float(lo[0]), float(lo[1]))
