"""Arc length along a polyline (k, d): the arc length at each vertex and the point at a given arc length.

Shared by the smoother (random shortcuts between points anywhere on a path), the guided sampler (points
spread along a coarse path) and the base controller's path follower (its carrot and watched stretch).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["arc_lengths", "point_at", "points_at", "project"]


def arc_lengths(path: NDArray[np.float64]) -> NDArray[np.float64]:
    """(k,) arc length from the first vertex to each vertex of ``path`` (k, d); 0 first."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])


def point_at(path: NDArray[np.float64], cum: NDArray[np.float64], s: float) -> tuple[int, NDArray[np.float64]]:
    """The segment index and the point at arc length ``s`` along ``path`` (``cum``: its :func:`arc_lengths`).

    ``s`` is clamped to [0, length]; a one-point path gives (0, that point).
    """
    k = path.shape[0]
    if k < 2:
        return 0, path[0].copy()
    s = min(max(s, 0.0), float(cum[-1]))
    i = min(max(int(np.searchsorted(cum, s, side="right") - 1), 0), k - 2)
    seg = cum[i + 1] - cum[i]
    u = 0.0 if seg <= 0 else (s - cum[i]) / seg
    return i, path[i] + u * (path[i + 1] - path[i])


def points_at(path: NDArray[np.float64], cum: NDArray[np.float64], s: NDArray[np.float64]) -> NDArray[np.float64]:
    """(m, d) points at the arc lengths ``s`` (m,) in [0, length] along ``path`` (k >= 2 vertices)."""
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, path.shape[0] - 2)
    seg = cum[i + 1] - cum[i]
    u = np.where(seg > 0, (s - cum[i]) / np.where(seg > 0, seg, 1.0), 0.0)
    return path[i] + u[:, None] * (path[i + 1] - path[i])


def project(path: NDArray[np.float64], cum: NDArray[np.float64], p: NDArray[np.float64],
            s_max: float = np.inf) -> tuple[float, NDArray[np.float64]]:
    """Arc length and position of the point of ``path`` (k >= 2 vertices) closest to ``p`` among those at most
    ``s_max`` along it."""
    a, b = path[:-1], path[1:]
    d = b - a
    dd = (d * d).sum(axis=1)
    length = np.sqrt(dd)
    t = np.clip(((p - a) * d).sum(axis=1) / np.maximum(dd, 1e-18), 0.0, 1.0)
    t = np.minimum(t, np.clip((s_max - cum[:-1]) / np.maximum(length, 1e-18), 0.0, 1.0))
    q = a + t[:, None] * d
    dist = np.where(cum[:-1] <= s_max, np.linalg.norm(q - p, axis=1), np.inf)
    k = int(np.argmin(dist))
    return float(cum[k] + t[k] * length[k]), q[k]
