"""Multi-tree RRT frontier detection (Umari & Mukhopadhyay, IROS 2017) as a pure library object.

A :class:`FrontierDetector` grows an RRT over the live occupancy grid (ROS int8: -1 unknown, 0..100
occupancy [%]) and reports the points where its extensions first reach unknown space. One call to
:meth:`FrontierDetector.update` runs ``options.iterations`` RRT iterations on the map it is given:

1. sample ``x_rand`` uniformly in the grid's current extent (nothing to click: the bounds are the map's);
2. take the nearest tree node ``x_near`` and steer from it by at most ``options.step`` [m] to ``x_new``;
3. walk the segment ``x_near -> x_new`` through the grid exactly, cell by cell (grid-line crossings in
   closed form, :func:`rrtcore.traversal.segment_cells`, the traversal of
   :meth:`~rrtcore.grid.OccupancyGridChecker.segment_first_hit`), and look at the first cell that is not
   free:

   * none (every cell free): ``x_new`` joins the tree under ``x_near``;
   * an occupied cell: the extension is discarded;
   * an unknown cell: a frontier point is recorded and the node is not added. The point is the centre
     of that unknown cell (``frontier_point="cell_center"``, the default: always inside unknown space
     and 8-adjacent to the free cell the segment came from) or the point where the segment enters it
     (``"boundary"``: on the free/unknown boundary).

Modes (one module, run twice by the service):

* ``"global"``: one tree for the whole run, rooted at the first robot position that lies in a free cell,
  never reset. It keeps growing as the map changes. Nodes whose cell or edge has since become occupied or
  unknown stay in the tree (the tree only detects, it is never used as a path): an extension from a node
  whose own cell is no longer free, or that now lies outside the grid, is discarded (``stale``), so no
  frontier is ever reported from a stale node.
* ``"local"``: the tree is re-rooted at the robot (reset to the single node ``robot_xy``) every time it
  detects a frontier point, so it keeps probing around the robot. When the robot's own cell is not free
  at that moment, the reset waits for the first update in which it is (the old tree keeps growing).

Map changes between calls: nodes are kept in world coordinates [m], so a new origin or a bigger (or
smaller) grid needs nothing but the new arrays; the next samples cover the new extent. The grid's outer
edge is not a frontier (the mapper grows the grid when it sees further). Within one call a frontier cell
is reported once (``dedupe``); across calls it is reported again whenever a new extension reaches it,
the assigner's filter clusters and expires them.

Cost: per iteration one nearest-neighbour query (:class:`~rrtcore.nearest.NearestIndex` via
:class:`~rrtcore.tree.Tree`) and one numpy traversal of the edge, never a Python loop over cells. Measured
(2 shared cores): one update of 500 iterations on a 400 x 400 grid at 5 cm (a 15 m known square with ten
walls, unknown around it), step 1 m, median over 20 successive calls: 15 ms local, 24 ms global (the global
tree had ~4000 nodes by then).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import OptionsError
from ..grid import OccupancyGridChecker
from ..planners.base import as_rng, steer
from ..traversal import segment_cells
from ..tree import Tree
from .frontier_options import FrontierDetectorOptions

__all__ = ["FrontierDetector", "FrontierUpdate"]

# cell classes of the traversal
_FREE, _UNKNOWN, _OCCUPIED = 0, 1, 2

@dataclass(frozen=True, eq=False)
class FrontierUpdate:
    """What one :meth:`FrontierDetector.grow` call did.

    Attributes:
        points: (n, 2) new frontier points [m], in detection order.
        sources: (n, 2) the tree node [m] each point's edge started from (the edge source -> point
            crosses only free cells up to the frontier cell).
        cells: (n, 2) (row, col) of each point's unknown cell in this call's grid.
        iterations: samples drawn (0 while waiting for a robot position in a free cell).
        added: nodes added to the tree.
        blocked: extensions discarded because they hit an occupied cell first.
        stale: extensions discarded because the nearest node is no longer in a free cell of this grid.
        detections: extensions that reached unknown space (>= n; more when ``dedupe`` merged some).
        resets: times the local tree was re-rooted at the robot (always 0 in global mode).
        nodes: tree size after the call.
        elapsed_s: wall time of the call [s].
        reason: why nothing was grown (e.g. the robot is not in a known free cell), else None.
    """

    points: NDArray[np.float64]
    sources: NDArray[np.float64]
    cells: NDArray[np.intp]
    iterations: int
    added: int
    blocked: int
    stale: int
    detections: int
    resets: int
    nodes: int
    elapsed_s: float
    reason: str | None = None


def _point(name: str, value: ArrayLike) -> NDArray[np.float64]:
    try:
        p = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        p = np.full(0, np.nan)
    if p.shape != (2,) or not np.isfinite(p).all():
        raise OptionsError(f"FrontierDetector.update: {name} must be a finite (x, y) [m], got {value!r}")
    return p


class _Grid:
    """One update's grid: cell classes and the exact first-non-free-cell traversal."""

    def __init__(self, checker: OccupancyGridChecker) -> None:
        g = checker.grid
        cls = np.where(g == -1, _UNKNOWN, np.where(g >= checker.occupied_threshold, _OCCUPIED, _FREE))
        self.cls = cls.astype(np.uint8).reshape(-1)  # (rows * cols,) flat cell classes
        self.rows, self.cols = checker.rows, checker.cols
        self.res = checker.resolution
        self.ox, self.oy = (float(v) for v in checker.origin)
        self.bounds = checker.bounds  # (2, 2) [[x_min, x_max], [y_min, y_max]] [m]
        self._cols_f, self._rows_f = float(self.cols), float(self.rows)
        (self._xlo, self._xhi), (self._ylo, self._yhi) = self.bounds.tolist()

    def grid_xy(self, x: float, y: float) -> tuple[float, float] | None:
        """Grid coordinates of a world point inside the closed extent (clamped into it), else None."""
        if not (self._xlo <= x <= self._xhi and self._ylo <= y <= self._yhi):
            return None
        return min((x - self.ox) / self.res, self._cols_f), min((y - self.oy) / self.res, self._rows_f)

    def flat_of(self, gx: float, gy: float) -> int:
        """Flat index of the cell holding grid point (gx, gy) (floor rule; outer top/right edge -> last cell)."""
        col = min(max(math.floor(gx), 0), self.cols - 1)
        row = min(max(math.floor(gy), 0), self.rows - 1)
        return row * self.cols + col

    def free_at(self, p: NDArray[np.float64]) -> bool:
        """True when world point p (2,) [m] is inside the grid and its cell is free."""
        g = self.grid_xy(float(p[0]), float(p[1]))
        return g is not None and self.cls[self.flat_of(*g)] == _FREE

    def first_nonfree(self, ux: float, uy: float, wx: float, wy: float) -> tuple[float, int]:
        """(t, flat index) of the first non-free cell the grid segment u->w enters; (inf, -1) if all free.

        u and w are inside the grid (grid coordinates). The cells come from
        :func:`rrtcore.traversal.segment_cells` (the same traversal as ``OccupancyGridChecker``), plus the
        end point's own cell (entered at t = 1 when w lies on a line). t is where the segment enters the cell.
        """
        p, flat = segment_cells((ux, uy), (wx - ux, wy - uy), self.rows, self.cols)
        hit = self.cls[flat] != _FREE
        j = int(hit.argmax())  # the first non-free cell along the segment
        if hit[j]:
            return float(p[j]), int(flat[j])
        end = self.flat_of(wx, wy)
        if self.cls[end]:
            return 1.0, end
        return math.inf, -1


class FrontierDetector:
    """The RRT frontier detector of Umari & Mukhopadhyay, global or local (see the module docstring).

    Args:
        options: :class:`FrontierDetectorOptions`; None for the defaults.
        rng: a ``np.random.Generator``, a seed, or None (fresh entropy). Same seed and same inputs give
            the same frontier points and tree.

    Typical use (the service throttles ``tree_edges`` for the recording)::

        det = FrontierDetector(FrontierDetectorOptions(mode="local", step=0.5), rng=seed)
        for grid, res, origin, pose in maps:
            points = det.update(grid, res, origin, pose[:2])  # (n, 2) [m]
    """

    def __init__(self, options: FrontierDetectorOptions | None = None,
                 rng: np.random.Generator | int | None = None) -> None:
        if options is None:
            options = FrontierDetectorOptions()
        if not isinstance(options, FrontierDetectorOptions):
            raise OptionsError(f"FrontierDetector: options must be a FrontierDetectorOptions, got "
                               f"{type(options).__name__}")
        self.options = options
        self.rng = as_rng(rng)
        self._tree: Tree | None = None
        self._pending_reset = False
        #: totals over the detector's life: iterations run, frontier points reported, local re-roots
        self.total_iterations = 0
        self.total_frontiers = 0
        self.total_resets = 0

    def __repr__(self) -> str:
        o = self.options
        return (f"FrontierDetector(mode={o.mode!r}, step={o.step:g} m, iterations={o.iterations}, "
                f"{self.node_count} nodes, {self.total_frontiers} frontier points so far)")

    # -- state ----------------------------------------------------------------------------------------
    @property
    def node_count(self) -> int:
        """Number of nodes in the current tree (0 before the first tree is rooted)."""
        return 0 if self._tree is None else self._tree.n

    @property
    def nodes(self) -> NDArray[np.float64]:
        """(n, 2) copy of the current tree's node positions [m]; node 0 is the root."""
        return np.empty((0, 2)) if self._tree is None else self._tree.points.copy()

    @property
    def root(self) -> NDArray[np.float64] | None:
        """(2,) the current tree's root [m], or None before the first tree."""
        return None if self._tree is None else self._tree.points[0].copy()

    def tree_edges(self) -> NDArray[np.float64]:
        """(n - 1, 2, 2) the tree's edges as segments [[parent_x, parent_y], [child_x, child_y]] [m]."""
        if self._tree is None or self._tree.n < 2:
            return np.empty((0, 2, 2))
        t = self._tree
        pts = t.points
        return np.stack([pts[t.parent[1:t.n]], pts[1:]], axis=1)

    def reset(self) -> None:
        """Drop the tree; the next update roots a new one at the robot (e.g. for a new run)."""
        self._tree = None
        self._pending_reset = False

    # -- growing --------------------------------------------------------------------------------------
    def update(self, grid: ArrayLike, resolution: float, origin: ArrayLike,
               robot_xy: ArrayLike) -> NDArray[np.float64]:
        """Grow the tree for ``options.iterations`` iterations on this map; the new frontier points.

        Args:
            grid: (rows, cols) integer occupancy, ROS convention (-1 unknown, 0..100 [%]); row = y index.
            resolution: cell edge [m/cell], > 0.
            origin: (x, y) [m] of the lower-left corner of cell (0, 0).
            robot_xy: (x, y) [m] of the robot: the root of the first tree, and of every local re-root.

        Returns:
            (n, 2) float64 frontier points [m] found in this call (possibly (0, 2)).

        Raises:
            OptionsError: an argument is invalid; the message names it and its value.
        """
        return self.grow(grid, resolution, origin, robot_xy).points

    def grow(self, grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike) -> FrontierUpdate:
        """:meth:`update` with the full account of the call (sources, counts, timing); same arguments."""
        t0 = time.perf_counter()
        try:
            checker = OccupancyGridChecker(grid, resolution, origin, occupied_threshold=self.options.occupied_threshold)
        except OptionsError as exc:
            raise OptionsError(f"FrontierDetector.update: {exc}") from None
        robot = _point("robot_xy", robot_xy)
        g = _Grid(checker)
        robot_free = g.free_at(robot)
        resets = 0
        if self._tree is None:
            if not robot_free:
                return self._empty(t0, f"waiting: robot at ({robot[0]:.3f}, {robot[1]:.3f}) is not in a known free "
                                       f"cell of the {g.rows}x{g.cols} grid")
            self._tree = Tree(robot.copy())
        elif self._pending_reset and robot_free:
            self._reroot(robot)
            resets += 1

        opts = self.options
        step, local, centre = float(opts.step), opts.mode == "local", opts.frontier_point == "cell_center"
        lo, hi = g.bounds[:, 0], g.bounds[:, 1]
        samples = self.rng.uniform(lo, hi, size=(opts.iterations, 2))  # (N, 2) [m]
        points: list[tuple[float, float]] = []
        sources: list[tuple[float, float]] = []
        cells: list[int] = []
        seen: set[int] = set()
        added = blocked = stale = detections = 0
        tree = self._tree
        for q in samples:
            i, dist = tree.index.nearest(q)
            if dist == 0.0:
                continue  # the sample is a node: nothing to extend
            a = tree.points[i]
            ax, ay = float(a[0]), float(a[1])
            ua = g.grid_xy(ax, ay)
            if ua is None or g.cls[g.flat_of(*ua)] != _FREE:
                stale += 1
                continue
            new, length = steer(a, q, step)
            w = g.grid_xy(float(new[0]), float(new[1]))
            if w is None:  # only by rounding: q and a are inside the convex extent
                stale += 1
                continue
            t, cell = g.first_nonfree(ua[0], ua[1], w[0], w[1])
            if cell < 0:
                tree.add(new, i, length)
                added += 1
                continue
            if g.cls[cell] == _OCCUPIED:
                blocked += 1
                continue
            detections += 1
            if not (opts.dedupe and cell in seen):
                seen.add(cell)
                if centre:
                    row, col = divmod(cell, g.cols)
                    points.append((g.ox + (col + 0.5) * g.res, g.oy + (row + 0.5) * g.res))
                else:
                    points.append((ax + t * (float(new[0]) - ax), ay + t * (float(new[1]) - ay)))
                sources.append((ax, ay))
                cells.append(cell)
            if local:
                if robot_free:
                    self._reroot(robot)
                    tree = self._tree
                    resets += 1
                else:
                    self._pending_reset = True
        self.total_iterations += opts.iterations
        self.total_frontiers += len(points)
        self.total_resets += resets
        rc = np.array(divmod(np.asarray(cells, dtype=np.intp), g.cols)).T.reshape(-1, 2)
        return FrontierUpdate(points=np.array(points, dtype=float).reshape(-1, 2),
                              sources=np.array(sources, dtype=float).reshape(-1, 2), cells=rc,
                              iterations=opts.iterations, added=added, blocked=blocked, stale=stale,
                              detections=detections, resets=resets, nodes=tree.n,
                              elapsed_s=time.perf_counter() - t0)

    def _reroot(self, robot: NDArray[np.float64]) -> None:
        self._tree = Tree(robot.copy())
        self._pending_reset = False

    def _empty(self, t0: float, reason: str) -> FrontierUpdate:
        e2 = np.empty((0, 2))
        return FrontierUpdate(points=e2, sources=e2.copy(), cells=np.empty((0, 2), dtype=np.intp), iterations=0,
                              added=0, blocked=0, stale=0, detections=0, resets=0, nodes=self.node_count,
                              elapsed_s=time.perf_counter() - t0, reason=reason)
