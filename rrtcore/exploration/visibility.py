"""What a point sees on the grid: the unknown cells rays from it reach before the first occupied cell."""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cells import GATHER_ELEMENTS, RTOL, UNKNOWN, cells_inside, point_cells

__all__ = [
    "ray_offsets",
    "visible_unknown",
]

@functools.lru_cache(maxsize=8)
def _ray_cells(radius_cells: float, n_rays: int) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]]:
    """The cells the rays of :func:`visible_gain` cross, as offsets from the start cell, the same for every
    start: (a, L) row and column offsets of the distinct cells each of the ``n_rays`` rays reaches in order,
    the last one repeated up to the longest ray's count L, and (a, L) whether each cell's centre is within
    the radius. A ray leaves the start cell's centre and is marched in quarter-cell steps; consecutive
    steps in one cell are one entry, which is what makes the march about 3x cheaper than step by step."""
    ang = np.linspace(0.0, 2.0 * math.pi, n_rays, endpoint=False)
    steps = np.arange(1, math.floor(4.0 * radius_cells) + 1) * 0.25  # (s,) in cells
    dc = np.floor(0.5 + np.cos(ang)[:, None] * steps[None, :]).astype(np.intp)  # (a, s)
    dr = np.floor(0.5 + np.sin(ang)[:, None] * steps[None, :]).astype(np.intp)
    new = np.ones(dc.shape, dtype=bool)
    new[:, 1:] = (dc[:, 1:] != dc[:, :-1]) | (dr[:, 1:] != dr[:, :-1])
    firsts = [np.flatnonzero(row) for row in new]  # per ray, the step that enters each of its cells
    length = max((f.size for f in firsts), default=0)
    pick = np.array([np.pad(f, (0, length - f.size), mode="edge") for f in firsts],
                    dtype=np.intp).reshape(n_rays, length)
    off_r, off_c = np.take_along_axis(dr, pick, axis=1), np.take_along_axis(dc, pick, axis=1)
    near = off_r.astype(float) ** 2 + off_c.astype(float) ** 2 <= (radius_cells * (1.0 + RTOL)) ** 2
    for a in (off_r, off_c, near):
        a.setflags(write=False)
    return off_r, off_c, near


def ray_offsets(radius_cells: float, n_rays: int) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """The rays' cell offsets and radius mask of :func:`visible_unknown` ((a, L) row, column offsets, in order
    along each ray, and whether each cell is within the radius) as the compiled kernels take them (int64,
    contiguous; cached)."""
    return _ray_offsets64(float(radius_cells), int(n_rays))


@functools.lru_cache(maxsize=8)
def _ray_offsets64(radius_cells: float, n_rays: int) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    off_r, off_c, near = _ray_cells(radius_cells, n_rays)
    return (np.ascontiguousarray(off_r, dtype=np.int64), np.ascontiguousarray(off_c, dtype=np.int64),
            np.ascontiguousarray(near))


def visible_unknown(g: NDArray[np.integer], resolution: float, origin: ArrayLike, p: NDArray[np.float64],
                     radius: float, n_rays: int, occupied_threshold: int
                     ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """The distinct unknown cells the rays of each point reach within ``radius`` (see :func:`visible_gain`):
    (point index, row, col), each (m,)."""
    rows, cols = g.shape
    off_r, off_c, near = _ray_cells(radius / resolution, int(n_rays))
    if off_r.size == 0:
        return (np.zeros(0, dtype=np.intp),) * 3
    # the grid in a border of occupied cells as wide as a ray is long: leaving the grid stops a ray
    pad = int(max(np.abs(off_r).max(), np.abs(off_c).max())) + 1
    padded = np.full((rows + 2 * pad, cols + 2 * pad), occupied_threshold, dtype=g.dtype)
    padded[pad:pad + rows, pad:pad + cols] = g
    width = cols + 2 * pad
    flat = padded.reshape(-1)
    offsets = off_r * width + off_c  # (a, L) flat offsets in the padded grid
    cells = point_cells(p, resolution, origin)
    # a ray's first cell is its start's: off the grid, it stops there
    idx = np.flatnonzero(cells_inside(cells, g.shape))
    found = []
    chunk = max(1, GATHER_ELEMENTS // offsets.size)
    for s0 in range(0, idx.size, chunk):
        sl = idx[s0:s0 + chunk]
        at = ((cells[sl, 0] + pad) * width + cells[sl, 1] + pad)[:, None, None] + offsets[None]  # (c, a, L)
        val = flat[at]
        alive = np.cumsum(val >= occupied_threshold, axis=2) == 0  # cells before the first occupied one
        hit = alive & near[None] & (val == UNKNOWN)
        c_idx, _, _ = np.nonzero(hit)
        f = at[hit]
        found.append(np.unique(sl[c_idx] * (rows * cols) + (f // width - pad) * cols + (f % width - pad)))
    key = np.concatenate(found) if found else np.zeros(0, dtype=np.intp)
    return key // (rows * cols), (key % (rows * cols)) // cols, key % cols
