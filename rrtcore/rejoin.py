"""Join a path planned from where a moving robot was to where the robot is now.

A plan takes time: the robot asks for a path from S while it follows an older path, and keeps driving
until the answer comes, so the new path starts behind it (up to a metre at cruise speed). Pure pursuit
would then cut straight from the robot toward the new path, through whatever lies between (a door jamb:
the new path may lead back the way it came). :func:`rejoin_path` joins the two the safe way: from the
robot back along the stretch of the followed path it has just driven (free: the robot's body was there),
to S, then the new path; and shortcuts the result with the exact checker, so the robot only drives back
as far as it has to.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .collision import CollisionChecker
from .polyline import arc_lengths, project
from .smoothing import greedy_shortcut

__all__ = ["REJOIN_TOLERANCE", "rejoin_path"]

REJOIN_TOLERANCE = 0.05
"""[m] a robot this close to the new path's start needs no join."""


def rejoin_path(robot: ArrayLike, followed: ArrayLike, new_path: ArrayLike, checker: CollisionChecker,
                tolerance: float = REJOIN_TOLERANCE) -> NDArray[np.float64]:
    """The path from ``robot`` (where it is now) that takes it onto ``new_path``, planned from
    ``new_path[0]`` while it kept following ``followed``.

    robot: (2,) or (d,) position; followed: (k, d) the path it was following (k >= 1); new_path: (m, d),
    m >= 1. The result starts at ``robot`` and ends at ``new_path[-1]``: the robot's way back along
    ``followed`` to where it asked (the closest point of ``followed`` to ``new_path[0]`` not beyond the
    robot's own place on it), then ``new_path``, greedily shortcut with ``checker`` (a segment from the
    robot is only taken when the checker says it is free, so a robot inside the inflation zone first goes
    back the way it came). A robot within ``tolerance`` of ``new_path[0]`` gets ``new_path`` unchanged.
    """
    p = np.asarray(robot, dtype=float).reshape(-1)
    old = np.asarray(followed, dtype=float).reshape(-1, p.size)
    new = np.asarray(new_path, dtype=float).reshape(-1, p.size)
    if new.shape[0] == 0:
        raise ValueError("rejoin_path: the new path is empty")
    if float(np.linalg.norm(p - new[0])) <= tolerance:
        return new.copy()
    way = [p]
    if old.shape[0] >= 2:
        cum = arc_lengths(old)
        s_robot, q_robot = project(old, cum, p)
        s_asked, q_asked = project(old, cum, new[0], s_max=s_robot)
        inner = old[1:-1][(cum[1:-1] > s_asked) & (cum[1:-1] < s_robot)]
        way += [q_robot, *inner[::-1], q_asked]
    joined = np.vstack([*way, new])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(joined, axis=0), axis=1) > 1e-9])
    return greedy_shortcut(joined[keep], checker)
