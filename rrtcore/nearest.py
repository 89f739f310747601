"""Incremental nearest-neighbour index: a static k-d tree plus a small recent-points buffer.

Points are appended one at a time. Queries look in the scipy ``cKDTree`` built over the first points
and scan (vectorised) only the points added since the last rebuild; the buffer is rebuilt into the
tree once it holds more than ``max(min_buffer, 8 * sqrt(n))`` points, so a query never scans the whole
set (O(log n + sqrt n)) and rebuilding costs O(sqrt(n) log n) amortised per insertion.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["NearestIndex"]


class NearestIndex:
    """Nearest, k-nearest and radius queries over a growing set of points in R^d.

    Indices are insertion order (0, 1, 2, ...), matching the planner's node ids.
    """

    def __init__(self, dim: int, capacity: int = 1024, min_buffer: int = 256) -> None:
        self.dim = dim
        self._pts = np.empty((max(capacity, 16), dim))  # (cap, d)
        self.n = 0
        self._built = 0  # points [0, _built) are in the k-d tree
        self._kd: cKDTree | None = None
        self._min_buffer = min_buffer
        self._limit = min_buffer

    @property
    def points(self) -> NDArray[np.float64]:
        """(n, d) view of the stored points."""
        return self._pts[: self.n]

    def add(self, p: NDArray[np.float64]) -> int:
        """Append a point; returns its index."""
        if self.n == self._pts.shape[0]:
            grown = np.empty((2 * self.n, self.dim))
            grown[: self.n] = self._pts[: self.n]
            self._pts = grown
        self._pts[self.n] = p
        self.n += 1
        if self.n - self._built > self._limit:
            self._rebuild()
        return self.n - 1

    def _rebuild(self) -> None:
        self._kd = cKDTree(self._pts[: self.n].copy(), balanced_tree=False, compact_nodes=False)
        self._built = self.n
        self._limit = max(self._min_buffer, int(8 * math.sqrt(self.n)))

    def nearest(self, q: NDArray[np.float64]) -> tuple[int, float]:
        """Index of the stored point nearest q, and its distance. The index must not be empty.

        The buffer's nearest distance bounds the answer, so the k-d tree is asked for the points
        within that ball (scipy's ball query costs a third of its 1-nearest query per call); the
        buffer is a random-like subset, so that ball holds about n / buffer points.
        """
        best_i, best_d = -1, math.inf
        if self._built < self.n:
            diff = self._pts[self._built : self.n] - q
            d2 = np.einsum("ij,ij->i", diff, diff)
            j = int(d2.argmin())
            best_i, best_d = self._built + j, math.sqrt(d2[j])
        kd = self._kd
        if kd is None:
            return best_i, best_d
        if best_i < 0:
            dist, i = kd.query(q)
            return int(i), float(dist)
        inside = kd.query_ball_point(q, best_d)
        if inside:
            idx = np.asarray(inside, dtype=np.intp)
            diff = self._pts[idx] - q
            d2 = np.einsum("ij,ij->i", diff, diff)
            j = int(d2.argmin())
            if d2[j] < best_d * best_d:
                best_i, best_d = int(idx[j]), math.sqrt(d2[j])
        return best_i, best_d

    def within(self, q: NDArray[np.float64], r: float) -> NDArray[np.intp]:
        """Indices of the stored points within distance r of q (closed ball), unordered."""
        parts = []
        if self._kd is not None:
            parts.append(np.asarray(self._kd.query_ball_point(q, r), dtype=np.intp))
        if self._built < self.n:
            diff = self._pts[self._built : self.n] - q
            d2 = np.einsum("ij,ij->i", diff, diff)
            parts.append(np.flatnonzero(d2 <= r * r) + self._built)
        return np.concatenate(parts) if len(parts) > 1 else (parts[0] if parts else np.empty(0, np.intp))

    def k_nearest(self, q: NDArray[np.float64], k: int) -> NDArray[np.intp]:
        """Indices of the (up to) k stored points nearest q, nearest first."""
        idx, dist = self.k_nearest_unsorted(q, k)
        return idx[np.argsort(dist, kind="stable")]

    def k_nearest_unsorted(self, q: NDArray[np.float64], k: int) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """The (up to) k stored points nearest q, in no particular order: (indices, distances)."""
        k = min(k, self.n)
        cand_i: list[NDArray[np.intp]] = []
        cand_d: list[NDArray[np.float64]] = []
        if self._kd is not None:
            kk = min(k, self._built)
            dist, idx = self._kd.query(q, k=kk)
            cand_i.append(np.atleast_1d(np.asarray(idx, dtype=np.intp)))
            cand_d.append(np.atleast_1d(dist))
        if self._built < self.n:
            diff = self._pts[self._built : self.n] - q
            cand_d.append(np.sqrt(np.einsum("ij,ij->i", diff, diff)))
            cand_i.append(np.arange(self._built, self.n, dtype=np.intp))
        idx = np.concatenate(cand_i)
        dist = np.concatenate(cand_d)
        if idx.size > k:
            part = np.argpartition(dist, k - 1)[:k]
            idx, dist = idx[part], dist[part]
        return idx, dist
