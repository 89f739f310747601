"""The blacklist of failed goals, and of places where goals keep ending.

A failed goal is kept out until the number of known cells in a window around it changes by
``min_change`` (the map there was updated) or ``timeout_s`` passes. A place where ``max_visits`` goals ended
(reached, seen on the way or failed) is kept out for good: a frontier whose cells the lidar keeps seeing and
losing again would otherwise draw the robot back and forth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cells import UNKNOWN, fmt_xy, point_cells

__all__ = ["Blacklist", "BlacklistEntry", "MapView"]

MapView = tuple[NDArray[np.integer], float, NDArray[np.float64]]
"""The map the known cells are counted on: (grid (rows, cols), resolution [m/cell], origin (2,) [m])."""


@dataclass
class BlacklistEntry:
    """One blacklisted goal."""

    goal: NDArray[np.float64]  # (2,) [m]
    since_s: float  # sim time [s] it was blacklisted
    known: int  # known cells in the window when blacklisted
    why: str
    permanent: bool = False  # kept whatever the map does (max_visits)


@dataclass
class _Visit:
    goal: NDArray[np.float64]  # (2,) [m]: the first goal that ended here
    ended: int = 0  # goals that ended within the radius of it


class Blacklist:
    """Failed goals and worn-out places (the module docstring). ``radius`` [m]: a goal within it of an entry
    is the entry's; ``window`` [m]: half-size of the square whose known cells are watched; ``min_change``
    cells; ``timeout_s`` [s] or None (never by time); ``max_visits`` or None (never for good)."""

    def __init__(self, radius: float, window: float, min_change: int, timeout_s: float | None,
                 max_visits: int | None) -> None:
        self.radius, self.window, self.min_change = radius, window, min_change
        self.timeout_s, self.max_visits = timeout_s, max_visits
        self.entries: list[BlacklistEntry] = []
        self._visits: list[_Visit] = []

    def known_near(self, goal: NDArray[np.float64], view: MapView | None) -> int:
        """Known cells of ``view`` in the window around ``goal`` (0 without a map)."""
        if view is None:
            return 0
        grid, res, origin = view
        w = self.window
        lo = point_cells((goal - w)[None, :], res, origin)[0]
        hi = point_cells((goal + w)[None, :], res, origin)[0] + 1
        r0, c0 = max(0, lo[0]), max(0, lo[1])
        r1, c1 = min(grid.shape[0], hi[0]), min(grid.shape[1], hi[1])
        if r1 <= r0 or c1 <= c0:
            return 0
        return int(np.count_nonzero(grid[r0:r1, c0:c1] != UNKNOWN))

    def goal_ended(self, goal: ArrayLike, reached: bool, now_s: float, why: str, view: MapView | None) -> None:
        """A goal ended at sim time ``now_s`` [s]: a failed one is blacklisted (with ``why``); the place counts
        one more visit, and is blacklisted for good at ``max_visits``."""
        g = np.asarray(goal, dtype=float).reshape(2)
        if not reached:
            self.entries.append(BlacklistEntry(g.copy(), float(now_s), self.known_near(g, view),
                                               why or "the goal was not reached"))
        if self.max_visits is None:
            return
        visit = next((v for v in self._visits if np.linalg.norm(v.goal - g) <= self.radius), None)
        if visit is None:
            visit = _Visit(g.copy())
            self._visits.append(visit)
        visit.ended += 1
        if visit.ended == self.max_visits:
            self.entries.append(BlacklistEntry(visit.goal.copy(), float(now_s), self.known_near(visit.goal, view),
                                               f"{visit.ended} goals ended here (reached, seen on the way or "
                                               f"failed) and its frontier is still there", permanent=True))

    def release(self, now_s: float, view: MapView | None) -> list[str]:
        """Release the entries whose window's map changed or whose time is up; a note per release."""
        notes, keep = [], []
        for b in self.entries:
            if b.permanent:
                keep.append(b)
                continue
            known = self.known_near(b.goal, view)
            if abs(known - b.known) >= self.min_change:
                notes.append(f"goal {fmt_xy(b.goal)} released from the blacklist: the map near it changed "
                             f"({b.known} -> {known} known cells)")
            elif self.timeout_s is not None and now_s - b.since_s >= self.timeout_s:
                notes.append(f"goal {fmt_xy(b.goal)} released from the blacklist after {now_s - b.since_s:.1f} s")
            else:
                keep.append(b)
        self.entries = keep
        return notes
