"""Information gain [m^2] of candidate goals: unknown area in a disk, the part of it a goal sees, or the unknown
region that part opens (:func:`information_gain`, :func:`visible_gain`, :func:`region_gain`).

Cells outside the grid are not counted.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt, label

from ..kernels.backend import use_compiled
from .cells import GATHER_ELEMENTS, RTOL, UNKNOWN, as_grid, disk_mask, point_cells
from .visibility import ray_offsets, visible_unknown

__all__ = [
    "REGION_GAP_RADIUS",
    "information_gain",
    "region_gain",
    "visible_gain",
]

def information_gain(grid: ArrayLike, resolution: float, origin: ArrayLike, points: ArrayLike,
                     radius: float) -> NDArray[np.float64]:
    """Unknown area [m^2] within ``radius`` of each point.

    The gain of a point is ``resolution**2`` times the number of unknown (-1) grid cells whose centre is
    within ``radius`` [m] of the centre of the point's cell. Vectorised: the disk windows of all points are
    gathered from a padded unknown mask at once (in chunks bounding memory) and summed; no per-cell loop.

    Args:
        grid: (rows, cols) ROS occupancy.
        resolution: [m/cell].
        origin: (x, y) [m] of cell (0, 0)'s lower-left corner.
        points: (k, 2) [m]; points off the grid count the grid cells within their disk (0 when far off).
        radius: [m], > 0.

    Returns:
        (k,) unknown area [m^2].
    """
    g = as_grid(grid)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    disk = disk_mask(radius / resolution)
    r = disk.shape[0] // 2
    unknown = np.pad(g == UNKNOWN, 2 * r, constant_values=False)
    cells = point_cells(p, resolution, origin)  # (k, 2) (row, col)
    ok = np.all((cells >= -r) & (cells < np.array(g.shape) + r), axis=1)  # windows that touch the grid
    starts = np.where(ok[:, None], cells + r, 0)  # window's first (row, col) in the padded mask
    out = np.zeros(p.shape[0])
    idx = np.flatnonzero(ok)
    dr, dc = np.nonzero(disk)  # (m,) offsets of the disk's cells in the window
    flat = unknown.reshape(-1)
    step = max(1, GATHER_ELEMENTS // max(dr.size, 1))
    for s in range(0, idx.size, step):
        sl = idx[s:s + step]
        base = starts[sl, 0] * unknown.shape[1] + starts[sl, 1]  # (c,)
        offs = dr * unknown.shape[1] + dc  # (m,)
        out[sl] = flat[base[:, None] + offs[None, :]].sum(axis=1)
    return out * resolution ** 2


def visible_gain(grid: ArrayLike, resolution: float, origin: ArrayLike, points: ArrayLike, radius: float,
                 n_rays: int = 180, occupied_threshold: int = 50, backend: str = "auto") -> NDArray[np.float64]:
    """Unknown area [m^2] within ``radius`` of each point that is visible from it (ray casting).

    ``n_rays`` rays leave the centre of each point's cell at equal angles; each is marched in steps of a
    quarter cell up to ``radius`` and stops at the first occupied cell or the grid's edge. The gain is
    ``resolution**2`` times the number of distinct unknown cells the rays of a point reach whose centre is
    within ``radius`` of the start (so it never exceeds :func:`information_gain`; unknown cells do not
    block: what is behind them is unknown too). The rays' cells, as offsets from the start cell, are the same
    for every point and are worked out once per radius (:func:`_ray_cells`); the march is vectorised over
    points, rays and cells.

    Note: the march is not the exact traversal (:mod:`rrtcore.traversal`): quarter-cell steps can skip a cell
    a ray only clips at a corner, which is immaterial for a gain estimate, and one set of offsets serves every
    point.

    Args:
        grid, resolution, origin: the map (see :func:`information_gain`).
        points: (k, 2) [m].
        radius: [m], > 0.
        n_rays: rays per point, >= 1.
        occupied_threshold: values >= this are occupied (block rays).
        backend: ``"reference"`` marches the rays in numpy (:func:`~.visibility.visible_unknown`), ``"compiled"``
            walks each ray cell by cell and stops at its first occupied cell
            (:func:`rrtcore.kernels.exploration.visible_counts`), the same cells; ``"auto"`` follows
            :data:`rrtcore.kernels.ENV_VAR`.

    Returns:
        (k,) visible unknown area [m^2].
    """
    g = as_grid(grid)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if p.shape[0] == 0:
        return np.zeros(0)
    if use_compiled(backend):
        from ..kernels.exploration import visible_counts

        off_r, off_c, near = ray_offsets(radius / resolution, int(n_rays))
        counts = np.zeros(p.shape[0], dtype=np.int64)
        if off_r.size:
            cells = point_cells(p, resolution, origin).astype(np.int64)
            visible_counts(np.ascontiguousarray(g).reshape(-1), g.shape[0], g.shape[1], cells, off_r, off_c, near,
                           occupied_threshold, counts)
        return counts * resolution ** 2
    idx, _, _ = visible_unknown(g, resolution, origin, p, radius, n_rays, occupied_threshold)
    return np.bincount(idx, minlength=p.shape[0]) * resolution ** 2


#: 4-connectivity inside each window of a (k, w, w) stack, none across windows (the regions of
#: :func:`region_gain` do not leak through a wall drawn as a diagonal line of cells).
_WINDOW_CROSS = np.zeros((3, 3, 3), dtype=bool)
_WINDOW_CROSS[1] = [[False, True, False], [True, True, True], [False, True, False]]


#: [m] :func:`region_gain` treats cells this close to an occupied cell as walls, so that its fill does not
#: leak through the few unseen cells of a wall the lidar has mostly drawn (a gap up to about twice this
#: wide closes; a doorway stays open).
REGION_GAP_RADIUS = 0.15


def region_gain(grid: ArrayLike, resolution: float, origin: ArrayLike, points: ArrayLike, radius: float,
                seed_radius: float, n_rays: int = 180, occupied_threshold: int = 50,
                gap_radius: float = REGION_GAP_RADIUS) -> NDArray[np.float64]:
    """Unknown area [m^2] behind what each point sees: the unknown region it opens, within ``radius``.

    Cells within ``gap_radius`` of an occupied cell count as walls here. The unknown cells visible from
    the point within ``seed_radius`` (:func:`visible_gain`'s rays, stopped by those walls) seed a flood
    fill through 4-connected unknown cells, off the walls, whose centre is within ``radius`` of the
    point's cell centre; the gain is the area filled. A doorway into an unexplored room opens a region
    that fills the disk, a nook or a gap behind furniture one as small as itself, although both look
    alike within ``seed_radius``: this is what lets revenue tell them apart. Unknown space on the far
    side of a wall is not seeded (the rays stop at it) and is not reached through the few unseen cells of
    a wall drawn almost whole (gaps narrower than about ``2 * gap_radius``), so the outside of a building
    does not count. Vectorised: the disk windows of all points are labelled in one pass
    (``scipy.ndimage.label`` on the (k, w, w) stack, no connectivity across windows).

    Args:
        grid, resolution, origin: the map (see :func:`information_gain`).
        points: (k, 2) [m].
        radius: [m], > 0: the region is cut at this distance.
        seed_radius: [m], > 0: rays that find the seeds reach this far (at most ``radius``).
        n_rays: rays per point, >= 1.
        occupied_threshold: values >= this are occupied.
        gap_radius: [m], >= 0 (0: only occupied cells are walls).

    Returns:
        (k,) unknown area [m^2], >= the point's :func:`visible_gain` at ``min(seed_radius, radius)`` when
        ``gap_radius`` is 0.
    """
    g = as_grid(grid)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    k = p.shape[0]
    if k == 0:
        return np.zeros(0)
    occupied = g >= occupied_threshold
    if gap_radius > 0 and occupied.any():
        walls = distance_transform_edt(~occupied, sampling=resolution) <= gap_radius * (1.0 + RTOL)
        g = np.where(walls, np.int8(max(occupied_threshold, 1)), g).astype(g.dtype)
    disk = disk_mask(radius / resolution)
    r = disk.shape[0] // 2
    unknown = np.pad(g == UNKNOWN, 2 * r, constant_values=False)
    cells = point_cells(p, resolution, origin)  # (k, 2) (row, col)
    out = np.zeros(k)
    idx, row, col = visible_unknown(g, resolution, origin, p, min(seed_radius, radius), n_rays,
                                     occupied_threshold)
    near = np.all((cells >= -r) & (cells < np.array(g.shape) + r), axis=1)  # windows that touch the grid
    wr = np.arange(-r, r + 1)
    per = max(1, GATHER_ELEMENTS // disk.size)
    for s0 in range(0, k, per):
        sl = np.arange(s0, min(k, s0 + per))
        sl = sl[near[sl]]
        if sl.size == 0:
            continue
        rr = cells[sl, 0, None] + 2 * r + wr[None, :]  # (c, w) rows in the padded mask
        cc = cells[sl, 1, None] + 2 * r + wr[None, :]
        win = unknown[rr[:, :, None], cc[:, None, :]] & disk[None]  # (c, w, w)
        seeds = np.zeros_like(win)
        pos = np.full(k, -1)
        pos[sl] = np.arange(sl.size)
        mine = pos[idx] >= 0
        seeds[pos[idx[mine]], row[mine] - cells[idx[mine], 0] + r, col[mine] - cells[idx[mine], 1] + r] = True
        labels, _ = label(win, structure=_WINDOW_CROSS)
        good = np.zeros(labels.max() + 1, dtype=bool)
        good[labels[seeds & win]] = True
        good[0] = False
        out[sl] = good[labels].sum(axis=(1, 2))
    return out * resolution ** 2
