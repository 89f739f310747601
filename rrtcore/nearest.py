"""Incremental nearest-neighbour index: a static k-d tree plus a small recent-points buffer.

Points are appended one at a time. Queries look in the scipy ``cKDTree`` built over the first points
and scan (vectorised) only the points added since the last rebuild; the buffer is rebuilt into the
tree once it holds more than ``max(min_buffer, 8 * sqrt(n))`` points, so a query never scans the whole
set (O(log n + sqrt n)) and rebuilding costs O(sqrt(n) log n) amortised per insertion.

Points can be removed (:meth:`NearestIndex.remove`): the next query rebuilds the k-d tree over the
points that are left, so a tree that lost most of its nodes (Dynamic RRT's invalidation, informed
RRT*'s pruning) is searched at the cost of its living nodes, and no query returns a removed point.
A rebuild over at most ``SCAN_MAX`` points keeps them for a vectorised scan instead (building and
asking a k-d tree costs far more than scanning a few hundred points).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["NearestIndex"]


#: Up to this many points, a rebuild keeps them for a vectorised scan instead of a k-d tree: after a
#: removal a small tree was searched at ~90 us (cKDTree build 46 us + one query 43 us) against ~6 us.
SCAN_MAX = 256


class _LinearScan:
    """The three ``cKDTree`` queries :class:`NearestIndex` asks, by one vectorised scan of a few points."""

    def __init__(self, pts: NDArray[np.float64]) -> None:
        self._cols = [pts[:, k].copy() for k in range(pts.shape[1])]  # per axis: numpy sums columns fastest

    def _d2(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        return sum((c - v) ** 2 for c, v in zip(self._cols, q.tolist(), strict=True))

    def query(self, q: NDArray[np.float64],
              k: int = 1) -> tuple[float, int] | tuple[NDArray[np.float64], NDArray[np.intp]]:
        """(distance, index) of the nearest point, or for k > 1 the k nearest, nearest first."""
        d2 = self._d2(q)
        if k == 1:
            i = int(d2.argmin())
            return math.sqrt(d2[i]), i
        idx = np.argsort(d2, kind="stable")[:k]
        return np.sqrt(d2[idx]), idx

    def query_ball_point(self, q: NDArray[np.float64], r: float) -> list[int]:
        return np.flatnonzero(self._d2(q) <= r * r).tolist()


def _index(pts: NDArray[np.float64]) -> cKDTree | _LinearScan:
    """A k-d tree over ``pts``, or a linear scan when there are at most ``SCAN_MAX`` of them."""
    if pts.shape[0] <= SCAN_MAX:
        return _LinearScan(pts)
    return cKDTree(pts, balanced_tree=False, compact_nodes=False)


class NearestIndex:
    """Nearest, k-nearest and radius queries over a growing set of points in R^d.

    Indices are insertion order (0, 1, 2, ...), matching the planner's node ids.
    """

    def __init__(self, dim: int, capacity: int = 1024, min_buffer: int = 256) -> None:
        self.dim = dim
        self._pts = np.empty((max(capacity, 16), dim))  # (cap, d)
        self.n = 0
        self._built = 0  # points [0, _built) are in the k-d tree
        self._kd: cKDTree | _LinearScan | None = None
        self._kd_ids: NDArray[np.intp] | None = None  # k-d tree row -> point index (None: identity)
        self._gone = np.zeros(self._pts.shape[0], dtype=bool)
        self._dirty = False  # points were removed since the last rebuild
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
            self._gone = np.concatenate([self._gone, np.zeros(self.n, dtype=bool)])
        self._pts[self.n] = p
        self.n += 1
        if self.n - self._built > self._limit:
            self._rebuild()
        return self.n - 1

    def remove(self, ids: list[int] | NDArray[np.intp]) -> None:
        """Remove points by index (the indices of the others do not change); the next query rebuilds."""
        self._gone[np.asarray(ids, dtype=np.intp)] = True
        self._dirty = True

    def _rebuild(self) -> None:
        n = self.n
        self._built = n
        self._dirty = False
        self._limit = max(self._min_buffer, int(8 * math.sqrt(n)))
        if not self._gone[:n].any():
            self._kd_ids = None
            self._kd = _index(self._pts[:n].copy())
            return
        keep = np.flatnonzero(~self._gone[:n])
        self._kd_ids = keep
        self._kd = _index(self._pts[keep]) if keep.size else None

    def nearest(self, q: NDArray[np.float64]) -> tuple[int, float]:
        """Index of the stored point nearest q, and its distance. The index must not be empty.

        The buffer's nearest distance bounds the answer, so the k-d tree is asked for the points
        within that ball (scipy's ball query costs a third of its 1-nearest query per call); the
        buffer is a random-like subset, so that ball holds about n / buffer points.
        """
        if self._dirty:
            self._rebuild()
        best_i, best_d = -1, math.inf
        if self._built < self.n:
            diff = self._pts[self._built : self.n] - q
            d2 = np.einsum("ij,ij->i", diff, diff)
            j = int(d2.argmin())
            best_i, best_d = self._built + j, math.sqrt(d2[j])
        kd = self._kd
        if kd is None:
            return best_i, best_d
        ids = self._kd_ids
        if best_i < 0 or type(kd) is _LinearScan:  # a scan answers directly, cheaper than a ball query
            dist, i = kd.query(q)
            if dist < best_d or best_i < 0:
                return (int(i) if ids is None else int(ids[i])), float(dist)
            return best_i, best_d
        inside = kd.query_ball_point(q, best_d)
        if inside:
            idx = np.asarray(inside, dtype=np.intp)
            if ids is not None:
                idx = ids[idx]
            diff = self._pts[idx] - q
            d2 = np.einsum("ij,ij->i", diff, diff)
            j = int(d2.argmin())
            if d2[j] < best_d * best_d:
                best_i, best_d = int(idx[j]), math.sqrt(d2[j])
        return best_i, best_d

    def within(self, q: NDArray[np.float64], r: float) -> NDArray[np.intp]:
        """Indices of the stored points within distance r of q (closed ball), unordered."""
        if self._dirty:
            self._rebuild()
        parts = []
        if self._kd is not None:
            idx = np.asarray(self._kd.query_ball_point(q, r), dtype=np.intp)
            parts.append(idx if self._kd_ids is None else self._kd_ids[idx])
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
        if self._dirty:
            self._rebuild()
        if k <= 0:
            return np.empty(0, np.intp), np.empty(0)
        cand_i: list[NDArray[np.intp]] = []
        cand_d: list[NDArray[np.float64]] = []
        if self._kd is not None:
            ids = self._kd_ids
            kk = min(k, self._built if ids is None else ids.size)
            dist, idx = self._kd.query(q, k=kk)
            idx = np.atleast_1d(np.asarray(idx, dtype=np.intp))
            cand_i.append(idx if ids is None else ids[idx])
            cand_d.append(np.atleast_1d(dist))
        if self._built < self.n:
            diff = self._pts[self._built : self.n] - q
            cand_d.append(np.sqrt(np.einsum("ij,ij->i", diff, diff)))
            cand_i.append(np.arange(self._built, self.n, dtype=np.intp))
        if not cand_i:
            return np.empty(0, np.intp), np.empty(0)
        idx = np.concatenate(cand_i)
        dist = np.concatenate(cand_d)
        if idx.size > k:
            part = np.argpartition(dist, k - 1)[:k]
            idx, dist = idx[part], dist[part]
        return idx, dist
