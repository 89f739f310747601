"""Travel cost over the inflated occupancy grid: where the robot may be, and the path cost [m] from it to every
cell (one Dijkstra pass over the 8-connected grid graph, no corner cutting).

``backend`` (``"auto"``, ``"compiled"``, ``"reference"``; auto follows :data:`rrtcore.kernels.ENV_VAR`): the
reference is scipy (a distance transform for the inflation, ``csgraph.dijkstra`` on a graph built from the
grid); the compiled one (:mod:`rrtcore.kernels.exploration`) stamps the squared distances near the obstacles and
runs Dijkstra's heap on the grid itself. Same masks and the same path costs bit for bit (tests compare them).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..errors import OptionsError
from ..grid import _INFLATION_RTOL, OccupancyGridChecker
from ..kernels.backend import use_compiled
from .cells import RTOL, as_grid, cell_centres, cells_inside, point_cells

__all__ = [
    "clear_masks",
    "grid_graph",
    "pairwise_travel",
    "reachable_within",
    "travel_cost",
    "travel_from_mask",
    "traversable_mask",
]

_SQRT2 = math.sqrt(2.0)


def _scipy_distance_rule(resolution: float, radius: float, k: int) -> int | None:
    """The largest squared distance [cells^2] up to k * k that scipy's distance transform (``sqrt((dr * res)**2 +
    (dc * res)**2)``, for the nearest cell's row and column offsets) puts within ``radius`` (the grid checker's
    inflation test, with its tolerance), or None when the offsets of one squared distance fall on both sides."""
    limit = radius * (1.0 + _INFLATION_RTOL)
    d = np.arange(k + 1, dtype=float) * resolution
    dist = np.sqrt(d[:, None] * d[:, None] + d[None, :] * d[None, :])  # (k+1, k+1): scipy's formula
    d2 = np.arange(k + 1)[:, None] ** 2 + np.arange(k + 1)[None, :] ** 2
    inside = dist <= limit
    mine = d2 <= k * k
    lo = d2[mine & ~inside].min(initial=k * k + 1)  # the nearest offset outside the radius
    hi = d2[mine & inside].max(initial=-1)  # the farthest inside
    return int(hi) if hi < lo else None


def clear_masks(grid: ArrayLike, resolution: float, radii: tuple[float, ...], occupied_threshold: int = 50,
                backend: str = "auto") -> tuple[NDArray[np.bool_], ...]:
    """For each radius [m]: (rows, cols) True where a cell's centre is farther than it from every occupied cell
    centre (:meth:`~rrtcore.grid.OccupancyGridChecker.clear_of`'s rule; radius 0: the cell is not occupied).
    ``traversable_mask`` is the first of them for the inflation, less the unknown cells."""
    g = as_grid(grid)
    if not use_compiled(backend):
        checker = OccupancyGridChecker(g, resolution, (0.0, 0.0), occupied_threshold=occupied_threshold)
        return tuple(checker.clear_of(r) for r in radii)
    from ..kernels.exploration import capped_sq_distance

    res = float(resolution)
    if not (math.isfinite(res) and res > 0.0):
        raise OptionsError(f"clear_masks: resolution must be a finite number > 0 [m/cell], got {resolution!r}")
    occupied = g >= occupied_threshold
    big = [r for r in radii if r > 0.0]
    k = max((math.floor(r * (1.0 + _INFLATION_RTOL) / res) + 1 for r in big), default=0)
    rules = {r: _scipy_distance_rule(res, r, k) for r in big}
    if any(t is None for t in rules.values()):  # a radius on the edge of float rounding: the reference decides
        return clear_masks(g, res, radii, occupied_threshold, "reference")
    d2 = np.empty(g.size, dtype=np.int64)
    if big:
        capped_sq_distance(np.ascontiguousarray(occupied).reshape(-1).view(np.uint8), g.shape[0], g.shape[1], k, d2)
    d2 = d2.reshape(g.shape)
    return tuple((d2 > rules[r]) if r > 0.0 else ~occupied for r in radii)


def traversable_mask(grid: ArrayLike, resolution: float, inflation: float,
                     occupied_threshold: int = 50) -> NDArray[np.bool_]:
    """(rows, cols) True where the robot's centre may be: known free, farther than ``inflation`` [m] from
    every occupied cell centre (exactly :class:`~rrtcore.grid.OccupancyGridChecker`'s unblocked cells)."""
    checker = OccupancyGridChecker(as_grid(grid), resolution, (0.0, 0.0), inflation_radius=inflation,
                                   occupied_threshold=occupied_threshold)
    return ~checker.blocked


def grid_graph(free: NDArray[np.bool_], resolution: float) -> tuple[NDArray[np.intp], list[NDArray[np.intp]],
                                                                     list[NDArray[np.intp]], list[NDArray[np.float64]]]:
    """The traversable cells as an undirected graph: (node id per cell, -1 off the graph; edge sources,
    destinations and lengths [m] as lists of arrays). 8-connected; a diagonal step needs both cells beside
    it traversable (no corner cutting)."""
    rows, cols = free.shape
    ids = np.full(free.shape, -1, dtype=np.intp)
    ids[free] = np.arange(int(free.sum()))
    src, dst, w = [], [], []
    # (drow, dcol, length): right, up, and the two upward diagonals; undirected, so these cover all 8
    for dr, dc, length in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, _SQRT2), (1, -1, _SQRT2)):
        r0, c0 = max(0, -dr), max(0, -dc)  # a = cells whose neighbour (row + dr, col + dc) is on the grid
        a_sl = (slice(r0, rows - max(0, dr)), slice(c0, cols - max(0, dc)))
        b_sl = (slice(r0 + dr, rows - max(0, dr) + dr), slice(c0 + dc, cols - max(0, dc) + dc))
        ok = free[a_sl] & free[b_sl]
        if dr and dc:  # no corner cutting: both cells beside the diagonal step must be free too
            ok &= free[a_sl[0], b_sl[1]] & free[b_sl[0], a_sl[1]]
        src.append(ids[a_sl][ok])
        dst.append(ids[b_sl][ok])
        w.append(np.full(int(ok.sum()), length * resolution))
    return ids, src, dst, w


def travel_from_mask(free: NDArray[np.bool_], resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                      escape_radius: float, backend: str = "auto") -> NDArray[np.float64]:
    """:func:`travel_cost` on a given traversable mask (rows, cols) (``escape_radius`` [m]: how far the entry
    cells may be when the robot's own cell is not traversable); ``backend`` as in the module docstring."""
    if use_compiled(backend):
        return _travel_compiled(free, resolution, origin, robot_xy, escape_radius)
    n = int(free.sum())
    ids, src, dst, w = grid_graph(free, resolution)
    # a virtual source (node n) linked to the robot's cell, or to the free cells near it when that is blocked
    seeds, d0 = _entry_cells(free, resolution, origin, robot_xy, escape_radius)
    out = np.full(free.shape, np.inf)
    if seeds.shape[0] == 0:
        return out
    src.append(np.full(seeds.shape[0], n))
    dst.append(ids[seeds[:, 0], seeds[:, 1]])
    w.append(d0)  # at least 1e-12: explicit zero weights would not be edges
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(n + 1, n + 1))
    dist = dijkstra(graph.tocsr(), directed=False, indices=n)
    out[free] = dist[:n]
    return out


def _entry_cells(free: NDArray[np.bool_], resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                 escape_radius: float) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """The cells (s, 2) (row, col) where the robot enters the graph and their entry costs (s,) [m]: its own cell,
    or the traversable cells within ``escape_radius`` when that is not traversable (as the reference)."""
    rows, cols = free.shape
    robot = np.asarray(robot_xy, dtype=float).reshape(1, 2)
    cell = point_cells(robot, resolution, origin)[0]
    on_own = bool(0 <= cell[0] < rows and 0 <= cell[1] < cols and free[cell[0], cell[1]])
    if on_own:
        seeds = cell[None, :]
    else:
        rr = math.ceil(escape_radius / resolution) + 1
        r_lo, r_hi = max(0, cell[0] - rr), min(rows, cell[0] + rr + 1)
        c_lo, c_hi = max(0, cell[1] - rr), min(cols, cell[1] + rr + 1)
        sr, sc = np.nonzero(free[r_lo:r_hi, c_lo:c_hi]) if r_lo < r_hi and c_lo < c_hi else ((), ())
        seeds = np.stack([np.asarray(sr, dtype=np.intp) + r_lo, np.asarray(sc, dtype=np.intp) + c_lo], axis=1)
    d0 = np.linalg.norm(cell_centres(seeds, resolution, origin) - robot, axis=1)  # (s,) [m]
    if seeds.shape[0] and not on_own:
        near = d0 <= escape_radius * (1.0 + RTOL)
        seeds, d0 = seeds[near], d0[near]
    return seeds, np.maximum(d0, 1e-12)


def _travel_compiled(free: NDArray[np.bool_], resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                     escape_radius: float) -> NDArray[np.float64]:
    """:func:`travel_from_mask` by the compiled grid Dijkstra (:func:`rrtcore.kernels.exploration.grid_dijkstra`)."""
    from ..kernels.exploration import grid_dijkstra

    rows, cols = free.shape
    seeds, w = _entry_cells(free, resolution, origin, robot_xy, escape_radius)
    dist = np.full(rows * cols, np.inf)
    if seeds.shape[0]:
        flat = np.ascontiguousarray(free, dtype=bool).reshape(-1).view(np.uint8)
        grid_dijkstra(flat, rows, cols, 1.0 * resolution, _SQRT2 * resolution,
                      (seeds[:, 0] * cols + seeds[:, 1]).astype(np.int64), w, dist)
    return dist.reshape(rows, cols)


def travel_cost(grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike, inflation: float,
                occupied_threshold: int = 50, escape_radius: float | None = None) -> NDArray[np.float64]:
    """Path cost [m] from the robot to every cell: one Dijkstra pass over the inflated grid.

    The graph's nodes are the traversable cells (:func:`traversable_mask`: known free, farther than
    ``inflation`` from every occupied cell; unknown cells are not traversable). Each cell links to its 8
    neighbours with the distance between their centres (``resolution`` or ``sqrt(2) * resolution``); a
    diagonal step needs both cells beside it traversable (no corner cutting). The robot enters at its cell,
    at the distance from ``robot_xy`` to the cell centre; if its cell is not traversable (mapping noise
    inside the inflation), at every traversable cell within ``inflation + 2 * resolution``, at the straight
    distance. ``scipy.sparse.csgraph.dijkstra`` on the whole grid graph (no Python loop over cells).

    Args:
        grid: (rows, cols) ROS occupancy.
        resolution: [m/cell].
        origin: (x, y) [m].
        robot_xy: (2,) the robot's position [m].
        inflation: [m], >= 0 (the robot's radius).
        occupied_threshold: values >= this are occupied.
        escape_radius: [m] how far from ``robot_xy`` the entry cells may be when its own cell is not
            traversable (default ``inflation + 2 * resolution``; a goal snap radius gives the cost from
            every cell a snapped goal could move to).

    Returns:
        (rows, cols) path cost [m]; ``inf`` where not traversable or not reachable.
    """
    free = traversable_mask(grid, resolution, inflation, occupied_threshold)
    radius = max(escape_radius or 0.0, inflation + 2.0 * resolution)
    return travel_from_mask(free, resolution, origin, robot_xy, radius)


def reachable_within(grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                     goal_xy: ArrayLike, inflation: float, radius: float, occupied_threshold: int = 50) -> bool:
    """True when some cell whose centre is within ``radius`` [m] of ``goal_xy`` is reachable from the robot
    on the inflated grid (:func:`travel_cost`): the global planner can then reach the goal or move it there
    (its goal snap). False for a goal off the grid or in an occupied cell, which the planner refuses rather
    than moves. One Dijkstra pass."""
    g = as_grid(grid)
    org = np.asarray(origin, dtype=float).reshape(2)
    goal = np.asarray(goal_xy, dtype=float).reshape(2)
    c0, r0 = (int(v) for v in np.floor((goal - org) / resolution))
    rows, cols = g.shape
    if not (0 <= r0 < rows and 0 <= c0 < cols) or g[r0, c0] >= occupied_threshold:
        return False
    cost = travel_cost(g, resolution, origin, robot_xy, inflation, occupied_threshold)
    n = math.ceil(radius / resolution) + 1
    r_lo, r_hi, c_lo, c_hi = max(0, r0 - n), min(rows, r0 + n + 1), max(0, c0 - n), min(cols, c0 + n + 1)
    if r_lo >= r_hi or c_lo >= c_hi:
        return False
    rr, cc = np.mgrid[r_lo:r_hi, c_lo:c_hi]
    centres = org + (np.stack([cc, rr], axis=-1) + 0.5) * resolution
    near = np.linalg.norm(centres - goal, axis=-1) <= radius
    return bool(np.isfinite(cost[r_lo:r_hi, c_lo:c_hi][near]).any())


def pairwise_travel(free: NDArray[np.bool_], resolution: float, origin: ArrayLike,
                     points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(k, k) path costs [m] between points on traversable cells (inf where a point is off the graph or
    cut off), from one multi-source Dijkstra pass."""
    k = points.shape[0]
    out = np.full((k, k), np.inf)
    if k == 0:
        return out
    ids, src, dst, w = grid_graph(free, resolution)
    n = int(free.sum())
    cells = point_cells(points, resolution, origin)
    on = cells_inside(cells, free.shape)
    node = np.full(k, -1, dtype=np.intp)
    node[on] = ids[cells[on, 0], cells[on, 1]]
    ok = np.flatnonzero(node >= 0)
    if ok.size == 0 or n == 0:
        return out
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)).tocsr()
    dist = dijkstra(graph, directed=False, indices=node[ok])  # (len(ok), n)
    out[np.ix_(ok, ok)] = dist[:, node[ok]]
    return out
