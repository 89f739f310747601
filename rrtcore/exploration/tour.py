"""Tour costs: the nearest-neighbour open tour from each candidate through the others (revenue's ``tour`` cost)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "TOUR_MAX_CANDIDATES",
    "nn_tour_length",
    "open_tour_lengths",
]

#: At most this many candidates (the nearest by path cost) are toured; farther ones wait their turn.
TOUR_MAX_CANDIDATES = 40


def open_tour_lengths(first: ArrayLike, pair: ArrayLike) -> NDArray[np.float64]:
    """For each node i: ``first[i]`` plus the length of the nearest-neighbour open tour that starts at i and
    visits every other node (no return), on the symmetric cost matrix ``pair`` (k, k) [m].

    ``first`` (k,) is the cost of getting to each node (the robot's path cost). An unreachable node (inf)
    makes every tour that must visit it inf."""
    d0 = np.asarray(first, dtype=float).reshape(-1)
    d = np.asarray(pair, dtype=float)
    k = d0.shape[0]
    if d.shape != (k, k):
        raise ValueError(f"open_tour_lengths: pair must be ({k}, {k}), got {d.shape}")
    out = d0.copy()
    for i in range(k):
        seen = np.zeros(k, dtype=bool)
        seen[i] = True
        out[i] += nn_tour_length(d[i], d, seen)
    return out


def nn_tour_length(start: NDArray[np.float64], pair: NDArray[np.float64], seen: NDArray[np.bool_]) -> float:
    """Length of the nearest-neighbour open tour from a point with costs ``start`` (k,) to the nodes, through
    every node not ``seen`` (updated in place)."""
    total, row = 0.0, start
    for _ in range(int((~seen).sum())):
        cand = np.where(seen, np.inf, row)
        nxt = int(np.argmin(cand))
        total += float(cand[nxt])
        seen[nxt] = True
        row = pair[nxt]
    return total
