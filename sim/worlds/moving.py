"""People and doors stepped together: :func:`step_moving_obstacles`, what a simulation of one or several robots
calls once per step (:meth:`sim.simulation.Simulation.step` does, for its one robot)."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .constants import ROBOT_RADIUS
from .doors import Doors
from .movers import Movers

__all__ = ["step_moving_obstacles"]


def step_moving_obstacles(model: mujoco.MjModel, data: mujoco.MjData, dt: float, robot_xy: ArrayLike,
                          movers: Movers | None = None, doors: Doors | None = None,
                          robot_radius: float = ROBOT_RADIUS) -> bool:
    """Advance the doors' schedule and the people by ``dt`` [s] and put their bodies there (``data.mocap_pos``;
    kinematics follow at the next ``mj_step``).

    Doors first: a door due to close waits while a robot (a disc of ``robot_radius`` [m] at each of ``robot_xy``
    (k, 2) [m]) or a person is in its doorway. Then the people: they yield to the robots and neither walk into
    nor plan through the doors closed now. Returns True when a door closed or opened.
    """
    robots = np.asarray(robot_xy, dtype=float).reshape(-1, 2)  # (k, 2) [m]
    changed = False
    if doors is not None:
        discs = np.zeros((0, 3))  # (k, 3) x, y, radius [m]: what a closing door must not hit
        if doors.time + dt >= doors.next_change:  # built only when a door is due
            discs = np.column_stack([robots, np.full(len(robots), robot_radius)])
            if movers is not None:
                discs = np.vstack([discs, np.column_stack([movers.positions, movers.radii])])
        changed = doors.step(model, data, dt, discs)
    if movers is not None:
        movers.step(model, data, dt, robots, doors.closed_segments() if doors is not None else None)
    return changed
