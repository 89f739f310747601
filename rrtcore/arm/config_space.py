"""The arm's joint space as an rrtcore planning space: a :class:`~rrtcore.collision.CollisionChecker` over
configurations q (6,) [rad], so that rrtcore's trees, nearest-neighbour index and planners (RRT-Connect's
:func:`~rrtcore.planners.rrt_connect.join_trees`) plan for the arm.

A configuration is free when it lies within the scene's joint limits and the collision model finds no contact
(:meth:`~rrtcore.arm.collision.ArmCollisionModel.in_collision`: the compiled filter, FCL for the pairs it cannot
clear). A joint-space segment a -> b is checked as the task space checks its joint lines
(:meth:`~rrtcore.arm.task_space.TaskSpace.polyline_collision`): cut into ``edge_steps`` pieces over which no point
of the arm moves more than the resolution, the samples after ``a`` checked in order. Its "first hit" is the
fraction of the last free sample before the first colliding one (0 when the first sample collides), so
everything rrtcore keeps of a blocked segment lies within the checked free stretch.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from .constants import ARM_DOF
from .errors import ArmError
from .task_space import TaskSpace

__all__ = ["JointSpaceChecker"]


class JointSpaceChecker:
    """Configurations and joint-space segments of one :class:`TaskSpace` (its model, limits, resolution and
    edge statistics), in rrtcore's checker protocol. Not thread-safe (the collision model is not)."""

    dim = ARM_DOF

    def __init__(self, space: TaskSpace) -> None:
        if not isinstance(space, TaskSpace):
            raise ArmError(f"JointSpaceChecker needs a TaskSpace; got {type(space).__name__}")
        self.space = space
        self.bounds = np.stack([space.lower, space.upper], axis=1)  # (6, 2) [rad]

    def _within(self, q: NDArray[np.float64]) -> NDArray[np.bool_]:
        return np.all((q >= self.space.lower) & (q <= self.space.upper), axis=-1)

    def point_free(self, p: NDArray[np.float64]) -> bool:
        """Whether q (6,) is within the limits and collision-free."""
        return self.space.config_free(p)

    def points_free(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) :meth:`point_free` of each row of (n, 6)."""
        qs = np.asarray(points, dtype=np.float64).reshape(-1, ARM_DOF)
        out = self._within(qs)
        if out.any():
            out[out] = ~self.space.model.in_collision_batch(qs[out])
        return out

    def segment_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        """The fraction of a -> b up to the last free sample before the first colliding one (a itself is not
        checked: it is a tree node), or ``inf`` when every sample is free."""
        space = self.space
        a = np.asarray(a, dtype=np.float64)
        d = np.asarray(b, dtype=np.float64) - a
        n = max(1, math.ceil(float(np.abs(d) @ space.sweep) / space.resolution))
        qs = a + (np.arange(1, n + 1) / n)[:, None] * d  # (n, 6)
        t0 = time.perf_counter()
        try:
            space.stats.collision_samples += n
            first = space.model.first_collision(qs)
        finally:
            space.stats.collision_s += time.perf_counter() - t0
        return math.inf if first < 0 else first / n

    def segment_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
        """Whether the joint-space segment a -> b is collision-free (a not checked)."""
        return self.segment_first_hit(a, b) > 1.0

    def segments_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n,) :meth:`segment_first_hit` of each segment a[i] -> b[i]."""
        a2, b2 = (np.asarray(x, dtype=np.float64).reshape(-1, ARM_DOF) for x in (a, b))
        return np.array([self.segment_first_hit(x, y) for x, y in zip(a2, b2, strict=True)])

    def segments_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) :meth:`segment_free` of each segment."""
        return self.segments_first_hit(a, b) > 1.0
