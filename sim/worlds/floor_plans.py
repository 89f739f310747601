"""Floor plans of the larger generated buildings, in whole cells: an open hall (:func:`hall_layout`), long
corridors with many small rooms (:func:`corridors_layout`) and a campus that mixes them with a
house-like wing (:func:`campus_layout`). Built from the pieces of :mod:`sim.worlds.layout` (outer walls,
door gaps, the binary space partition); used by :func:`sim.worlds.building.generate_building`.

Every room has a door gap 1.2-1.4 m wide (``LayoutParams.door_widths``) at least 0.6 m from the walls it
meets, or opens onto a corridor across the corridor's whole width, so the robot (0.9 m across at the
planners' inflation) passes everywhere.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from .layout import Door, Layout, LayoutParams, door_interval, outer_walls, partition

__all__ = [
    "campus_layout",
    "corridors_layout",
    "hall_layout",
]

_LANE_MARGIN = 1.6  # [m] a hall's tour lanes to its walls
_LANE_SPACING = 4.0  # [m] about, between a hall's tour lanes
_PILLAR = 0.4  # [m] side of a square pillar
_PILLAR_SPACING = 5.0  # [m] about, between pillars along a row
_SMALL_ROOM = (2.6, 3.6)  # [m] widths of the rooms along a corridor (corridors world)
_CAMPUS_ROOM = (3.0, 4.5)  # [m] widths of the rooms along the campus's north corridor


def _cells(m: float, p: LayoutParams) -> int:
    return round(m / p.res)


def _lanes(x0: int, y0: int, x1: int, y1: int, p: LayoutParams, odd: bool = False) -> list[float]:
    """Rows (cells) of tour lanes across a hall's free rectangle: about ``_LANE_SPACING`` apart and
    ``_LANE_MARGIN`` from its walls; ``odd``: an odd number of them, so that one runs through the centre."""
    margin = _LANE_MARGIN / p.res
    n = max(2, round((y1 - y0 - 2 * margin) * p.res / _LANE_SPACING) + 1)
    if odd and n % 2 == 0:
        n += 1
    return [float(v) for v in np.linspace(y0 + margin, y1 - margin, n)]


def _pillars(x0: int, y0: int, x1: int, y1: int, rows: list[float], p: LayoutParams) -> list[tuple[int, int, int, int]]:
    """Square pillars on the rows ``rows`` (cells), about ``_PILLAR_SPACING`` apart along x, none nearer than
    half that to the walls."""
    side = _cells(_PILLAR, p)
    n = max(1, round((x1 - x0) * p.res / _PILLAR_SPACING) - 1)
    xs = np.linspace(x0, x1, n + 2)[1:-1]
    return [(round(x) - side // 2, round(y) - side // 2, round(x) - side // 2 + side, round(y) - side // 2 + side)
            for y in rows for x in xs]


def hall_layout(cols: int, rows: int, rng: np.random.Generator, p: LayoutParams) -> Layout:
    """One open hall: pillars in rows between tour lanes about 4 m apart, a tour that sweeps the lanes
    (boustrophedon) from the start at the first lane's west end. ``rng`` is not drawn from (the furniture
    step scatters the tables, shelves and crates)."""
    del rng
    walls = outer_walls(cols, rows, p)
    x0, y0, x1, y1 = p.outer, p.outer, cols - p.outer, rows - p.outer
    lanes = _lanes(x0, y0, x1, y1, p, odd=True)  # the tour passes the hall's centre (unreachable_rooms checks it)
    xa, xb = x0 + _LANE_MARGIN / p.res, x1 - _LANE_MARGIN / p.res
    sweep: list[tuple[float, float]] = []
    for i, y in enumerate(lanes):
        sweep += [(xa, y), (xb, y)] if i % 2 == 0 else [(xb, y), (xa, y)]
    between = [0.5 * (a + b) for a, b in itertools.pairwise(lanes)]
    return Layout(walls, [("hall", x0, y0, x1, y1)], [], start_room=0, start_cell=sweep[0],
                  pillars=_pillars(x0, y0, x1, y1, between, p), sweep=sweep[1:])


def _widths(length: int, lo_m: float, hi_m: float, rng: np.random.Generator, p: LayoutParams) -> list[int]:
    """Widths (cells) of rooms ``lo_m``-``hi_m`` wide filling ``length`` cells with a wall between neighbours;
    the last takes the rest: at least ``lo_m``, less than two rooms' width."""
    lo, hi = _cells(lo_m, p), _cells(hi_m, p)
    out: list[int] = []
    rem = length
    while rem > hi:
        top = min(hi, rem - p.wall - lo)
        if top < lo:
            break
        w = int(rng.integers(lo, top + 1))
        out.append(w)
        rem -= w + p.wall
    out.append(rem)
    return out


class _Plan:
    """A floor plan under construction: walls, rooms, doors and openings in cells."""

    def __init__(self, walls: NDArray[np.bool_], rng: np.random.Generator, p: LayoutParams) -> None:
        self.walls, self.rng, self.p = walls, rng, p
        self.rooms: list[tuple[str, int, int, int, int]] = []
        self.doors: list[Door] = []
        self.openings: list[Door] = []
        self.pillars: list[tuple[int, int, int, int]] = []

    def room(self, name: str, x0: int, y0: int, x1: int, y1: int) -> None:
        self.rooms.append((name, x0, y0, x1, y1))

    def hwall(self, row: int, x0: int, x1: int) -> None:
        """A horizontal inner wall: rows ``[row, row + wall)``, columns ``[x0, x1)``."""
        self.walls[row:row + self.p.wall, x0:x1] = True

    def vwall(self, col: int, y0: int, y1: int) -> None:
        """A vertical inner wall: columns ``[col, col + wall)``, rows ``[y0, y1)``."""
        self.walls[y0:y1, col:col + self.p.wall] = True

    def hdoor(self, row: int, x0: int, x1: int) -> None:
        """A door gap in the horizontal wall at ``row``, somewhere in columns ``[x0, x1)``."""
        d0, d1 = door_interval(x0, x1, self.rng, self.p)
        self.walls[row:row + self.p.wall, d0:d1] = False
        self.doors.append(Door(False, row, row + self.p.wall, d0, d1))

    def band(self, tag: str, x0: int, x1: int, b0: int, b1: int, wall_row: int, widths: tuple[float, float]) -> None:
        """A row of rooms in rows ``[b0, b1)`` between columns ``[x0, x1)`` (walls at both ends stand
        outside), each with a door in the corridor wall at ``wall_row``."""
        x = x0
        for w in _widths(x1 - x0, *widths, self.rng, self.p):
            if x + w < x1:
                self.vwall(x + w, b0, b1)
            self.hdoor(wall_row, x, x + w)
            self.room(f"{tag} {len(self.rooms)}", x, b0, x + w, b1)
            x += w + self.p.wall

    def corridor_block(self, tag: str, x0: int, y0: int, x1: int, y1: int, strips: int,
                       widths: tuple[float, float]) -> None:
        """Cross corridors along y at the block's west and east ends, and between them ``strips`` corridors
        along x, each with a row of rooms on both sides; the corridors along x run into the cross corridors
        (openings without a wall)."""
        p = self.p
        c, w = p.corridor, p.wall
        self.room(f"corridor {tag}W", x0, y0, x0 + c, y1)
        self.room(f"corridor {tag}E", x1 - c, y0, x1, y1)
        ix0, ix1 = x0 + c, x1 - c
        depth = (y1 - y0 - strips * (2 * w + c) - (strips - 1) * w) // (2 * strips)
        y = y0
        for i in range(strips):
            last = i == strips - 1
            a0, a1 = y, y + depth
            k0 = a1 + w
            k1 = k0 + c
            b0 = k1 + w
            b1 = y1 if last else b0 + depth
            self.room(f"corridor {tag}{i}", ix0, k0, ix1, k1)
            self.openings += [Door(True, ix0, ix0, k0, k1), Door(True, ix1, ix1, k0, k1)]
            self.hwall(a1, ix0, ix1)
            self.hwall(k1, ix0, ix1)
            for r0, r1, wall_row in ((a0, a1, a1), (b0, b1, k1)):
                self.vwall(ix0, r0, r1)
                self.vwall(ix1 - w, r0, r1)
                self.band("office", ix0 + w, ix1 - w, r0, r1, wall_row, widths)
            if not last:
                self.hwall(b1, ix0, ix1)
            y = b1 + w

    def layout(self, start_room: int, start_cell: tuple[float, float]) -> Layout:
        return Layout(self.walls, self.rooms, self.doors, start_room, start_cell, 0.0, self.openings,
                      self.pillars)


def corridors_layout(cols: int, rows: int, rng: np.random.Generator, p: LayoutParams) -> Layout:
    """Long corridors along x (one per 10 m of depth) with a row of small rooms (2.6-3.6 m wide) on each side,
    one door each, joined by cross corridors at the west and east ends; the start is the west cross
    corridor's middle."""
    plan = _Plan(outer_walls(cols, rows, p), rng, p)
    x0, y0, x1, y1 = p.outer, p.outer, cols - p.outer, rows - p.outer
    strips = max(1, round((y1 - y0) * p.res / 10.0))
    plan.corridor_block("", x0, y0, x1, y1, strips, _SMALL_ROOM)
    return plan.layout(0, (x0 + 0.5 * p.corridor, 0.5 * (y0 + y1)))


def campus_layout(cols: int, rows: int, rng: np.random.Generator, p: LayoutParams) -> Layout:
    """A main corridor along x through the middle; south of it a hall with pillars (west half, two doors onto
    the corridor) and a wing of house-like rooms (east half, binary space partition, doors onto the corridor
    from its first and last room along it); north of it a corridor block (a corridor along x with rooms
    3-4.5 m wide on both sides, cross corridors at both ends that open onto the main corridor). The start is
    the main corridor's west end."""
    plan = _Plan(outer_walls(cols, rows, p), rng, p)
    x0, y0, x1, y1 = p.outer, p.outer, cols - p.outer, rows - p.outer
    c, w = p.corridor, p.wall
    k0 = y0 + (y1 - y0 - c) // 2
    k1 = k0 + c
    plan.room("corridor", x0, k0, x1, k1)
    plan.hwall(k0 - w, x0, x1)
    plan.hwall(k1, x0, x1)
    # south: the hall and the house wing
    xs = x0 + (x1 - x0) // 2
    s1 = k0 - w
    plan.vwall(xs, y0, s1)
    plan.room("hall", x0, y0, xs, s1)
    lanes = _lanes(x0, y0, xs, s1, p)
    plan.pillars = _pillars(x0, y0, xs, s1, [0.5 * (a + b) for a, b in itertools.pairwise(lanes)], p)
    mid = x0 + (xs - x0) // 2
    plan.hdoor(s1, x0, mid)
    plan.hdoor(s1, mid, xs)
    leaves, doors = partition(plan.walls, (xs + w, y0, x1, s1), rng, p)
    leaves.sort(key=lambda r: (r.y0, r.x0))
    plan.doors += doors
    for r in leaves:
        plan.room(f"room {len(plan.rooms)}", r.x0, r.y0, r.x1, r.y1)
    along = sorted((r for r in leaves if r.y1 == s1), key=lambda r: r.x0)
    for r in along[:1] + along[1:][-1:]:
        plan.hdoor(s1, r.x0, r.x1)
    # north: a corridor block whose cross corridors open onto the main corridor
    plan.corridor_block("N", x0, k1 + w, x1, y1, 1, _CAMPUS_ROOM)
    plan.walls[k1:k1 + w, x0:x0 + c] = False
    plan.walls[k1:k1 + w, x1 - c:x1] = False
    plan.openings += [Door(False, k1, k1 + w, x0, x0 + c), Door(False, k1, k1 + w, x1 - c, x1)]
    return plan.layout(0, (x0 + 1.0 / p.res, 0.5 * (k0 + k1)))
