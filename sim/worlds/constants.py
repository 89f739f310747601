"""Constants of the worlds: wall height, generator resolution, clearances, the robot's radius for
connectivity, building kinds, the wall label and the shipped default world's file."""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "BASE_INFLATION",
    "BUILDING_KINDS",
    "DEFAULT_RESOLUTION",
    "DEFAULT_WALL_HEIGHT",
    "DEFAULT_WORLD_YAML",
    "ESCAPE_INFLATION",
    "GOAL_SNAP",
    "ROBOT_RADIUS",
    "START_CLEARANCE",
    "TOUR_CLEARANCE",
    "TOUR_SPACING",
    "WALL_LABEL",
]

DEFAULT_WALL_HEIGHT = 1.0
"""[m] height of the walls extruded from map files and of generated walls."""
DEFAULT_RESOLUTION = 0.05
"""[m/cell] raster resolution of generated buildings."""
TOUR_CLEARANCE = 0.45
"""[m] every tour segment keeps at least this distance from every obstacle."""
TOUR_SPACING = 3.0
"""[m] the side of the squares a generated tour puts one waypoint in (:func:`sim.worlds.tour.generate_tour`)."""
START_CLEARANCE = 0.45
"""[m] the start position is at least this far from every obstacle: the 0.5 x 0.4 m base (half diagonal
0.32 m) fits at any yaw with 0.13 m to spare."""
ROBOT_RADIUS = 0.35
"""[m] inflation radius of the connectivity check (the base's half diagonal, 0.32 m, plus a margin)."""
BASE_INFLATION = 0.45
"""[m] inflation of the base planners, assigner and coverage meter: the half diagonal (0.32 m) plus 0.13 m for
cell discretisation (a wall surface lies up to half a cell inside an occupied cell's centre), tracking error and
the box's corners sweeping as it turns. At 0.35 m a shortcut path grazing the inflation touched walls."""
ESCAPE_INFLATION = 0.44
"""[m] the inflation of an escape: a robot trapped in a pocket of the map inflated by BASE_INFLATION (it drove
in through a gap the map now shows a centimetre or two narrower than twice that; on the grid such a gap can
be a one-cell diagonal the grid graph cannot pass) plans its way out at this inflation, to the rest of the
map, and explores on from there. At 0.40 an escape path grazed a table whose top the lidar does not see."""
GOAL_SNAP = 1.0
"""[m] how far the global planner may move a goal that the latest map puts inside the inflation or walls off
(to the nearest cell the robot can reach); the explorer asks for no plan it sees no such cell for."""
BUILDING_KINDS = ("house", "office", "hall", "corridors", "campus")
"""The kinds :func:`sim.worlds.building.generate_building` makes."""
DEFAULT_WORLD_YAML = Path(__file__).with_name("default.yaml")
"""The shipped default world (map_server YAML + PGM), written by ``python -m sim.worlds --write-default``."""
WALL_LABEL = "wall"
"""The label of wall boxes (:attr:`sim.worlds.world.World.labels`); every other label is furniture."""
