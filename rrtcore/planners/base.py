"""Pieces every planner shares: option checks, the step rule, budgets, rng handling, goal joining."""

from __future__ import annotations

import contextlib
import contextvars
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..collision import CollisionChecker
from ..errors import OptionsError
from ..problem import Problem
from ..validate import check_number

__all__ = ["Budget", "PlanningClock", "as_rng", "check_fraction", "check_positive", "cpu_time_budgets", "resolve_step",
           "steer"]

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


@dataclass(frozen=True)
class PlanningClock:
    """What a planner's ``time_limit`` measures. ``cpu``: the CPU time of the planning thread
    (``time.thread_time``), so a loaded machine, which gives the thread fewer cycles, does not shrink the work
    a budget buys; then ``wall_factor`` x the limit of wall time caps it (a planner starved for minutes still
    answers). ``wall`` (the default): wall time, ``time.perf_counter``."""

    kind: str = "wall"
    wall_factor: float = 10.0

    def __post_init__(self) -> None:
        if self.kind not in ("wall", "cpu"):
            raise OptionsError(f"planning clock must be 'wall' or 'cpu', got {self.kind!r}")
        check_positive("wall_factor", self.wall_factor, allow_none=False)


WALL_CLOCK = PlanningClock()
_CLOCK: contextvars.ContextVar[PlanningClock] = contextvars.ContextVar("rrtcore_planning_clock", default=WALL_CLOCK)


@contextlib.contextmanager
def cpu_time_budgets(wall_factor: float = 10.0) -> Iterator[PlanningClock]:
    """Within the block (this thread or task), planners measure ``time_limit`` in the planning thread's CPU
    time, capped at ``wall_factor`` x the limit of wall time (:class:`PlanningClock`)."""
    token = _CLOCK.set(PlanningClock("cpu", wall_factor))
    try:
        yield _CLOCK.get()
    finally:
        _CLOCK.reset(token)


@dataclass
class Budget:
    """Iteration and time limits of one run: wall time (``time.perf_counter``), or, inside
    :func:`cpu_time_budgets`, the planning thread's CPU time with a wall-time cap. ``elapsed`` is wall time."""

    max_iter: int
    time_limit: float | None
    t0: float = 0.0
    cpu0: float = 0.0
    clock: PlanningClock = WALL_CLOCK

    def start(self) -> Budget:
        self.clock = _CLOCK.get()
        self.t0 = time.perf_counter()
        self.cpu0 = time.thread_time()
        return self

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def out_of_time(self) -> bool:
        if self.time_limit is None:
            return False
        wall = time.perf_counter() - self.t0
        if self.clock.kind == "wall":
            return wall >= self.time_limit
        return time.thread_time() - self.cpu0 >= self.time_limit or wall >= self.clock.wall_factor * self.time_limit

    def reason(self, iterations: int) -> str:
        if iterations >= self.max_iter:
            return f"iteration budget of {self.max_iter} used up"
        if self.clock.kind == "cpu":
            return (f"time limit of {self.time_limit:g} s of CPU time reached (or {self.clock.wall_factor:g} x that of "
                    "wall time)")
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
