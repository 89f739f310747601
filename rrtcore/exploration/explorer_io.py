"""What the explorer's goal lifecycle (:class:`~rrtcore.exploration.explorer.Explorer`) asks of the world around
it: the latest map, plans, the base controller and a log, behind one small interface (:class:`ExplorerPort`).

A plan is a request the explorer issues (:class:`PlanRequest`) and a reply it is handed (:class:`PlanReply`):
at once, when the port answers ``request_plan`` itself, or on a later cycle
(:meth:`~rrtcore.exploration.explorer.Explorer.plan_replied`), when the port returns None and asks in the
background. The explorer service answers at once over the bus; a test answers from a function.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["ExplorerPort", "MapSnapshot", "NavStatus", "PlanReply", "PlanRequest", "StampedMap"]

MapSnapshot = tuple[NDArray[np.integer], float, tuple[float, float]]
"""A map: (grid (rows, cols) ROS occupancy, resolution [m/cell], origin (x, y) [m])."""
StampedMap = tuple[MapSnapshot, int]
"""A map and the stamp [ns of sim time] of the message that made it."""


@dataclass(frozen=True)
class NavStatus:
    """The base controller's state for the path it follows: ``state`` ("idle", "following", "reached",
    "blocked"), ``path_seq`` (that path's sequence number, as :meth:`ExplorerPort.send_path` returned it) and
    ``reason`` (why, e.g. where the obstacle that blocks it is)."""

    state: str = "idle"
    path_seq: int = 0
    reason: str = ""


@dataclass(frozen=True)
class PlanRequest:
    """A path the explorer asks for: from ``start`` to ``goal`` (x, y) [m] on the map stamped ``map_stamp_ns``
    (the one it judged the goal on), at ``inflation`` [m] (0: the planner's own). ``id`` matches the reply.
    ``repair``: the controller found the current path blocked; the planner may repair its latest plan to this goal
    (Dynamic RRT) instead of planning afresh."""

    id: int
    start: tuple[float, float]
    goal: tuple[float, float]
    map_stamp_ns: int
    inflation: float = 0.0
    repair: bool = False


@dataclass(frozen=True)
class PlanReply:
    """The answer to the request ``request_id``: ``path`` (k, 2) or (k, 3) [m] and its ``length`` [m], or, when
    the planner refused, an empty path and ``error`` (why, in words)."""

    request_id: int
    path: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 2)))
    length: float = 0.0
    error: str | None = None

    @property
    def ok(self) -> bool:
        """Whether there is a path."""
        return self.error is None


class ExplorerPort(Protocol):
    """The explorer's surroundings. Every method is called from the thread that runs the cycles."""

    def latest_map(self) -> StampedMap | None:
        """The newest map and its stamp, or None before the first one."""
        ...

    def request_plan(self, request: PlanRequest) -> PlanReply | None:
        """Ask for a path: the reply, or None when it comes later (through ``Explorer.plan_replied``)."""
        ...

    def send_path(self, points: NDArray[np.float64]) -> int:
        """Hand the base controller a path (k, 2) [m] to follow; its sequence number, which the controller's
        status repeats (``path_seq``)."""
        ...

    def publish_goal(self, goal: tuple[float, float]) -> None:
        """Say which goal [m] the robot now drives to."""
        ...

    def publish_clusters(self, centres: NDArray[np.float64], gains: NDArray[np.float64]) -> None:
        """Show the filtered cluster centres (k, 2) [m] with their gains (k,) [m^2]."""
        ...

    def info(self, text: str) -> None:
        """Log what was decided and why."""
        ...

    def warn(self, text: str) -> None:
        """Log a problem."""
        ...
