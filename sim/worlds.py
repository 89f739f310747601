"""Worlds for the simulation: ROS map_server files, a procedural building generator, MJCF, a registry.

A :class:`World` is the static ground truth of a building: axis-aligned boxes (walls and furniture) for
MuJoCo, the occupancy raster they cover, a suggested start pose and a fixed tour through the rooms.

Conventions (the ROS ones, as in :mod:`rrtcore.grid` and :mod:`sim.mapping`):

* ``occupied[row, col]``: ``row`` indexes y, ``col`` indexes x; ``origin`` is the world position [m] of the
  lower-left corner of cell (0, 0); cell (row, col) covers
  ``[ox + col*res, ox + (col+1)*res) x [oy + row*res, oy + (row+1)*res)``.
* ``boxes`` (n, 6): centre x, y, z and full size sx, sy, sz [m], axis-aligned, standing on the floor.
* ``bounds`` (2, 2): ``[[x_min, x_max], [y_min, y_max]]`` of the raster [m] (as ``WorldInfo.bounds``).

Map files: :func:`load_map_server` reads the YAML + image with :func:`sim.mapping.load_map_server` (one
reader for the whole package) and extrudes every *occupied* cell into a wall ``wall_height`` tall; cells
are merged into few boxes (:func:`merge_cells`), whose union is exactly the occupied cells. Unknown cells
(between the thresholds in ``trinary`` mode, transparent in ``scale`` mode) are free space in MuJoCo (no
geometry) and are kept apart in :attr:`World.unknown`, so that metrics can leave them out. Optional
``sapling_*`` keys (ignored by ROS) carry the name, start pose, tour and rooms; :func:`save_map_server`
writes them.

Clearance checks are conservative on the raster: a point passes when its cell's centre is farther than
``clearance + resolution * sqrt(2)`` from every occupied cell's centre, which guarantees a true distance of
at least ``clearance`` from every occupied cell (:func:`tour_violations`).

The generator (:func:`generate_building`) works in whole cells, so its boxes cover exactly its raster.
Every furniture box is taller than the lidar plane (0.33 m above the floor), so the 2D raster is what the
lidar sees.
"""

from __future__ import annotations

import argparse
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt, label

from rrtcore.grid import OccupancyGridChecker

from . import mapping
from .robot_constants import TUNED_INTEGRATOR, TUNED_TIMESTEP, WORLD_GEOM_GROUP

__all__ = [
    "BUILDING_KINDS",
    "DEFAULT_RESOLUTION",
    "DEFAULT_WALL_HEIGHT",
    "DEFAULT_WORLD_YAML",
    "ROBOT_RADIUS",
    "START_CLEARANCE",
    "TOUR_CLEARANCE",
    "WORLDS",
    "Room",
    "World",
    "WorldEntry",
    "WorldError",
    "WorldFileError",
    "boxes_from_cells",
    "generate_building",
    "generate_default",
    "load_map_server",
    "merge_cells",
    "rasterize_boxes",
    "resolve_world",
    "save_map_server",
    "tour_violations",
    "unreachable_rooms",
    "world_mjcf",
]

DEFAULT_WALL_HEIGHT = 1.0
"""[m] height of the walls extruded from map files and of generated walls."""
DEFAULT_RESOLUTION = 0.05
"""[m/cell] raster resolution of generated buildings."""
TOUR_CLEARANCE = 0.45
"""[m] every tour segment keeps at least this distance from every obstacle."""
START_CLEARANCE = 0.45
"""[m] the start position is at least this far from every obstacle: the 0.5 x 0.4 m base (half diagonal
0.32 m) fits at any yaw with 0.13 m to spare."""
ROBOT_RADIUS = 0.35
"""[m] inflation radius of the connectivity check (the base's half diagonal, 0.32 m, plus a margin)."""
BUILDING_KINDS = ("house", "office")
"""The kinds :func:`generate_building` makes."""
DEFAULT_WORLD_YAML = Path(__file__).with_name("worlds") / "default.yaml"
"""The shipped default world (map_server YAML + PGM), written by ``python -m sim.worlds --write-default``."""

_OCCUPIED_VALUE = 100  # ROS int8 occupancy of an occupied cell
_WALL_LABEL = "wall"


# ------------------------------------------------------------------------------------------------ errors
class WorldError(ValueError):
    """A world cannot be built, loaded or found; the message names the world, file or field and the value."""


class WorldFileError(WorldError, mapping.MapFileError):
    """A map file (YAML or image) cannot be used: also a :class:`sim.mapping.MapFileError`.

    The message starts with the file and the field (``map.yaml: resolution: must be ...``).
    """

    def __init__(self, message: str, *, source: str | Path | None = None, field: str | None = None) -> None:
        mapping.MapFileError.__init__(self, message, source=source, field=field)


# ------------------------------------------------------------------------------------------------ World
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
        labels = tuple(self.labels) if self.labels else (_WALL_LABEL,) * len(boxes)
        if len(labels) != len(boxes):
            raise WorldError(f"world {self.name!r}: {len(labels)} labels for {len(boxes)} boxes")
        ox, oy = (float(v) for v in self.origin)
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
        grid[self.occupied] = _OCCUPIED_VALUE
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
            grid = self.occupied.astype(np.int8) * _OCCUPIED_VALUE
            checker = OccupancyGridChecker(grid, self.resolution, self.origin,
                                           inflation_radius=key + self.resolution * math.sqrt(2.0))
            self._checkers[key] = checker
        return checker

    def describe(self) -> str:
        """One line: name, size, rooms, boxes, tour."""
        w, h = self.size
        rows, cols = self.shape
        furniture = sum(1 for lab in self.labels if lab != _WALL_LABEL)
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


# -------------------------------------------------------------------------------------- boxes <-> cells
def merge_cells(occupied: ArrayLike) -> NDArray[np.int64]:
    """Cover the True cells of a raster with few disjoint rectangles of cells.

    Greedy, rows then runs: each row is cut into maximal runs of True cells; a run extends the rectangle
    that ended on the row below with exactly the same columns, otherwise it starts a new rectangle. The
    rectangles are disjoint and their union is exactly the True cells. Linear in the number of runs.

    Args:
        occupied: (rows, cols) bool.

    Returns:
        (k, 4) int64 rectangles ``(row0, col0, row1, col1)``, half-open: rows ``row0 <= r < row1``.
    """
    occ = np.asarray(occupied, dtype=bool)
    if occ.ndim != 2:
        raise WorldError(f"merge_cells: occupied must be 2D (rows, cols), got shape {occ.shape}")
    padded = np.zeros((occ.shape[0], occ.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = occ
    edges = np.diff(padded, axis=1)  # (rows, cols + 1): +1 where a run starts, -1 one past its end
    start_r, start_c = np.nonzero(edges == 1)  # row-major order, so starts and ends pair up
    _, end_c = np.nonzero(edges == -1)
    rects: list[list[int]] = []
    open_rects: dict[tuple[int, int], int] = {}  # (col0, col1) -> index of the rectangle ending there
    for r, c0, c1 in zip(start_r.tolist(), start_c.tolist(), end_c.tolist(), strict=True):
        idx = open_rects.get((c0, c1))
        if idx is not None and rects[idx][2] == r:
            rects[idx][2] = r + 1
        else:
            open_rects[(c0, c1)] = len(rects)
            rects.append([r, c0, r + 1, c1])
    return np.array(rects, dtype=np.int64).reshape(-1, 4)


def boxes_from_cells(rects: ArrayLike, resolution: float, origin: Sequence[float],
                     height: float) -> NDArray[np.float64]:
    """(k, 6) boxes (centre x, y, z, size sx, sy, sz [m]) standing on the floor, from (k, 4) cell rectangles
    ``(row0, col0, row1, col1)`` (half-open) of a raster with ``resolution`` [m/cell] and ``origin`` (x, y) [m]."""
    r = np.asarray(rects, dtype=np.float64).reshape(-1, 4)
    ox, oy = float(origin[0]), float(origin[1])
    x0, x1 = ox + r[:, 1] * resolution, ox + r[:, 3] * resolution
    y0, y1 = oy + r[:, 0] * resolution, oy + r[:, 2] * resolution
    z = np.full(len(r), 0.5 * height)
    return np.stack([0.5 * (x0 + x1), 0.5 * (y0 + y1), z, x1 - x0, y1 - y0, np.full(len(r), height)], axis=1)


def rasterize_boxes(boxes: ArrayLike, shape: tuple[int, int], resolution: float,
                    origin: Sequence[float]) -> NDArray[np.bool_]:
    """(rows, cols) bool: the cells whose centre lies inside (or on the edge of) some box's x-y footprint.

    ``boxes`` (n, 6) as in :class:`World`; a box aligned to the cell edges covers exactly its cells.
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    out = np.zeros(shape, dtype=bool)
    ox, oy = float(origin[0]), float(origin[1])
    eps = 1e-9
    for cx, cy, _, sx, sy, _ in b.tolist():
        c0 = max(math.ceil((cx - 0.5 * sx - ox) / resolution - 0.5 - eps), 0)
        c1 = min(math.floor((cx + 0.5 * sx - ox) / resolution - 0.5 + eps), shape[1] - 1)
        r0 = max(math.ceil((cy - 0.5 * sy - oy) / resolution - 0.5 - eps), 0)
        r1 = min(math.floor((cy + 0.5 * sy - oy) / resolution - 0.5 + eps), shape[0] - 1)
        if c0 <= c1 and r0 <= r1:
            out[r0:r1 + 1, c0:c1 + 1] = True
    return out


# ------------------------------------------------------------------------------------- clearance checks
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


def _freest_start(occupancy: NDArray[np.bool_], unknown: NDArray[np.bool_], resolution: float,
                  origin: tuple[float, float]) -> tuple[float, float, float]:
    """The centre of the known-free cell farthest from every obstacle and from the raster's edge, yaw 0."""
    padded = np.pad(occupancy, 1, constant_values=True)
    dist = distance_transform_edt(~padded)[1:-1, 1:-1]
    dist[unknown | occupancy] = -1.0
    row, col = np.unravel_index(int(np.argmax(dist)), dist.shape)
    return (origin[0] + (col + 0.5) * resolution, origin[1] + (row + 0.5) * resolution, 0.0)


# --------------------------------------------------------------------------------------- map_server files
def _pairs(values: list[Any], n: int, source: Path, key: str) -> list[tuple[float, ...]]:
    if (not isinstance(values, list) or len(values) % n
            or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) for v in values)):
        raise WorldFileError(f"must be a flat list of numbers, {n} per item, got {values!r}", source=source,
                             field=key)
    return [tuple(float(v) for v in values[i:i + n]) for i in range(0, len(values), n)]


def load_map_server(yaml_path: str | Path) -> World:
    """Read a ROS ``map_server`` map (YAML + PGM/PNG) into a :class:`World` with walls extruded from it.

    The file is read by :func:`sim.mapping.load_map_server` (fields ``image``, ``resolution``, ``origin``,
    ``negate``, ``occupied_thresh``, ``free_thresh`` and ``mode``, default ``trinary``, as ROS does). A cell
    is an obstacle when the map says occupied (value 100); unknown (-1, and raw values above 100) goes to
    :attr:`World.unknown` and, like every other value, is free space. Occupied cells become boxes
    ``sapling_wall_height`` (default 1.0 m) tall through :func:`merge_cells`.

    Optional Sapling keys (ROS ignores them): ``sapling_name``, ``sapling_wall_height`` [m],
    ``sapling_start: [x, y, yaw]``, ``sapling_tour: [x0, y0, x1, y1, ...]``,
    ``sapling_rooms: [xmin, ymin, xmax, ymax, ...]``, ``sapling_room_names: [name, ...]``. A given start
    and tour are checked for clearance (``START_CLEARANCE``, ``TOUR_CLEARANCE``); without a start the
    freest known-free cell is suggested.

    Raises:
        WorldFileError: the YAML or the image cannot be read, a field is missing or invalid, or the start
            or the tour is too close to an obstacle; the message names the file, the field and the value.
    """
    path = Path(yaml_path)
    try:
        grid, res, origin = mapping.load_map_server(path)
        doc = mapping._parse_flat_yaml(path.read_text(encoding="utf-8"), path)
    except mapping.MapFileError as exc:  # re-raised as a WorldError too; names the YAML first
        err = WorldFileError(str(exc) if exc.source in (None, str(path)) else f"{path}: {exc}")
        err.source, err.field = str(path), exc.field
        raise err from None
    occupancy = grid == _OCCUPIED_VALUE
    unknown = (grid < 0) | (grid > _OCCUPIED_VALUE)

    name = doc.get("sapling_name", path.stem)
    if not isinstance(name, str) or not name:
        raise WorldFileError(f"must be a non-empty name, got {name!r}", source=path, field="sapling_name")
    height = doc.get("sapling_wall_height", DEFAULT_WALL_HEIGHT)
    if isinstance(height, bool) or not isinstance(height, int | float) or not 0.0 < height < math.inf:
        raise WorldFileError(f"must be a number > 0 [m], got {height!r}", source=path, field="sapling_wall_height")
    rooms: list[Room] = []
    if "sapling_rooms" in doc:
        rects = _pairs(doc["sapling_rooms"], 4, path, "sapling_rooms")
        names = doc.get("sapling_room_names", [f"room {i}" for i in range(len(rects))])
        if not isinstance(names, list) or len(names) != len(rects):
            raise WorldFileError(f"must list {len(rects)} names, got {names!r}", source=path,
                                 field="sapling_room_names")
        rooms = [Room(str(n), *r) for n, r in zip(names, rects, strict=True)]

    def build(start: tuple[float, float, float], tour: list[tuple[float, ...]]) -> World:
        return World(name=name, boxes=boxes_from_cells(merge_cells(occupancy), res, origin, float(height)),
                     occupied=occupancy, resolution=res, origin=origin, start=start,
                     tour=tuple((t[0], t[1]) for t in tour), rooms=tuple(rooms), unknown=unknown,
                     wall_height=float(height), source=str(path))

    tour = _pairs(doc["sapling_tour"], 2, path, "sapling_tour") if "sapling_tour" in doc else []
    if "sapling_start" in doc:
        starts = _pairs(doc["sapling_start"], 3, path, "sapling_start")
        if len(starts) != 1:
            raise WorldFileError(f"must be [x, y, yaw], got {doc['sapling_start']!r}", source=path,
                                 field="sapling_start")
        start = starts[0]
        world = build((start[0], start[1], start[2]), tour)
        if tour_violations(world, [start[:2]], START_CLEARANCE):
            raise WorldFileError(f"start ({start[0]:g}, {start[1]:g}) is within {START_CLEARANCE:g} m of an "
                                 f"obstacle or off the map", source=path, field="sapling_start")
    else:
        world = build(_freest_start(occupancy, unknown, res, origin), tour)
    problems = tour_violations(world)
    if problems:
        raise WorldFileError(f"{len(problems)} segment(s) too close to obstacles: {problems[0]}", source=path,
                             field="sapling_tour")
    return world


def _num(v: float) -> str:
    return repr(round(float(v), 6) + 0.0)


def save_map_server(world: World, path_stem: str | Path) -> tuple[Path, Path]:
    """Write ``world`` as ``<path_stem>.yaml`` + ``<path_stem>.pgm`` (:func:`sim.mapping.save_map_server`), with
    the ``sapling_*`` keys for its name, wall height, start, tour and rooms appended to the YAML.

    :func:`load_map_server` reads back the same raster, start, tour and rooms; the boxes come back as walls
    ``wall_height`` tall (furniture heights are not stored). Returns (yaml_path, pgm_path).
    """
    yaml_path, pgm_path = mapping.save_map_server(path_stem, world.to_ros_grid(), world.resolution, world.origin)
    lines = [
        "# Sapling keys (ROS map_server ignores them): name, wall height [m], start [x, y, yaw],",
        "# tour [x0, y0, x1, y1, ...] and rooms [xmin, ymin, xmax, ymax, ...] in metres.",
        f"sapling_name: {world.name}",
        f"sapling_wall_height: {_num(world.wall_height)}",
        f"sapling_start: [{', '.join(_num(v) for v in world.start)}]",
    ]
    if world.tour:
        lines.append(f"sapling_tour: [{', '.join(_num(v) for p in world.tour for v in p)}]")
    if world.rooms:
        lines.append(f"sapling_rooms: [{', '.join(_num(v) for r in world.rooms for v in r[1:])}]")
        lines.append(f"sapling_room_names: [{', '.join(r.name for r in world.rooms)}]")
    with yaml_path.open("a", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    return yaml_path, pgm_path


# ----------------------------------------------------------------------------------------- the generator
@dataclass(frozen=True)
class _Params:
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
    def at(cls, res: float) -> _Params:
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
class _Door:
    """A door gap in a wall: for a vertical wall (``vertical``) the wall spans columns ``[f0, f1)`` and the
    gap rows ``[lo, hi)``; for a horizontal wall rows ``[f0, f1)`` and columns ``[lo, hi)``."""

    vertical: bool
    f0: int
    f1: int
    lo: int
    hi: int

    def transposed(self) -> _Door:
        return _Door(not self.vertical, self.f0, self.f1, self.lo, self.hi)

    def points(self, p: _Params) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """(centre, approach on the low side, approach on the high side) [m]."""
        along = 0.5 * (self.lo + self.hi) * p.res
        across = 0.5 * (self.f0 + self.f1) * p.res
        low, high = self.f0 * p.res - p.approach, self.f1 * p.res + p.approach
        if self.vertical:
            return (across, along), (low, along), (high, along)
        return (along, across), (along, low), (along, high)


@dataclass
class _Layout:
    """Walls, rooms and doors in cells; ``walls`` (rows, cols) bool."""

    walls: NDArray[np.bool_]
    rooms: list[tuple[str, int, int, int, int]]  # name, x0, y0, x1, y1 (free interior, half-open)
    doors: list[_Door]
    start_room: int
    start_cell: tuple[float, float] | None = None  # (x, y) in cells; None: the start room's centre
    start_yaw: float = 0.0  # [rad]

    def transposed(self) -> _Layout:
        return _Layout(self.walls.T.copy(), [(n, y0, x0, y1, x1) for n, x0, y0, x1, y1 in self.rooms],
                       [d.transposed() for d in self.doors], self.start_room,
                       None if self.start_cell is None else (self.start_cell[1], self.start_cell[0]),
                       0.5 * math.pi - self.start_yaw)


def _outer_walls(cols: int, rows: int, p: _Params) -> NDArray[np.bool_]:
    walls = np.zeros((rows, cols), dtype=bool)
    t = p.outer
    walls[:t, :] = walls[-t:, :] = True
    walls[:, :t] = walls[:, -t:] = True
    return walls


def _split_candidates(rect: _Rect, vertical: bool, p: _Params) -> list[int]:
    """Positions s of a new wall (cells ``[s, s + wall)`` across the rectangle) leaving both parts at least
    ``min_room`` and keeping ``door_margin`` from the doors on the two sides the wall meets."""
    if vertical:
        lo, hi, blocking = rect.x0 + p.min_room, rect.x1 - p.min_room - p.wall, rect.doors["S"] + rect.doors["N"]
    else:
        lo, hi, blocking = rect.y0 + p.min_room, rect.y1 - p.min_room - p.wall, rect.doors["W"] + rect.doors["E"]
    m = p.door_margin
    return [s for s in range(lo, hi + 1) if all(s + p.wall <= a - m or s >= b + m for a, b in blocking)]


def _split(rect: _Rect, vertical: bool, s: int, door: tuple[int, int], p: _Params) -> tuple[_Rect, _Rect]:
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


def _door_interval(a0: int, a1: int, rng: np.random.Generator, p: _Params) -> tuple[int, int]:
    """A door gap ``[d, d + w)`` inside ``[a0, a1)`` with ``door_margin`` to both ends."""
    w = int(rng.choice(p.door_widths))
    hi = a1 - p.door_margin - w
    while hi < a0 + p.door_margin and w > min(p.door_widths):  # a short wall: take a narrower door
        w = min(p.door_widths)
        hi = a1 - p.door_margin - w
    d = int(rng.integers(a0 + p.door_margin, hi + 1))
    return d, d + w


def _house_layout(cols: int, rows: int, rng: np.random.Generator, p: _Params) -> _Layout:
    """Binary space partition of the interior into rooms; every split wall gets one door, so the rooms
    form a tree joined by doors."""
    walls = _outer_walls(cols, rows, p)
    doors: list[_Door] = []
    leaves: list[_Rect] = []
    stack = [_Rect(p.outer, p.outer, cols - p.outer, rows - p.outer)]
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
            door = _door_interval(rect.y0, rect.y1, rng, p)
            walls[rect.y0:rect.y1, s:s + p.wall] = True
            walls[door[0]:door[1], s:s + p.wall] = False
            doors.append(_Door(True, s, s + p.wall, *door))
        else:
            door = _door_interval(rect.x0, rect.x1, rng, p)
            walls[s:s + p.wall, rect.x0:rect.x1] = True
            walls[s:s + p.wall, door[0]:door[1]] = False
            doors.append(_Door(False, s, s + p.wall, *door))
        a, b = _split(rect, vertical, s, door, p)
        stack.extend((b, a))
    leaves.sort(key=lambda r: (r.y0, r.x0))
    rooms = [(f"room {i}", r.x0, r.y0, r.x1, r.y1) for i, r in enumerate(leaves)]
    areas = [(r.x1 - r.x0) * (r.y1 - r.y0) for r in leaves]
    return _Layout(walls, rooms, doors, start_room=int(np.argmax(areas)))


def _band_widths(length: int, rng: np.random.Generator, p: _Params) -> list[int]:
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


def _office_layout(cols: int, rows: int, rng: np.random.Generator, p: _Params) -> _Layout:
    """A corridor along x with rows of offices on one or both sides, each with one door onto it."""
    walls = _outer_walls(cols, rows, p)
    x0, x1, y0, y1 = p.outer, cols - p.outer, p.outer, rows - p.outer
    two_bands = (y1 - y0) >= 2 * p.min_room + 2 * p.wall + p.corridor
    c0 = y0 + (y1 - y0 - p.corridor) // 2 if two_bands else y0
    c1 = c0 + p.corridor
    bands = [(c1 + p.wall, y1, c1)]  # (band's free rows lo, hi; first row of its corridor wall)
    if two_bands:
        bands.insert(0, (y0, c0 - p.wall, c0 - p.wall))
    rooms: list[tuple[str, int, int, int, int]] = [("corridor", x0, c0, x1, c1)]
    doors: list[_Door] = []
    for b_lo, b_hi, wall_row in bands:
        walls[wall_row:wall_row + p.wall, x0:x1] = True
        x = x0
        for w in _band_widths(x1 - x0, rng, p):
            if x + w < x1:
                walls[b_lo:b_hi, x + w:x + w + p.wall] = True
            d0, d1 = _door_interval(x, x + w, rng, p)
            walls[wall_row:wall_row + p.wall, d0:d1] = False
            doors.append(_Door(False, wall_row, wall_row + p.wall, d0, d1))
            rooms.append((f"office {len(rooms) - 1}", x, b_lo, x + w, b_hi))
            x += w + p.wall
    return _Layout(walls, rooms, doors, start_room=0, start_cell=(x0 + 1.0 / p.res, 0.5 * (c0 + c1)))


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


_FURNITURE: dict[str, tuple[tuple[str, float, float, float, bool], ...]] = {
    # label, length along the wall [m], depth [m], height [m], against a wall (else free-standing)
    "house": (("bed", 2.0, 1.6, 0.5, True), ("sofa", 2.0, 0.9, 0.45, True), ("shelf", 1.2, 0.4, 0.9, True),
              ("cabinet", 0.8, 0.5, 0.9, True), ("table", 1.2, 0.8, 0.75, False)),
    "office": (("desk", 1.4, 0.7, 0.75, True), ("shelf", 1.6, 0.4, 0.9, True), ("cabinet", 0.8, 0.5, 0.9, True),
               ("meeting_table", 2.4, 1.2, 0.75, False)),
}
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


def _place_furniture(layout: _Layout, kind: str, tour: list[tuple[float, float]], rng: np.random.Generator,
                     p: _Params) -> list[tuple[str, int, int, int, int, float]]:
    """Furniture pieces (label, x0, y0, x1, y1 cells, height [m]) against walls or free-standing in the rooms,
    away from the tour, the doors and each other; pieces that do not fit after some tries are skipped."""
    catalogue = _FURNITURE[kind]
    pts = np.asarray(tour, dtype=float)
    seg_a, seg_b = pts[:-1], pts[1:]
    res = p.res
    keepouts = []
    for door in layout.doors:
        side, depth = _DOOR_KEEPOUT
        lo, hi = door.lo * res - side, door.hi * res + side
        f0, f1 = door.f0 * res - depth, door.f1 * res + depth
        keepouts.append((f0, lo, f1, hi) if door.vertical else (lo, f0, hi, f1))
    placed: list[tuple[str, int, int, int, int, float]] = []
    for name, rx0, ry0, rx1, ry1 in layout.rooms:
        if name == "corridor":
            continue
        for _ in range(int(rng.integers(1, 4))):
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
                rect = (x0 * res, y0 * res, x1 * res, y1 * res)
                if any(_rect_gap(rect, k) <= 0.0 for k in keepouts):
                    continue
                if any(_rect_gap(rect, (q[1] * res, q[2] * res, q[3] * res, q[4] * res)) < _FURNITURE_GAP
                       for q in placed):
                    continue
                if len(seg_a) and _segments_rect_distance(seg_a, seg_b, rect).min() < _FURNITURE_TOUR_GAP:
                    continue
                placed.append((label_, x0, y0, x1, y1, height))
                break
    return placed


def generate_building(seed: int | np.random.Generator, kind: str = "house", size: tuple[float, float] = (16.0, 12.0),
                      *, resolution: float = DEFAULT_RESOLUTION, wall_height: float = DEFAULT_WALL_HEIGHT,
                      name: str | None = None) -> World:
    """A seeded procedural building: outer walls, rooms, doors, furniture, a start pose and a tour.

    * ``house``: the interior is split recursively (binary space partition) into rooms of about 12-26 m^2,
      at least 2.6 m on a side; each split wall gets one door, so every room is reachable.
    * ``office``: a 2 m corridor along the longer side with offices 3-5 m wide on one or both sides, each
      with one door onto the corridor.

    Walls are 0.2 m (outer) and 0.1 m (inner) thick and ``wall_height`` tall; doors are 1.2-1.4 m wide and
    at least 0.6 m from the room's corners; furniture (beds, sofas, shelves, cabinets, tables; desks and
    meeting tables in offices) stands against walls or free in the room, at least 0.6 m from the tour and
    clear of the doors. Everything is aligned to the cells, so the boxes cover exactly the raster
    ``[0, w] x [0, h]`` (origin (0, 0)).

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
    p = _Params.at(float(resolution))
    min_side = {"house": 3.0, "office": 5.2}[kind]
    if not (min_side <= min(w_m, h_m) and max(w_m, h_m) <= 200.0):
        raise WorldError(f"generate_building: size {size!r} is out of range for kind {kind!r}: each side must be "
                         f">= {min_side:g} m and <= 200 m")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    cols, rows = round(w_m / p.res), round(h_m / p.res)

    if kind == "house":
        layout = _house_layout(cols, rows, rng, p)
    elif cols >= rows:
        layout = _office_layout(cols, rows, rng, p)
    else:
        layout = _office_layout(rows, cols, rng, p).transposed()

    rooms = [Room(n, x0 * p.res, y0 * p.res, x1 * p.res, y1 * p.res) for n, x0, y0, x1, y1 in layout.rooms]
    room_of = np.full(layout.walls.shape, -1, dtype=np.int64)
    for i, (_, x0, y0, x1, y1) in enumerate(layout.rooms):
        room_of[y0:y1, x0:x1] = i

    def room_at(q: tuple[float, float]) -> int:
        return int(room_of[math.floor(q[1] / p.res), math.floor(q[0] / p.res)])

    links = []
    for door in layout.doors:
        centre, low, high = door.points(p)
        links.append((room_at(low), room_at(high), centre, low, high))
    centres = [r.center for r in rooms]
    if layout.start_cell is None:
        start_xy = centres[layout.start_room]
    else:
        start_xy = (layout.start_cell[0] * p.res, layout.start_cell[1] * p.res)
    tour, visited = _tour(centres, links, layout.start_room, start_xy)
    if len(visited) != len(rooms) or min(min(ln[0], ln[1]) for ln in links or [(0, 0)]) < 0:
        raise WorldError(f"generate_building(seed={seed!r}, kind={kind!r}): internal error, the doors do not "
                         f"join all {len(rooms)} rooms")

    pieces = _place_furniture(layout, kind, tour, rng, p)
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
        labels=(_WALL_LABEL,) * len(wall_boxes) + tuple(q[0] for q in pieces),
        rooms=tuple(rooms),
        wall_height=float(wall_height),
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


# ------------------------------------------------------------------------------------------------- MJCF
_RGBA = {
    _WALL_LABEL: "0.86 0.84 0.80 1",
    "bed": "0.55 0.62 0.78 1",
    "sofa": "0.45 0.55 0.45 1",
    "shelf": "0.55 0.40 0.28 1",
    "cabinet": "0.62 0.50 0.38 1",
    "table": "0.70 0.55 0.38 1",
    "desk": "0.70 0.60 0.45 1",
    "meeting_table": "0.60 0.48 0.35 1",
}
_OTHER_RGBA = "0.6 0.6 0.6 1"


def _f(v: float) -> str:
    return f"{float(v):.6g}"


def world_mjcf(world: World, robot_xml: str | None = None, robot_actuators: str | None = None, *,
               timestep: float = TUNED_TIMESTEP, integrator: str = TUNED_INTEGRATOR) -> str:
    """A MuJoCo MJCF model (radians) of ``world``: a floor, its boxes as static geoms, lights, and optionally
    the robot.

    Every world geom is in geom group ``WORLD_GEOM_GROUP`` (0) with MuJoCo's default contype/conaffinity
    (1/1); boxes are named ``<label>_<index>`` (``wall_0``, ``table_31``, ...) and the floor ``floor``.

    Args:
        world: the world.
        robot_xml: a ``<worldbody>`` fragment (e.g. :func:`sim.robot_model.robot_body_xml`), inserted as is.
        robot_actuators: the contents of an ``<actuator>`` element (e.g.
            :func:`sim.robot_model.robot_actuators_xml`); a fragment that already starts with
            ``<actuator`` (or holds other top-level elements) is inserted unwrapped.
        timestep: [s] the simulation timestep.
        integrator: a MuJoCo integrator name.

    Compile with ``mujoco.MjModel.from_xml_string(world_mjcf(world))``.
    """
    (x0, x1), (y0, y1) = world.bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    hx, hy = 0.5 * (x1 - x0) + 1.0, 0.5 * (y1 - y0) + 1.0
    extent = math.hypot(hx, hy)
    lines = [
        f'<mujoco model="sapling_{world.name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{_f(timestep)}" integrator="{integrator}"/>',
        f'  <statistic center="{_f(cx)} {_f(cy)} 0.5" extent="{_f(extent)}"/>',
        '  <visual><headlight ambient="0.3 0.3 0.3" diffuse="0.4 0.4 0.4"/></visual>',
        "  <asset>",
        '    <texture name="floor_grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.74 0.74 0.72" '
        'width="256" height="256" mark="edge" markrgb="0.6 0.6 0.6"/>',
        '    <material name="floor" texture="floor_grid" texrepeat="1 1" texuniform="true"/>',
        "  </asset>",
        "  <worldbody>",
        f'    <light name="sun" type="directional" pos="{_f(cx)} {_f(cy)} 10" dir="0.3 0.2 -1" '
        'diffuse="0.6 0.6 0.6" castshadow="false"/>',
        f'    <light name="fill" type="directional" pos="{_f(cx)} {_f(cy)} 10" dir="-0.3 -0.2 -1" '
        'diffuse="0.3 0.3 0.3" castshadow="false"/>',
        f'    <geom name="floor" type="plane" pos="{_f(cx)} {_f(cy)} 0" size="{_f(hx)} {_f(hy)} 0.1" '
        f'material="floor" group="{WORLD_GEOM_GROUP}"/>',
    ]
    for i, ((bx, by, bz, sx, sy, sz), lab) in enumerate(zip(world.boxes.tolist(), world.labels, strict=True)):
        lines.append(f'    <geom name="{lab}_{i}" type="box" pos="{_f(bx)} {_f(by)} {_f(bz)}" '
                     f'size="{_f(sx / 2)} {_f(sy / 2)} {_f(sz / 2)}" group="{WORLD_GEOM_GROUP}" '
                     f'rgba="{_RGBA.get(lab, _OTHER_RGBA)}"/>')
    if robot_xml:
        lines.extend("    " + ln for ln in robot_xml.strip().splitlines())
    lines.append("  </worldbody>")
    if robot_actuators and robot_actuators.strip():
        frag = robot_actuators.strip()
        body = frag.splitlines()
        if frag.startswith("<actuator"):
            lines.extend("  " + ln for ln in body)
        else:
            lines.append("  <actuator>")
            lines.extend("    " + ln for ln in body)
            lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------- registry
class WorldEntry(NamedTuple):
    """A registered world: what it is, and how to build it (a call without arguments)."""

    description: str
    build: Callable[[], World]


WORLDS: dict[str, WorldEntry] = {
    "default": WorldEntry("16 x 12 m house shipped as map_server files (sim/worlds/default.yaml + .pgm; "
                          "generate_building(7, 'house', (16, 12)), all boxes 1 m tall)",
                          lambda: load_map_server(DEFAULT_WORLD_YAML)),
    "house": WorldEntry("the default house straight from the generator, with furniture at its own heights",
                        lambda: generate_default("house")),
    "house_small": WorldEntry("10 x 8 m house", lambda: generate_building(3, "house", (10.0, 8.0),
                                                                          name="house_small")),
    "house_large": WorldEntry("24 x 18 m house", lambda: generate_building(5, "house", (24.0, 18.0),
                                                                           name="house_large")),
    "office": WorldEntry("24 x 14 m office: corridor with offices on both sides",
                         lambda: generate_building(11, "office", (24.0, 14.0), name="office")),
}
"""Named worlds; :func:`resolve_world` builds (and caches) them."""


@functools.cache
def _registered(name: str) -> World:
    return WORLDS[name].build()


def resolve_world(name_or_path: str | Path | World) -> World:
    """A world by registry name (``WORLDS``), by map_server YAML path, or a :class:`World` as is.

    Registered worlds are built once and cached (worlds are immutable).

    Raises:
        WorldError: an unknown name (the message lists the registered names), or a file that cannot be
            loaded (:class:`WorldFileError`).
    """
    if isinstance(name_or_path, World):
        return name_or_path
    if isinstance(name_or_path, str) and name_or_path in WORLDS:
        return _registered(name_or_path)
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or text.endswith((".yaml", ".yml")) or "/" in text:
        return load_map_server(text)
    raise WorldError(f"unknown world {text!r}; choose one of: {', '.join(WORLDS)}; or give the path of a ROS "
                     f"map_server .yaml file")


def _main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim.worlds", description="Describe the registered worlds.")
    parser.add_argument("--write-default", action="store_true",
                        help=f"regenerate {DEFAULT_WORLD_YAML} (+ .pgm) with generate_default()")
    args = parser.parse_args(argv)
    if args.write_default:
        paths = save_map_server(generate_default("default"), DEFAULT_WORLD_YAML.with_suffix(""))
        print("wrote", *paths)
    for name, entry in WORLDS.items():
        print(f"{name:12s} {resolve_world(name).describe()}\n{'':12s} {entry.description}")
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
