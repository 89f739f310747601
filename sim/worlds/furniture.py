"""Furniture for generated buildings: pieces against the walls or free-standing in the rooms, kept away from
the tour, the doors and each other (:func:`place_furniture`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .layout import Layout, LayoutParams

__all__ = [
    "place_furniture",
]

_FURNITURE: dict[str, tuple[tuple[str, float, float, float, bool], ...]] = {
    # label, length along the wall [m], depth [m], height [m], against a wall (else free-standing)
    "house": (("bed", 2.0, 1.6, 0.5, True), ("sofa", 2.0, 0.9, 0.45, True), ("shelf", 1.2, 0.4, 0.9, True),
              ("cabinet", 0.8, 0.5, 0.9, True), ("table", 1.2, 0.8, 0.75, False)),
    "office": (("desk", 1.4, 0.7, 0.75, True), ("shelf", 1.6, 0.4, 0.9, True), ("cabinet", 0.8, 0.5, 0.9, True),
               ("meeting_table", 2.4, 1.2, 0.75, False)),
    "hall": (("table", 1.6, 0.8, 0.75, False), ("crate", 1.0, 1.0, 0.8, False), ("shelf", 2.0, 0.5, 0.9, True),
             ("shelf", 1.6, 0.5, 0.9, False), ("bench", 1.8, 0.5, 0.45, False), ("cabinet", 0.8, 0.5, 0.9, True)),
}
_CATALOGUE_OF_ROOM = {"room": "house", "office": "office", "hall": "hall"}  # a room's name's first word
_HALL_AREA_PER_PIECE = 8.0  # [m^2] a hall gets one try at a piece per this much floor (other rooms: 1-3)
_HALL_GAP = 1.0  # [m] between two pieces in a hall: a gap the robot passes (0.9 m at the inflation) or none
_FURNITURE_TOUR_GAP = 0.6  # [m] furniture to tour segments (> TOUR_CLEARANCE + the raster check's slack)
_FURNITURE_GAP = 0.1  # [m] between two pieces
_FREE_STANDING_GAP = 0.8  # [m] free-standing pieces to the walls
_DOOR_KEEPOUT = (0.3, 1.0)  # [m] around a door gap: beyond its edges, into the rooms


def _segments_rect_distance(a: NDArray[np.float64], b: NDArray[np.float64],
                            rect: tuple[float, float, float, float]) -> NDArray[np.float64]:
    """(m,) exact distance [m] from each segment a[i] -> b[i] (a, b: (m, 2)) to the rectangle
    (xmin, ymin, xmax, ymax); 0 where they touch."""
    lo, hi = np.array(rect[:2]), np.array(rect[2:])
    d = b - a
    t0, t1 = np.zeros(len(a)), np.ones(len(a))
    miss = np.zeros(len(a), dtype=bool)
    for k in range(2):
        par = np.abs(d[:, k]) < 1e-15
        miss |= par & ((a[:, k] < lo[k]) | (a[:, k] > hi[k]))
        with np.errstate(divide="ignore", invalid="ignore"):
            ta, tb = (lo[k] - a[:, k]) / d[:, k], (hi[k] - a[:, k]) / d[:, k]
        t0 = np.where(par, t0, np.maximum(t0, np.minimum(ta, tb)))
        t1 = np.where(par, t1, np.minimum(t1, np.maximum(ta, tb)))
    hit = ~miss & (t0 <= t1)

    def point_rect(q: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.linalg.norm(np.maximum(np.maximum(lo - q, q - hi), 0.0), axis=1)

    best = np.minimum(point_rect(a), point_rect(b))
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-30)
    for corner in ((lo[0], lo[1]), (lo[0], hi[1]), (hi[0], lo[1]), (hi[0], hi[1])):
        c = np.array(corner)
        t = np.clip(((c - a) * d).sum(axis=1) / dd, 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(a + t[:, None] * d - c, axis=1))
    return np.where(hit, 0.0, best)


def _rect_gap(r: tuple[float, float, float, float], s: tuple[float, float, float, float]) -> float:
    """Distance [m] between two rectangles (0 when they overlap or touch)."""
    dx = max(s[0] - r[2], r[0] - s[2], 0.0)
    dy = max(s[1] - r[3], r[1] - s[3], 0.0)
    return math.hypot(dx, dy)


def place_furniture(layout: Layout, tour: list[tuple[float, float]], rng: np.random.Generator,
                    p: LayoutParams, pillar_height: float = 1.0) -> list[tuple[str, int, int, int, int, float]]:
    """Furniture pieces (label, x0, y0, x1, y1 cells, height [m]) against walls or free-standing in the rooms,
    away from the tour, the doors and each other; pieces that do not fit after some tries are skipped.

    A room's first word picks its catalogue ("room": a house's, "office", "hall"); corridors get none. The
    layout's pillars (``pillar_height`` tall) come first, each where it keeps clear of the tour and the doors.
    A hall gets one try per ``_HALL_AREA_PER_PIECE`` of floor, its pieces ``_HALL_GAP`` apart."""
    pts = np.asarray(tour, dtype=float)
    seg_a, seg_b = pts[:-1], pts[1:]
    res = p.res
    keepouts = []
    for door in [*layout.doors, *layout.openings]:
        side, depth = _DOOR_KEEPOUT
        lo, hi = door.lo * res - side, door.hi * res + side
        f0, f1 = door.f0 * res - depth, door.f1 * res + depth
        keepouts.append((f0, lo, f1, hi) if door.vertical else (lo, f0, hi, f1))
    placed: list[tuple[str, int, int, int, int, float]] = []

    def clear(rect: tuple[float, float, float, float], gap: float) -> bool:
        return not (any(_rect_gap(rect, k) <= 0.0 for k in keepouts)
                    or any(_rect_gap(rect, (q[1] * res, q[2] * res, q[3] * res, q[4] * res)) < gap for q in placed)
                    or (len(seg_a) and _segments_rect_distance(seg_a, seg_b, rect).min() < _FURNITURE_TOUR_GAP))

    for x0, y0, x1, y1 in layout.pillars:
        if clear((x0 * res, y0 * res, x1 * res, y1 * res), _HALL_GAP):
            placed.append(("pillar", x0, y0, x1, y1, float(pillar_height)))
    for name, rx0, ry0, rx1, ry1 in layout.rooms:
        kind = _CATALOGUE_OF_ROOM.get(name.split()[0])
        if kind is None:  # a corridor
            continue
        catalogue = _FURNITURE[kind]
        if kind == "hall":
            tries, piece_gap = round((rx1 - rx0) * (ry1 - ry0) * res**2 / _HALL_AREA_PER_PIECE), _HALL_GAP
        else:
            tries, piece_gap = int(rng.integers(1, 4)), _FURNITURE_GAP
        for _ in range(tries):
            label_, length_m, depth_m, height, against_wall = catalogue[int(rng.integers(len(catalogue)))]
            length, depth = round(length_m / res), round(depth_m / res)
            for _try in range(30):
                if against_wall:
                    side = int(rng.integers(4))
                    along = length if side < 2 else depth  # S/N walls: length along x
                    across = depth if side < 2 else length
                    if rx1 - rx0 < along or ry1 - ry0 < across:
                        continue
                    if side < 2:
                        x0 = int(rng.integers(rx0, rx1 - along + 1))
                        y0 = ry0 if side == 0 else ry1 - across
                    else:
                        y0 = int(rng.integers(ry0, ry1 - across + 1))
                        x0 = rx0 if side == 2 else rx1 - along
                    x1, y1 = x0 + along, y0 + across
                else:
                    sx, sy = (length, depth) if rng.integers(2) else (depth, length)
                    gap = round(_FREE_STANDING_GAP / res)
                    if rx1 - rx0 < sx + 2 * gap or ry1 - ry0 < sy + 2 * gap:
                        break
                    x0 = int(rng.integers(rx0 + gap, rx1 - gap - sx + 1))
                    y0 = int(rng.integers(ry0 + gap, ry1 - gap - sy + 1))
                    x1, y1 = x0 + sx, y0 + sy
                if not clear((x0 * res, y0 * res, x1 * res, y1 * res), piece_gap):
                    continue
                placed.append((label_, x0, y0, x1, y1, height))
                break
    return placed
