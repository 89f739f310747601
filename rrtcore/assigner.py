"""Frontier filter and exploration goal assigner (Umari & Mukhopadhyay, IROS 2017, done better).

The assigner receives frontier points from the RRT frontier detectors, keeps them in a pool, and on every
:meth:`Assigner.decide` re-filters the whole pool against the *current* map, clusters the survivors,
snaps each cluster to a cell where the robot fits, scores the candidates and picks a goal:

1. every pool point is checked on its own: a point outside the map, in an occupied cell, or with no
   unknown cell within ``frontier_radius`` (explored) is removed from the pool for good; of several
   points in one cell only the newest is kept;
2. the survivors are clustered (connected components of the ``cluster_radius`` graph); each cluster is
   represented by its member nearest the cluster's mean (a mean can lie off a curved frontier);
3. each centre is snapped (:func:`snap_to_free`) to the nearest cell whose inflated footprint is free and
   that is reachable from the robot (finite path cost) and sees the centre (no occupied cell in between),
   within ``snap_radius``; a centre with no such cell is dropped as ``inflated`` (the robot fits nowhere
   near it) or ``unreachable`` (it fits, but not where the robot can drive to);
4. goals near a blacklisted goal are dropped (``blacklisted``), then goals whose information gain [m^2] is
   below ``min_gain`` (``low gain``); the gain is, by ``gain_mode``, the unknown area within ``info_radius``
   of the goal (``area``), the part of it the goal sees (``visible``), or the unknown region those visible
   cells open, filled out to ``region_radius`` (``region``);
5. the rest are scored by the strategy: ``revenue`` = lambda * h * gain - path cost (path cost from one
   Dijkstra pass over the inflated grid, :func:`travel_cost`), ``umari`` = the same with the straight-line
   distance (the original), ``nearest`` = the smallest path cost (explore_lite-like baseline). h is
   ``hysteresis_gain`` for goals within ``hysteresis_radius`` of the robot, else 1 (Umari's hysteresis).
   With ``cost_mode="tour"`` revenue's cost is the travel of the whole round that starts with the goal: its
   path cost plus a nearest-neighbour open tour from it through the other candidates (path costs between
   them from one multi-source Dijkstra pass), so a goal that leaves frontiers behind to come back for
   costs what the coming back costs (:func:`open_tour_lengths`).

A failed goal (:meth:`Assigner.report_result`) is blacklisted until the number of known cells in a window
around it changes (the map there was updated) or ``blacklist_timeout_s`` passes. Exploration is *done*
when ``done_cycles`` decisions in a row found no candidate. Every decision says why (:class:`Decision`).

Grid conventions are :mod:`rrtcore.grid`'s (ROS): ``grid[row, col]`` with row = y, col = x, -1 unknown,
0..100 occupancy [%], ``origin`` the world (x, y) [m] of the lower-left corner of cell (0, 0). A point's
cell is ``floor((p - origin) / resolution)``. Cells outside the grid are treated as unknown for the
"explored" test (a frontier may lie at the map's edge) and are not counted by the information gain.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt, label
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from .errors import OptionsError
from .grid import OccupancyGridChecker

__all__ = [
    "COST_MODES",
    "DROP_BLACKLISTED",
    "DROP_EXPLORED",
    "DROP_INFLATED",
    "DROP_LOW_GAIN",
    "DROP_OCCUPIED",
    "DROP_OUTSIDE",
    "DROP_UNREACHABLE",
    "STRATEGIES",
    "Assigner",
    "AssignerOptions",
    "Candidate",
    "Decision",
    "Dropped",
    "cluster_points",
    "escape_target",
    "information_gain",
    "open_tour_lengths",
    "reachable_within",
    "region_gain",
    "snap_to_free",
    "travel_cost",
    "traversable_mask",
    "visible_gain",
]

#: The scoring strategies :class:`AssignerOptions` accepts.
STRATEGIES = ("revenue", "umari", "nearest")
#: The gain measures :class:`AssignerOptions` accepts.
GAIN_MODES = ("area", "visible", "region")
#: The travel costs :class:`AssignerOptions` accepts for the revenue strategy.
COST_MODES = ("path", "tour")
#: At most this many candidates (the nearest by path cost) are toured; farther ones wait their turn.
TOUR_MAX_CANDIDATES = 40
#: Reasons a candidate is dropped (``Dropped.reason``).
DROP_OUTSIDE = "outside map"
DROP_OCCUPIED = "occupied"
DROP_EXPLORED = "explored"
DROP_INFLATED = "inflated"
DROP_UNREACHABLE = "unreachable"
DROP_BLACKLISTED = "blacklisted"
DROP_LOW_GAIN = "low gain"
_UNKNOWN = -1
_SQRT2 = math.sqrt(2.0)
_RTOL = 1e-9  # radius tests include cells exactly on the circle despite rounding
_GATHER_ELEMENTS = 1 << 22  # window elements per chunk of information_gain


# -- options ------------------------------------------------------------------------------------------
def _number(name: str, value: Any, *, low: float = 0.0, strict: bool = False, unit: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise OptionsError(f"AssignerOptions: {name} must be a number{unit}, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (v <= low if strict else v < low):
        raise OptionsError(f"AssignerOptions: {name} must be a finite number {'>' if strict else '>='} {low:g}"
                           f"{unit}, got {value!r}")
    return v


@dataclass(frozen=True)
class AssignerOptions:
    """Every setting of :class:`Assigner`; validated on construction (:class:`~rrtcore.errors.OptionsError`).

    Attributes:
        strategy: "revenue" (lambda * h * gain - path cost), "umari" (same with straight-line distance, the
            original) or "nearest" (smallest path cost, explore_lite-like).
        gain_weight: lambda [m per m^2]: how many metres of travel one m^2 of unknown area is worth, > 0.
        hysteresis_gain: h >= 1, multiplies the gain of candidates within ``hysteresis_radius`` of the robot.
        hysteresis_radius: [m], >= 0.
        info_radius: [m], > 0: radius of the disk whose unknown area is a candidate's gain (for
            ``gain_mode="region"``: how far the rays that seed the region reach).
        gain_mode: "area" (unknown area in the disk), "visible" (unknown cells in the disk visible from
            the goal by ray casting, :func:`visible_gain`) or "region" (the unknown region those visible
            cells open, flood-filled out to ``region_radius``, :func:`region_gain`).
        region_radius: [m], > 0: how far the region of ``gain_mode="region"`` is filled.
        cost_mode: revenue's cost: "path" (the path cost to the goal) or "tour" (the path cost plus an open
            tour from the goal through the other candidates, :func:`open_tour_lengths`); "tour" needs
            ``strategy="revenue"``.
        visible_rays: rays per goal for ``gain_mode="visible"``, >= 8.
        robot_radius: [m], >= 0: the inflation of occupied cells; the robot's centre may only be on cells
            farther than this from every occupied cell.
        min_gain: [m^2], >= 0: candidates with less gain are dropped ("low gain").
        cluster_radius: [m], > 0: frontier points closer than this are one cluster (connected components).
        frontier_radius: [m], >= 0: a point with no unknown cell within this distance is explored.
        snap_radius: [m], > 0: how far a cluster centre may be moved to a cell where the robot fits.
        snap_margin: [m], >= 0: a goal cell is at least ``robot_radius + snap_margin`` from every obstacle, so
            the walls the next scans add near it do not put it inside the planner's inflation.
        blacklist_radius: [m], > 0: candidates within this distance of a failed goal are dropped.
        blacklist_window: [m], > 0: half-size of the square around a failed goal whose count of known cells
            is watched; the goal is released when the count changes by ``blacklist_min_change`` cells.
        blacklist_min_change: cells, >= 1.
        blacklist_timeout_s: [s] of sim time after which a blacklisted goal is released; None: never by time.
        max_visits: goals that ended this many times within ``blacklist_radius`` of one place (reached, seen
            on the way or failed) blacklist that place for good, whatever the map does near it; None: never.
            A frontier whose cells the lidar keeps seeing and losing again (a furniture edge, grazing beams)
            otherwise draws the robot back and forth between two such places until the run's time is up.
        goal_timeout_s: [s] a goal may stay current before it counts as failed; None: no time budget.
        switch_margin: [m] of revenue, >= 0: while the robot drives to a goal, :meth:`Assigner.reconsider`
            switches to a candidate whose revenue beats the goal's own (scored from where the robot is now)
            by more than this, as Umari's assigner re-assigns every cycle; None: a goal is kept until it ends.
        done_cycles: K >= 1: exploration is done after K decisions in a row without a candidate (15: the
            frontier detectors' trees need a few seconds to reach a far corner of a large map; 5 ended one
            office run at 52%).
        max_pool_points: >= 1: the pool keeps at most this many frontier points (the newest).
        occupied_threshold: values >= this (1..100) are occupied.
    """

    strategy: str = "revenue"
    gain_weight: float = 3.0
    hysteresis_gain: float = 2.0
    hysteresis_radius: float = 3.0
    info_radius: float = 1.0
    gain_mode: str = "area"
    region_radius: float = 3.0
    cost_mode: str = "path"
    visible_rays: int = 180
    robot_radius: float = 0.3
    min_gain: float = 0.5
    cluster_radius: float = 0.5
    frontier_radius: float = 0.15
    snap_radius: float = 1.0
    snap_margin: float = 0.1
    blacklist_radius: float = 0.5
    blacklist_window: float = 1.0
    blacklist_min_change: int = 10
    blacklist_timeout_s: float | None = 120.0
    max_visits: int | None = 3
    goal_timeout_s: float | None = None
    switch_margin: float | None = None
    done_cycles: int = 15
    max_pool_points: int = 20000
    occupied_threshold: int = 50

    @property
    def gain_radius(self) -> float:
        """How far from a goal its gain counts [m]: ``region_radius`` for ``gain_mode="region"``, else
        ``info_radius``."""
        return self.region_radius if self.gain_mode == "region" else self.info_radius

    @property
    def max_gain(self) -> float:
        """The most unknown area [m^2] a goal's gain can count: the disc of :attr:`gain_radius`. A frontier
        has known space on one side, so its gain rarely reaches half of this, and a ``min_gain`` near it
        drops nearly every frontier."""
        return math.pi * self.gain_radius ** 2

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise OptionsError(f"AssignerOptions: unknown strategy {self.strategy!r}; choose one of: "
                               f"{', '.join(STRATEGIES)}")
        if self.gain_mode not in GAIN_MODES:
            raise OptionsError(f"AssignerOptions: unknown gain_mode {self.gain_mode!r}; choose one of: "
                               f"{', '.join(GAIN_MODES)}")
        if self.cost_mode not in COST_MODES:
            raise OptionsError(f"AssignerOptions: unknown cost_mode {self.cost_mode!r}; choose one of: "
                               f"{', '.join(COST_MODES)}")
        if self.cost_mode == "tour" and self.strategy != "revenue":
            raise OptionsError(f"AssignerOptions: cost_mode 'tour' is revenue's; strategy {self.strategy!r} "
                               "scores by its own cost")
        _number("gain_weight", self.gain_weight, strict=True, unit=" [m/m^2]")
        _number("hysteresis_gain", self.hysteresis_gain, low=1.0)
        for name in ("hysteresis_radius", "robot_radius", "frontier_radius", "snap_margin"):
            _number(name, getattr(self, name), unit=" [m]")
        for name in ("info_radius", "region_radius", "cluster_radius", "snap_radius", "blacklist_radius",
                     "blacklist_window"):
            _number(name, getattr(self, name), strict=True, unit=" [m]")
        _number("min_gain", self.min_gain, unit=" [m^2]")
        for name in ("blacklist_timeout_s", "goal_timeout_s"):
            if getattr(self, name) is not None:
                _number(name, getattr(self, name), strict=True, unit=" [s] (or None)")
        if self.switch_margin is not None:
            _number("switch_margin", self.switch_margin, unit=" [m] (or None)")
        for name, low in (("visible_rays", 8), ("blacklist_min_change", 1), ("done_cycles", 1),
                          ("max_pool_points", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < low:
                raise OptionsError(f"AssignerOptions: {name} must be an integer >= {low}, got {v!r}")
        v = self.max_visits
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1):
            raise OptionsError(f"AssignerOptions: max_visits must be an integer >= 1 or None, got {v!r}")
        t = self.occupied_threshold
        if isinstance(t, bool) or not isinstance(t, int | np.integer) or not 1 <= t <= 100:
            raise OptionsError(f"AssignerOptions: occupied_threshold must be an integer in 1..100, got {t!r}")


# -- grid helpers ---------------------------------------------------------------------------------------
def _as_grid(grid: ArrayLike) -> NDArray[np.integer]:
    g = np.asarray(grid)
    if g.ndim != 2 or g.size == 0 or not np.issubdtype(g.dtype, np.integer):
        raise OptionsError(f"grid must be a non-empty 2D integer (rows, cols) array, got shape {g.shape} and "
                           f"dtype {g.dtype}")
    return g


def _cells(points: NDArray[np.float64], resolution: float, origin: ArrayLike) -> NDArray[np.intp]:
    """(n, 2) integer (row, col) of world points (n, 2) [m] by the floor rule (may lie outside the grid)."""
    u = np.floor((points - np.asarray(origin, dtype=float).reshape(2)) / resolution)
    return u[:, ::-1].astype(np.intp)


def _centres(cells: NDArray[np.intp], resolution: float, origin: ArrayLike) -> NDArray[np.float64]:
    """(n, 2) world (x, y) [m] of the centres of cells (n, 2) given as (row, col)."""
    return np.asarray(origin, dtype=float).reshape(2) + (cells[:, ::-1] + 0.5) * resolution


def _inside(cells: NDArray[np.intp], shape: tuple[int, ...]) -> NDArray[np.bool_]:
    return (cells[:, 0] >= 0) & (cells[:, 0] < shape[0]) & (cells[:, 1] >= 0) & (cells[:, 1] < shape[1])


def _disk(radius_cells: float) -> NDArray[np.bool_]:
    """(2R+1, 2R+1) cells whose centre is within ``radius_cells`` of the middle cell's centre."""
    r = math.floor(radius_cells * (1.0 + _RTOL))
    d = np.arange(-r, r + 1)
    return (d[:, None] ** 2 + d[None, :] ** 2) <= (radius_cells * (1.0 + _RTOL)) ** 2


def traversable_mask(grid: ArrayLike, resolution: float, inflation: float,
                     occupied_threshold: int = 50) -> NDArray[np.bool_]:
    """(rows, cols) True where the robot's centre may be: known free, farther than ``inflation`` [m] from
    every occupied cell centre (exactly :class:`~rrtcore.grid.OccupancyGridChecker`'s unblocked cells)."""
    checker = OccupancyGridChecker(_as_grid(grid), resolution, (0.0, 0.0), inflation_radius=inflation,
                                   occupied_threshold=occupied_threshold)
    return ~checker.blocked


# -- pure functions -----------------------------------------------------------------------------------
def _cluster_labels(p: NDArray[np.float64], radius: float) -> tuple[int, NDArray[np.intp]]:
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
    k, labels = _cluster_labels(p, radius)
    counts = np.bincount(labels, minlength=k)
    sums = np.stack([np.bincount(labels, weights=p[:, i], minlength=k) for i in (0, 1)], axis=1)
    means = sums / counts[:, None]  # (k, 2)
    if representative == "mean":
        return means
    d = np.linalg.norm(p - means[labels], axis=1)
    order = np.lexsort((d, labels))  # by label, then by distance to the mean
    first = np.searchsorted(labels[order], np.arange(k))
    return p[order[first]]


def information_gain(grid: ArrayLike, resolution: float, origin: ArrayLike, points: ArrayLike,
                     radius: float) -> NDArray[np.float64]:
    """Unknown area [m^2] within ``radius`` of each point.

    The gain of a point is ``resolution**2`` times the number of unknown (-1) grid cells whose centre is
    within ``radius`` [m] of the centre of the point's cell. Vectorised: the disk windows of all points are
    gathered from a padded unknown mask at once (in chunks bounding memory) and summed; no per-cell loop.

    Args:
        grid: (rows, cols) ROS occupancy.
        resolution: [m/cell].
        origin: (x, y) [m] of cell (0, 0)'s lower-left corner.
        points: (k, 2) [m]; points off the grid count the grid cells within their disk (0 when far off).
        radius: [m], > 0.

    Returns:
        (k,) unknown area [m^2].
    """
    g = _as_grid(grid)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    disk = _disk(radius / resolution)
    r = disk.shape[0] // 2
    unknown = np.pad(g == _UNKNOWN, 2 * r, constant_values=False)
    cells = _cells(p, resolution, origin)  # (k, 2) (row, col)
    ok = np.all((cells >= -r) & (cells < np.array(g.shape) + r), axis=1)  # windows that touch the grid
    starts = np.where(ok[:, None], cells + r, 0)  # window's first (row, col) in the padded mask
    out = np.zeros(p.shape[0])
    idx = np.flatnonzero(ok)
    dr, dc = np.nonzero(disk)  # (m,) offsets of the disk's cells in the window
    flat = unknown.reshape(-1)
    step = max(1, _GATHER_ELEMENTS // max(dr.size, 1))
    for s in range(0, idx.size, step):
        sl = idx[s:s + step]
        base = starts[sl, 0] * unknown.shape[1] + starts[sl, 1]  # (c,)
        offs = dr * unknown.shape[1] + dc  # (m,)
        out[sl] = flat[base[:, None] + offs[None, :]].sum(axis=1)
    return out * resolution ** 2


@functools.lru_cache(maxsize=8)
def _ray_cells(radius_cells: float, n_rays: int) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]]:
    """The cells the rays of :func:`visible_gain` cross, as offsets from the start cell, the same for every
    start: (a, L) row and column offsets of the distinct cells each of the ``n_rays`` rays reaches in order,
    the last one repeated up to the longest ray's count L, and (a, L) whether each cell's centre is within
    the radius. A ray leaves the start cell's centre and is marched in quarter-cell steps; consecutive
    steps in one cell are one entry, which is what makes the march about 3x cheaper than step by step."""
    ang = np.linspace(0.0, 2.0 * math.pi, n_rays, endpoint=False)
    steps = np.arange(1, math.floor(4.0 * radius_cells) + 1) * 0.25  # (s,) in cells
    dc = np.floor(0.5 + np.cos(ang)[:, None] * steps[None, :]).astype(np.intp)  # (a, s)
    dr = np.floor(0.5 + np.sin(ang)[:, None] * steps[None, :]).astype(np.intp)
    new = np.ones(dc.shape, dtype=bool)
    new[:, 1:] = (dc[:, 1:] != dc[:, :-1]) | (dr[:, 1:] != dr[:, :-1])
    firsts = [np.flatnonzero(row) for row in new]  # per ray, the step that enters each of its cells
    length = max((f.size for f in firsts), default=0)
    pick = np.array([np.pad(f, (0, length - f.size), mode="edge") for f in firsts],
                    dtype=np.intp).reshape(n_rays, length)
    off_r, off_c = np.take_along_axis(dr, pick, axis=1), np.take_along_axis(dc, pick, axis=1)
    near = off_r.astype(float) ** 2 + off_c.astype(float) ** 2 <= (radius_cells * (1.0 + _RTOL)) ** 2
    for a in (off_r, off_c, near):
        a.setflags(write=False)
    return off_r, off_c, near


def _visible_unknown(g: NDArray[np.integer], resolution: float, origin: ArrayLike, p: NDArray[np.float64],
                     radius: float, n_rays: int, occupied_threshold: int
                     ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """The distinct unknown cells the rays of each point reach within ``radius`` (see :func:`visible_gain`):
    (point index, row, col), each (m,)."""
    rows, cols = g.shape
    off_r, off_c, near = _ray_cells(radius / resolution, int(n_rays))
    if off_r.size == 0:
        return (np.zeros(0, dtype=np.intp),) * 3
    # the grid in a border of occupied cells as wide as a ray is long: leaving the grid stops a ray
    pad = int(max(np.abs(off_r).max(), np.abs(off_c).max())) + 1
    padded = np.full((rows + 2 * pad, cols + 2 * pad), occupied_threshold, dtype=g.dtype)
    padded[pad:pad + rows, pad:pad + cols] = g
    width = cols + 2 * pad
    flat = padded.reshape(-1)
    offsets = off_r * width + off_c  # (a, L) flat offsets in the padded grid
    cells = _cells(p, resolution, origin)
    idx = np.flatnonzero(_inside(cells, g.shape))  # a ray's first cell is its start's: off the grid, it stops there
    found = []
    chunk = max(1, _GATHER_ELEMENTS // offsets.size)
    for s0 in range(0, idx.size, chunk):
        sl = idx[s0:s0 + chunk]
        at = ((cells[sl, 0] + pad) * width + cells[sl, 1] + pad)[:, None, None] + offsets[None]  # (c, a, L)
        val = flat[at]
        alive = np.cumsum(val >= occupied_threshold, axis=2) == 0  # cells before the first occupied one
        hit = alive & near[None] & (val == _UNKNOWN)
        c_idx, _, _ = np.nonzero(hit)
        f = at[hit]
        found.append(np.unique(sl[c_idx] * (rows * cols) + (f // width - pad) * cols + (f % width - pad)))
    key = np.concatenate(found) if found else np.zeros(0, dtype=np.intp)
    return key // (rows * cols), (key % (rows * cols)) // cols, key % cols


def visible_gain(grid: ArrayLike, resolution: float, origin: ArrayLike, points: ArrayLike, radius: float,
                 n_rays: int = 180, occupied_threshold: int = 50) -> NDArray[np.float64]:
    """Unknown area [m^2] within ``radius`` of each point that is visible from it (ray casting).

    ``n_rays`` rays leave the centre of each point's cell at equal angles; each is marched in steps of a
    quarter cell up to ``radius`` and stops at the first occupied cell or the grid's edge. The gain is
    ``resolution**2`` times the number of distinct unknown cells the rays of a point reach whose centre is
    within ``radius`` of the start (so it never exceeds :func:`information_gain`; unknown cells do not
    block: what is behind them is unknown too). The rays' cells, as offsets from the start cell, are the same
    for every point and are worked out once per radius (:func:`_ray_cells`); the march is vectorised over
    points, rays and cells.

    Note: rrtcore does not depend on ``sim`` (so not on ``sim.ray_traversal.ray_cells``); quarter-cell
    marching can skip a cell a ray only clips at a corner, which is immaterial for a gain estimate.

    Args:
        grid, resolution, origin: the map (see :func:`information_gain`).
        points: (k, 2) [m].
        radius: [m], > 0.
        n_rays: rays per point, >= 1.
        occupied_threshold: values >= this are occupied (block rays).

    Returns:
        (k,) visible unknown area [m^2].
    """
    g = _as_grid(grid)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if p.shape[0] == 0:
        return np.zeros(0)
    idx, _, _ = _visible_unknown(g, resolution, origin, p, radius, n_rays, occupied_threshold)
    return np.bincount(idx, minlength=p.shape[0]) * resolution ** 2


#: 4-connectivity inside each window of a (k, w, w) stack, none across windows (the regions of
#: :func:`region_gain` do not leak through a wall drawn as a diagonal line of cells).
_WINDOW_CROSS = np.zeros((3, 3, 3), dtype=bool)
_WINDOW_CROSS[1] = [[False, True, False], [True, True, True], [False, True, False]]


#: [m] :func:`region_gain` treats cells this close to an occupied cell as walls, so that its fill does not
#: leak through the few unseen cells of a wall the lidar has mostly drawn (a gap up to about twice this
#: wide closes; a doorway stays open).
REGION_GAP_RADIUS = 0.15


def region_gain(grid: ArrayLike, resolution: float, origin: ArrayLike, points: ArrayLike, radius: float,
                seed_radius: float, n_rays: int = 180, occupied_threshold: int = 50,
                gap_radius: float = REGION_GAP_RADIUS) -> NDArray[np.float64]:
    """Unknown area [m^2] behind what each point sees: the unknown region it opens, within ``radius``.

    Cells within ``gap_radius`` of an occupied cell count as walls here. The unknown cells visible from
    the point within ``seed_radius`` (:func:`visible_gain`'s rays, stopped by those walls) seed a flood
    fill through 4-connected unknown cells, off the walls, whose centre is within ``radius`` of the
    point's cell centre; the gain is the area filled. A doorway into an unexplored room opens a region
    that fills the disk, a nook or a gap behind furniture one as small as itself, although both look
    alike within ``seed_radius``: this is what lets revenue tell them apart. Unknown space on the far
    side of a wall is not seeded (the rays stop at it) and is not reached through the few unseen cells of
    a wall drawn almost whole (gaps narrower than about ``2 * gap_radius``), so the outside of a building
    does not count. Vectorised: the disk windows of all points are labelled in one pass
    (``scipy.ndimage.label`` on the (k, w, w) stack, no connectivity across windows).

    Args:
        grid, resolution, origin: the map (see :func:`information_gain`).
        points: (k, 2) [m].
        radius: [m], > 0: the region is cut at this distance.
        seed_radius: [m], > 0: rays that find the seeds reach this far (at most ``radius``).
        n_rays: rays per point, >= 1.
        occupied_threshold: values >= this are occupied.
        gap_radius: [m], >= 0 (0: only occupied cells are walls).

    Returns:
        (k,) unknown area [m^2], >= the point's :func:`visible_gain` at ``min(seed_radius, radius)`` when
        ``gap_radius`` is 0.
    """
    g = _as_grid(grid)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    k = p.shape[0]
    if k == 0:
        return np.zeros(0)
    occupied = g >= occupied_threshold
    if gap_radius > 0 and occupied.any():
        walls = distance_transform_edt(~occupied, sampling=resolution) <= gap_radius * (1.0 + _RTOL)
        g = np.where(walls, np.int8(max(occupied_threshold, 1)), g).astype(g.dtype)
    disk = _disk(radius / resolution)
    r = disk.shape[0] // 2
    unknown = np.pad(g == _UNKNOWN, 2 * r, constant_values=False)
    cells = _cells(p, resolution, origin)  # (k, 2) (row, col)
    out = np.zeros(k)
    idx, row, col = _visible_unknown(g, resolution, origin, p, min(seed_radius, radius), n_rays,
                                     occupied_threshold)
    near = np.all((cells >= -r) & (cells < np.array(g.shape) + r), axis=1)  # windows that touch the grid
    wr = np.arange(-r, r + 1)
    per = max(1, _GATHER_ELEMENTS // disk.size)
    for s0 in range(0, k, per):
        sl = np.arange(s0, min(k, s0 + per))
        sl = sl[near[sl]]
        if sl.size == 0:
            continue
        rr = cells[sl, 0, None] + 2 * r + wr[None, :]  # (c, w) rows in the padded mask
        cc = cells[sl, 1, None] + 2 * r + wr[None, :]
        win = unknown[rr[:, :, None], cc[:, None, :]] & disk[None]  # (c, w, w)
        seeds = np.zeros_like(win)
        pos = np.full(k, -1)
        pos[sl] = np.arange(sl.size)
        mine = pos[idx] >= 0
        seeds[pos[idx[mine]], row[mine] - cells[idx[mine], 0] + r, col[mine] - cells[idx[mine], 1] + r] = True
        labels, _ = label(win, structure=_WINDOW_CROSS)
        good = np.zeros(labels.max() + 1, dtype=bool)
        good[labels[seeds & win]] = True
        good[0] = False
        out[sl] = good[labels].sum(axis=(1, 2))
    return out * resolution ** 2


def _grid_graph(free: NDArray[np.bool_], resolution: float) -> tuple[NDArray[np.intp], list[NDArray[np.intp]],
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


def _travel_from_mask(free: NDArray[np.bool_], resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                      escape_radius: float) -> NDArray[np.float64]:
    rows, cols = free.shape
    n = int(free.sum())
    ids, src, dst, w = _grid_graph(free, resolution)
    # a virtual source (node n) linked to the robot's cell, or to the free cells near it when that is blocked
    robot = np.asarray(robot_xy, dtype=float).reshape(1, 2)
    cell = _cells(robot, resolution, origin)[0]
    if 0 <= cell[0] < rows and 0 <= cell[1] < cols and free[cell[0], cell[1]]:
        seeds = cell[None, :]
    else:
        rr = math.ceil(escape_radius / resolution) + 1
        r_lo, r_hi = max(0, cell[0] - rr), min(rows, cell[0] + rr + 1)
        c_lo, c_hi = max(0, cell[1] - rr), min(cols, cell[1] + rr + 1)
        sr, sc = np.nonzero(free[r_lo:r_hi, c_lo:c_hi]) if r_lo < r_hi and c_lo < c_hi else ((), ())
        seeds = np.stack([np.asarray(sr, dtype=np.intp) + r_lo, np.asarray(sc, dtype=np.intp) + c_lo], axis=1)
    d0 = np.linalg.norm(_centres(seeds, resolution, origin) - robot, axis=1)  # (s,) [m]
    if seeds.shape[0] and not (0 <= cell[0] < rows and 0 <= cell[1] < cols and free[cell[0], cell[1]]):
        near = d0 <= escape_radius * (1.0 + _RTOL)
        seeds, d0 = seeds[near], d0[near]
    out = np.full(free.shape, np.inf)
    if seeds.shape[0] == 0:
        return out
    src.append(np.full(seeds.shape[0], n))
    dst.append(ids[seeds[:, 0], seeds[:, 1]])
    w.append(np.maximum(d0, 1e-12))  # explicit zero weights would not be edges
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(n + 1, n + 1))
    dist = dijkstra(graph.tocsr(), directed=False, indices=n)
    out[free] = dist[:n]
    return out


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
    return _travel_from_mask(free, resolution, origin, robot_xy, radius)


def reachable_within(grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                     goal_xy: ArrayLike, inflation: float, radius: float, occupied_threshold: int = 50) -> bool:
    """True when some cell whose centre is within ``radius`` [m] of ``goal_xy`` is reachable from the robot
    on the inflated grid (:func:`travel_cost`): the global planner can then reach the goal or move it there
    (its goal snap). False for a goal off the grid or in an occupied cell, which the planner refuses rather
    than moves. One Dijkstra pass."""
    g = _as_grid(grid)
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
    g = _as_grid(grid)
    res = float(resolution)
    org = np.asarray(origin, dtype=float).reshape(2)
    free = traversable_mask(g, res, inflation, occupied_threshold)
    total = int(free.sum())
    if total == 0:
        return None
    here = np.isfinite(_travel_from_mask(free, res, org, robot_xy, inflation + 2.0 * res))
    if here.sum() > max_share * total:
        return None
    # the other regions of the traversable grid: the components of travel_cost's graph
    _, src, dst, _ = _grid_graph(free, res)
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


@functools.lru_cache(maxsize=8)
def _disk_offsets(radius_cells: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(row, col) offsets of the cells of :func:`_disk`, nearest first (ties in row-major order), read-only."""
    disk = _disk(radius_cells)
    r = disk.shape[0] // 2
    dr, dc = np.nonzero(disk)
    dr, dc = dr - r, dc - r
    order = np.argsort(dr ** 2 + dc ** 2, kind="stable")
    dr, dc = dr[order], dc[order]
    dr.setflags(write=False)
    dc.setflags(write=False)
    return dr, dc


def _snap_many(good: NDArray[np.bool_], los: OccupancyGridChecker | None, resolution: float, origin: ArrayLike,
               points: NDArray[np.float64], max_radius: float) -> NDArray[np.float64]:
    """(n, 2) the centre [m] of the nearest ``good`` cell to each point's cell within ``max_radius`` that
    sees the point (``los``: segment free of occupied cells, the point's own cell excepted); NaN if none.
    Of cells at the same distance, the first in row-major order of their offsets is taken."""
    out = np.full(points.shape, np.nan)
    if points.shape[0] == 0 or not good.any():
        return out
    rows, cols = good.shape
    cells = _cells(points, resolution, origin)
    dr, dc = _disk_offsets(max_radius / resolution)
    idx = np.flatnonzero(_inside(cells, good.shape))
    # fast path: each point's nearest good cell, from one gather over the disks of all points
    first = np.full(points.shape[0], -1)
    chunk = max(1, _GATHER_ELEMENTS // dr.size)
    for s0 in range(0, idx.size, chunk):
        sl = idx[s0:s0 + chunk]
        rr, cc = cells[sl, 0:1] + dr[None, :], cells[sl, 1:2] + dc[None, :]  # (c, m)
        on = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        hit = on & good[np.clip(rr, 0, rows - 1), np.clip(cc, 0, cols - 1)]
        first[sl] = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
    some = idx[first[idx] >= 0]  # points with a good cell in their disk
    cand = _centres(np.stack([cells[some, 0] + dr[first[some]], cells[some, 1] + dc[first[some]]], axis=1),
                    resolution, origin)
    ok = np.ones(some.size, dtype=bool)
    if los is not None and some.size:
        ok = los.segments_first_hit(cand, points[some]) >= 1.0
    out[some[ok]] = cand[ok]
    # slow path (points whose nearest good cell does not see them): every good cell in the disk, by distance
    for i in some[~ok]:
        rr, cc = cells[i, 0] + dr, cells[i, 1] + dc
        m = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        rr, cc = rr[m], cc[m]
        g = good[rr, cc]
        c = _centres(np.stack([rr[g], cc[g]], axis=1), resolution, origin)
        seen = los.segments_first_hit(c, np.repeat(points[i:i + 1], c.shape[0], axis=0)) >= 1.0
        if seen.any():
            out[i] = c[int(np.argmax(seen))]
    return out


def snap_to_free(grid: ArrayLike, resolution: float, origin: ArrayLike, point: ArrayLike, robot_radius: float,
                 reachable: ArrayLike | None = None, max_radius: float = 1.0,
                 occupied_threshold: int = 50) -> NDArray[np.float64] | None:
    """The nearest place near ``point`` where the robot fits: a cell centre, or None.

    The cell must be traversable (:func:`traversable_mask` with ``robot_radius``: known free and its
    inflated footprint free), reachable when ``reachable`` is given, within ``max_radius`` [m] of the centre
    of ``point``'s cell, and must see ``point`` (the straight segment to it crosses no occupied cell except
    ``point``'s own; unknown cells do not block), so a goal is never moved through a wall.

    Args:
        grid, resolution, origin: the map (ROS occupancy, [m/cell], (x, y) [m]).
        point: (2,) [m].
        robot_radius: [m], >= 0.
        reachable: optional (rows, cols) bool mask, or a path-cost field [m] (finite = reachable).
        max_radius: [m], > 0.
        occupied_threshold: values >= this are occupied.

    Returns:
        (2,) the chosen cell's centre [m], or None when no cell qualifies.
    """
    g = _as_grid(grid)
    good = traversable_mask(g, resolution, robot_radius, occupied_threshold)
    if reachable is not None:
        m = np.asarray(reachable)
        good &= m if m.dtype == bool else np.isfinite(m)
    los = OccupancyGridChecker(g, resolution, origin, unknown_is_free=True, occupied_threshold=occupied_threshold)
    p = np.asarray(point, dtype=float).reshape(1, 2)
    out = _snap_many(good, los, resolution, origin, p, max_radius)[0]
    return None if np.isnan(out).any() else out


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
        out[i] += _nn_tour(d[i], d, seen)
    return out


def _nn_tour(start: NDArray[np.float64], pair: NDArray[np.float64], seen: NDArray[np.bool_]) -> float:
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


def _pairwise_travel(free: NDArray[np.bool_], resolution: float, origin: ArrayLike,
                     points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(k, k) path costs [m] between points on traversable cells (inf where a point is off the graph or
    cut off), from one multi-source Dijkstra pass."""
    k = points.shape[0]
    out = np.full((k, k), np.inf)
    if k == 0:
        return out
    ids, src, dst, w = _grid_graph(free, resolution)
    n = int(free.sum())
    cells = _cells(points, resolution, origin)
    on = _inside(cells, free.shape)
    node = np.full(k, -1, dtype=np.intp)
    node[on] = ids[cells[on, 0], cells[on, 1]]
    ok = np.flatnonzero(node >= 0)
    if ok.size == 0 or n == 0:
        return out
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)).tocsr()
    dist = dijkstra(graph, directed=False, indices=node[ok])  # (len(ok), n)
    out[np.ix_(ok, ok)] = dist[:, node[ok]]
    return out


# -- the assigner -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Candidate:
    """One scored goal candidate (a snapped cluster centre)."""

    centre: tuple[float, float]  # cluster centre [m]
    goal: tuple[float, float]  # snapped goal [m]
    points: int  # frontier points in the cluster
    gain: float  # information gain [m^2]
    cost: float  # the strategy's cost [m]: path cost (revenue, nearest) or straight-line distance (umari)
    path_cost: float  # path cost [m] from the distance field
    hysteresis: float  # h factor applied (1 or hysteresis_gain)
    revenue: float  # lambda * h * gain - cost; for "nearest", -cost


@dataclass(frozen=True)
class Dropped:
    """A candidate (a pool point or a cluster) the filter dropped, and why."""

    point: tuple[float, float]  # [m]
    reason: str  # one of the DROP_* constants
    detail: str  # a sentence a person can read


@dataclass(frozen=True)
class Decision:
    """What :meth:`Assigner.decide` chose and why."""

    goal: tuple[float, float] | None  # [m]
    reason: str
    strategy: str
    gain: float | None = None  # [m^2] of the chosen goal
    cost: float | None = None  # [m]
    revenue: float | None = None
    candidates: tuple[Candidate, ...] = ()  # the valid ones, best first
    dropped: tuple[Dropped, ...] = ()
    done: bool = False
    done_reason: str | None = None
    cycles_without_goal: int = 0
    notes: tuple[str, ...] = ()  # events of this cycle: goals released from the blacklist, goal timeouts
    pool_size: int = 0  # frontier points kept after this decision
    elapsed_s: float = 0.0  # wall time of the decision [s]


@dataclass
class _Blacklisted:
    goal: NDArray[np.float64]  # (2,) [m]
    since_s: float
    known: int  # known cells in the window when blacklisted
    why: str
    permanent: bool = False  # kept whatever the map does (max_visits)


@dataclass
class _Visit:
    goal: NDArray[np.float64]  # (2,) [m]: the first goal that ended here
    ended: int = 0  # goals that ended within blacklist_radius of it


@dataclass
class _State:
    pool: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 2)))
    blacklist: list[_Blacklisted] = field(default_factory=list)
    visits: list[_Visit] = field(default_factory=list)
    cycles_without_goal: int = 0
    goal: NDArray[np.float64] | None = None
    goal_since_s: float = 0.0
    grid: NDArray[np.integer] | None = None
    resolution: float = 1.0
    origin: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))


@dataclass
class _Evaluation:
    """One pass of the filter and the scores (:meth:`Assigner._evaluate`)."""

    candidates: tuple[Candidate, ...]  # best first
    dropped: list[Dropped]
    notes: list[str]
    robot: NDArray[np.float64]  # (2,) [m]
    dist: NDArray[np.float64]  # path cost [m] from the robot to every cell (inf: unreachable)
    reachable: bool  # the robot reaches some cell
    pool_size: int
    t0: float  # perf_counter at the start
    free: NDArray[np.bool_]  # the traversable cells
    tour: tuple[NDArray[np.float64], NDArray[np.float64]] | None  # cost_mode "tour": the toured goals, their path costs


def _fmt(p: ArrayLike) -> str:
    x, y = np.asarray(p, dtype=float).reshape(2)
    return f"({x:.2f}, {y:.2f})"


class Assigner:
    """Frontier filter and goal assigner: a plain object, fed maps and frontier points, asked for goals.

    Args:
        options: the settings; None for the defaults.
    """

    def __init__(self, options: AssignerOptions | None = None) -> None:
        self.options = options if options is not None else AssignerOptions()
        self._s = _State()

    @property
    def pool(self) -> NDArray[np.float64]:
        """(m, 2) the frontier points kept [m] (a copy)."""
        return self._s.pool.copy()

    @property
    def blacklist(self) -> list[tuple[tuple[float, float], str]]:
        """The blacklisted goals [m] and why."""
        return [((float(b.goal[0]), float(b.goal[1])), b.why) for b in self._s.blacklist]

    @property
    def current_goal(self) -> tuple[float, float] | None:
        """The last goal assigned and not yet reported, [m]."""
        g = self._s.goal
        return None if g is None else (float(g[0]), float(g[1]))

    def _known_near(self, goal: NDArray[np.float64]) -> int:
        s, w = self._s, self.options.blacklist_window
        if s.grid is None:
            return 0
        lo = _cells((goal - w)[None, :], s.resolution, s.origin)[0]
        hi = _cells((goal + w)[None, :], s.resolution, s.origin)[0] + 1
        r0, c0 = max(0, lo[0]), max(0, lo[1])
        r1, c1 = min(s.grid.shape[0], hi[0]), min(s.grid.shape[1], hi[1])
        if r1 <= r0 or c1 <= c0:
            return 0
        return int(np.count_nonzero(s.grid[r0:r1, c0:c1] != _UNKNOWN))

    def report_result(self, goal: ArrayLike, reached: bool, now_s: float, why: str = "") -> None:
        """Tell the assigner how a goal ended; a failed goal is blacklisted.

        Args:
            goal: (2,) the goal [m] (as given in a :class:`Decision`).
            reached: True when the robot got there.
            now_s: sim time [s].
            why: optional reason for a failure, kept with the blacklist entry.
        """
        g = np.asarray(goal, dtype=float).reshape(2)
        s = self._s
        if s.goal is not None and np.linalg.norm(s.goal - g) <= self.options.blacklist_radius:
            s.goal = None
        if not reached:
            s.blacklist.append(_Blacklisted(g.copy(), float(now_s), self._known_near(g),
                                            why or "the goal was not reached"))
        o = self.options
        if o.max_visits is None:
            return
        visit = next((v for v in s.visits if np.linalg.norm(v.goal - g) <= o.blacklist_radius), None)
        if visit is None:
            visit = _Visit(g.copy())
            s.visits.append(visit)
        visit.ended += 1
        if visit.ended == o.max_visits:
            s.blacklist.append(_Blacklisted(visit.goal.copy(), float(now_s), self._known_near(visit.goal),
                                            f"{visit.ended} goals ended here (reached, seen on the way or "
                                            f"failed) and its frontier is still there", permanent=True))

    def _update_blacklist(self, now_s: float) -> list[str]:
        o, notes, keep = self.options, [], []
        for b in self._s.blacklist:
            if b.permanent:
                keep.append(b)
                continue
            known = self._known_near(b.goal)
            if abs(known - b.known) >= o.blacklist_min_change:
                notes.append(f"goal {_fmt(b.goal)} released from the blacklist: the map near it changed "
                             f"({b.known} -> {known} known cells)")
            elif o.blacklist_timeout_s is not None and now_s - b.since_s >= o.blacklist_timeout_s:
                notes.append(f"goal {_fmt(b.goal)} released from the blacklist after {now_s - b.since_s:.1f} s")
            else:
                keep.append(b)
        self._s.blacklist = keep
        return notes

    def gain_at(self, grid: ArrayLike, resolution: float, origin: ArrayLike, point: ArrayLike) -> float:
        """The information gain [m^2] of one goal on this map, as :meth:`decide` scores its candidates (the
        explorer asks it for the goal it is driving to: a frontier seen on the way leaves nothing to go for)."""
        g, org = _as_grid(grid), np.asarray(origin, dtype=float).reshape(2)
        pt = np.asarray(point, dtype=float).reshape(1, 2)
        return float(self._gains(g, float(resolution), org, pt)[0])

    def _gains(self, g: NDArray[np.integer], res: float, org: NDArray[np.float64],
               points: NDArray[np.float64]) -> NDArray[np.float64]:
        """(k,) the information gain [m^2] of each point by ``gain_mode``."""
        o = self.options
        if o.gain_mode == "visible":
            return visible_gain(g, res, org, points, o.info_radius, o.visible_rays, o.occupied_threshold)
        if o.gain_mode == "region":
            return region_gain(g, res, org, points, o.region_radius, o.info_radius, o.visible_rays,
                               o.occupied_threshold)
        return information_gain(g, res, org, points, o.info_radius)

    def _pooled(self, frontier_points: ArrayLike) -> NDArray[np.float64]:
        """The pool with the finite ones of ``frontier_points`` added, the newest ``max_pool_points`` kept."""
        new = np.asarray(frontier_points, dtype=float).reshape(-1, 2)
        return np.concatenate([self._s.pool, new[np.isfinite(new).all(axis=1)]])[-self.options.max_pool_points:]

    def _evaluate(self, grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                  frontier_points: ArrayLike, now_s: float) -> _Evaluation:
        """The filter and the scores: adds the points to the pool, updates the blacklist, returns the candidates."""
        t0 = time.perf_counter()
        o, s = self.options, self._s
        g = _as_grid(grid)
        res = float(resolution)
        org = np.asarray(origin, dtype=float).reshape(2)
        robot = np.asarray(robot_xy, dtype=float).reshape(2)
        s.grid, s.resolution, s.origin = g, res, org
        notes = self._update_blacklist(now_s)
        if s.goal is not None and o.goal_timeout_s is not None and now_s - s.goal_since_s > o.goal_timeout_s:
            notes.append(f"goal {_fmt(s.goal)} timed out after {now_s - s.goal_since_s:.1f} s; blacklisted")
            self.report_result(s.goal, False, now_s, why=f"not reached within {o.goal_timeout_s:g} s")

        pool = self._pooled(frontier_points)
        dropped: list[Dropped] = []

        # 1. per point: outside, occupied, explored (removed from the pool)
        cells = _cells(pool, res, org)
        inside = _inside(cells, g.shape)
        cl = np.clip(cells, 0, [g.shape[0] - 1, g.shape[1] - 1])
        occupied = inside & (g[cl[:, 0], cl[:, 1]] >= o.occupied_threshold)
        known = np.pad(g != _UNKNOWN, 1, constant_values=False)  # beyond the map is unknown
        to_unknown = distance_transform_edt(known, sampling=res)[1:-1, 1:-1]
        explored = inside & ~occupied & (to_unknown[cl[:, 0], cl[:, 1]] > o.frontier_radius * (1.0 + _RTOL))
        for mask, reason, text in ((~inside, DROP_OUTSIDE, "outside the map"),
                                   (occupied, DROP_OCCUPIED, "in an occupied cell"),
                                   (explored, DROP_EXPLORED, f"no unknown cell within {o.frontier_radius:g} m")):
            dropped.extend(Dropped((float(x), float(y)), reason, f"frontier point {_fmt((x, y))} is {text}")
                           for x, y in pool[mask])
        keep_pt = inside & ~occupied & ~explored
        pool, cells = pool[keep_pt], cells[keep_pt]
        # one point per cell (the newest): bounds the pool by the number of frontier cells
        key = (cells[:, 0] * g.shape[1] + cells[:, 1])[::-1]
        _, last = np.unique(key, return_index=True)
        pool = pool[np.sort(pool.shape[0] - 1 - last)]
        s.pool = pool

        # 2. cluster; 3. snap to a reachable cell where the robot fits and that sees the centre
        inflated = OccupancyGridChecker(g, res, (0.0, 0.0), inflation_radius=o.robot_radius,
                                        occupied_threshold=o.occupied_threshold)
        free = ~inflated.blocked  # traversable_mask's, with the distance field kept for the roomy cells
        dist = _travel_from_mask(free, res, org, robot, o.robot_radius + 2.0 * res)
        reachable = np.isfinite(dist)
        centres = cluster_points(pool, o.cluster_radius, "member") if pool.shape[0] else np.empty((0, 2))
        sizes = np.bincount(_cluster_labels(pool, o.cluster_radius)[1]) if pool.shape[0] else np.zeros(0, int)
        # (sizes: frontier points per cluster, for the log)
        los = OccupancyGridChecker(g, res, org, unknown_is_free=True, occupied_threshold=o.occupied_threshold)
        roomy = free & inflated.clear_of(o.robot_radius + o.snap_margin) if o.snap_margin else free
        goals = _snap_many(roomy & reachable, los, res, org, centres, o.snap_radius)
        late = np.isnan(goals).any(axis=1)
        if late.any() and o.snap_margin:  # no roomy cell near: a cell where the robot just fits will do
            goals[late] = _snap_many(free & reachable, los, res, org, centres[late], o.snap_radius)
        failed = np.isnan(goals).any(axis=1)
        fits = np.zeros(centres.shape[0], dtype=bool)
        if failed.any():
            fits[failed] = ~np.isnan(_snap_many(free, los, res, org, centres[failed], o.snap_radius)).any(axis=1)
        for i in np.flatnonzero(failed):
            c = centres[i]
            if fits[i]:
                dropped.append(Dropped((float(c[0]), float(c[1])), DROP_UNREACHABLE,
                                       f"cluster {_fmt(c)}: the robot fits within {o.snap_radius:g} m but no such "
                                       f"place is reachable from {_fmt(robot)}"))
            else:
                dropped.append(Dropped((float(c[0]), float(c[1])), DROP_INFLATED,
                                       f"cluster {_fmt(c)}: no free cell within {o.snap_radius:g} m where the robot "
                                       f"(radius {o.robot_radius:g} m) fits"))
        keep = np.flatnonzero(~failed)

        # 4. blacklist, gain
        if s.blacklist and keep.size:
            bl = np.stack([b.goal for b in s.blacklist])
            d_bl, j_bl = cKDTree(bl).query(goals[keep])
            hit = d_bl <= o.blacklist_radius
            for i, j in zip(keep[hit], j_bl[hit], strict=True):
                dropped.append(Dropped((float(centres[i, 0]), float(centres[i, 1])), DROP_BLACKLISTED,
                                       f"cluster {_fmt(centres[i])}: goal {_fmt(goals[i])} is within "
                                       f"{o.blacklist_radius:g} m of failed goal {_fmt(bl[j])} "
                                       f"({s.blacklist[j].why})"))
            keep = keep[~hit]
        gain = self._gains(g, res, org, goals[keep])
        low = gain < o.min_gain
        for i, gi in zip(keep[low], gain[low], strict=True):
            dropped.append(Dropped((float(centres[i, 0]), float(centres[i, 1])), DROP_LOW_GAIN,
                                   f"cluster {_fmt(centres[i])}: gain {gi:.3f} m^2 at goal {_fmt(goals[i])} is below "
                                   f"{o.min_gain:g} m^2"))
        keep, gain = keep[~low], gain[~low]

        # 5. score
        gk = goals[keep]
        gc = _cells(gk, res, org)
        path = dist[gc[:, 0], gc[:, 1]] if keep.size else np.zeros(0)
        tour = None
        if o.cost_mode == "tour" and keep.size:
            near = np.argsort(path, kind="stable")[:TOUR_MAX_CANDIDATES]
            tour = (gk[near], _pairwise_travel(free, res, org, gk[near]))
            toured = np.full(path.shape, np.inf)
            toured[near] = open_tour_lengths(path[near], tour[1])
        cost, h, revenue = self._score(gain, path, gk, robot, toured if tour is not None else None)
        order = np.lexsort((cost, -revenue))  # best revenue first; ties: the cheaper
        cands = tuple(Candidate((float(centres[i, 0]), float(centres[i, 1])), (float(goals[i, 0]), float(goals[i, 1])),
                                int(sizes[i]), float(gain[j]), float(cost[j]), float(path[j]), float(h[j]),
                                float(revenue[j])) for j, i in ((j, keep[j]) for j in order))
        return _Evaluation(cands, dropped, notes, robot, dist, bool(reachable.any()), pool.shape[0], t0, free, tour)

    def _score(self, gain: NDArray[np.float64], path: NDArray[np.float64], goals: NDArray[np.float64],
               robot: NDArray[np.float64], toured: NDArray[np.float64] | None = None,
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(cost, h, revenue) of goals (k, 2) with these gains and path costs (and tour costs, for
        ``cost_mode="tour"``), seen from ``robot``."""
        o = self.options
        straight = np.linalg.norm(goals - robot, axis=1)
        h = np.where(straight <= o.hysteresis_radius * (1.0 + _RTOL), o.hysteresis_gain, 1.0)
        cost = toured if toured is not None else straight if o.strategy == "umari" else path
        revenue = -cost if o.strategy == "nearest" else o.gain_weight * h * gain - cost
        return cost, h, revenue

    def _terms(self, c: Candidate) -> str:
        o = self.options
        if o.strategy == "nearest":
            return f"path cost {c.cost:.2f} m (nearest reachable frontier), gain {c.gain:.2f} m^2"
        kind = ("straight-line distance" if o.strategy == "umari" else
                f"tour cost (path {c.path_cost:.2f} m)" if o.cost_mode == "tour" else "path cost")
        return (f"revenue {c.revenue:.2f} = {o.gain_weight:g} x {c.hysteresis:g} x {c.gain:.2f} m^2 "
                f"- {c.cost:.2f} m {kind}")

    def decide(self, grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
               frontier_points: ArrayLike, now_s: float) -> Decision:
        """Add the new frontier points to the pool, re-filter the pool on this map, and choose a goal.

        Args:
            grid: (rows, cols) ROS occupancy (-1 unknown, 0..100); not copied, not modified.
            resolution: [m/cell], > 0.
            origin: (x, y) [m] of cell (0, 0)'s lower-left corner.
            robot_xy: (2,) the robot's position [m].
            frontier_points: (n, 2) new frontier points [m] (may be empty).
            now_s: sim time [s].

        Returns:
            The :class:`Decision`.
        """
        ev = self._evaluate(grid, resolution, origin, robot_xy, frontier_points, now_s)
        o, s = self.options, self._s
        cands, dropped, notes = ev.candidates, ev.dropped, ev.notes
        if not cands:
            s.cycles_without_goal += 1
            s.goal = None
            counts = {}
            for d in dropped:
                counts[d.reason] = counts.get(d.reason, 0) + 1
            why = ", ".join(f"{n} {r}" for r, n in sorted(counts.items())) or "no frontier points"
            done = s.cycles_without_goal >= o.done_cycles
            reason = f"no candidate ({why}); {s.cycles_without_goal} cycle(s) without a goal"
            if not ev.reachable:
                reason += f"; the robot at {_fmt(ev.robot)} is on no traversable cell"
            return Decision(None, reason, o.strategy, candidates=(), dropped=tuple(dropped), done=done,
                            done_reason=(f"no reachable frontier of useful gain for {o.done_cycles} cycles"
                                         if done else None),
                            cycles_without_goal=s.cycles_without_goal, notes=tuple(notes), pool_size=ev.pool_size,
                            elapsed_s=time.perf_counter() - ev.t0)

        best = cands[0]
        s.cycles_without_goal = 0
        goal_arr = np.array(best.goal)
        if s.goal is None or np.linalg.norm(s.goal - goal_arr) > o.blacklist_radius:
            s.goal_since_s = float(now_s)
        s.goal = goal_arr
        terms = self._terms(best)
        reason = (f"goal {_fmt(best.goal)} (cluster {_fmt(best.centre)}, {best.points} point(s)): {terms}; best of "
                  f"{len(cands)} candidate(s), {len(dropped)} dropped")
        return Decision(best.goal, reason, o.strategy, gain=best.gain, cost=best.cost, revenue=best.revenue,
                        candidates=cands, dropped=tuple(dropped), cycles_without_goal=0, notes=tuple(notes),
                        pool_size=ev.pool_size, elapsed_s=time.perf_counter() - ev.t0)

    def reconsider(self, grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                   frontier_points: ArrayLike, now_s: float, current: ArrayLike) -> Decision | None:
        """While the robot drives to ``current``: switch to a better goal, or keep going (None).

        The candidates are scored as :meth:`decide` scores them, and so is ``current``, from where the robot
        is now (its path cost shrinks on the way, its gain as the scans see it), or as its frontier's
        candidate if that scores better. The best candidate takes over when its revenue beats the current
        goal's by more than ``switch_margin``; a current goal this map cuts off is kept (None); with
        ``switch_margin=None`` nothing is switched. The pool takes ``frontier_points`` either way, and a
        cycle without a candidate is not counted towards the end (the robot is on its way somewhere).

        Args:
            grid, resolution, origin, robot_xy, frontier_points, now_s: as for :meth:`decide`.
            current: (2,) the goal being driven to [m].

        Returns:
            The :class:`Decision` for the new goal (its reason names the one it replaces), or None.
        """
        o, s = self.options, self._s
        if o.switch_margin is None:
            s.pool = self._pooled(frontier_points)
            return None
        ev = self._evaluate(grid, resolution, origin, robot_xy, frontier_points, now_s)
        if not ev.candidates:
            return None
        best, cur = ev.candidates[0], np.asarray(current, dtype=float).reshape(1, 2)
        if np.linalg.norm(cur[0] - np.asarray(best.goal)) <= o.blacklist_radius:
            return None  # the best is the current goal
        g, res, org = s.grid, s.resolution, s.origin
        cell = _cells(cur, res, org)
        path = (ev.dist[cell[:, 0], cell[:, 1]] if _inside(cell, g.shape).all()  # type: ignore[union-attr]
                else np.full(1, np.inf))
        gain = self._gains(g, res, org, cur)  # type: ignore[arg-type]
        toured = None
        if ev.tour is not None:  # its round: the path there, then the tour from it through the candidates
            field = _travel_from_mask(ev.free, res, org, cur[0], o.robot_radius + 2.0 * res)
            tc = _cells(ev.tour[0], res, org)
            seen = np.linalg.norm(ev.tour[0] - cur[0], axis=1) <= o.blacklist_radius  # its own cluster: there
            toured = path + _nn_tour(field[tc[:, 0], tc[:, 1]], ev.tour[1], seen)
        cost, h, revenue = self._score(gain, path, cur, ev.robot, toured)
        was = Candidate((float(cur[0, 0]), float(cur[0, 1])), (float(cur[0, 0]), float(cur[0, 1])), 0,
                        float(gain[0]), float(cost[0]), float(path[0]), float(h[0]), float(revenue[0]))
        # its frontier's candidate this cycle, if any: the goal cell itself can fall inside the newest inflation
        # (an infinite path cost) while the frontier, snapped afresh, is as good as ever; switching away from
        # it and back made an office run thrash between two goals every cycle
        same = [c for c in ev.candidates[1:] if math.dist(c.goal, was.goal) <= o.blacklist_radius]
        if same and same[0].revenue > was.revenue:
            was = same[0]
        if not math.isfinite(was.revenue):
            # cut off on this map, and its frontier has no candidate: keep going. A reachable set that flickers
            # at a narrow passage made another office run switch away and back every cycle; a goal that really
            # is cut off ends by the explorer's own rules (blocked, no longer reachable, out of time)
            return None
        if not best.revenue > was.revenue + o.switch_margin:
            return None
        s.goal, s.goal_since_s = np.array(best.goal), float(now_s)
        reason = (f"goal {_fmt(best.goal)} (cluster {_fmt(best.centre)}, {best.points} point(s)) replaces "
                  f"{_fmt(cur[0])}: {self._terms(best)} beats its {self._terms(was)} by more than "
                  f"{o.switch_margin:g}; best of {len(ev.candidates)} candidate(s), {len(ev.dropped)} dropped")
        return Decision(best.goal, reason, o.strategy, gain=best.gain, cost=best.cost, revenue=best.revenue,
                        candidates=ev.candidates, dropped=tuple(ev.dropped), notes=tuple(ev.notes),
                        pool_size=ev.pool_size, elapsed_s=time.perf_counter() - ev.t0)
