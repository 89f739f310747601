"""Tree growth events, for animating how a planner's trees grew. Costs nothing when unused."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["EventRecorder", "OnTreeEvent", "TreeEvent"]


class TreeEvent(NamedTuple):
    """One change to a planner tree.

    kind: ``"add"`` (new node ``child`` under ``parent``), ``"rewire"`` (``child`` moved under
    ``parent``), ``"remove"`` (``child`` pruned or invalidated; ``parent`` is -1).
    tree: which tree (0 = start tree, 1 = goal tree for bidirectional planners).
    iteration: the planner iteration at which it happened.
    """

    kind: str
    tree: int
    child: int
    parent: int
    child_point: NDArray[np.float64]
    parent_point: NDArray[np.float64] | None
    iteration: int


OnTreeEvent = Callable[[TreeEvent], None]


class EventRecorder:
    """A callable that keeps every event in order: ``rec = EventRecorder(); plan(..., on_event=rec)``."""

    def __init__(self) -> None:
        self.events: list[TreeEvent] = []

    def __call__(self, event: TreeEvent) -> None:
        self.events.append(event)

    def edges(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """(parent_point, child_point) of every add/rewire event, in order."""
        return [(e.parent_point, e.child_point) for e in self.events if e.parent_point is not None]
