"""Floor plans of generated buildings, in whole cells: outer and inner walls, rooms and doors.

:func:`house_layout` splits the interior recursively (binary space partition) into rooms, one door per
split wall; :func:`office_layout` puts a corridor along x with rows of offices on one or both sides, one
door each. Dimensions in cells come from metres at a resolution (:class:`LayoutParams`). Used by
:func:`sim.worlds.building.generate_building`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Door",
    "Layout",
    "LayoutParams",
    "door_interval",
    "house_layout",
    "office_layout",
    "outer_walls",
    "partition",
]


@dataclass(frozen=True)
class LayoutParams:
    """Generator dimensions in whole cells (from metres at the given resolution)."""

    res: float
    outer: int  # outer wall thickness
    wall: int  # inner wall thickness
    door_widths: tuple[int, ...]
    door_margin: int  # door edge to the nearest perpendicular wall surface
    approach: float  # [m] tour approach point to the door's wall surface
    min_room: int  # smallest room edge
    corridor: int  # office corridor width

    @classmethod
    def at(cls, res: float) -> LayoutParams:
        """The dimensions at ``res`` [m/cell]."""

        def c(m: float) -> int:
            return round(m / res)

        return cls(res=res, outer=c(0.2), wall=c(0.1), door_widths=(c(1.2), c(1.3), c(1.4)), door_margin=c(0.6),
                   approach=0.6, min_room=c(2.6), corridor=c(2.0))


@dataclass
class _Rect:
    """Free interior cells ``[x0, x1) x [y0, y1)`` of a room under construction, with the door intervals
    on each side (W, E: row intervals; S, N: column intervals)."""

    x0: int
    y0: int
    x1: int
    y1: int
    doors: dict[str, list[tuple[int, int]]] = field(
        default_factory=lambda: {"W": [], "E": [], "S": [], "N": []})


@dataclass(frozen=True)
class Door:
    """A door gap in a wall: for a vertical wall (``vertical``) the wall spans columns ``[f0, f1)`` and the
    gap rows ``[lo, hi)``; for a horizontal wall rows ``[f0, f1)`` and columns ``[lo, hi)``."""

    vertical: bool
    f0: int
    f1: int
    lo: int
    hi: int

    def transposed(self) -> Door:
        """The same door with x and y swapped."""
        return Door(not self.vertical, self.f0, self.f1, self.lo, self.hi)

    def points(self, p: LayoutParams) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """(centre, approach on the low side, approach on the high side) [m]."""
        along = 0.5 * (self.lo + self.hi) * p.res
        across = 0.5 * (self.f0 + self.f1) * p.res
        low, high = self.f0 * p.res - p.approach, self.f1 * p.res + p.approach
        if self.vertical:
            return (across, along), (low, along), (high, along)
        return (along, across), (along, low), (along, high)


@dataclass
class Layout:
    """Walls, rooms and doors in cells; ``walls`` (rows, cols) bool.

    ``doors`` are the door gaps in walls (where a door could hang); ``openings`` join two rooms without a
    door (a corridor running into a cross corridor: a gap as wide as the corridor, or no wall at all,
    ``f0 == f1``). Both link rooms for the tour. ``pillars`` (x0, y0, x1, y1 cells) are free-standing columns
    the furniture step places first (where they keep clear of the tour and the doors); ``sweep`` (x, y cells)
    continues the tour from the start through a room too large to see from its centre (a hall)."""

    walls: NDArray[np.bool_]
    rooms: list[tuple[str, int, int, int, int]]  # name, x0, y0, x1, y1 (free interior, half-open)
    doors: list[Door]
    start_room: int
    start_cell: tuple[float, float] | None = None  # (x, y) in cells; None: the start room's centre
    start_yaw: float = 0.0  # [rad]
    openings: list[Door] = field(default_factory=list)
    pillars: list[tuple[int, int, int, int]] = field(default_factory=list)
    sweep: list[tuple[float, float]] = field(default_factory=list)

    def transposed(self) -> Layout:
        """The same plan with x and y swapped (an office built along y)."""
        return Layout(self.walls.T.copy(), [(n, y0, x0, y1, x1) for n, x0, y0, x1, y1 in self.rooms],
                      [d.transposed() for d in self.doors], self.start_room,
                      None if self.start_cell is None else (self.start_cell[1], self.start_cell[0]),
                      0.5 * math.pi - self.start_yaw, [d.transposed() for d in self.openings],
                      [(y0, x0, y1, x1) for x0, y0, x1, y1 in self.pillars], [(y, x) for x, y in self.sweep])


def outer_walls(cols: int, rows: int, p: LayoutParams) -> NDArray[np.bool_]:
    walls = np.zeros((rows, cols), dtype=bool)
    t = p.outer
    walls[:t, :] = walls[-t:, :] = True
    walls[:, :t] = walls[:, -t:] = True
    return walls


def _split_candidates(rect: _Rect, vertical: bool, p: LayoutParams) -> list[int]:
    """Positions s of a new wall (cells ``[s, s + wall)`` across the rectangle) leaving both parts at least
    ``min_room`` and keeping ``door_margin`` from the doors on the two sides the wall meets."""
    if vertical:
        lo, hi, blocking = rect.x0 + p.min_room, rect.x1 - p.min_room - p.wall, rect.doors["S"] + rect.doors["N"]
    else:
        lo, hi, blocking = rect.y0 + p.min_room, rect.y1 - p.min_room - p.wall, rect.doors["W"] + rect.doors["E"]
    m = p.door_margin
    return [s for s in range(lo, hi + 1) if all(s + p.wall <= a - m or s >= b + m for a, b in blocking)]


def _split(rect: _Rect, vertical: bool, s: int, door: tuple[int, int], p: LayoutParams) -> tuple[_Rect, _Rect]:
    d = rect.doors
    if vertical:
        left = _Rect(rect.x0, rect.y0, s, rect.y1, {"W": d["W"], "E": [door],
                                                   "S": [iv for iv in d["S"] if iv[1] <= s],
                                                   "N": [iv for iv in d["N"] if iv[1] <= s]})
        right = _Rect(s + p.wall, rect.y0, rect.x1, rect.y1, {"W": [door], "E": d["E"],
                                                              "S": [iv for iv in d["S"] if iv[0] >= s + p.wall],
                                                              "N": [iv for iv in d["N"] if iv[0] >= s + p.wall]})
        return left, right
    low = _Rect(rect.x0, rect.y0, rect.x1, s, {"S": d["S"], "N": [door],
                                               "W": [iv for iv in d["W"] if iv[1] <= s],
                                               "E": [iv for iv in d["E"] if iv[1] <= s]})
    high = _Rect(rect.x0, s + p.wall, rect.x1, rect.y1, {"S": [door], "N": d["N"],
                                                         "W": [iv for iv in d["W"] if iv[0] >= s + p.wall],
                                                         "E": [iv for iv in d["E"] if iv[0] >= s + p.wall]})
    return low, high


def door_interval(a0: int, a1: int, rng: np.random.Generator, p: LayoutParams) -> tuple[int, int]:
    """A door gap ``[d, d + w)`` inside ``[a0, a1)`` with ``door_margin`` to both ends."""
    w = int(rng.choice(p.door_widths))
    hi = a1 - p.door_margin - w
    while hi < a0 + p.door_margin and w > min(p.door_widths):  # a short wall: take a narrower door
        w = min(p.door_widths)
        hi = a1 - p.door_margin - w
    d = int(rng.integers(a0 + p.door_margin, hi + 1))
    return d, d + w


def house_layout(cols: int, rows: int, rng: np.random.Generator, p: LayoutParams) -> Layout:
    """Binary space partition of the interior into rooms; every split wall gets one door, so the rooms
    form a tree joined by doors."""
    walls = outer_walls(cols, rows, p)
    leaves, doors = partition(walls, (p.outer, p.outer, cols - p.outer, rows - p.outer), rng, p)
    leaves.sort(key=lambda r: (r.y0, r.x0))
    rooms = [(f"room {i}", r.x0, r.y0, r.x1, r.y1) for i, r in enumerate(leaves)]
    areas = [(r.x1 - r.x0) * (r.y1 - r.y0) for r in leaves]
    return Layout(walls, rooms, doors, start_room=int(np.argmax(areas)))


def partition(walls: NDArray[np.bool_], area: tuple[int, int, int, int], rng: np.random.Generator,
              p: LayoutParams) -> tuple[list[_Rect], list[Door]]:
    """Split the free rectangle ``area`` (x0, y0, x1, y1 cells) recursively into rooms of about 12-26 m^2, at
    least ``min_room`` on a side, drawing the split walls into ``walls``; each split wall gets one door, so
    the rooms form a tree joined by doors. Returns (the rooms' free rectangles, the doors)."""
    doors: list[Door] = []
    leaves: list[_Rect] = []
    stack = [_Rect(*area)]
    while stack:
        rect = stack.pop()
        w, h = rect.x1 - rect.x0, rect.y1 - rect.y0
        area = w * h * p.res**2
        if area <= rng.uniform(12.0, 26.0):
            leaves.append(rect)
            continue
        if w > 1.25 * h:
            orders = (True, False)
        elif h > 1.25 * w:
            orders = (False, True)
        else:
            first = bool(rng.integers(2))
            orders = (first, not first)
        for vertical in orders:
            cands = _split_candidates(rect, vertical, p)
            if cands:
                break
        else:
            leaves.append(rect)
            continue
        length = w if vertical else h
        mid = (rect.x0 if vertical else rect.y0) + 0.5 * (length - p.wall)
        central = [s for s in cands if abs(s - mid) <= 0.2 * length]
        s = int(rng.choice(central or cands))
        if vertical:
            door = door_interval(rect.y0, rect.y1, rng, p)
            walls[rect.y0:rect.y1, s:s + p.wall] = True
            walls[door[0]:door[1], s:s + p.wall] = False
            doors.append(Door(True, s, s + p.wall, *door))
        else:
            door = door_interval(rect.x0, rect.x1, rng, p)
            walls[s:s + p.wall, rect.x0:rect.x1] = True
            walls[s:s + p.wall, door[0]:door[1]] = False
            doors.append(Door(False, s, s + p.wall, *door))
        a, b = _split(rect, vertical, s, door, p)
        stack.extend((b, a))
    return leaves, doors


def _band_widths(length: int, rng: np.random.Generator, p: LayoutParams) -> list[int]:
    """Widths of offices 3-5 m wide filling ``length`` cells with a wall between neighbours."""
    lo, hi = round(3.0 / p.res), round(5.0 / p.res)
    out: list[int] = []
    rem = length
    while rem > hi:
        top = min(hi, rem - p.wall - p.min_room)
        w = int(rng.integers(lo, top + 1)) if top >= lo else (rem - p.wall) // 2
        out.append(w)
        rem -= w + p.wall
    out.append(rem)
    return out


def office_layout(cols: int, rows: int, rng: np.random.Generator, p: LayoutParams) -> Layout:
    """A corridor along x with rows of offices on one or both sides, each with one door onto it."""
    walls = outer_walls(cols, rows, p)
    x0, x1, y0, y1 = p.outer, cols - p.outer, p.outer, rows - p.outer
    two_bands = (y1 - y0) >= 2 * p.min_room + 2 * p.wall + p.corridor
    c0 = y0 + (y1 - y0 - p.corridor) // 2 if two_bands else y0
    c1 = c0 + p.corridor
    bands = [(c1 + p.wall, y1, c1)]  # (band's free rows lo, hi; first row of its corridor wall)
    if two_bands:
        bands.insert(0, (y0, c0 - p.wall, c0 - p.wall))
    rooms: list[tuple[str, int, int, int, int]] = [("corridor", x0, c0, x1, c1)]
    doors: list[Door] = []
    for b_lo, b_hi, wall_row in bands:
        walls[wall_row:wall_row + p.wall, x0:x1] = True
        x = x0
        for w in _band_widths(x1 - x0, rng, p):
            if x + w < x1:
                walls[b_lo:b_hi, x + w:x + w + p.wall] = True
            d0, d1 = door_interval(x, x + w, rng, p)
            walls[wall_row:wall_row + p.wall, d0:d1] = False
            doors.append(Door(False, wall_row, wall_row + p.wall, d0, d1))
            rooms.append((f"office {len(rooms) - 1}", x, b_lo, x + w, b_hi))
            x += w + p.wall
    return Layout(walls, rooms, doors, start_room=0, start_cell=(x0 + 1.0 / p.res, 0.5 * (c0 + c1)))
