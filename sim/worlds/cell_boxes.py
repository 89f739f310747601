"""Axis-aligned boxes <-> raster cells: cover occupied cells with few boxes (:func:`merge_cells`,
:func:`boxes_from_cells`) and rasterise boxes back (:func:`rasterize_boxes`).

Rasters follow :mod:`sim.mapping.grid` (``[row, col]``, row indexes y); boxes are (n, 6) centre x, y, z and
full size sx, sy, sz [m], standing on the floor, as in :class:`sim.worlds.world.World`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import WorldError

__all__ = [
    "boxes_from_cells",
    "merge_cells",
    "rasterize_boxes",
]


def merge_cells(occupied: ArrayLike) -> NDArray[np.int64]:
    """Cover the True cells of a raster with few disjoint rectangles of cells.

    Greedy, rows then runs: each row is cut into maximal runs of True cells; a run extends the rectangle
    that ended on the row below with exactly the same columns, otherwise it starts a new rectangle. The
    rectangles are disjoint and their union is exactly the True cells. Linear in the number of runs.

    Args:
        occupied: (rows, cols) bool.

    Returns:
        (k, 4) int64 rectangles ``(row0, col0, row1, col1)``, half-open: rows ``row0 <= r < row1``.
    """
    occ = np.asarray(occupied, dtype=bool)
    if occ.ndim != 2:
        raise WorldError(f"merge_cells: occupied must be 2D (rows, cols), got shape {occ.shape}")
    padded = np.zeros((occ.shape[0], occ.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = occ
    edges = np.diff(padded, axis=1)  # (rows, cols + 1): +1 where a run starts, -1 one past its end
    start_r, start_c = np.nonzero(edges == 1)  # row-major order, so starts and ends pair up
    _, end_c = np.nonzero(edges == -1)
    rects: list[list[int]] = []
    open_rects: dict[tuple[int, int], int] = {}  # (col0, col1) -> index of the rectangle ending there
    for r, c0, c1 in zip(start_r.tolist(), start_c.tolist(), end_c.tolist(), strict=True):
        idx = open_rects.get((c0, c1))
        if idx is not None and rects[idx][2] == r:
            rects[idx][2] = r + 1
        else:
            open_rects[(c0, c1)] = len(rects)
            rects.append([r, c0, r + 1, c1])
    return np.array(rects, dtype=np.int64).reshape(-1, 4)


def boxes_from_cells(rects: ArrayLike, resolution: float, origin: Sequence[float],
                     height: float) -> NDArray[np.float64]:
    """(k, 6) boxes (centre x, y, z, size sx, sy, sz [m]) standing on the floor, from (k, 4) cell rectangles
    ``(row0, col0, row1, col1)`` (half-open) of a raster with ``resolution`` [m/cell] and ``origin`` (x, y) [m]."""
    r = np.asarray(rects, dtype=np.float64).reshape(-1, 4)
    ox, oy = float(origin[0]), float(origin[1])
    x0, x1 = ox + r[:, 1] * resolution, ox + r[:, 3] * resolution
    y0, y1 = oy + r[:, 0] * resolution, oy + r[:, 2] * resolution
    z = np.full(len(r), 0.5 * height)
    return np.stack([0.5 * (x0 + x1), 0.5 * (y0 + y1), z, x1 - x0, y1 - y0, np.full(len(r), height)], axis=1)


def rasterize_boxes(boxes: ArrayLike, shape: tuple[int, int], resolution: float,
                    origin: Sequence[float]) -> NDArray[np.bool_]:
    """(rows, cols) bool: the cells whose centre lies inside (or on the edge of) some box's x-y footprint.

    ``boxes`` (n, 6) as in :class:`sim.worlds.world.World`; a box aligned to the cell edges covers exactly its cells.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    out = np.zeros(shape, dtype=bool)
    ox, oy = float(origin[0]), float(origin[1])
    eps = 1e-9
    for cx, cy, _, sx, sy, _ in b.tolist():
        c0 = max(math.ceil((cx - 0.5 * sx - ox) / resolution - 0.5 - eps), 0)
        c1 = min(math.floor((cx + 0.5 * sx - ox) / resolution - 0.5 + eps), shape[1] - 1)
        r0 = max(math.ceil((cy - 0.5 * sy - oy) / resolution - 0.5 - eps), 0)
        r1 = min(math.floor((cy + 0.5 * sy - oy) / resolution - 0.5 + eps), shape[0] - 1)
        if c0 <= c1 and r0 <= r1:
            out[r0:r1 + 1, c0:c1 + 1] = True
    return out
