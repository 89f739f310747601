"""Exploration coverage: the fraction of the ground truth's free cells the robot can see from where it can go
that a map marks free."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

__all__ = ["CoverageMeter", "GroundTruth", "first_time_at"]


class GroundTruth(Protocol):
    """What the meter reads of a world (``sim.worlds.World`` is one): boolean (rows, cols) rasters and their grid."""

    occupied: NDArray[np.bool_]  # (rows, cols)
    unknown: NDArray[np.bool_]  # (rows, cols), or empty: no cell is unknown
    resolution: float  # [m/cell]
    origin: tuple[float, float] | NDArray[np.float64]  # (x, y) [m] of cell (0, 0)'s lower-left corner


class CoverageMeter:
    """Fraction of the reachable ground-truth free cells that a map marks free.

    Args:
        world: the ground truth (read for metrics only).
        start_xy: (2,) [m] where the robot starts.
        robot_radius: [m]: cells the robot's centre can reach are farther than this from every wall (the
            planners' inflation); what counts is every free cell within this radius of them (what it can see).
    """

    def __init__(self, world: GroundTruth, start_xy: ArrayLike, robot_radius: float) -> None:
        occ = np.asarray(world.occupied, dtype=bool)
        res = world.resolution
        free = ~occ & ~np.asarray(world.unknown, dtype=bool) if world.unknown.size else ~occ
        fits = ndimage.distance_transform_edt(~occ) * res > robot_radius
        labels, _ = ndimage.label(fits)
        start = np.asarray(start_xy, dtype=float).reshape(-1)
        c = int((start[0] - world.origin[0]) / res)
        r = int((start[1] - world.origin[1]) / res)
        reach = labels == labels[r, c] if labels[r, c] else np.zeros_like(fits)
        # every free cell within the robot radius of the reachable region can be seen and counts
        reach = ndimage.binary_dilation(reach, iterations=max(1, round(robot_radius / res) + 2)) & free
        rows, cols = np.nonzero(reach)
        self.points = np.column_stack([world.origin[0] + (cols + 0.5) * res, world.origin[1] + (rows + 0.5) * res])
        self.total = self.points.shape[0]

    def coverage(self, data: NDArray[np.integer], resolution: float, origin: ArrayLike) -> float:
        """Coverage of the map ``data`` (rows, cols) int8 with its resolution [m] and origin (x, y) [m]."""
        if data.size == 0 or self.total == 0:
            return 0.0
        c = np.floor((self.points[:, 0] - origin[0]) / resolution).astype(np.intp)
        r = np.floor((self.points[:, 1] - origin[1]) / resolution).astype(np.intp)
        h, w = data.shape
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        vals = data[r[inside], c[inside]]
        return float(np.count_nonzero((vals >= 0) & (vals < 50))) / self.total


def first_time_at(curve: list[list[float]], level: float) -> float | None:
    """The first time [s] of a coverage curve [[t, coverage], ...] at which coverage reaches ``level``."""
    return next((t for t, c in curve if c >= level), None)
