"""Worlds for the simulation, and the front door for everything about them.

* :mod:`~.registry`: :data:`WORLDS`, :func:`resolve_world` (``python -m sim.worlds`` describes them);
* :mod:`~.world`: :class:`World`, :class:`Room`, :class:`Doorway`, :func:`tour_violations`, :func:`unreachable_rooms`;
* :mod:`~.files`: :func:`load_map_server`, :func:`save_map_server` (worlds as ROS map_server files);
* :mod:`~.building` (with :mod:`~.layout`, :mod:`~.floor_plans` and :mod:`~.furniture`): :func:`generate_building`,
  :func:`generate_default` (the procedural generator: houses, offices, a hall, corridors, a campus);
* :mod:`~.mjcf`: :func:`world_spec` (the world in MuJoCo, with the robot), :func:`world_mjcf` (as text);
* :mod:`~.cell_boxes`: :func:`merge_cells`, :func:`boxes_from_cells`, :func:`rasterize_boxes`;
* :mod:`~.tour`: :func:`~.tour.generate_tour` (a tour for a map without one);
* :mod:`~.task_obstacles`: the arm task's obstacles as MuJoCo bodies of the world;
* :mod:`~.movers`: :func:`add_movers`, :class:`Movers` (people walking through the world, yielding to robots);
* :mod:`~.doors`: :func:`add_doors`, :class:`Doors` (doors closing and opening on a seeded schedule);
* :mod:`~.moving`: :func:`step_moving_obstacles` (people and doors stepped together, for any number of robots);
* :mod:`~.constants`: the clearances, heights, kinds and the default world's file (``default.yaml`` here);
* :mod:`sim.errors`: :class:`WorldError`, :class:`WorldFileError`.
"""

from ..errors import WorldError, WorldFileError
from .building import generate_building, generate_default
from .cell_boxes import boxes_from_cells, merge_cells, rasterize_boxes
from .constants import (
    BUILDING_KINDS,
    DEFAULT_RESOLUTION,
    DEFAULT_WALL_HEIGHT,
    DEFAULT_WORLD_YAML,
    ROBOT_RADIUS,
    START_CLEARANCE,
    TOUR_CLEARANCE,
)
from .doors import DoorOptions, Doors, add_doors
from .files import load_map_server, save_map_server
from .mjcf import world_mjcf, world_spec
from .movers import MoverOptions, Movers, add_movers
from .registry import WORLDS, WorldEntry, resolve_world
from .world import Doorway, Room, World, tour_violations, unreachable_rooms

__all__ = [
    "BUILDING_KINDS",
    "DEFAULT_RESOLUTION",
    "DEFAULT_WALL_HEIGHT",
    "DEFAULT_WORLD_YAML",
    "ROBOT_RADIUS",
    "START_CLEARANCE",
    "TOUR_CLEARANCE",
    "WORLDS",
    "DoorOptions",
    "Doors",
    "Doorway",
    "MoverOptions",
    "Movers",
    "Room",
    "World",
    "WorldEntry",
    "WorldError",
    "WorldFileError",
    "add_doors",
    "add_movers",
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
    "world_spec",
]
