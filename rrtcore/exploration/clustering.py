"""Clusters of frontier points: connected components of the graph linking points closer than a radius."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import OptionsError

__all__ = [
    "cluster_labels",
    "cluster_points",
]

def cluster_labels(p: NDArray[np.float64], radius: float) -> tuple[int, NDArray[np.intp]]:
    """(k, labels (n,)): connected components of the radius graph, numbered by their first point."""
    n = p.shape[0]
    pairs = cKDTree(p).query_pairs(radius, output_type="ndarray")  # (e, 2)
    graph = coo_matrix((np.ones(pairs.shape[0]), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    k, labels = connected_components(graph, directed=False)
    _, first = np.unique(labels, return_index=True)  # first point of each label
    rank = np.empty(k, dtype=np.intp)
    rank[np.argsort(first, kind="stable")] = np.arange(k)
    return k, rank[labels]


def cluster_points(points: ArrayLike, radius: float, representative: str = "mean") -> NDArray[np.float64]:
    """Cluster centres of 2D points: connected components of the graph linking points closer than ``radius``.

    Args:
        points: (n, 2) [m].
        radius: [m], > 0; two points at distance <= radius are in the same cluster (and so, transitively,
            are chains of such points).
        representative: "mean" (the cluster's mean) or "member" (the cluster's point nearest its mean:
            on a curved frontier the mean lies off the frontier, inside known space, the member does not).

    Returns:
        (k, 2) one centre per cluster [m], ordered by each cluster's first point in ``points``.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if isinstance(radius, bool) or not isinstance(radius, int | float) or not radius > 0:
        raise OptionsError(f"cluster_points: radius must be > 0 [m], got {radius!r}")
    if representative not in ("mean", "member"):
        raise OptionsError(f"cluster_points: unknown representative {representative!r}; choose one of: mean, member")
    if p.shape[0] == 0:
        return np.empty((0, 2))
    k, labels = cluster_labels(p, radius)
    counts = np.bincount(labels, minlength=k)
    sums = np.stack([np.bincount(labels, weights=p[:, i], minlength=k) for i in (0, 1)], axis=1)
    means = sums / counts[:, None]  # (k, 2)
    if representative == "mean":
        return means
    d = np.linalg.norm(p - means[labels], axis=1)
    order = np.lexsort((d, labels))  # by label, then by distance to the mean
    first = np.searchsorted(labels[order], np.arange(k))
    return p[order[first]]
