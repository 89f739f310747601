"""Doors that close and open: :func:`add_doors` puts one thin box per doorway of a world (``World.doors``) on a
MuJoCo mocap body into its spec; :class:`Doors` keeps a seeded schedule that closes a random subset of them for
random intervals of sim time.

A door is a box across its doorway, jamb to jamb less ``DOOR_GAP`` at each end, ``DOOR_THICKNESS`` thick and as
tall as the world's walls, geom ``door_<i>`` (i: the doorway's index in ``World.doors``) in ``WORLD_GEOM_GROUP``
(the lidar sees a closed door). It touches robot geoms only (the same ``contype``/``conaffinity`` as people,
:mod:`sim.worlds.movers`). Open, it waits ``DOOR_OPEN_Z`` below the floor; closed, it stands in its doorway.

The schedule (:class:`DoorOptions`): ``max(1, round(fraction * doorways))`` doorways drawn at random take part;
each starts open and alternates open for a time drawn from ``open_s`` and closed for a time drawn from
``closed_s``. A door never closes onto anything: while a robot or a person (a disc) is within its doorway grown
by ``clearance``, its closing waits, and its closed time starts when it really closes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrtcore.validate import check_number

from ..errors import MovingObstacleError, check_range
from ..robot.constants import WORLD_GEOM_GROUP
from .movers import MOVER_CONAFFINITY, MOVER_CONTYPE
from .world import Doorway, World

__all__ = [
    "DOOR_CLEARANCE",
    "DOOR_GAP",
    "DOOR_NAME",
    "DOOR_OPEN_Z",
    "DOOR_THICKNESS",
    "DoorOptions",
    "Doors",
    "add_doors",
]

DOOR_THICKNESS = 0.06
"""[m] a door's thickness (inner walls are 0.1 m)."""
DOOR_GAP = 0.01
"""[m] between each end of a door and its jamb."""
DOOR_OPEN_Z = -5.0
"""[m] the height of an open door's body: below the floor, out of every ray and contact."""
DOOR_CLEARANCE = 0.3
"""[m] a door does not close while a robot or a person is within its doorway grown by this much."""
DOOR_NAME = "door_{}"
"""Name of doorway i's mocap body and of its geom."""
_RGBA = (0.45, 0.30, 0.18, 1.0)


def _frame(d: Doorway) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """(centre (2,), unit vector along the doorway (2,), width [m])."""
    a, b = np.array(d[:2], dtype=float), np.array(d[2:], dtype=float)
    width = float(np.linalg.norm(b - a))
    return 0.5 * (a + b), (b - a) / width, width


def add_doors(spec: mujoco.MjSpec, world: World) -> None:
    """Add one open door (a mocap body ``door_<i>`` with a box geom ``door_<i>``) per doorway of ``world`` to
    ``spec``'s world body. Raises MovingObstacleError when the world has no doorways."""
    if not world.doors:
        raise MovingObstacleError(f"world {world.name!r} declares no doorways (World.doors; sapling_doors in a map "
                                  "file): it has no doors to close")
    height = world.wall_height
    for i, d in enumerate(world.doors):
        centre, u, width = _frame(d)
        yaw = math.atan2(u[1], u[0])
        body = spec.worldbody.add_body(name=DOOR_NAME.format(i), mocap=True,
                                       pos=[float(centre[0]), float(centre[1]), DOOR_OPEN_Z],
                                       quat=[math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)])
        body.add_geom(name=DOOR_NAME.format(i), type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[max(0.5 * width - DOOR_GAP, 0.01), 0.5 * DOOR_THICKNESS, 0.5 * height],
                      group=WORLD_GEOM_GROUP, contype=MOVER_CONTYPE, conaffinity=MOVER_CONAFFINITY, rgba=list(_RGBA))


@dataclass(frozen=True)
class DoorOptions:
    """The door schedule (the module docstring). Times [s of sim time].

    Attributes:
        fraction: the share of the doorways that take part, in (0, 1] (at least one does).
        closed_s: (low, high) [s] how long a door stays closed, drawn per closing; low > 0.
        open_s: (low, high) [s] how long it stays open (the first time too), drawn; low > 0.
        clearance: [m] see ``DOOR_CLEARANCE``.
    """

    fraction: float = 1.0 / 3.0
    closed_s: tuple[float, float] = (20.0, 60.0)
    open_s: tuple[float, float] = (30.0, 90.0)
    clearance: float = DOOR_CLEARANCE

    def __post_init__(self) -> None:
        own = "DoorOptions"
        check_number(self.fraction, f"{own}: fraction", low=0.0, high=1.0, strict=True, error=MovingObstacleError)
        check_number(self.clearance, f"{own}: clearance", low=0.0, error=MovingObstacleError)
        for name in ("closed_s", "open_s"):
            value = check_range(own, name, getattr(self, name), 0.0)
            if value[0] <= 0.0:
                raise MovingObstacleError(f"{own}: {name} must be > 0 [s], got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)


class Doors:
    """The doors of ``world`` and their seeded schedule (the module docstring).

    Args:
        world: its doorways are the doors (the model must have them: :func:`add_doors`).
        rng: a seed or a ``numpy.random.Generator``.
        options: :class:`DoorOptions` (None: the defaults).

    Attributes:
        active: indices of the doorways that take part.
        closed: (doorways,) bool, True for the doors closed now.
        version: counts the steps in which a door closed or opened, for publishing on change.
        postponed: closings delayed because something stood in the doorway (counted once per closing).

    Raises:
        MovingObstacleError: a world without doorways, or invalid options.
    """

    def __init__(self, world: World, rng: int | np.random.Generator = 0, options: DoorOptions | None = None) -> None:
        if not world.doors:
            raise MovingObstacleError(f"world {world.name!r} declares no doorways (World.doors; sapling_doors in a "
                                      "map file): it has no doors to close")
        self.options = opt = options if options is not None else DoorOptions()
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.doorways = world.doors
        self.height = world.wall_height
        n = len(world.doors)
        k = max(1, round(opt.fraction * n))
        self.active = tuple(sorted(int(i) for i in self.rng.choice(n, size=k, replace=False)))
        self.closed = np.zeros(n, dtype=bool)
        self.time = 0.0  # [s] sim time the schedule has reached
        self._due = np.full(n, math.inf)  # [s] when each active door changes next
        self._due[list(self.active)] = self.rng.uniform(*opt.open_s, size=k)
        self._waiting = np.zeros(n, dtype=bool)  # a closing is postponed
        self.version = 0
        self.postponed = 0
        frames = [_frame(d) for d in world.doors]
        self._centre = np.array([f[0] for f in frames])  # (n, 2)
        self._along = np.array([f[1] for f in frames])  # (n, 2)
        self._width = np.array([f[2] for f in frames])  # (n,)
        self._ids: tuple[int, NDArray[np.int64]] | None = None
        self._segments: tuple[int, NDArray[np.float64]] = (-1, np.zeros((0, 2, 2)))

    @property
    def next_change(self) -> float:
        """[s of sim time] when the schedule next wants a door to change (a postponed closing: now)."""
        return float(self._due.min())

    def occupied(self, i: int, occupants: NDArray[np.float64]) -> bool:
        """True when a disc of ``occupants`` (k, 3) (x, y, radius [m]) reaches into doorway i grown by
        ``clearance``."""
        if len(occupants) == 0:
            return False
        rel = occupants[:, :2] - self._centre[i]
        u = self._along[i]
        along = np.abs(rel @ u) - (0.5 * self._width[i] + self.options.clearance)
        across = np.abs(rel @ np.array([-u[1], u[0]])) - (0.5 * DOOR_THICKNESS + self.options.clearance)
        gap = np.hypot(np.maximum(along, 0.0), np.maximum(across, 0.0))
        return bool(np.any(gap < occupants[:, 2]))

    def step(self, model: mujoco.MjModel, data: mujoco.MjData, dt: float, occupants: ArrayLike = ()) -> bool:
        """Advance the schedule by ``dt`` [s] and put the doors where it says (``data.mocap_pos``).

        Args:
            occupants: (k, 3) x, y, radius [m] of everything a door must not close onto (robots, people); only
                looked at when a change is due (``next_change``), so a caller may pass () before then.

        Returns:
            True when a door closed or opened.
        """
        self.time += dt
        changed = False
        if self.time < self._due.min():
            if self._ids is None:
                self.place(model, data)
            return changed
        discs = np.asarray(occupants, dtype=float).reshape(-1, 3)
        for i in self.active:
            if self.time < self._due[i]:
                continue
            if self.closed[i]:
                self.closed[i] = False
                self._due[i] = self.time + self.rng.uniform(*self.options.open_s)
                changed = True
            elif self.occupied(i, discs):
                if not self._waiting[i]:
                    self._waiting[i] = True
                    self.postponed += 1
            else:
                self.closed[i] = True
                self._waiting[i] = False
                self._due[i] = self.time + self.rng.uniform(*self.options.closed_s)
                changed = True
        if changed:
            self.version += 1
        if changed or self._ids is None:
            self.place(model, data)
        return changed

    def place(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Put the door bodies where the schedule says (closed: in the doorway, open: ``DOOR_OPEN_Z``).
        Raises MovingObstacleError when the model lacks them (:func:`add_doors`)."""
        if self._ids is None or self._ids[0] != id(model):
            ids = []
            for i in range(len(self.doorways)):
                body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, DOOR_NAME.format(i))
                if body < 0 or model.body_mocapid[body] < 0:
                    raise MovingObstacleError(f"the model has no mocap body {DOOR_NAME.format(i)!r} for doorway {i}: "
                                              "build it with add_doors(spec, world)")
                ids.append(int(model.body_mocapid[body]))
            self._ids = (id(model), np.array(ids, dtype=np.int64))
        mocap = self._ids[1]
        data.mocap_pos[mocap, :2] = self._centre
        data.mocap_pos[mocap, 2] = np.where(self.closed, 0.5 * self.height, DOOR_OPEN_Z)

    def closed_segments(self) -> NDArray[np.float64]:
        """(c, 2, 2) [m] the closed doorways, jamb to jamb (what ``sim/doors`` publishes); read-only."""
        if self._segments[0] != self.version:
            idx = np.flatnonzero(self.closed)
            segs = np.array([[self.doorways[i][:2], self.doorways[i][2:]] for i in idx], dtype=float).reshape(-1, 2, 2)
            segs.setflags(write=False)
            self._segments = (self.version, segs)
        return self._segments[1]
