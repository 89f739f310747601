"""A holonomic waypoint follower: the simple base controller of the ``tour`` scenario.

Drives straight at the next waypoint with a speed that ramps down near it, turning the heading toward
the direction of travel; pure functions of the pose, so it is tested without any process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..robot.constants import BASE_VELOCITY_LIMITS

__all__ = ["FollowerOptions", "WaypointFollower"]


@dataclass(frozen=True)
class FollowerOptions:
    """tolerance: a waypoint is reached within this distance [m]; speed: cruise speed [m/s];
    slow_radius: start slowing down this far from the final waypoint [m]; k_yaw: heading gain [1/s]."""

    tolerance: float = 0.25
    speed: float = 0.45
    slow_radius: float = 0.8
    k_yaw: float = 2.0

    def __post_init__(self) -> None:
        for name in ("tolerance", "speed", "slow_radius", "k_yaw"):
            if not getattr(self, name) > 0:
                raise ValueError(f"FollowerOptions.{name} must be > 0, got {getattr(self, name)!r}")


class WaypointFollower:
    """Visits ``waypoints`` (n, 2) [m] in order; :meth:`command` gives the body-frame twist for a pose."""

    def __init__(self, waypoints: ArrayLike, options: FollowerOptions | None = None) -> None:
        self.waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)  # (n, 2)
        if self.waypoints.shape[0] == 0:
            raise ValueError("a tour needs at least one waypoint")
        self.options = options or FollowerOptions()
        self.index = 0
        self.distance = 0.0  # path length driven [m]
        self._last: NDArray[np.float64] | None = None

    @property
    def done(self) -> bool:
        return self.index >= self.waypoints.shape[0]

    def command(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """Body-frame (vx, vy, wz) toward the current waypoint; (0, 0, 0) once the tour is done."""
        p = np.array([x, y])
        if self._last is not None:
            self.distance += float(np.linalg.norm(p - self._last))
        self._last = p
        o = self.options
        while not self.done and np.linalg.norm(self.waypoints[self.index] - p) <= o.tolerance:
            self.index += 1
        if self.done:
            return 0.0, 0.0, 0.0
        goal = self.waypoints[self.index]
        delta = goal - p
        dist = float(np.linalg.norm(delta))
        last = self.index == self.waypoints.shape[0] - 1
        speed = min(o.speed, BASE_VELOCITY_LIMITS[0])
        if last:
            speed = min(speed, speed * dist / o.slow_radius + 0.05)
        heading = math.atan2(delta[1], delta[0])
        c, s = math.cos(yaw), math.sin(yaw)
        vx_w, vy_w = speed * delta / max(dist, 1e-9)
        err = math.atan2(math.sin(heading - yaw), math.cos(heading - yaw))
        wz = float(np.clip(o.k_yaw * err, -BASE_VELOCITY_LIMITS[2], BASE_VELOCITY_LIMITS[2]))
        return float(c * vx_w + s * vy_w), float(-s * vx_w + c * vy_w), wz
