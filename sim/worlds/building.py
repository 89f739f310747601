"""The procedural building generator: :func:`generate_building` (a seeded house or office with rooms, doors,
furniture, a start pose and a tour) and :func:`generate_default` (the building of the default world).

The generator works in whole cells (:mod:`sim.worlds.layout`), so its boxes cover exactly its raster.
Every furniture box (:mod:`sim.worlds.furniture`) is taller than the lidar plane (0.33 m above the floor), so the 2D
raster is what the lidar sees.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import distance_transform_edt, label

from ..errors import WorldError
from .cell_boxes import boxes_from_cells, merge_cells
from .constants import BASE_INFLATION, BUILDING_KINDS, DEFAULT_RESOLUTION, DEFAULT_WALL_HEIGHT, WALL_LABEL
from .floor_plans import campus_layout, corridors_layout, hall_layout
from .furniture import place_furniture
from .layout import Layout, LayoutParams, house_layout, office_layout
from .world import Doorway, Room, World, tour_violations, unreachable_rooms

__all__ = [
    "generate_building",
    "generate_default",
]


def _tour(centres: list[tuple[float, float]], links: list[tuple[int, int, tuple[float, float],
          tuple[float, float], tuple[float, float]]], start_room: int,
          start: tuple[float, float]) -> tuple[list[tuple[float, float]], set[int]]:
    """Depth-first walk over the rooms from ``start``: through each door (approach, centre, approach) to the
    next room's centre, nearest door first; ends at the last room it reaches. ``links``: (room a, room b,
    door centre, approach in a, approach in b). Returns (waypoints, visited rooms)."""
    visited = {start_room}
    walk: list[tuple[float, float]] = [start]
    last_new = 1

    def visit(room: int, pos: tuple[float, float]) -> None:
        nonlocal last_new
        while True:
            options = []
            for k, (ra, rb, centre, app_a, app_b) in enumerate(links):
                if ra == room and rb not in visited:
                    options.append((math.dist(pos, app_a), k, app_a, centre, app_b, rb))
                elif rb == room and ra not in visited:
                    options.append((math.dist(pos, app_b), k, app_b, centre, app_a, ra))
            if not options:
                return
            _, _, here, centre, there, other = min(options)
            visited.add(other)
            walk.extend([here, centre, there, centres[other]])
            last_new = len(walk)
            visit(other, centres[other])
            walk.extend([there, centre, here])
            pos = here

    visit(start_room, start)
    out: list[tuple[float, float]] = []
    for q in walk[:last_new]:
        if not out or math.dist(out[-1], q) > 1e-9:
            out.append(q)
    return out, visited


_CONNECTED_KINDS = ("hall", "corridors", "campus")
"""Kinds whose free space is one piece at ``BASE_INFLATION`` (:func:`_without_pockets`); house and office
keep the furniture they always had (a few pockets of 0.01-0.5 m^2 behind it), so that their worlds and
the benchmarks on them stay as they were."""


def _inflated_free(occupied: np.ndarray, res: float) -> np.ndarray:
    """(rows, cols) bool: cells farther than ``BASE_INFLATION`` from every occupied cell and the raster's edge."""
    padded = np.pad(occupied, 1, constant_values=True)
    return distance_transform_edt(~padded)[1:-1, 1:-1] * res > BASE_INFLATION


def _without_pockets(layout: Layout, pieces: list[tuple[str, int, int, int, int, float]],
                     start_xy: tuple[float, float], res: float) -> list[tuple[str, int, int, int, int, float]]:
    """``pieces`` less those that wall off a pocket: while the free space at ``BASE_INFLATION`` has a part the
    start's part does not reach, drop the piece nearest to that part. Raises if walls alone make one."""
    pieces = list(pieces)
    start = (math.floor(start_xy[1] / res), math.floor(start_xy[0] / res))
    while True:
        occupancy = layout.walls.copy()
        for _, x0, y0, x1, y1, _ in pieces:
            occupancy[y0:y1, x0:x1] = True
        labels, n = label(_inflated_free(occupancy, res))
        if n <= 1 and labels[start]:
            return pieces
        home = labels[start]
        other = np.isin(labels, [k for k in range(1, n + 1) if k != home])
        rows, cols = np.nonzero(other)
        if not pieces or not len(rows) or not home:
            raise WorldError(f"internal error: the walls alone leave {n} parts of free space at "
                             f"{BASE_INFLATION:g} m inflation")
        r, c = rows[0], cols[0]
        gaps = [math.hypot(max(x0 - c, c - x1, 0), max(y0 - r, r - y1, 0)) for _, x0, y0, x1, y1, _ in pieces]
        pieces.pop(int(np.argmin(gaps)))


def generate_building(seed: int | np.random.Generator, kind: str = "house", size: tuple[float, float] = (16.0, 12.0),
                      *, resolution: float = DEFAULT_RESOLUTION, wall_height: float = DEFAULT_WALL_HEIGHT,
                      name: str | None = None) -> World:
    """A seeded procedural building: outer walls, rooms, doors, furniture, a start pose and a tour.

    * ``house``: the interior is split recursively (binary space partition) into rooms of about 12-26 m^2,
      at least 2.6 m on a side; each split wall gets one door, so every room is reachable.
    * ``office``: a 2 m corridor along the longer side with offices 3-5 m wide on one or both sides, each
      with one door onto the corridor.
    * ``hall``: one open hall, pillars in rows between tour lanes about 4 m apart, tables, crates, shelves
      and benches scattered 1 m or more apart; the tour sweeps the lanes.
    * ``corridors``: a corridor along x per 10 m of depth, small rooms (2.6-3.6 m wide) on both sides, cross
      corridors at both ends.
    * ``campus`` (at least 24 m on a side): a main corridor, a pillared hall and a wing of house rooms on one
      side, a corridor with offices on both sides on the other (:mod:`sim.worlds.floor_plans`).

    In the last three the free space is one piece at ``BASE_INFLATION`` (a piece of furniture that walls off
    a pocket is dropped); the house and office kinds keep their furniture as it always was.

    Walls are 0.2 m (outer) and 0.1 m (inner) thick and ``wall_height`` tall; doors are 1.2-1.4 m wide and
    at least 0.6 m from the room's corners; furniture (beds, sofas, shelves, cabinets, tables; desks and
    meeting tables in offices) stands against walls or free in the room, at least 0.6 m from the tour and
    clear of the doors. Everything is aligned to the cells, so the boxes cover exactly the raster
    ``[0, w] x [0, h]`` (origin (0, 0)).

    Every door gap is a :class:`~sim.worlds.world.Doorway` of the world (``World.doors``), for
    :mod:`sim.doors`.

    The tour starts at ``start`` (the largest room's centre; in an office the corridor's west end), goes
    depth first through every door (approach point 0.6 m in front of it, its centre, the approach point on
    the other side) to every room's centre. Checked before returning: the tour keeps ``TOUR_CLEARANCE``,
    and every room is reachable from the start for a robot of radius ``ROBOT_RADIUS``.

    Args:
        seed: an int (the same int gives the same building) or a numpy Generator.
        kind: one of ``BUILDING_KINDS``.
        size: (w, h) [m] outer dimensions, rounded to whole cells.
        resolution: [m/cell] of the raster, in (0, 0.1].
        wall_height: [m] of the walls.
        name: the world's name (default ``"<kind>_<seed>"``).

    Raises:
        WorldError: an unknown kind, a size too small for the kind, or an invalid resolution.
    """
    if kind not in BUILDING_KINDS:
        raise WorldError(f"unknown building kind {kind!r}; choose one of: {', '.join(BUILDING_KINDS)}")
    if isinstance(resolution, bool) or not isinstance(resolution, int | float) or not 0.0 < resolution <= 0.1:
        raise WorldError(f"generate_building: resolution must be in (0, 0.1] [m/cell], got {resolution!r}")
    if not (isinstance(wall_height, int | float) and 0.5 <= wall_height < math.inf):
        raise WorldError(f"generate_building: wall_height must be >= 0.5 [m] (above the furniture), "
                         f"got {wall_height!r}")
    try:
        w_m, h_m = (float(v) for v in size)
    except (TypeError, ValueError):
        raise WorldError(f"generate_building: size must be (w, h) in metres, got {size!r}") from None
    p = LayoutParams.at(float(resolution))
    min_side = {"house": 3.0, "office": 5.2, "hall": 8.0, "corridors": 12.0, "campus": 24.0}[kind]
    if not (min_side <= min(w_m, h_m) and max(w_m, h_m) <= 200.0):
        raise WorldError(f"generate_building: size {size!r} is out of range for kind {kind!r}: each side must be "
                         f">= {min_side:g} m and <= 200 m")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    cols, rows = round(w_m / p.res), round(h_m / p.res)

    if kind == "house":
        layout = house_layout(cols, rows, rng, p)
    else:
        plan = {"office": office_layout, "hall": hall_layout, "corridors": corridors_layout,
                "campus": campus_layout}[kind]
        layout = plan(cols, rows, rng, p) if cols >= rows else plan(rows, cols, rng, p).transposed()

    rooms = [Room(n, x0 * p.res, y0 * p.res, x1 * p.res, y1 * p.res) for n, x0, y0, x1, y1 in layout.rooms]
    room_of = np.full(layout.walls.shape, -1, dtype=np.int64)
    for i, (_, x0, y0, x1, y1) in enumerate(layout.rooms):
        room_of[y0:y1, x0:x1] = i

    def room_at(q: tuple[float, float]) -> int:
        return int(room_of[math.floor(q[1] / p.res), math.floor(q[0] / p.res)])

    doorways = []
    for door in layout.doors:  # jamb to jamb along the wall's centre line
        across, lo, hi = 0.5 * (door.f0 + door.f1) * p.res, door.lo * p.res, door.hi * p.res
        doorways.append(Doorway(across, lo, across, hi) if door.vertical else Doorway(lo, across, hi, across))
    links = []
    for door in [*layout.doors, *layout.openings]:
        centre, low, high = door.points(p)
        links.append((room_at(low), room_at(high), centre, low, high))
    centres = [r.center for r in rooms]
    if layout.start_cell is None:
        start_xy = centres[layout.start_room]
    else:
        start_xy = (layout.start_cell[0] * p.res, layout.start_cell[1] * p.res)
    tour, visited = _tour(centres, links, layout.start_room, start_xy)
    tour += [(x * p.res, y * p.res) for x, y in layout.sweep]
    if len(visited) != len(rooms) or min(min(ln[0], ln[1]) for ln in links or [(0, 0)]) < 0:
        raise WorldError(f"generate_building(seed={seed!r}, kind={kind!r}): internal error, the doors do not "
                         f"join all {len(rooms)} rooms")

    pieces = place_furniture(layout, tour, rng, p, pillar_height=float(wall_height))
    if kind in _CONNECTED_KINDS:
        pieces = _without_pockets(layout, pieces, start_xy, p.res)
    occupancy = layout.walls.copy()
    for _, x0, y0, x1, y1, _ in pieces:
        occupancy[y0:y1, x0:x1] = True
    wall_boxes = boxes_from_cells(merge_cells(layout.walls), p.res, (0.0, 0.0), float(wall_height))
    furn_rects = np.array([[y0, x0, y1, x1] for _, x0, y0, x1, y1, _ in pieces], dtype=np.int64).reshape(-1, 4)
    furn_boxes = boxes_from_cells(furn_rects, p.res, (0.0, 0.0), 1.0)
    if len(pieces):
        heights = np.array([q[5] for q in pieces])
        furn_boxes[:, 2], furn_boxes[:, 5] = 0.5 * heights, heights
    world = World(
        name=name or f"{kind}_{seed if isinstance(seed, int) else 'rng'}",
        boxes=np.concatenate([wall_boxes, furn_boxes]),
        occupied=occupancy,
        resolution=p.res,
        origin=(0.0, 0.0),
        start=(start_xy[0], start_xy[1], layout.start_yaw),
        tour=tuple(tour),
        labels=(WALL_LABEL,) * len(wall_boxes) + tuple(q[0] for q in pieces),
        rooms=tuple(rooms),
        wall_height=float(wall_height),
        doors=tuple(doorways),
        source=f"generate_building(seed={seed!r}, kind={kind!r}, size=({w_m:g}, {h_m:g}))",
    )
    problems = tour_violations(world)
    unreachable = unreachable_rooms(world)
    if problems or unreachable:
        raise WorldError(f"{world.source}: internal error: {problems[:1]} {[r.name for r in unreachable]}")
    return world


def generate_default(name: str = "default") -> World:
    """The building behind the shipped default world: ``generate_building(7, "house", (16, 12))``, named
    ``name``. ``python -m sim.worlds --write-default`` saves it as ``DEFAULT_WORLD_YAML``."""
    return generate_building(7, "house", (16.0, 12.0), name=name)
