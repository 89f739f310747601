"""The occupancy-grid conventions shared by the mapper, the map files and the worlds (the ROS ones, as in
:mod:`rrtcore.grid`).

* ``grid[row, col]``: ``row`` indexes y, ``col`` indexes x; ``origin`` is the world position [m] of the
  lower-left corner of cell (0, 0); cell (row, col) covers
  ``[ox + col*res, ox + (col+1)*res) x [oy + row*res, oy + (row+1)*res)`` (a point belongs to the cell
  given by ``floor`` of its grid coordinates).
* int8 export (``nav_msgs/OccupancyGrid``): ``UNKNOWN`` -1, ``FREE`` 0, ``OCCUPIED`` 100.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    "EMPTY_BOX",
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "CellBox",
    "MapMetadata",
]

UNKNOWN = -1
FREE = 0
OCCUPIED = 100


class CellBox(NamedTuple):
    """A half-open box of cells: rows ``row0 <= r < row1``, columns ``col0 <= c < col1``."""

    row0: int
    col0: int
    row1: int
    col1: int

    @property
    def empty(self) -> bool:
        """True when the box holds no cell."""
        return self.row1 <= self.row0 or self.col1 <= self.col0

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the box (0 for an empty box)."""
        return max(self.row1 - self.row0, 0), max(self.col1 - self.col0, 0)

    @property
    def slices(self) -> tuple[slice, slice]:
        """``grid[box.slices]`` is the box's sub-array."""
        return slice(self.row0, self.row1), slice(self.col0, self.col1)


EMPTY_BOX = CellBox(0, 0, 0, 0)


class MapMetadata(NamedTuple):
    """What a consumer needs to place the grid (``nav_msgs/MapMetaData``)."""

    resolution: float  # [m/cell]
    origin: tuple[float, float]  # world (x, y) [m] of the lower-left corner of cell (0, 0)
    width: int  # columns (x)
    height: int  # rows (y)
