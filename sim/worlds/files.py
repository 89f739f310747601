"""Worlds as ROS ``map_server`` files: :func:`load_map_server` reads a :class:`sim.worlds.world.World` from a YAML +
image, :func:`save_map_server` writes one.

The YAML + image are read with :func:`sim.mapping.files.load_map_server` (one reader for the whole package) and
every *occupied* cell is extruded into a wall ``wall_height`` tall; cells are merged into few boxes
(:func:`sim.worlds.cell_boxes.merge_cells`), whose union is exactly the occupied cells. Unknown cells (between the
thresholds in ``trinary`` mode, transparent in ``scale`` mode) are free space in MuJoCo (no geometry) and
are kept apart in :attr:`World.unknown`, so that metrics can leave them out. Optional ``sapling_*`` keys
(ignored by ROS) carry the name, start pose, tour and rooms; :func:`save_map_server` writes them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt

from rrtcore.validate import LARGEST_LENGTH_M, check_length

from ..errors import MapFileError, WorldFileError
from ..mapping import files as map_files
from ..mapping.grid import OCCUPIED
from .cell_boxes import boxes_from_cells, merge_cells
from .constants import DEFAULT_WALL_HEIGHT, START_CLEARANCE
from .world import Doorway, Room, World, tour_violations

__all__ = [
    "WorldFileError",
    "load_map_server",
    "save_map_server",
]


def _freest_start(occupancy: NDArray[np.bool_], unknown: NDArray[np.bool_], resolution: float,
                  origin: tuple[float, float]) -> tuple[float, float, float]:
    """The centre of the known-free cell farthest from every obstacle and from the raster's edge, yaw 0."""
    padded = np.pad(occupancy, 1, constant_values=True)
    dist = distance_transform_edt(~padded)[1:-1, 1:-1]
    dist[unknown | occupancy] = -1.0
    row, col = np.unravel_index(int(np.argmax(dist)), dist.shape)
    return (origin[0] + (col + 0.5) * resolution, origin[1] + (row + 0.5) * resolution, 0.0)


def _pairs(values: list[Any], n: int, source: Path, key: str) -> list[tuple[float, ...]]:
    if (not isinstance(values, list) or len(values) % n
            or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
                   or abs(v) > LARGEST_LENGTH_M for v in values)):
        raise WorldFileError(f"must be a flat list of finite numbers of magnitude <= {LARGEST_LENGTH_M:g}, {n} per "
                             f"item, got {values!r}", source=source, field=key)
    return [tuple(float(v) for v in values[i:i + n]) for i in range(0, len(values), n)]


def load_map_server(yaml_path: str | Path) -> World:
    """Read a ROS ``map_server`` map (YAML + PGM/PNG) into a :class:`World` with walls extruded from it.

    The file is read by :func:`sim.mapping.files.load_map_server` (fields ``image``, ``resolution``, ``origin``,
    ``negate``, ``occupied_thresh``, ``free_thresh`` and ``mode``, default ``trinary``, as ROS does). A cell
    is an obstacle when the map says occupied (value 100); unknown (-1, and raw values above 100) goes to
    :attr:`World.unknown` and, like every other value, is free space. Occupied cells become boxes
    ``sapling_wall_height`` (default 1.0 m) tall through :func:`merge_cells`.

    Optional Sapling keys (ROS ignores them): ``sapling_name``, ``sapling_wall_height`` [m],
    ``sapling_start: [x, y, yaw]``, ``sapling_tour: [x0, y0, x1, y1, ...]``,
    ``sapling_rooms: [xmin, ymin, xmax, ymax, ...]``, ``sapling_room_names: [name, ...]``,
    ``sapling_doors: [x0, y0, x1, y1, ...]`` (each doorway as the segment across its opening, jamb to jamb, on
    the wall's centre line, inside the map; :mod:`sim.doors` closes doors there). A given start
    and tour are checked for clearance (``START_CLEARANCE``, ``TOUR_CLEARANCE``); without a start the
    freest known-free cell is suggested.

    Raises:
        WorldFileError: the YAML or the image cannot be read, a field is missing or invalid, or the start
            or the tour is too close to an obstacle; the message names the file, the field and the value.
    """
    path = Path(yaml_path)
    try:
        grid, res, origin = map_files.load_map_server(path)
        doc = map_files.parse_flat_yaml(path.read_text(encoding="utf-8"), path)
    except MapFileError as exc:  # re-raised as a WorldError too; names the YAML first
        err = WorldFileError(str(exc) if exc.source in (None, str(path)) else f"{path}: {exc}")
        err.source, err.field = str(path), exc.field
        raise err from None
    occupancy = grid == OCCUPIED
    unknown = (grid < 0) | (grid > OCCUPIED)

    name = doc.get("sapling_name", path.stem)
    if not isinstance(name, str) or not name:
        raise WorldFileError(f"must be a non-empty name, got {name!r}", source=path, field="sapling_name")
    height = check_length(doc.get("sapling_wall_height", DEFAULT_WALL_HEIGHT), positive=True,
                          error=lambda message: WorldFileError(message, source=path, field="sapling_wall_height"))
    rooms: list[Room] = []
    if "sapling_rooms" in doc:
        rects = _pairs(doc["sapling_rooms"], 4, path, "sapling_rooms")
        names = doc.get("sapling_room_names", [f"room {i}" for i in range(len(rects))])
        if not isinstance(names, list) or len(names) != len(rects):
            raise WorldFileError(f"must list {len(rects)} names, got {names!r}", source=path,
                                 field="sapling_room_names")
        rooms = [Room(str(n), *r) for n, r in zip(names, rects, strict=True)]
    doorways: list[Doorway] = []
    if "sapling_doors" in doc:
        doorways = [Doorway(*d) for d in _pairs(doc["sapling_doors"], 4, path, "sapling_doors")]
        rows, cols = occupancy.shape
        x_max, y_max = origin[0] + cols * res, origin[1] + rows * res
        for i, d in enumerate(doorways):
            if d.width <= 0.0 or not (origin[0] <= min(d.x0, d.x1) and max(d.x0, d.x1) <= x_max
                                      and origin[1] <= min(d.y0, d.y1) and max(d.y0, d.y1) <= y_max):
                raise WorldFileError(f"doorway {i} {tuple(d)} (x0, y0, x1, y1) must have a width > 0 and lie inside "
                                     f"the map [{origin[0]:g}, {x_max:g}] x [{origin[1]:g}, {y_max:g}]",
                                     source=path, field="sapling_doors")

    def build(start: tuple[float, float, float], tour: list[tuple[float, ...]]) -> World:
        return World(name=name, boxes=boxes_from_cells(merge_cells(occupancy), res, origin, float(height)),
                     occupied=occupancy, resolution=res, origin=origin, start=start,
                     tour=tuple((t[0], t[1]) for t in tour), rooms=tuple(rooms), unknown=unknown,
                     wall_height=float(height), doors=tuple(doorways), source=str(path))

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
    """Write ``world`` as ``<path_stem>.yaml`` + ``<path_stem>.pgm`` (:func:`sim.mapping.files.save_map_server`), with
    the ``sapling_*`` keys for its name, wall height, start, tour, rooms and doorways appended to the YAML.

    :func:`load_map_server` reads back the same raster, start, tour, rooms and doorways; the boxes come back as walls
    ``wall_height`` tall (furniture heights are not stored). Returns (yaml_path, pgm_path).
    """
    yaml_path, pgm_path = map_files.save_map_server(path_stem, world.to_ros_grid(), world.resolution, world.origin)
    lines = [
        "# Sapling keys (ROS map_server ignores them): name, wall height [m], start [x, y, yaw],",
        "# tour [x0, y0, x1, y1, ...], rooms [xmin, ymin, xmax, ymax, ...] and doorways [x0, y0, x1, y1, ...]",
        "# (jamb to jamb) in metres.",
        f"sapling_name: {world.name}",
        f"sapling_wall_height: {_num(world.wall_height)}",
        f"sapling_start: [{', '.join(_num(v) for v in world.start)}]",
    ]
    if world.tour:
        lines.append(f"sapling_tour: [{', '.join(_num(v) for p in world.tour for v in p)}]")
    if world.rooms:
        lines.append(f"sapling_rooms: [{', '.join(_num(v) for r in world.rooms for v in r[1:])}]")
        lines.append(f"sapling_room_names: [{', '.join(r.name for r in world.rooms)}]")
    if world.doors:
        lines.append(f"sapling_doors: [{', '.join(_num(v) for d in world.doors for v in d)}]")
    with yaml_path.open("a", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    return yaml_path, pgm_path
