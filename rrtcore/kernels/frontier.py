"""The RRT frontier detector's update compiled whole: sample, nearest, steer, exact traversal, add or report.

:class:`~rrtcore.exploration.frontier_detector.FrontierDetector` with ``backend="compiled"`` runs one call of
:func:`grow` per update instead of a Python loop over its iterations. The samples are drawn by the caller
(the same ``Generator.uniform`` call as the reference), the nearest node comes from the compiled k-d tree
(:mod:`.kdtree`), the steer and the grid coordinates are the reference's formulas in the same order, and the
edge is walked by :func:`.traversal.first_flagged` (the reference's cells, in the reference's order), so the
same seed gives the same tree and the same frontier points (a test compares them).

The tree: ``pts`` (cap, 2) [m], ``parent`` (cap,) int64, ``cost`` (cap,) [m], the k-d links ``left``, ``right``,
``axis`` (cap,) int64 and ``alive`` (cap,) bool; the caller makes room for ``n + len(samples)`` nodes.
Cell classes ``cls`` (rows * cols,) uint8: 0 free, 1 unknown, 2 occupied.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kdtree import kd_insert, kd_nearest
from .traversal import first_flagged

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "classify", "grow", "reroot"]

FREE, UNKNOWN, OCCUPIED = 0, 1, 2

#: ``grow``'s counters, in order (the ``counts`` array).
COUNTERS = ("added", "blocked", "stale", "detections", "resets", "found", "pending_reset")


@njit(cache=True, nogil=True)
def classify(flat_grid, occupied_threshold, cls):  # pragma: no cover - compiled
    """Cell classes of a flat ROS grid into ``cls``; returns the index of the first value that is neither -1 nor
    in 0..100 (-1 when every value is valid)."""
    for i in range(flat_grid.shape[0]):
        v = flat_grid[i]
        if v == -1:
            cls[i] = UNKNOWN
        elif v < 0 or v > 100:
            return i
        elif v >= occupied_threshold:
            cls[i] = OCCUPIED
        else:
            cls[i] = FREE
    return -1


@njit(cache=True, nogil=True)
def reroot(pts, parent, cost, left, right, axis, alive, x, y):  # pragma: no cover - compiled
    """Reset the tree to the single node (x, y); returns the new node count (1)."""
    pts[0, 0] = x
    pts[0, 1] = y
    parent[0] = -1
    cost[0] = 0.0
    alive[0] = True
    kd_insert(pts, left, right, axis, 0)
    return 1


@njit(cache=True, nogil=True)
def _flat_of(gx, gy, rows, cols):  # pragma: no cover - compiled
    col = min(max(math.floor(gx), 0), cols - 1)
    row = min(max(math.floor(gy), 0), rows - 1)
    return row * cols + col


@njit(cache=True, nogil=True)
def grow(samples, pts, parent, cost, left, right, axis, alive, n, stack, bounds, cls, rows, cols, geo,
         step, local, centre, dedupe, robot_x, robot_y, robot_free, out_points, out_sources, out_cells,
         counts):  # pragma: no cover - compiled
    """Run one update's iterations over ``samples`` (N, 2) [m]; returns the node count after it.

    ``geo`` (7,) float64: resolution, origin x, origin y and the extent x_min, x_max, y_min, y_max [m].
    Frontier points go to ``out_points`` / ``out_sources`` (N, 2) and their flat cells to ``out_cells`` (N,);
    ``counts`` (7,) int64 receives :data:`COUNTERS`.
    """
    res, ox, oy = geo[0], geo[1], geo[2]
    xlo, xhi, ylo, yhi = geo[3], geo[4], geo[5], geo[6]
    cols_f, rows_f = float(cols), float(rows)
    seen = np.zeros(cls.shape[0] if dedupe else 0, dtype=np.uint8)
    added = blocked = stale = detections = resets = found = pending = 0
    q = np.empty(2)
    for s in range(samples.shape[0]):
        q[0] = samples[s, 0]
        q[1] = samples[s, 1]
        i, d2 = kd_nearest(pts, left, right, axis, alive, q, stack, bounds)
        if math.sqrt(d2) == 0.0:
            continue  # the sample is a node: nothing to extend
        ax, ay = pts[i, 0], pts[i, 1]
        if not (xlo <= ax <= xhi and ylo <= ay <= yhi):
            stale += 1
            continue
        ux, uy = min((ax - ox) / res, cols_f), min((ay - oy) / res, rows_f)
        if cls[_flat_of(ux, uy, rows, cols)] != FREE:
            stale += 1
            continue
        # steer (rrtcore.planners.base.steer)
        dx, dy = q[0] - ax, q[1] - ay
        dist = math.sqrt(dx * dx + dy * dy)
        if dist <= step:
            nx, ny, length = q[0], q[1], dist
        else:
            f = step / dist
            nx, ny, length = ax + dx * f, ay + dy * f, step
        if not (xlo <= nx <= xhi and ylo <= ny <= yhi):  # only by rounding
            stale += 1
            continue
        wx, wy = min((nx - ox) / res, cols_f), min((ny - oy) / res, rows_f)
        t, cell = first_flagged(ux, uy, wx - ux, wy - uy, rows, cols, 1.0, cls)
        if cell < 0:
            end = _flat_of(wx, wy, rows, cols)
            if cls[end] != FREE:
                t, cell = 1.0, end
        if cell < 0:
            pts[n, 0] = nx
            pts[n, 1] = ny
            parent[n] = i
            cost[n] = cost[i] + length
            alive[n] = True
            kd_insert(pts, left, right, axis, n)
            n += 1
            added += 1
            continue
        if cls[cell] == OCCUPIED:
            blocked += 1
            continue
        detections += 1
        if not (dedupe and seen[cell] != 0):
            if dedupe:
                seen[cell] = 1
            if centre:
                row, col = cell // cols, cell % cols
                out_points[found, 0] = ox + (col + 0.5) * res
                out_points[found, 1] = oy + (row + 0.5) * res
            else:
                out_points[found, 0] = ax + t * (nx - ax)
                out_points[found, 1] = ay + t * (ny - ay)
            out_sources[found, 0] = ax
            out_sources[found, 1] = ay
            out_cells[found] = cell
            found += 1
        if local:
            if robot_free:
                n = reroot(pts, parent, cost, left, right, axis, alive, robot_x, robot_y)
                resets += 1
                pending = 0
            else:
                pending = 1
    counts[0], counts[1], counts[2], counts[3] = added, blocked, stale, detections
    counts[4], counts[5], counts[6] = resets, found, pending
    return n
