"""Path smoothing: the report's greedy shortcut ("straighten the curve") and random shortcutting.

Both replace a stretch of the path by one straight segment only when the exact checker says it is
free, so the result never collides; by the triangle inequality it is never longer.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .collision import CollisionChecker
from .polyline import arc_lengths, point_at
from .result import path_length

__all__ = ["greedy_shortcut", "random_shortcut", "smooth_path"]


def greedy_shortcut(path: NDArray[np.float64], checker: CollisionChecker) -> NDArray[np.float64]:
    """From each kept waypoint, jump to the farthest later waypoint reachable by a free segment.

    path: (k, d), assumed valid. All candidate segments from a waypoint are checked in one batch.
    """
    k = path.shape[0]
    if k <= 2:
        return path.copy()
    keep = [0]
    i = 0
    while i < k - 1:
        later = path[i + 2 :]
        j = i + 1
        if later.shape[0]:
            free = checker.segments_free(np.broadcast_to(path[i], later.shape), later)
            hits = np.flatnonzero(free)
            if hits.size:
                j = i + 2 + int(hits[-1])
        keep.append(j)
        i = j
    return path[keep].copy()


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
