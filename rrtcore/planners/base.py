"""Pieces every planner shares: option checks, the step rule, budgets, rng handling, goal joining."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..collision import CollisionChecker
from ..errors import OptionsError
from ..problem import Problem
from ..validate import check_number

__all__ = ["Budget", "as_rng", "check_fraction", "check_positive", "resolve_step", "steer"]

#: OMPL's default range is this fraction of the space's extent (MAX_MOTION_LENGTH_AS_SPACE_EXTENT_FRACTION).
STEP_FRACTION_OF_EXTENT = 0.2


def check_fraction(name: str, value: float) -> None:
    """Options check: value in [0, 1] (:func:`rrtcore.validate.check_number`)."""
    check_number(value, name, low=0.0, high=1.0)


def check_positive(name: str, value: float | None, *, allow_none: bool = True) -> None:
    """Options check: value > 0 (or None when allowed) (:func:`rrtcore.validate.check_number`)."""
    if value is None and not allow_none:
        raise OptionsError(f"{name} is required")
    check_number(value, name, low=0.0, strict=True, none_ok=allow_none)


def resolve_step(step: float | None, problem: Problem) -> float:
    """The maximum edge length [m]: ``step``, or 0.2 x the extent of the space like OMPL's range."""
    return float(step) if step is not None else STEP_FRACTION_OF_EXTENT * problem.extent


def as_rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    """A Generator from a Generator, a seed, or None (fresh entropy)."""
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def steer(a: NDArray[np.float64], b: NDArray[np.float64], step: float) -> tuple[NDArray[np.float64], float]:
    """The point at most ``step`` from a toward b, and its distance from a."""
    d = b - a
    dist = math.sqrt(float(d @ d))
    if dist <= step:
        return b.copy(), dist
    return a + d * (step / dist), step


@dataclass
class Budget:
    """Iteration and wall-time limits of one run; ``time.perf_counter`` based."""

    max_iter: int
    time_limit: float | None
    t0: float = 0.0

    def start(self) -> Budget:
        self.t0 = time.perf_counter()
        return self

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def out_of_time(self) -> bool:
        return self.time_limit is not None and time.perf_counter() - self.t0 >= self.time_limit

    def reason(self, iterations: int) -> str:
        if iterations >= self.max_iter:
            return f"iteration budget of {self.max_iter} used up"
        return f"time limit of {self.time_limit:g} s reached"


def goal_join(p: NDArray[np.float64], problem: Problem, checker: CollisionChecker, reach: float) -> float | None:
    """If p can finish the path, the length of its last leg to the goal (0 when p is within tolerance
    and the straight leg is blocked); None when p cannot finish. ``reach``: how far a final straight leg
    to the goal may be (the planner's step)."""
    d = float(np.linalg.norm(problem.goal - p))
    if d <= reach and checker.segment_free(p, problem.goal):
        return d
    if d <= problem.goal_tolerance:
        return 0.0
    return None
