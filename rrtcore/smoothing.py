"""Path smoothing: the report's greedy shortcut ("straighten the curve") and random shortcutting.

Both replace a stretch of the path by one straight segment only when the exact checker says it is
free, so the result never collides; by the triangle inequality it is never longer.

The greedy shortcut itself is :func:`greedy_shortcut_indices`, over indices and a test of which later points a
point joins; :func:`greedy_shortcut` runs it on a path and a checker, the arm planner on task and joint paths
(:mod:`rrtcore.arm.task_planner`) with its own edge tests.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from .collision import CollisionChecker
from .polyline import arc_lengths, point_at
from .result import path_length

__all__ = ["farthest_first", "greedy_shortcut", "greedy_shortcut_indices", "random_shortcut", "smooth_path"]


FirstJoin = Callable[[int, NDArray[np.intp]], int]
"""``first(i, js)``: the position in ``js`` (later indices, farthest first) of the first index that point ``i``
joins by one valid edge, or -1."""


def greedy_shortcut_indices(n: int, first: FirstJoin) -> list[int]:
    """The indices of a path of ``n`` points that the greedy shortcut keeps: from each kept index i, the farthest
    later j > i + 1 it joins (``first(i, [n - 1, ..., i + 2])``), else i + 1. Keeps 0 and n - 1."""
    keep = [0]
    i = 0
    while i < n - 1:
        js = np.arange(n - 1, i + 1, -1)
        p = first(i, js) if js.size else -1
        i = int(js[p]) if p >= 0 else i + 1
        keep.append(i)
    return keep


def farthest_first(joins: Callable[[int, int], bool], deadline: float | None = None) -> FirstJoin:
    """A ``first`` for :func:`greedy_shortcut_indices` that tries ``joins(i, j)`` one j at a time, farthest first
    (for costly tests); none is tried once ``time.perf_counter()`` passes ``deadline``."""

    def first(i: int, js: NDArray[np.intp]) -> int:
        for p, j in enumerate(js.tolist()):
            if deadline is not None and time.perf_counter() > deadline:
                return -1
            if joins(i, j):
                return p
        return -1

    return first


def greedy_shortcut(path: NDArray[np.float64], checker: CollisionChecker) -> NDArray[np.float64]:
    """From each kept waypoint, jump to the farthest later waypoint reachable by a free segment.

    path: (k, d), assumed valid. All candidate segments from a waypoint are checked in one batch.
    """
    if path.shape[0] <= 2:
        return path.copy()

    def first(i: int, js: NDArray[np.intp]) -> int:
        free = checker.segments_free(np.broadcast_to(path[i], (js.size, path.shape[1])), path[js])
        return int(np.argmax(free)) if free.any() else -1

    return path[greedy_shortcut_indices(path.shape[0], first)].copy()


def random_shortcut(path: NDArray[np.float64], checker: CollisionChecker, rng: np.random.Generator,
                    attempts: int = 100) -> NDArray[np.float64]:
    """Try ``attempts`` times to join two random points of the path by a free straight segment.

    The points lie anywhere along the polyline (not only at waypoints), which lets the path cut
    corners that vertex-only shortcutting cannot.
    """
    p = path.copy()
    for _ in range(attempts):
        if p.shape[0] < 3:
            break
        cum = arc_lengths(p)
        s1, s2 = np.sort(rng.random(2) * cum[-1])
        i1, q1 = point_at(p, cum, s1)
        i2, q2 = point_at(p, cum, s2)
        if i1 == i2:
            continue
        if not checker.segment_free(q1, q2):
            continue
        candidate = np.vstack([p[: i1 + 1], q1, q2, p[i2 + 1 :]])
        # drop zero-length steps created when q1/q2 fall on waypoints
        step = np.linalg.norm(np.diff(candidate, axis=0), axis=1)
        candidate = candidate[np.concatenate([[True], step > 1e-12])]
        if path_length(candidate) < path_length(p):
            p = candidate
    return p


def smooth_path(path: NDArray[np.float64], checker: CollisionChecker, rng: np.random.Generator,
                attempts: int = 100) -> NDArray[np.float64]:
    """Greedy shortcut, then random shortcutting, then greedy again: never longer, never colliding."""
    if path.shape[0] <= 2:
        return path.copy()
    p = greedy_shortcut(path, checker)
    p = random_shortcut(p, checker, rng, attempts)
    return greedy_shortcut(p, checker)
