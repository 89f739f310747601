"""How well an occupancy map matches the ground truth: :func:`map_accuracy`."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..errors import MappingError, check_number
from .grid import UNKNOWN

__all__ = [
    "map_accuracy",
]


def map_accuracy(
    grid_int8: ArrayLike,
    grid_origin: ArrayLike,
    resolution: float,
    truth_occupied_bool: ArrayLike,
    truth_origin: ArrayLike,
    truth_resolution: float,
    occupied_value: int = 50,
) -> float:
    """Fraction of the map's observed cells whose free/occupied state matches the ground truth.

    The truth is sampled at each map cell's centre (the truth cell holding it, floor rule); a centre
    outside the truth grid counts as free.

    Args:
        grid_int8: (rows, cols) map, ROS convention: -1 unknown (not counted), values >= ``occupied_value``
            occupied, other values free.
        grid_origin: (x, y) [m] lower-left corner of the map's cell (0, 0).
        resolution: map cell edge [m].
        truth_occupied_bool: (rows_t, cols_t) True where the world is occupied.
        truth_origin: (x, y) [m] lower-left corner of truth cell (0, 0).
        truth_resolution: truth cell edge [m].
        occupied_value: map values at or above it are occupied.

    Returns:
        Matching fraction in [0, 1]; ``nan`` when the map has no observed cell.
    """
    g = np.asarray(grid_int8)
    t = np.asarray(truth_occupied_bool, dtype=bool)
    if g.ndim != 2 or t.ndim != 2:
        raise MappingError(f"map_accuracy: grid {g.shape} and truth {t.shape} must be 2D")
    res = check_number("map_accuracy", "resolution", resolution, positive=True)
    tres = check_number("map_accuracy", "truth_resolution", truth_resolution, positive=True)
    go = np.asarray(grid_origin, dtype=float).reshape(2)
    to = np.asarray(truth_origin, dtype=float).reshape(2)
    rows, cols = np.nonzero(g != UNKNOWN)
    if rows.size == 0:
        return math.nan
    cx = go[0] + (cols + 0.5) * res
    cy = go[1] + (rows + 0.5) * res
    tc = np.floor((cx - to[0]) / tres).astype(np.intp)
    tr = np.floor((cy - to[1]) / tres).astype(np.intp)
    inside = (tc >= 0) & (tc < t.shape[1]) & (tr >= 0) & (tr < t.shape[0])
    truth = np.zeros(rows.size, dtype=bool)
    truth[inside] = t[tr[inside], tc[inside]]
    mapped = g[rows, cols] >= occupied_value
    return float(np.count_nonzero(mapped == truth) / rows.size)
