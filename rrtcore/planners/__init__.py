"""The planner registry: every planner by name, with its options class and plan function."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import OptionsError, PlannerError
from ..events import OnTreeEvent
from ..problem import Problem
from ..result import PlanResult
from .bit_star import BITStarOptions, plan_bit_star
from .dynamic_rrt import DynamicRRTOptions, plan_dynamic_rrt
from .informed_rrt_star import InformedRRTStarOptions, plan_informed_rrt_star
from .rrt import RRTOptions, plan_rrt
from .rrt_connect import RRTConnectOptions, plan_rrt_connect
from .rrt_star import RRTStarOptions, plan_rrt_star

__all__ = [
    "PLANNERS",
    "BITStarOptions",
    "DynamicRRTOptions",
    "InformedRRTStarOptions",
    "PlannerSpec",
    "RRTConnectOptions",
    "RRTOptions",
    "RRTStarOptions",
    "get_planner",
    "plan",
    "plan_bit_star",
    "plan_dynamic_rrt",
    "plan_informed_rrt_star",
    "plan_rrt",
    "plan_rrt_connect",
    "plan_rrt_star",
]


@dataclass(frozen=True)
class PlannerSpec:
    """A registered planner: its plan function, options class, and whether it optimises (anytime)."""

    name: str
    plan: Callable[..., PlanResult]
    options: type
    optimising: bool
    summary: str

    def make_options(self, **values: Any) -> Any:
        """Options from keyword values; unknown names get an error listing the valid ones."""
        fields = {f.name for f in dataclasses.fields(self.options)}
        unknown = sorted(set(values) - fields)
        if unknown:
            raise OptionsError(f"{self.name} has no option(s) {', '.join(unknown)}; its options: "
                               + ", ".join(sorted(fields)))
        return self.options(**values)


PLANNERS: dict[str, PlannerSpec] = {
    spec.name: spec
    for spec in (
        PlannerSpec("rrt", plan_rrt, RRTOptions, False, "goal-biased RRT (P = 0: classic)"),
        PlannerSpec("rrt_connect", plan_rrt_connect, RRTConnectOptions, False, "bidirectional RRT-Connect"),
        PlannerSpec("rrt_star", plan_rrt_star, RRTStarOptions, True, "RRT*, anytime, node or time budget"),
        PlannerSpec("informed_rrt_star", plan_informed_rrt_star, InformedRRTStarOptions, True,
                    "Informed RRT*: ellipsoid sampling and pruning after the first solution"),
        PlannerSpec("dynamic_rrt", plan_dynamic_rrt, DynamicRRTOptions, False,
                    "RRT that repairs its tree when obstacles appear"),
        PlannerSpec("bit_star", plan_bit_star, BITStarOptions, True,
                    "BIT*: batches of informed samples searched in order of estimated cost (compiled)"),
    )
}


def get_planner(name: str) -> PlannerSpec:
    """The registered planner called ``name``; the error lists every valid name."""
    try:
        return PLANNERS[name]
    except KeyError:
        raise PlannerError(f"unknown planner {name!r}; choose one of: {', '.join(PLANNERS)}") from None


def plan(problem: Problem, planner: str, rng: np.random.Generator | int | None = None,
         on_event: OnTreeEvent | None = None, **options: Any) -> PlanResult:
    """Plan with the planner called ``planner``; keyword arguments are its options."""
    spec = get_planner(planner)
    return spec.plan(problem, spec.make_options(**options), rng, on_event)
