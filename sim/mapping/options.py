"""The occupancy mapper's validated options (:class:`MapperOptions`) and what one scan changed
(:class:`UpdateInfo`), for :class:`sim.mapping.OccupancyMapper`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import MappingError, check_number
from .grid import CellBox

__all__ = [
    "MapperOptions",
    "UpdateInfo",
]


@dataclass(frozen=True)
class UpdateInfo:
    """What one :meth:`OccupancyMapper.integrate` call changed.

    Attributes:
        bbox: the smallest box of cells holding every updated cell (in the grid after any growth);
            empty when nothing was updated.
        n_free: cells given the free update (``l_free``).
        n_occupied: cells given the occupied update (``l_occ``).
        n_beams: beams integrated (returns + no-returns).
        n_returns: beams with a return (``min_range <= range < max_range``).
        n_no_return: beams that cleared up to ``max_range`` (``range >= max_range``, ``inf``, ``nan``).
        n_skipped: beams ignored (``range < min_range``, ``range <= 0``, ``-inf``).
        grew: the grid was reallocated by this call: earlier exports and boxes are stale, publish anew.
        shift: (cols, rows) added on the low-x and low-y sides when it grew: old cell (r, c) is now
            (r + rows, c + cols). (0, 0) when it did not grow.
    """

    bbox: CellBox
    n_free: int
    n_occupied: int
    n_beams: int
    n_returns: int
    n_no_return: int
    n_skipped: int
    grew: bool = False
    shift: tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class MapperOptions:
    """Every parameter of :class:`OccupancyMapper`, validated.

    Attributes:
        resolution: cell edge [m/cell], > 0.
        size_m: (x, y) extent [m] of the initial grid; it grows as needed.
        l_occ: log-odds added to a hit cell, > 0 (0.85: one hit gives p = 0.70).
        l_free: log-odds added to a crossed cell, < 0 (-0.4: one miss gives p = 0.40).
        l_min, l_max: clamps of the log-odds, l_min < 0 < l_max (-2 and 3.5: p in [0.12, 0.97]), so a cell
            can change its mind after a few contrary scans.
        occupied_threshold: probability at or above which the int8 export says occupied (100).
        free_threshold: probability at or below which the int8 export says free (0); between the two
            thresholds (and never observed, p = 0.5) it says unknown (-1). The defaults 0.65 / 0.45
            make one hit or one miss decide, and one of each leave the cell unknown.
        max_range: sensor range [m] used when :meth:`OccupancyMapper.integrate` is not given one;
            readings at or beyond it are no-returns.
        grow_margin: [m] added beyond the needed extent when the grid grows (>= 0).
        max_cells: the grid never grows beyond this many cells (memory guard against a bad pose).
    """

    resolution: float = 0.05
    size_m: tuple[float, float] = (30.0, 30.0)
    l_occ: float = 0.85
    l_free: float = -0.4
    l_min: float = -2.0
    l_max: float = 3.5
    occupied_threshold: float = 0.65
    free_threshold: float = 0.45
    max_range: float = 8.0
    grow_margin: float = 5.0
    max_cells: int = 100_000_000

    def __post_init__(self) -> None:
        own = "OccupancyMapper"
        for name in ("resolution", "max_range"):
            check_number(own, name, getattr(self, name), positive=True)
        size = self.size_m
        if not isinstance(size, tuple | list) or len(size) != 2:
            raise MappingError(f"{own}: size_m must be (x, y) [m], got {size!r}")
        for i, s in enumerate(size):
            check_number(own, f"size_m[{i}]", s, positive=True)
        for name in ("l_occ", "l_free", "l_min", "l_max", "occupied_threshold", "free_threshold", "grow_margin"):
            check_number(own, name, getattr(self, name))
        if self.l_occ <= 0.0:
            raise MappingError(f"{own}: l_occ must be > 0, got {self.l_occ!r}")
        if self.l_free >= 0.0:
            raise MappingError(f"{own}: l_free must be < 0, got {self.l_free!r}")
        if not self.l_min < 0.0 < self.l_max:
            raise MappingError(f"{own}: need l_min < 0 < l_max, got l_min={self.l_min!r}, l_max={self.l_max!r}")
        if not 0.0 < self.free_threshold < 0.5 < self.occupied_threshold < 1.0:
            raise MappingError(f"{own}: need 0 < free_threshold < 0.5 < occupied_threshold < 1, got "
                               f"free_threshold={self.free_threshold!r}, occupied_threshold="
                               f"{self.occupied_threshold!r}")
        if self.grow_margin < 0.0:
            raise MappingError(f"{own}: grow_margin must be >= 0 [m], got {self.grow_margin!r}")
        if isinstance(self.max_cells, bool) or not isinstance(self.max_cells, int | np.integer) or self.max_cells < 1:
            raise MappingError(f"{own}: max_cells must be a positive integer, got {self.max_cells!r}")
        cells = [math.ceil(s / self.resolution - 1e-9) for s in size]
        if cells[0] * cells[1] > self.max_cells:
            raise MappingError(f"{own}: size_m {tuple(size)!r} at resolution {self.resolution!r} needs "
                               f"{cells[0] * cells[1]} cells, more than max_cells={self.max_cells}")
