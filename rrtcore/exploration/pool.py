"""The pool of frontier points the assigner keeps, and its filter against the current map.

Every pool point is checked on its own: a point outside the map, in an occupied cell, or with no unknown cell
within ``frontier_radius`` (explored) is removed for good; of several points in one cell only the newest is
kept, which bounds the pool by the number of frontier cells. Cells outside the grid count as unknown for the
"explored" test (a frontier may lie at the map's edge).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt

from ..kernels.backend import use_compiled
from .cells import GATHER_ELEMENTS, RTOL, UNKNOWN, cells_inside, fmt_xy, point_cells
from .decision import DROP_EXPLORED, DROP_OCCUPIED, DROP_OUTSIDE, Dropped

__all__ = ["filter_pool", "near_unknown", "pooled"]


def pooled(pool: NDArray[np.float64], frontier_points: ArrayLike, max_points: int) -> NDArray[np.float64]:
    """``pool`` (m, 2) [m] with the finite ones of ``frontier_points`` (n, 2) added, the newest ``max_points``
    kept."""
    new = np.asarray(frontier_points, dtype=float).reshape(-1, 2)
    return np.concatenate([pool, new[np.isfinite(new).all(axis=1)]])[-max_points:]


def near_unknown(grid: NDArray[np.integer], cells: NDArray[np.intp], resolution: float,
                 radius: float) -> NDArray[np.bool_]:
    """(m,) whether an unknown cell, or the outside of the grid, lies within ``radius`` [m] of each cell (m, 2)
    (row, col) on the grid: the disk of offsets whose distance by scipy's formula (``sqrt((dr * res)**2 +
    (dc * res)**2)``) is within the radius, gathered for all cells at once. The same test as a distance
    transform of the known cells compared with the radius, without transforming the whole grid."""
    rows, cols = grid.shape
    limit = radius * (1.0 + RTOL)
    k = math.floor(limit / resolution) + 1
    d = np.arange(-k, k + 1)
    dm = d * resolution
    inside = np.sqrt(dm[:, None] * dm[:, None] + dm[None, :] * dm[None, :]) <= limit
    dr, dc = (a - k for a in np.nonzero(inside))  # (o,) the disk's offsets
    out = np.zeros(cells.shape[0], dtype=bool)
    step = max(1, GATHER_ELEMENTS // dr.size)
    for s in range(0, cells.shape[0], step):
        c = cells[s:s + step]
        rr, cc = c[:, 0:1] + dr[None, :], c[:, 1:2] + dc[None, :]  # (m, o)
        off = (rr < 0) | (rr >= rows) | (cc < 0) | (cc >= cols)
        unknown = grid[np.clip(rr, 0, rows - 1), np.clip(cc, 0, cols - 1)] == UNKNOWN
        out[s:s + step] = (off | unknown).any(axis=1)
    return out


def filter_pool(pool: NDArray[np.float64], grid: NDArray[np.integer], resolution: float, origin: NDArray[np.float64],
                frontier_radius: float, occupied_threshold: int,
                backend: str = "auto") -> tuple[NDArray[np.float64], list[Dropped]]:
    """The points of ``pool`` (m, 2) [m] that are still frontiers on this map (the module docstring), in pool
    order, and the dropped ones with the reason. ``backend="reference"`` finds the explored points by a distance
    transform of the whole grid, otherwise by :func:`near_unknown` on the pool's cells only (the same test)."""
    g, res, org = grid, resolution, origin
    dropped: list[Dropped] = []
    cells = point_cells(pool, res, org)
    inside = cells_inside(cells, g.shape)
    cl = np.clip(cells, 0, [g.shape[0] - 1, g.shape[1] - 1])
    occupied = inside & (g[cl[:, 0], cl[:, 1]] >= occupied_threshold)
    if use_compiled(backend):
        explored = inside & ~occupied
        explored[explored] = ~near_unknown(g, cl[explored], res, frontier_radius)
    else:
        known = np.pad(g != UNKNOWN, 1, constant_values=False)  # beyond the map is unknown
        to_unknown = distance_transform_edt(known, sampling=res)[1:-1, 1:-1]
        explored = inside & ~occupied & (to_unknown[cl[:, 0], cl[:, 1]] > frontier_radius * (1.0 + RTOL))
    for mask, reason, text in ((~inside, DROP_OUTSIDE, "outside the map"),
                               (occupied, DROP_OCCUPIED, "in an occupied cell"),
                               (explored, DROP_EXPLORED, f"no unknown cell within {frontier_radius:g} m")):
        dropped.extend(Dropped((float(x), float(y)), reason, f"frontier point {fmt_xy((x, y))} is {text}")
                       for x, y in pool[mask])
    keep = inside & ~occupied & ~explored
    pool, cells = pool[keep], cells[keep]
    # one point per cell (the newest): bounds the pool by the number of frontier cells
    key = (cells[:, 0] * g.shape[1] + cells[:, 1])[::-1]
    _, last = np.unique(key, return_index=True)
    return pool[np.sort(pool.shape[0] - 1 - last)], dropped
