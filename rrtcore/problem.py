"""What a planner solves: a checker, bounds, a start and a goal region."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .collision import CollisionChecker
from .errors import SceneError
from .scene import Scene

__all__ = ["Problem"]


@dataclass(frozen=True, eq=False)
class Problem:
    """A single-query planning problem in R^d.

    ``changed_checker``/``added_checker`` describe an optional change of the world after the first
    solution (the world with the added obstacles, and the added obstacles alone), for ``dynamic_rrt``.
    ``sampling_guide`` (k, d): an optional coarse path (e.g. a grid wavefront's) that the planners sample
    around half of the time (:class:`~rrtcore.sampling.GuidedSampler`); None samples uniformly.
    """

    checker: CollisionChecker
    bounds: NDArray[np.float64]  # (d, 2)
    start: NDArray[np.float64]  # (d,)
    goal: NDArray[np.float64]  # (d,)
    goal_tolerance: float = 0.5
    changed_checker: CollisionChecker | None = None
    added_checker: CollisionChecker | None = None
    name: str = "problem"
    sampling_guide: NDArray[np.float64] | None = None

    @property
    def dim(self) -> int:
        """Dimension of the space."""
        return int(self.bounds.shape[0])

    @property
    def extent(self) -> float:
        """Diagonal of the bounds [m] (OMPL's maximum extent)."""
        return float(np.linalg.norm(self.bounds[:, 1] - self.bounds[:, 0]))

    @classmethod
    def from_scene(cls, scene: Scene) -> Problem:
        """The problem a scene poses (with its dynamic change when it has one)."""
        changed = scene.checker(dynamic=True) if scene.has_dynamic else None
        added = scene.dynamic_checker() if scene.has_dynamic else None
        return cls(scene.checker(), scene.bounds, scene.start, scene.goal, scene.goal_tolerance,
                   changed, added, scene.name)

    def validate(self) -> None:
        """Raise :class:`SceneError` if start or goal is not a free point of the space."""
        for what, p in (("start", self.start), ("goal", self.goal)):
            if p.shape != (self.dim,):
                raise SceneError(f"{what} has shape {p.shape}, expected ({self.dim},)", source=self.name)
            if not self.checker.point_free(p):
                raise SceneError(f"{what} {p.tolist()} is outside the bounds or in collision", source=self.name)
