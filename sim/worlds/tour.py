"""A tour for any world: :func:`generate_tour` for a map without a built-in one (a map_server file with no
``sapling_tour``), so that ``sapling up --scenario tour`` works on every map.

The tour visits a grid of waypoints over the free space the start reaches: the map is cut into squares of
``spacing`` [m]; in each square that holds a reachable cell, the waypoint is the reachable cell farthest from
the obstacles (the middle of a corridor, not its wall). "Reachable" is the 4-connected component of the
start's cell in the cells a point may be at ``clearance`` from every obstacle
(:meth:`~sim.worlds.world.World.clearance_checker`, unknown cells left out). From the start the route goes
greedily to the nearest waypoint not yet visited, by path length through that free space (one Dijkstra pass
per leg, :func:`scipy.sparse.csgraph.dijkstra`); each leg's cell path is shortened by the greedy line-of-sight
shortcut, so the tour is a polyline of straight segments that keep ``clearance``
(:func:`~sim.worlds.world.tour_violations` holds for it, and is checked).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt, label
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from rrtcore.exploration.travel import grid_graph
from rrtcore.smoothing import greedy_shortcut
from rrtcore.validate import check_number

from ..errors import WorldError
from .constants import TOUR_CLEARANCE, TOUR_SPACING
from .world import World, tour_violations

__all__ = ["generate_tour", "tour_or_generated"]


def tour_or_generated(world: World, spacing: float = TOUR_SPACING) -> tuple[tuple[float, float], ...]:
    """The world's own tour, or :func:`generate_tour`'s when it has none."""
    return world.tour if world.tour else generate_tour(world, spacing)


def generate_tour(world: World, spacing: float = TOUR_SPACING,
                  clearance: float = TOUR_CLEARANCE) -> tuple[tuple[float, float], ...]:
    """Waypoints (x, y) [m] of a tour over the free space of ``world`` reachable from its start (module
    docstring): one waypoint per ``spacing`` [m] square, visited in greedy nearest-neighbour order, joined by
    straight segments that keep ``clearance`` [m] from every obstacle.

    Raises:
        WorldError: the start reaches no cell with that clearance (the message names the world and the start).
    """
    spacing = check_number(spacing, "generate_tour: spacing", low=0.0, strict=True, unit=" [m]", error=WorldError)
    checker = world.clearance_checker(clearance)
    res, org = world.resolution, np.asarray(world.origin, dtype=float)
    free = ~checker.blocked & ~world.unknown  # (rows, cols) where the robot's centre may be
    start = _start_cell(world, free)
    if start is None:
        raise WorldError(f"world {world.name!r}: no cell within reach of the start ({world.start[0]:g}, "
                         f"{world.start[1]:g}) keeps {clearance:g} m from the obstacles: no tour can be made")
    components, _ = label(free)  # 4-connected: exactly the grid graph's (a diagonal step needs both sides free)
    reach = components == components[start]
    waypoints = _grid_waypoints(world, reach, spacing)  # (k, 2) cells (row, col)
    ids, src, dst, w = grid_graph(reach, res)
    n = int(reach.sum())
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)).tocsr()
    cells_of = np.argwhere(reach)  # node id -> (row, col): ids number the reachable cells in this order
    todo = {int(ids[r, c]) for r, c in waypoints} - {int(ids[start])}
    here = int(ids[start])
    route = [org + (np.asarray(start)[::-1] + 0.5) * res]  # (x, y) [m] points
    while todo:
        dist, pred = dijkstra(graph, directed=False, indices=here, return_predecessors=True)
        goal = min(todo, key=lambda node: dist[node])
        leg = [goal]
        while leg[-1] != here:
            leg.append(int(pred[leg[-1]]))
        leg.reverse()
        todo -= set(leg)  # waypoints passed on the way are visited too
        points = org + (cells_of[leg][:, ::-1] + 0.5) * res
        short = greedy_shortcut(points, checker)
        route.extend(short[1:])
        here = goal
    tour = tuple((float(x), float(y)) for x, y in route)
    problems = tour_violations(world, tour, clearance)
    if problems:  # the cells are free and the shortcut checks every segment: this would be a bug
        raise WorldError(f"world {world.name!r}: the generated tour fails its own check: {problems[0]}")
    return tour


def _start_cell(world: World, free: NDArray[np.bool_]) -> tuple[int, int] | None:
    """The free cell nearest the world's start (its own when free), or None when none is within 1 m."""
    res, (ox, oy) = world.resolution, world.origin
    rows, cols = free.shape
    col, row = math.floor((world.start[0] - ox) / res), math.floor((world.start[1] - oy) / res)
    if 0 <= row < rows and 0 <= col < cols and free[row, col]:
        return row, col
    n = math.ceil(1.0 / res)
    r_lo, r_hi, c_lo, c_hi = max(row - n, 0), min(row + n + 1, rows), max(col - n, 0), min(col + n + 1, cols)
    if r_lo >= r_hi or c_lo >= c_hi:
        return None
    rr, cc = np.nonzero(free[r_lo:r_hi, c_lo:c_hi])
    if rr.size == 0:
        return None
    i = int(np.argmin((rr + r_lo - row) ** 2 + (cc + c_lo - col) ** 2))
    return int(rr[i] + r_lo), int(cc[i] + c_lo)


def _grid_waypoints(world: World, reach: NDArray[np.bool_], spacing: float) -> NDArray[np.intp]:
    """(k, 2) cells (row, col): in each ``spacing`` square holding a reachable cell, the one farthest from the
    obstacles (ties: the first in row-major order)."""
    clear = distance_transform_edt(~world.occupied)  # (rows, cols) [cells] to the nearest occupied cell
    clear = np.where(reach, clear, -1.0)
    step = max(1, round(spacing / world.resolution))
    out = []
    rows, cols = reach.shape
    for r0 in range(0, rows, step):
        for c0 in range(0, cols, step):
            block = clear[r0:r0 + step, c0:c0 + step]
            if block.max() < 0:
                continue
            r, c = np.unravel_index(int(np.argmax(block)), block.shape)
            out.append((r0 + int(r), c0 + int(c)))
    return np.asarray(out, dtype=np.intp).reshape(-1, 2)
