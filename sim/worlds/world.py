"""The static ground truth of a building (:class:`World`, :class:`Room`) and its checks: tour clearance
(:func:`tour_violations`) and connectivity (:func:`unreachable_rooms`).

A :class:`World` is axis-aligned boxes (walls and furniture) for MuJoCo, the occupancy raster they cover, a
suggested start pose and a fixed tour through the rooms. Conventions (the ROS ones, as in
:mod:`rrtcore.grid` and :mod:`sim.mapping.grid`):

* ``occupied[row, col]``: ``row`` indexes y, ``col`` indexes x; ``origin`` is the world position [m] of the
  lower-left corner of cell (0, 0); cell (row, col) covers
  ``[ox + col*res, ox + (col+1)*res) x [oy + row*res, oy + (row+1)*res)``.
* ``boxes`` (n, 6): centre x, y, z and full size sx, sy, sz [m], axis-aligned, standing on the floor.
* ``bounds`` (2, 2): ``[[x_min, x_max], [y_min, y_max]]`` of the raster [m] (as ``WorldInfo.bounds``).

Clearance checks are conservative on the raster: a point passes when its cell's centre is farther than
``clearance + resolution * sqrt(2)`` from every occupied cell's centre, which guarantees a true distance of
at least ``clearance`` from every occupied cell (:func:`tour_violations`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt, label

from rrtcore.grid import OccupancyGridChecker

from ..errors import WorldError
from ..mapping.grid import OCCUPIED
from .constants import DEFAULT_WALL_HEIGHT, ROBOT_RADIUS, TOUR_CLEARANCE, WALL_LABEL

__all__ = [
    "Doorway",
    "Room",
    "World",
    "tour_violations",
    "unreachable_rooms",
]


class Room(NamedTuple):
    """A named axis-aligned rectangle of free floor [m] (the room's interior, wall surfaces excluded)."""

    name: str
    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @property
    def center(self) -> tuple[float, float]:
        """(x, y) [m] of the rectangle's centre."""
        return (0.5 * (self.xmin + self.xmax), 0.5 * (self.ymin + self.ymax))

    @property
    def area(self) -> float:
        """[m^2]."""
        return (self.xmax - self.xmin) * (self.ymax - self.ymin)

    def contains(self, x: float, y: float) -> bool:
        """True when (x, y) [m] lies in the closed rectangle."""
        return self.xmin <= x <= self.xmax and self.ymin <= y <= self.ymax


class Doorway(NamedTuple):
    """A doorway: the segment (x0, y0) -> (x1, y1) [m] across the opening, from one jamb to the other, on the
    wall's centre line (:mod:`sim.worlds.doors` closes a door along it)."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def center(self) -> tuple[float, float]:
        """(x, y) [m] of the opening's middle."""
        return (0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))

    @property
    def width(self) -> float:
        """[m] jamb to jamb."""
        return math.hypot(self.x1 - self.x0, self.y1 - self.y0)


def _ro(arr: NDArray[Any]) -> NDArray[Any]:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class World:
    """The static ground truth of a building. Arrays are read-only copies.

    Attributes:
        name: registry name or file stem.
        boxes: (n, 6) float64 boxes: centre x, y, z and full size sx, sy, sz [m], axis-aligned.
        occupied: (rows, cols) bool ground-truth raster, True where an obstacle is; ``row`` indexes y.
        resolution: [m/cell] edge length of a raster cell, > 0.
        origin: (x, y) [m] world position of the lower-left corner of cell (0, 0).
        start: (x, y [m], yaw [rad]) a suggested start pose of the base, at least ``START_CLEARANCE`` from
            every obstacle (best effort for map files without ``sapling_start``: the freest known cell).
        tour: waypoints (x, y) [m] through the rooms, joined by straight segments that keep
            ``TOUR_CLEARANCE`` from every obstacle; empty for map files without ``sapling_tour``.
        labels: (n,) one label per box ("wall", "table", ...); defaults to "wall" for every box.
        rooms: the rooms' interiors (empty for map files without ``sapling_rooms``).
        unknown: (rows, cols) bool, True where the map file marks the cell unknown (free space in MuJoCo);
            all False for generated worlds. Defaults (an empty array) to all False.
        wall_height: [m] height of extruded walls.
        doors: the doorways (:class:`Doorway`) a door can close (empty for map files without
            ``sapling_doors``); each is finite, wider than 0 and inside the raster's bounds.
        source: the file the world was read from, or the generator call that made it.
    """

    name: str
    boxes: NDArray[np.float64]
    occupied: NDArray[np.bool_]
    resolution: float
    origin: tuple[float, float]
    start: tuple[float, float, float]
    tour: tuple[tuple[float, float], ...] = ()
    labels: tuple[str, ...] = ()
    rooms: tuple[Room, ...] = ()
    unknown: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    wall_height: float = DEFAULT_WALL_HEIGHT
    doors: tuple[Doorway, ...] = ()
    source: str = ""
    _checkers: dict[float, OccupancyGridChecker] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        boxes = np.array(self.boxes, dtype=np.float64).reshape(-1, 6)
        if not np.isfinite(boxes).all() or (boxes[:, 3:] <= 0.0).any():
            raise WorldError(f"world {self.name!r}: boxes must be finite with sizes > 0")
        occ = np.array(self.occupied, dtype=bool)
        if occ.ndim != 2 or occ.size == 0:
            raise WorldError(f"world {self.name!r}: occupied must be a non-empty 2D array, got shape {occ.shape}")
        res = float(self.resolution)
        if not (math.isfinite(res) and res > 0.0):
            raise WorldError(f"world {self.name!r}: resolution must be > 0 [m/cell], got {self.resolution!r}")
        unknown = np.array(self.unknown, dtype=bool)
        if unknown.size == 0:
            unknown = np.zeros(occ.shape, dtype=bool)
        if unknown.shape != occ.shape:
            raise WorldError(f"world {self.name!r}: unknown has shape {unknown.shape}, occupied {occ.shape}")
        labels = tuple(self.labels) if self.labels else (WALL_LABEL,) * len(boxes)
        if len(labels) != len(boxes):
            raise WorldError(f"world {self.name!r}: {len(labels)} labels for {len(boxes)} boxes")
        ox, oy = (float(v) for v in self.origin)
        doors = tuple(Doorway(*(float(v) for v in d)) for d in self.doors)
        x_max, y_max = ox + occ.shape[1] * res, oy + occ.shape[0] * res
        for i, d in enumerate(doors):
            if (not all(math.isfinite(v) for v in d) or d.width <= 0.0
                    or not (ox <= min(d.x0, d.x1) and max(d.x0, d.x1) <= x_max
                            and oy <= min(d.y0, d.y1) and max(d.y0, d.y1) <= y_max)):
                raise WorldError(f"world {self.name!r}: doors[{i}] {tuple(d)} must be a finite segment (x0, y0, x1, "
                                 f"y1) [m] of width > 0 inside the bounds [{ox:g}, {x_max:g}] x [{oy:g}, {y_max:g}]")
        sx, sy, syaw = (float(v) for v in self.start)
        object.__setattr__(self, "boxes", _ro(boxes))
        object.__setattr__(self, "occupied", _ro(occ))
        object.__setattr__(self, "unknown", _ro(unknown & ~occ))
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "origin", (ox, oy))
        object.__setattr__(self, "start", (sx, sy, syaw))
        object.__setattr__(self, "tour", tuple((float(x), float(y)) for x, y in self.tour))
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "rooms", tuple(Room(*r) for r in self.rooms))
        object.__setattr__(self, "doors", doors)
        object.__setattr__(self, "wall_height", float(self.wall_height))

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the raster."""
        rows, cols = self.occupied.shape
        return int(rows), int(cols)

    @property
    def bounds(self) -> NDArray[np.float64]:
        """(2, 2) ``[[x_min, x_max], [y_min, y_max]]`` [m] of the raster."""
        rows, cols = self.shape
        ox, oy = self.origin
        return np.array([[ox, ox + cols * self.resolution], [oy, oy + rows * self.resolution]])

    @property
    def size(self) -> tuple[float, float]:
        """(width along x, height along y) [m] of the raster."""
        rows, cols = self.shape
        return cols * self.resolution, rows * self.resolution

    def to_ros_grid(self) -> NDArray[np.int8]:
        """(rows, cols) int8 in the ROS ``nav_msgs/OccupancyGrid`` convention: 100 occupied, 0 free, -1 unknown."""
        grid = np.zeros(self.shape, dtype=np.int8)
        grid[self.unknown] = -1
        grid[self.occupied] = OCCUPIED
        return grid

    def clearance_checker(self, clearance: float) -> OccupancyGridChecker:
        """A grid checker whose free points are at least ``clearance`` [m] from every occupied cell.

        Cells whose centre is within ``clearance + resolution * sqrt(2)`` of an occupied cell's centre are
        blocked (conservative: a point's distance to its cell's centre and an obstacle point's distance to
        its cell's centre are each at most ``resolution / sqrt(2)``). Unknown cells are free; points off the
        raster are blocked. Cached per clearance.
        """
        key = float(clearance)
        checker = self._checkers.get(key)
        if checker is None:
            grid = self.occupied.astype(np.int8) * OCCUPIED
            checker = OccupancyGridChecker(grid, self.resolution, self.origin,
                                           inflation_radius=key + self.resolution * math.sqrt(2.0))
            self._checkers[key] = checker
        return checker

    def describe(self) -> str:
        """One line: name, size, rooms, boxes, tour."""
        w, h = self.size
        rows, cols = self.shape
        furniture = sum(1 for lab in self.labels if lab != WALL_LABEL)
        return (f"{self.name}: {w:g} x {h:g} m ({cols} x {rows} cells at {self.resolution:g} m), "
                f"{len(self.rooms)} rooms, {len(self.boxes)} boxes ({furniture} furniture), "
                f"{int(self.occupied.sum())} occupied cells, tour of {len(self.tour)} waypoints "
                f"({_polyline_length(self.tour):.1f} m), start ({self.start[0]:g}, {self.start[1]:g}, "
                f"{self.start[2]:g})")


def _polyline_length(points: Sequence[tuple[float, float]]) -> float:
    if len(points) < 2:
        return 0.0
    p = np.asarray(points, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def tour_violations(world: World, waypoints: Sequence[tuple[float, float]] | None = None,
                    clearance: float = TOUR_CLEARANCE) -> list[str]:
    """Why a polyline does not keep ``clearance`` [m] from the obstacles of ``world``; empty when it does.

    Checked on the raster, conservatively (:meth:`World.clearance_checker`): every point of every
    segment, end points included. ``waypoints`` defaults to the world's tour.
    """
    pts = world.tour if waypoints is None else tuple((float(x), float(y)) for x, y in waypoints)
    checker = world.clearance_checker(clearance)
    problems: list[str] = []
    if len(pts) == 1 and not checker.point_free(np.array(pts[0])):
        problems.append(f"waypoint ({pts[0][0]:.3f}, {pts[0][1]:.3f}) is within {clearance:g} m of an obstacle")
    for i in range(len(pts) - 1):
        a, b = np.array(pts[i]), np.array(pts[i + 1])
        if not checker.segment_free(a, b):
            problems.append(f"segment {i} ({a[0]:.3f}, {a[1]:.3f}) -> ({b[0]:.3f}, {b[1]:.3f}) comes within "
                            f"{clearance:g} m of an obstacle or leaves the map")
    return problems


def _free_component_labels(world: World, robot_radius: float) -> NDArray[np.int32]:
    """(rows, cols) labels of the 4-connected components of cells farther than ``robot_radius`` from every
    occupied cell (centre to centre) and from the raster's edge; 0 on blocked cells."""
    padded = np.pad(world.occupied, 1, constant_values=True)
    dist = distance_transform_edt(~padded, sampling=world.resolution)[1:-1, 1:-1]
    labels, _ = label(dist > robot_radius)
    return labels.astype(np.int32)


def _cell_of(world: World, x: float, y: float) -> tuple[int, int] | None:
    col = math.floor((x - world.origin[0]) / world.resolution)
    row = math.floor((y - world.origin[1]) / world.resolution)
    rows, cols = world.shape
    return (row, col) if 0 <= row < rows and 0 <= col < cols else None


def unreachable_rooms(world: World, robot_radius: float = ROBOT_RADIUS) -> list[Room]:
    """The rooms whose centre a disc of ``robot_radius`` [m] cannot reach from the start (flood fill on the
    raster inflated by ``robot_radius``); empty when every room is connected to the start."""
    labels = _free_component_labels(world, robot_radius)
    start_cell = _cell_of(world, world.start[0], world.start[1])
    start_label = 0 if start_cell is None else int(labels[start_cell])
    out = []
    for room in world.rooms:
        cell = _cell_of(world, *room.center)
        if start_label == 0 or cell is None or int(labels[cell]) != start_label:
            out.append(room)
    return out

