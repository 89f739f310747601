"""Informed RRT* (Gammell, Srinivasa & Barfoot 2014).

RRT* until the first solution; from then on samples are drawn directly (no rejection from the whole
space) from the prolate hyperspheroid of points that could improve the best solution, whose cost
c_best includes the last leg to the goal point (so the ellipsoid's foci are the start and the goal).
Whenever c_best drops by ``prune_ratio``, subtrees that cannot improve it are pruned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import OptionsError
from ..events import OnTreeEvent
from ..kernels.backend import check_backend
from ..problem import Problem
from ..result import PlanResult
from .base import as_rng, check_fraction, check_positive
from .rrt_star import NEIGHBOUR_RULES, RRTStarOptions, RRTStarSearch

__all__ = ["InformedRRTStarOptions", "plan_informed_rrt_star"]


@dataclass(frozen=True)
class InformedRRTStarOptions:
    """Options of :func:`plan_informed_rrt_star` (as :class:`RRTStarOptions`, plus pruning).

    Defaults to a 2 s time budget and no node budget. prune_ratio: prune when the best cost falls by
    this fraction since the last prune (0 disables pruning). backend, keep_trees: as :class:`RRTStarOptions`.
    """

    step: float | None = None
    goal_bias: float = 0.05
    max_nodes: int | None = None
    time_limit: float | None = 2.0
    max_iter: int = 5_000_000
    neighbours: str = "k_nearest"
    rewire_factor: float = 1.5
    prune_ratio: float = 0.01
    backend: str = "auto"
    keep_trees: bool = False

    def __post_init__(self) -> None:
        check_backend(self.backend)
        check_positive("step", self.step)
        check_fraction("goal_bias", self.goal_bias)
        check_positive("max_nodes", self.max_nodes)
        check_positive("time_limit", self.time_limit)
        check_fraction("prune_ratio", self.prune_ratio)
        if self.neighbours not in NEIGHBOUR_RULES:
            raise OptionsError(f"unknown neighbours rule {self.neighbours!r}; choose one of: "
                               + ", ".join(NEIGHBOUR_RULES))
        if self.max_nodes is None and self.time_limit is None:
            raise OptionsError("informed_rrt_star needs a budget: set max_nodes or time_limit")

    def as_rrt_star(self) -> RRTStarOptions:
        return RRTStarOptions(step=self.step, goal_bias=self.goal_bias, max_nodes=self.max_nodes,
                              time_limit=self.time_limit, max_iter=self.max_iter, neighbours=self.neighbours,
                              rewire_factor=self.rewire_factor, backend=self.backend,
                              keep_trees=self.keep_trees)


class _InformedSearch(RRTStarSearch):
    name = "informed_rrt_star"


def plan_informed_rrt_star(problem: Problem, options: InformedRRTStarOptions | None = None,
                           rng: np.random.Generator | int | None = None,
                           on_event: OnTreeEvent | None = None) -> PlanResult:
    """Plan with Informed RRT*; runs to its budget and returns the best path."""
    options = options or InformedRRTStarOptions()
    search = _InformedSearch(problem, options.as_rrt_star(), as_rng(rng), on_event, informed=True,
                             prune_ratio=options.prune_ratio)
    return search.run()
