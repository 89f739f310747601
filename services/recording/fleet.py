"""Where each robot of a run is drawn in the Rerun recording: its entity paths and its colour.

One rule, for the keys of ``scope="robot"`` (:mod:`services.bus.keys`: a robot's odometry, scan, joint states,
commands, path, goal, frontiers, ...):

* a **one-robot recording** (``robots`` names at most one robot) draws its robot where it always did:
  ``map/world/robot``, ``map/world/trail``, ``map/world/nav/path``, ``world/robot/arm``, ``commands/base`` ...
  whatever the namespace of the key;
* a **fleet recording** (two robots or more) draws robot ``<name>`` at the same paths with ``robots/<name>/``
  after the view's frame, and its time series under ``fleet/<name>/``::

      map/world/robot            ->  map/world/robots/<name>/robot
      map/world/nav/path         ->  map/world/robots/<name>/nav/path
      world/robot/base           ->  world/robots/<name>/robot/base
      commands/base              ->  fleet/<name>/commands/base
      log/nav/status             ->  log/<name>/nav/status

  every robot of the fleet, the run's own included; a robot the recorder was not told about gets the next
  colour when its first message comes. A fleet recording also has two series of each robot's own:
  ``fleet/<name>/distance_m`` (summed from its odometry) and ``fleet/<name>/nav_state`` (0 idle, 1 following,
  2 reached, 3 blocked).

Everything else (the map, walls, movers, doors, logs, stats, the run's progress) is one for the run and keeps
its path. Colours: :data:`FLEET_COLORS` in the fleet's order; the first robot keeps the one-robot orange.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

from services.bus.keys import ROOT, KeySpec, spec_of, valid_robot_name

__all__ = ["FLEET_COLORS", "MAP_FRAME", "WORLD", "FleetLayout", "RobotLayout", "robot_of"]

FLEET_COLORS: tuple[tuple[int, int, int], ...] = (
    (230, 120, 20),   # orange: the one-robot colour, kept by the first robot
    (0, 114, 178),    # blue
    (0, 158, 115),    # bluish green
    (204, 121, 167),  # reddish purple
    (240, 200, 0),    # yellow
    (86, 180, 233),   # sky blue
    (150, 90, 40),    # brown
    (110, 110, 110),  # grey
)
"""RGB of the robots, in the fleet's order (Okabe-Ito-like: apart for most colour vision); it repeats after 8."""

MAP_FRAME = "map/world"
"""World coordinates [m], +y up, inside the 2D view (this entity flips y for Rerun's y-down 2D space)."""
WORLD = "world"
"""Origin of the 3D view (z up)."""
_UNSAFE = re.compile(r"[^A-Za-z0-9_\-]")


def robot_of(key: str, spec: KeySpec | None = None) -> str | None:
    """The robot name of a per-robot key (``sapling/<name>/sim/odom`` -> ``name``); None for the run's keys.
    ``spec``: the key's registered spec, if the caller has it already."""
    spec = spec if spec is not None else spec_of(key)
    if spec is None or spec.scope != "robot":
        return None
    parts = key.split("/", 2)
    return parts[1] if len(parts) == 3 and parts[0] == ROOT else None


@dataclass(frozen=True)
class RobotLayout:
    """The entity paths and colour of one robot. ``map``/``world``: the bases of its entities in the 2D and 3D
    views (``map/world`` and ``world`` in a one-robot recording); ``series``: the prefix of its time series
    (empty in a one-robot recording); ``log``: where its state lines go."""

    name: str
    index: int
    color: tuple[int, int, int]
    map: str
    world: str
    series: str
    log: str
    in_fleet: bool

    def series_path(self, path: str) -> str:
        """A time series of this robot: ``commands/base`` -> ``fleet/<name>/commands/base`` in a fleet."""
        return f"{self.series}/{path}" if self.series else path

    def label(self, text: str) -> str:
        """A readable series or log label, named for the robot in a fleet."""
        return f"{self.name} {text}" if self.in_fleet else text

    def rgba(self, alpha: int) -> tuple[int, int, int, int]:
        return (*self.color, alpha)


class FleetLayout:
    """The robots of a recording and where each is drawn (see the module docstring for the rule).

    ``robots``: the fleet's names in order (None or one name: a one-robot recording). Raises ValueError for a
    name that cannot be a key chunk."""

    def __init__(self, robots: Iterable[str] | None = None) -> None:
        names = list(dict.fromkeys(robots or ()))
        for name in names:
            if not valid_robot_name(name):
                raise ValueError(f"robot name {name!r} must be letters, digits, '_' or '-'")
        self.names = names
        self.is_fleet = len(names) > 1
        self._robots: dict[str, RobotLayout] = {}
        self._single: RobotLayout | None = None
        for name in names:
            self.robot(name)

    def robot(self, name: str) -> RobotLayout:
        """The layout of robot ``name`` (made the first time: the next colour)."""
        if not self.is_fleet:
            if self._single is None:
                self._single = RobotLayout(self.names[0] if self.names else name, 0, FLEET_COLORS[0], MAP_FRAME,
                                           WORLD, "", "log", in_fleet=False)
            return self._single
        found = self._robots.get(name)
        if found is None:
            index, part = len(self._robots), _UNSAFE.sub("_", name) or "unnamed"  # a key chunk from the bus
            found = self._robots[name] = RobotLayout(
                name, index, FLEET_COLORS[index % len(FLEET_COLORS)], f"{MAP_FRAME}/robots/{part}",
                f"{WORLD}/robots/{part}", f"fleet/{part}", f"log/{part}", in_fleet=True)
        return found

    @property
    def robots(self) -> list[RobotLayout]:
        """Every robot drawn so far (the announced ones first, in order)."""
        if not self.is_fleet:
            return [] if self._single is None else [self._single]
        return list(self._robots.values())
