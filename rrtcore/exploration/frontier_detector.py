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

Backends (``options.backend``): ``"compiled"`` runs each update as one compiled loop
(:mod:`rrtcore.kernels.frontier`: the compiled k-d tree, the compiled traversal
:func:`rrtcore.kernels.traversal.first_flagged`, the grid classified and checked in one compiled pass);
``"reference"`` is the Python loop below, per iteration one nearest-neighbour query
(:class:`~rrtcore.nearest.NearestIndex` via :class:`~rrtcore.tree.Tree`) and one numpy traversal of the edge.
The samples are drawn by the same generator call and every formula is the reference's, so both give the same
tree and frontier points for the same seed (a test compares them); ``"auto"`` follows
:data:`rrtcore.kernels.ENV_VAR`. Figures: ``python -m services.bench_frontier RUN`` and docs/benchmarks.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import OptionsError
from ..grid import OccupancyGridChecker
from ..kernels.backend import use_compiled
from ..planners.base import as_rng, steer
from ..traversal import segment_cells
from ..tree import Tree
from ..validate import check_number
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


class _CompiledTree:
    """The compiled backend's tree: node arrays and k-d links (:mod:`rrtcore.kernels.frontier`), grown by
    doubling; ``points`` and ``parent`` as :class:`~rrtcore.tree.Tree` has them."""

    def __init__(self, root: NDArray[np.float64], capacity: int = 1024) -> None:
        from ..kernels.frontier import reroot

        self._alloc(max(capacity, 16))
        self.n = reroot(self.pts, self.parent, self.cost, self.left, self.right, self.axis, self.alive,
                        float(root[0]), float(root[1]))

    def _alloc(self, cap: int) -> None:
        self.pts = np.zeros((cap, 2))
        self.parent = np.full(cap, -1, dtype=np.int64)
        self.cost = np.zeros(cap)
        self.left = np.full(cap, -1, dtype=np.int64)
        self.right = np.full(cap, -1, dtype=np.int64)
        self.axis = np.zeros(cap, dtype=np.int64)
        self.alive = np.zeros(cap, dtype=bool)
        self.stack = np.empty(cap + 1, dtype=np.int64)  # scratch of the nearest query: deeper than any tree
        self.bounds = np.empty(cap + 1)

    def reserve(self, extra: int) -> None:
        """Room for ``extra`` more nodes (the arrays keep their contents, the k-d links stay valid)."""
        need = self.n + extra
        cap = self.pts.shape[0]
        if need <= cap:
            return
        old = (self.pts, self.parent, self.cost, self.left, self.right, self.axis, self.alive)
        while cap < need:
            cap *= 2
        self._alloc(cap)
        for new, a in zip((self.pts, self.parent, self.cost, self.left, self.right, self.axis, self.alive), old,
                          strict=True):
            new[:self.n] = a[:self.n]

    @property
    def points(self) -> NDArray[np.float64]:
        """(n, 2) view of the node positions [m]."""
        return self.pts[:self.n]


def _compiled_grid(grid: ArrayLike, resolution: float, origin: ArrayLike,
                   occupied_threshold: int) -> tuple[NDArray[np.uint8], int, int, NDArray[np.float64]]:
    """The compiled backend's view of one update's map: (flat cell classes, rows, cols, geo (7,): resolution,
    origin x, y, extent x_min, x_max, y_min, y_max [m]); OptionsError naming a bad argument."""
    from ..kernels.frontier import classify

    what = "FrontierDetector.update:"
    g = np.asarray(grid)
    if g.ndim != 2 or g.shape[0] == 0 or g.shape[1] == 0:
        raise OptionsError(f"{what} grid must be a non-empty 2D (rows, cols) array, got shape {g.shape}")
    if not np.issubdtype(g.dtype, np.integer):
        raise OptionsError(f"{what} grid must hold integers (ROS int8 occupancy: -1 unknown, 0..100), got dtype "
                           f"{g.dtype}")
    res = check_number(resolution, f"{what} resolution", low=0.0, strict=True, unit=" [m/cell]")
    o = np.asarray(origin, dtype=object).reshape(-1) if np.ndim(origin) else None
    if o is None or o.shape[0] != 2:
        raise OptionsError(f"{what} origin must be (x, y) [m], got {origin!r}")
    ox, oy = (check_number(v, f"{what} origin[{i}]", unit=" [m]") for i, v in enumerate(o))
    rows, cols = (int(v) for v in g.shape)
    cls = np.empty(rows * cols, dtype=np.uint8)
    bad = classify(np.ascontiguousarray(g).reshape(-1), occupied_threshold, cls)
    if bad >= 0:
        r, c = divmod(int(bad), cols)
        count = int(((g != -1) & ((g < 0) | (g > 100))).sum())
        raise OptionsError(f"{what} grid values must be -1 (unknown) or 0..100, got {g[r, c]} at grid[{r}, {c}] "
                           f"({count} bad cell(s))")
    geo = np.array([res, ox, oy, ox, ox + cols * res, oy, oy + rows * res])
    return cls, rows, cols, geo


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
        self._compiled = use_compiled(options.backend)
        self._tree: Tree | _CompiledTree | None = None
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
        if self._compiled:
            return self._grow_compiled(grid, resolution, origin, robot_xy)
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

    def _grow_compiled(self, grid: ArrayLike, resolution: float, origin: ArrayLike,
                       robot_xy: ArrayLike) -> FrontierUpdate:
        """:meth:`grow` by one compiled loop (:func:`rrtcore.kernels.frontier.grow`): the same samples, tree and
        points as the reference loop."""
        from ..kernels.frontier import FREE, grow

        t0 = time.perf_counter()
        opts = self.options
        cls, rows, cols, geo = _compiled_grid(grid, resolution, origin, opts.occupied_threshold)
        robot = _point("robot_xy", robot_xy)
        res, ox, oy = float(geo[0]), float(geo[1]), float(geo[2])
        rx, ry = float(robot[0]), float(robot[1])
        robot_free = bool(geo[3] <= rx <= geo[4] and geo[5] <= ry <= geo[6])
        if robot_free:
            gx, gy = min((rx - ox) / res, float(cols)), min((ry - oy) / res, float(rows))
            col = min(max(math.floor(gx), 0), cols - 1)
            row = min(max(math.floor(gy), 0), rows - 1)
            robot_free = bool(cls[row * cols + col] == FREE)
        resets = 0
        tree = self._tree
        if tree is None:
            if not robot_free:
                return self._empty(t0, f"waiting: robot at ({robot[0]:.3f}, {robot[1]:.3f}) is not in a known free "
                                       f"cell of the {rows}x{cols} grid")
            tree = self._tree = _CompiledTree(robot)
        elif self._pending_reset and robot_free:
            tree = self._tree = _CompiledTree(robot, capacity=tree.pts.shape[0])
            self._pending_reset = False
            resets += 1
        assert isinstance(tree, _CompiledTree)
        samples = self.rng.uniform(geo[[3, 5]], geo[[4, 6]], size=(opts.iterations, 2))  # (N, 2) [m]
        tree.reserve(opts.iterations)
        n_it = opts.iterations
        points, sources = np.empty((n_it, 2)), np.empty((n_it, 2))
        cells = np.empty(n_it, dtype=np.int64)
        counts = np.zeros(7, dtype=np.int64)
        tree.n = grow(samples, tree.pts, tree.parent, tree.cost, tree.left, tree.right, tree.axis, tree.alive,
                      tree.n, tree.stack, tree.bounds, cls, rows, cols, geo, float(opts.step), opts.mode == "local",
                      opts.frontier_point == "cell_center", opts.dedupe, rx, ry, robot_free, points, sources, cells,
                      counts)
        added, blocked, stale, detections, k_resets, found, pending = (int(c) for c in counts)
        resets += k_resets
        if k_resets:
            self._pending_reset = False
        if pending:
            self._pending_reset = True
        self.total_iterations += n_it
        self.total_frontiers += found
        self.total_resets += resets
        rc = np.stack(divmod(cells[:found].astype(np.intp), cols), axis=1)
        return FrontierUpdate(points=points[:found].copy(), sources=sources[:found].copy(), cells=rc,
                              iterations=n_it, added=added, blocked=blocked, stale=stale, detections=detections,
                              resets=resets, nodes=tree.n, elapsed_s=time.perf_counter() - t0)

    def _reroot(self, robot: NDArray[np.float64]) -> None:
        self._tree = Tree(robot.copy())
        self._pending_reset = False

    def _empty(self, t0: float, reason: str) -> FrontierUpdate:
        e2 = np.empty((0, 2))
        return FrontierUpdate(points=e2, sources=e2.copy(), cells=np.empty((0, 2), dtype=np.intp), iterations=0,
                              added=0, blocked=0, stale=0, detections=0, resets=0, nodes=self.node_count,
                              elapsed_s=time.perf_counter() - t0, reason=reason)
