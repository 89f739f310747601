"""Snapping a cluster centre to the nearest cell where the robot fits, that it can reach and that sees the centre."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..grid import OccupancyGridChecker
from ..kernels.backend import use_compiled
from .cells import GATHER_ELEMENTS, as_grid, cell_centres, cells_inside, disk_offsets, point_cells
from .travel import traversable_mask

__all__ = [
    "snap_many",
    "snap_to_free",
]

def snap_many(good: NDArray[np.bool_], los: OccupancyGridChecker | None, resolution: float, origin: ArrayLike,
               points: NDArray[np.float64], max_radius: float, backend: str = "auto") -> NDArray[np.float64]:
    """(n, 2) the centre [m] of the nearest ``good`` cell to each point's cell within ``max_radius`` that
    sees the point (``los``: segment free of occupied cells, the point's own cell excepted); NaN if none.
    Of cells at the same distance, the first in row-major order of their offsets is taken.

    ``backend``: ``"reference"`` gathers the disks in numpy and checks the sight lines with
    ``los.segments_first_hit``; ``"compiled"`` (:func:`rrtcore.kernels.exploration.snap_points`) walks each disk
    in the same order and stops at the first good cell that sees the point, by the same first-hit rule (when
    ``los`` covers the same cells as ``good``; otherwise the reference runs). ``"auto"`` follows
    :data:`rrtcore.kernels.ENV_VAR`."""
    out = np.full(points.shape, np.nan)
    if points.shape[0] == 0 or not good.any():
        return out
    rows, cols = good.shape
    cells = point_cells(points, resolution, origin)
    dr, dc = disk_offsets(max_radius / resolution)
    same_cells = los is None or (los.grid.shape == good.shape and los.resolution == float(resolution)
                                 and np.array_equal(los.origin, np.asarray(origin, dtype=float).reshape(2)))
    if use_compiled(backend) and same_cells:
        from ..kernels.exploration import snap_points

        ox, oy = (float(v) for v in np.asarray(origin, dtype=float).reshape(2))
        flags = los._flags if los is not None else np.zeros(rows * cols, dtype=np.uint8)
        snap_points(np.ascontiguousarray(good, dtype=bool).reshape(-1).view(np.uint8), flags, rows, cols,
                    float(resolution), ox, oy, np.ascontiguousarray(points, dtype=float), cells.astype(np.int64),
                    dr.astype(np.int64), dc.astype(np.int64), out)
        return out
    idx = np.flatnonzero(cells_inside(cells, good.shape))
    # fast path: each point's nearest good cell, from one gather over the disks of all points
    first = np.full(points.shape[0], -1)
    chunk = max(1, GATHER_ELEMENTS // dr.size)
    for s0 in range(0, idx.size, chunk):
        sl = idx[s0:s0 + chunk]
        rr, cc = cells[sl, 0:1] + dr[None, :], cells[sl, 1:2] + dc[None, :]  # (c, m)
        on = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        hit = on & good[np.clip(rr, 0, rows - 1), np.clip(cc, 0, cols - 1)]
        first[sl] = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
    some = idx[first[idx] >= 0]  # points with a good cell in their disk
    cand = cell_centres(np.stack([cells[some, 0] + dr[first[some]], cells[some, 1] + dc[first[some]]], axis=1),
                    resolution, origin)
    ok = np.ones(some.size, dtype=bool)
    if los is not None and some.size:
        ok = los.segments_first_hit(cand, points[some]) >= 1.0
    out[some[ok]] = cand[ok]
    # slow path (points whose nearest good cell does not see them): every good cell in the disk, by distance
    for i in some[~ok]:
        rr, cc = cells[i, 0] + dr, cells[i, 1] + dc
        m = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        rr, cc = rr[m], cc[m]
        g = good[rr, cc]
        c = cell_centres(np.stack([rr[g], cc[g]], axis=1), resolution, origin)
        seen = los.segments_first_hit(c, np.repeat(points[i:i + 1], c.shape[0], axis=0)) >= 1.0
        if seen.any():
            out[i] = c[int(np.argmax(seen))]
    return out


def snap_to_free(grid: ArrayLike, resolution: float, origin: ArrayLike, point: ArrayLike, robot_radius: float,
                 reachable: ArrayLike | None = None, max_radius: float = 1.0,
                 occupied_threshold: int = 50) -> NDArray[np.float64] | None:
    """The nearest place near ``point`` where the robot fits: a cell centre, or None.

    The cell must be traversable (:func:`traversable_mask` with ``robot_radius``: known free and its
    inflated footprint free), reachable when ``reachable`` is given, within ``max_radius`` [m] of the centre
    of ``point``'s cell, and must see ``point`` (the straight segment to it crosses no occupied cell except
    ``point``'s own; unknown cells do not block), so a goal is never moved through a wall.

    Args:
        grid, resolution, origin: the map (ROS occupancy, [m/cell], (x, y) [m]).
        point: (2,) [m].
        robot_radius: [m], >= 0.
        reachable: optional (rows, cols) bool mask, or a path-cost field [m] (finite = reachable).
        max_radius: [m], > 0.
        occupied_threshold: values >= this are occupied.

    Returns:
        (2,) the chosen cell's centre [m], or None when no cell qualifies.
    """
    g = as_grid(grid)
    good = traversable_mask(g, resolution, robot_radius, occupied_threshold)
    if reachable is not None:
        m = np.asarray(reachable)
        good &= m if m.dtype == bool else np.isfinite(m)
    los = OccupancyGridChecker(g, resolution, origin, unknown_is_free=True, occupied_threshold=occupied_threshold)
    p = np.asarray(point, dtype=float).reshape(1, 2)
    out = snap_many(good, los, resolution, origin, p, max_radius)[0]
    return None if np.isnan(out).any() else out
