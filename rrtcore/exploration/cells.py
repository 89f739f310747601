"""Grid cells of the exploration code: a point's cell, a cell's centre, disks of cells, in ROS convention.

``grid[row, col]`` with row = y, col = x, -1 unknown, 0..100 occupancy [%]; ``origin`` is the world (x, y) [m]
of the lower-left corner of cell (0, 0), and a point's cell is ``floor((p - origin) / resolution)`` (it may
lie outside the grid).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import OptionsError

__all__ = [
    "GATHER_ELEMENTS",
    "RTOL",
    "UNKNOWN",
    "as_grid",
    "cell_centres",
    "cells_inside",
    "disk_mask",
    "disk_offsets",
    "fmt_xy",
    "point_cells",
]

UNKNOWN = -1
"""The ROS value of an unknown cell."""
RTOL = 1e-9
"""Radius tests include cells exactly on the circle despite rounding."""
GATHER_ELEMENTS = 1 << 22
"""Window elements per chunk of the vectorised gathers (bounds their memory)."""


def as_grid(grid: ArrayLike) -> NDArray[np.integer]:
    """``grid`` as a (rows, cols) integer array (not copied); OptionsError for anything else."""
    g = np.asarray(grid)
    if g.ndim != 2 or g.size == 0 or not np.issubdtype(g.dtype, np.integer):
        raise OptionsError(f"grid must be a non-empty 2D integer (rows, cols) array, got shape {g.shape} and "
                           f"dtype {g.dtype}")
    return g


def point_cells(points: NDArray[np.float64], resolution: float, origin: ArrayLike) -> NDArray[np.intp]:
    """(n, 2) integer (row, col) of world points (n, 2) [m] by the floor rule (may lie outside the grid)."""
    u = np.floor((points - np.asarray(origin, dtype=float).reshape(2)) / resolution)
    return u[:, ::-1].astype(np.intp)


def cell_centres(cells: NDArray[np.intp], resolution: float, origin: ArrayLike) -> NDArray[np.float64]:
    """(n, 2) world (x, y) [m] of the centres of cells (n, 2) given as (row, col)."""
    return np.asarray(origin, dtype=float).reshape(2) + (cells[:, ::-1] + 0.5) * resolution


def cells_inside(cells: NDArray[np.intp], shape: tuple[int, ...]) -> NDArray[np.bool_]:
    """(n,) whether each (row, col) of cells (n, 2) lies on a grid of ``shape``."""
    return (cells[:, 0] >= 0) & (cells[:, 0] < shape[0]) & (cells[:, 1] >= 0) & (cells[:, 1] < shape[1])


def disk_mask(radius_cells: float) -> NDArray[np.bool_]:
    """(2R+1, 2R+1) cells whose centre is within ``radius_cells`` of the middle cell's centre."""
    r = math.floor(radius_cells * (1.0 + RTOL))
    d = np.arange(-r, r + 1)
    return (d[:, None] ** 2 + d[None, :] ** 2) <= (radius_cells * (1.0 + RTOL)) ** 2


@functools.lru_cache(maxsize=8)
def disk_offsets(radius_cells: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(row, col) offsets of the cells of :func:`disk_mask`, nearest first (ties in row-major order), read-only."""
    disk = disk_mask(radius_cells)
    r = disk.shape[0] // 2
    dr, dc = np.nonzero(disk)
    dr, dc = dr - r, dc - r
    order = np.argsort(dr ** 2 + dc ** 2, kind="stable")
    dr, dc = dr[order], dc[order]
    dr.setflags(write=False)
    dc.setflags(write=False)
    return dr, dc


def fmt_xy(p: ArrayLike) -> str:
    """A point (2,) [m] as text for the decisions' reasons: ``(1.25, -0.50)``."""
    x, y = np.asarray(p, dtype=float).reshape(2)
    return f"({x:.2f}, {y:.2f})"
