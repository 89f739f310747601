"""The typed result every planner returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .tree import Tree

__all__ = ["REPAIR_STAGES", "PlanResult", "path_length"]

#: What can rejoin Dynamic RRT's trees, cheapest first (``PlanResult.repair_stage``).
REPAIR_STAGES = ("edge", "waypoint", "regrowth")


def path_length(path: NDArray[np.float64]) -> float:
    """Sum of segment lengths of a (k, d) polyline; ``inf`` for an empty path."""
    if path.shape[0] == 0:
        return float("inf")
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Outcome of one planner run.

    path: (k, d) from the start to a point within the goal tolerance; (0, d) when unsuccessful.
    time_to_first_s: wall time to the first solution [s], None if none was found.
    elapsed_s: wall time of the whole run [s].
    cost_curve: (t [s], best cost) each time the best solution improved.
    message: why the run ended, in words.
    For ``dynamic_rrt``: ``replan_time_s`` (repair after the change), ``scratch_time_s`` (a fresh plan
    on the changed world), ``final_path`` (valid in the changed world), ``replan_needed``, and
    ``repair_stage``: how the repair rejoined the trees (``"edge"``: one free edge, ``"waypoint"``: one or
    two waypoints, ``"regrowth"``: RRT-Connect iterations; None when the first path survived).
    trees: the search trees as the run left them, only when the options asked for them (``keep_trees``: a
    grid plan keeps them to repair later, :mod:`rrtcore.grid_repair`); empty otherwise, and always for the
    compiled planners, which keep their trees in arrays.
    """

    planner: str
    success: bool
    message: str
    path: NDArray[np.float64]
    time_to_first_s: float | None
    elapsed_s: float
    iterations: int
    nodes: int
    cost_curve: tuple[tuple[float, float], ...] = ()
    smoothed_path: NDArray[np.float64] | None = None
    replan_time_s: float | None = None
    scratch_time_s: float | None = None
    final_path: NDArray[np.float64] | None = None
    replan_needed: bool | None = None
    repair_stage: str | None = None
    extra: dict[str, float] = field(default_factory=dict)
    trees: tuple[Tree, ...] = ()

    @property
    def path_length(self) -> float:
        """Length of ``path`` (``inf`` when unsuccessful)."""
        return path_length(self.path)

    @property
    def smoothed_length(self) -> float | None:
        """Length of ``smoothed_path`` when smoothing ran."""
        return None if self.smoothed_path is None else path_length(self.smoothed_path)

    @property
    def final_length(self) -> float | None:
        """Length of ``final_path`` (dynamic_rrt)."""
        return None if self.final_path is None else path_length(self.final_path)
