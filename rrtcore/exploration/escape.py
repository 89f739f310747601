"""Escape from a pocket of the inflated map: where a trapped robot should drive, at a smaller inflation."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .cells import as_grid
from .travel import grid_graph, travel_cost, travel_from_mask, traversable_mask

__all__ = [
    "escape_target",
]

def escape_target(grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike, inflation: float,
                  escape_inflation: float, max_share: float = 0.2, depth: float = 0.6,
                  occupied_threshold: int = 50) -> tuple[tuple[float, float], float] | None:
    """Where a robot trapped in a pocket of the inflated map should go, at a smaller inflation, to rejoin
    the rest of it; None when it is not trapped or cannot get out.

    The robot is trapped when the cells it reaches at ``inflation`` (:func:`travel_cost`) are at most
    ``max_share`` of all traversable cells: it drove in through a gap the map, seen more completely since,
    now shows narrower than twice the inflation (a diagonal gap as narrow as one cell is cut by the grid
    graph's no-corner-cutting rule, though the robot fits). The target is a traversable cell of the
    largest other region, ``depth`` [m] farther by path at ``escape_inflation`` than that region's nearest
    cell (so a follower's goal tolerance does not count the robot arrived while it is still in the gap).

    Returns:
        ((x, y) [m] the target cell's centre, its path cost [m] at ``escape_inflation``), or None.
    """
    g = as_grid(grid)
    res = float(resolution)
    org = np.asarray(origin, dtype=float).reshape(2)
    free = traversable_mask(g, res, inflation, occupied_threshold)
    total = int(free.sum())
    if total == 0:
        return None
    here = np.isfinite(travel_from_mask(free, res, org, robot_xy, inflation + 2.0 * res))
    if here.sum() > max_share * total:
        return None
    # the other regions of the traversable grid: the components of travel_cost's graph
    _, src, dst, _ = grid_graph(free, res)
    e_src, e_dst = np.concatenate(src), np.concatenate(dst)
    graph = coo_matrix((np.ones(e_src.size), (e_src, e_dst)), shape=(total, total))
    _, label = connected_components(graph, directed=False)
    cols = free.shape[1]
    label_grid = np.full(free.shape, -1, dtype=np.intp)
    label_grid[free] = label
    mine = np.unique(label_grid[here])  # reached cells are traversable ones
    sizes = np.bincount(label, minlength=int(label.max()) + 1)
    sizes[mine] = 0
    if sizes.max(initial=0) == 0:
        return None
    target_region = label_grid == int(sizes.argmax())
    cost = travel_cost(g, res, org, robot_xy, escape_inflation, occupied_threshold)
    cost = np.where(target_region, cost, np.inf)
    entry = float(cost.min())
    if not np.isfinite(entry):
        return None
    k = int(np.argmin(np.where(cost >= entry + depth, cost, np.inf)))
    if not np.isfinite(cost.flat[k]):  # the region is smaller than the depth: its farthest cell
        k = int(np.argmax(np.where(np.isfinite(cost), cost, -1.0)))
    r, c = divmod(k, cols)
    x, y = org + (np.array([c, r]) + 0.5) * res
    return (float(x), float(y)), float(cost.flat[k])
