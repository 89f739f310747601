"""Occupancy mapping from 2D laser scans (the mapper service's core) and ROS map_server files.

:mod:`~.mapper` (:class:`OccupancyMapper`, log-odds, a growing grid), its :mod:`~.options` and results, the
grid conventions (:mod:`~.grid`: ROS ``nav_msgs/OccupancyGrid`` int8), :func:`map_accuracy`
(:mod:`~.accuracy`), map_server YAML + PGM/PNG files (:mod:`~.files`, images in :mod:`~.images`) and
``python -m sim.mapping.bench``. The exact beam traversal is rrtcore's (:mod:`rrtcore.traversal`,
:func:`ray_cells`). Errors: :mod:`sim.errors`.
"""

from rrtcore.traversal import ray_cells

from ..errors import MapFileError, MappingError
from .accuracy import map_accuracy
from .files import (
    MAP_SERVER_FREE_THRESH,
    MAP_SERVER_OCCUPIED_THRESH,
    PGM_FREE,
    PGM_OCCUPIED,
    PGM_UNKNOWN,
    load_map_server,
    save_map_server,
)
from .grid import EMPTY_BOX, FREE, OCCUPIED, UNKNOWN, CellBox, MapMetadata
from .mapper import OccupancyMapper
from .options import MapperOptions, UpdateInfo

__all__ = [
    "EMPTY_BOX",
    "FREE",
    "MAP_SERVER_FREE_THRESH",
    "MAP_SERVER_OCCUPIED_THRESH",
    "OCCUPIED",
    "PGM_FREE",
    "PGM_OCCUPIED",
    "PGM_UNKNOWN",
    "UNKNOWN",
    "CellBox",
    "MapFileError",
    "MapMetadata",
    "MapperOptions",
    "MappingError",
    "OccupancyMapper",
    "UpdateInfo",
    "load_map_server",
    "map_accuracy",
    "ray_cells",
    "save_map_server",
]
