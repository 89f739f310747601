"""Log-odds occupancy mapping from 2D laser scans: the mapper service's core, as a plain object.

:class:`OccupancyMapper` keeps a growing grid of log-odds and integrates scans into it; it exports the
ROS ``nav_msgs/OccupancyGrid`` int8 convention and writes / reads ROS ``map_server`` files. Nothing here
imports Zenoh or MuJoCo.

Conventions (the ROS ones, as in :mod:`rrtcore.grid`):

* ``grid[row, col]``: ``row`` indexes y, ``col`` indexes x; ``origin`` is the world position [m] of the
  lower-left corner of cell (0, 0); cell (row, col) covers
  ``[ox + col*res, ox + (col+1)*res) x [oy + row*res, oy + (row+1)*res)`` (a point belongs to the cell
  given by ``floor`` of its grid coordinates).
* int8 export: -1 unknown, 0 free, 100 occupied.

Scan integration (:meth:`OccupancyMapper.integrate`):

* Every beam is traversed exactly: for each beam the grid-line parameters it crosses are computed in
  closed form (vectorised over beams and crossings, padded to the longest beam), and the cell the beam
  enters at each crossing is taken, plus the sensor's cell and the end point's cell. So the set of cells
  is ``{cell holding p(t) : t in [0, 1]}`` for the segment ``p(t)`` from the sensor to the end point, up
  to float rounding of the crossing positions (~1e-13 of a cell) and with one convention at exact grid
  corners: where the beam passes exactly through a corner, the cells the beam leaves and enters are
  taken (not the corner's own ``floor`` cell when only its corner point is touched). No point sampling.
* A beam with a return (``min_range <= range < max_range``) marks the cells before its end free and the
  end cell occupied; a no-return beam (``range >= max_range``, ``inf`` or ``nan``) marks every cell up
  to ``max_range`` free and nothing occupied; beams with ``range < min_range`` or ``range <= 0`` (or
  ``-inf``) are skipped.
* Each cell is updated at most once per scan (a cell crossed by 100 beams gets one ``l_free``); a cell
  both hit and crossed in one scan gets ``l_occ`` only (occupied wins). Values are clamped to
  ``[l_min, l_max]``.
* The grid grows when a scan reaches beyond it: it is reallocated with ``grow_margin`` [m] beyond the
  needed extent on the sides that need it; cells keep their world coordinates (``origin`` moves by whole
  cells, and :attr:`UpdateInfo.shift` says by how many).

Storage and speed: log-odds are float32 (a 30 m x 30 m grid at 5 cm is 1.4 MB); a scan's crossings are
computed in float64 into reused buffers, and the update touches only the scan's box of cells (one dense
add and clamp over it). ``python -m sim.bench_mapping`` measures it: about 1 ms per 360-beam, 8 m scan on
a 5 cm grid on a 2-core machine.

Map files (ROS ``map_server``): :func:`save_map_server` writes a P5 PGM (254 free, 0 occupied, 205
unknown; image row 0 is the top, i.e. the largest y) and a YAML; :func:`load_map_server` reads PGM (P5,
P2) without extra dependencies and PNG and other formats through Pillow, honouring ``negate``,
``occupied_thresh``, ``free_thresh``, ``mode`` and ``origin``, like ``map_server`` does.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CellBox",
    "MapFileError",
    "MapMetadata",
    "MapperOptions",
    "MappingError",
    "OccupancyMapper",
    "UpdateInfo",
    "load_map_server",
    "map_accuracy",
    "ray_cells",
    "save_map_server",
]

UNKNOWN = -1
FREE = 0
OCCUPIED = 100
#: PGM pixel values written by :func:`save_map_server` (those of ROS ``map_saver``).
PGM_FREE, PGM_OCCUPIED, PGM_UNKNOWN = 254, 0, 205
#: Thresholds written into the YAML by :func:`save_map_server` (those of ROS ``map_saver``).
MAP_SERVER_OCCUPIED_THRESH = 0.65
MAP_SERVER_FREE_THRESH = 0.196
_MAP_SERVER_MODES = ("trinary", "scale", "raw")


# -- errors ---------------------------------------------------------------------------------------
class MappingError(ValueError):
    """An invalid mapper option or scan: the message names the argument and its value."""


class MapFileError(MappingError):
    """A map file (YAML or image) that cannot be used; the message names the file and the field."""

    def __init__(self, message: str, *, source: str | Path | None = None, field: str | None = None) -> None:
        self.source = None if source is None else str(source)
        self.field = field
        where = ": ".join(part for part in (self.source, field) if part)
        super().__init__(f"{where}: {message}" if where else message)


# -- small result types ---------------------------------------------------------------------------
class CellBox(NamedTuple):
    """A half-open box of cells: rows ``row0 <= r < row1``, columns ``col0 <= c < col1``."""

    row0: int
    col0: int
    row1: int
    col1: int

    @property
    def empty(self) -> bool:
        """True when the box holds no cell."""
        return self.row1 <= self.row0 or self.col1 <= self.col0

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the box (0 for an empty box)."""
        return max(self.row1 - self.row0, 0), max(self.col1 - self.col0, 0)

    @property
    def slices(self) -> tuple[slice, slice]:
        """``grid[box.slices]`` is the box's sub-array."""
        return slice(self.row0, self.row1), slice(self.col0, self.col1)


EMPTY_BOX = CellBox(0, 0, 0, 0)


class MapMetadata(NamedTuple):
    """What a consumer needs to place the grid (``nav_msgs/MapMetaData``)."""

    resolution: float  # [m/cell]
    origin: tuple[float, float]  # world (x, y) [m] of the lower-left corner of cell (0, 0)
    width: int  # columns (x)
    height: int  # rows (y)


@dataclass(frozen=True)
class UpdateInfo:
    """What one :meth:`OccupancyMapper.integrate` call changed.

    Attributes:
        bbox: the smallest box of cells holding every updated cell (in the grid after any growth);
            empty when nothing was updated.
        n_free: cells given the free update (``l_free``).
        n_occupied: cells given the occupied update (``l_occ``).
        n_beams: beams integrated (returns + no-returns).
        n_returns: beams with a return (``min_range <= range < max_range``).
        n_no_return: beams that cleared up to ``max_range`` (``range >= max_range``, ``inf``, ``nan``).
        n_skipped: beams ignored (``range < min_range``, ``range <= 0``, ``-inf``).
        grew: the grid was reallocated by this call: earlier exports and boxes are stale, publish anew.
        shift: (cols, rows) added on the low-x and low-y sides when it grew: old cell (r, c) is now
            (r + rows, c + cols). (0, 0) when it did not grow.
    """

    bbox: CellBox
    n_free: int
    n_occupied: int
    n_beams: int
    n_returns: int
    n_no_return: int
    n_skipped: int
    grew: bool = False
    shift: tuple[int, int] = (0, 0)


def _number(owner: str, name: str, value: Any, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise MappingError(f"{owner}: {name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise MappingError(f"{owner}: {name} must be finite, got {value!r}")
    if positive and v <= 0.0:
        raise MappingError(f"{owner}: {name} must be > 0, got {value!r}")
    return v


def _logit(p: float) -> float:
    return math.log(p / (1.0 - p))


@dataclass(frozen=True)
class MapperOptions:
    """Every parameter of :class:`OccupancyMapper`, validated.

    Attributes:
        resolution: cell edge [m/cell], > 0.
        size_m: (x, y) extent [m] of the initial grid; it grows as needed.
        l_occ: log-odds added to a hit cell, > 0 (0.85: one hit gives p = 0.70).
        l_free: log-odds added to a crossed cell, < 0 (-0.4: one miss gives p = 0.40).
        l_min, l_max: clamps of the log-odds, l_min < 0 < l_max (-2 and 3.5: p in [0.12, 0.97]), so a cell
            can change its mind after a few contrary scans.
        occupied_threshold: probability at or above which the int8 export says occupied (100).
        free_threshold: probability at or below which the int8 export says free (0); between the two
            thresholds (and never observed, p = 0.5) it says unknown (-1). The defaults 0.65 / 0.45
            make one hit or one miss decide, and one of each leave the cell unknown.
        max_range: sensor range [m] used when :meth:`OccupancyMapper.integrate` is not given one;
            readings at or beyond it are no-returns.
        grow_margin: [m] added beyond the needed extent when the grid grows (>= 0).
        max_cells: the grid never grows beyond this many cells (memory guard against a bad pose).
    """

    resolution: float = 0.05
    size_m: tuple[float, float] = (30.0, 30.0)
    l_occ: float = 0.85
    l_free: float = -0.4
    l_min: float = -2.0
    l_max: float = 3.5
    occupied_threshold: float = 0.65
    free_threshold: float = 0.45
    max_range: float = 8.0
    grow_margin: float = 5.0
    max_cells: int = 100_000_000

    def __post_init__(self) -> None:
        own = "OccupancyMapper"
        for name in ("resolution", "max_range"):
            _number(own, name, getattr(self, name), positive=True)
        size = self.size_m
        if not isinstance(size, tuple | list) or len(size) != 2:
            raise MappingError(f"{own}: size_m must be (x, y) [m], got {size!r}")
        for i, s in enumerate(size):
            _number(own, f"size_m[{i}]", s, positive=True)
        for name in ("l_occ", "l_free", "l_min", "l_max", "occupied_threshold", "free_threshold", "grow_margin"):
            _number(own, name, getattr(self, name))
        if self.l_occ <= 0.0:
            raise MappingError(f"{own}: l_occ must be > 0, got {self.l_occ!r}")
        if self.l_free >= 0.0:
            raise MappingError(f"{own}: l_free must be < 0, got {self.l_free!r}")
        if not self.l_min < 0.0 < self.l_max:
            raise MappingError(f"{own}: need l_min < 0 < l_max, got l_min={self.l_min!r}, l_max={self.l_max!r}")
        if not 0.0 < self.free_threshold < 0.5 < self.occupied_threshold < 1.0:
            raise MappingError(f"{own}: need 0 < free_threshold < 0.5 < occupied_threshold < 1, got "
                               f"free_threshold={self.free_threshold!r}, occupied_threshold="
                               f"{self.occupied_threshold!r}")
        if self.grow_margin < 0.0:
            raise MappingError(f"{own}: grow_margin must be >= 0 [m], got {self.grow_margin!r}")
        if isinstance(self.max_cells, bool) or not isinstance(self.max_cells, int | np.integer) or self.max_cells < 1:
            raise MappingError(f"{own}: max_cells must be a positive integer, got {self.max_cells!r}")
        cells = [math.ceil(s / self.resolution - 1e-9) for s in size]
        if cells[0] * cells[1] > self.max_cells:
            raise MappingError(f"{own}: size_m {tuple(size)!r} at resolution {self.resolution!r} needs "
                               f"{cells[0] * cells[1]} cells, more than max_cells={self.max_cells}")


# -- exact ray traversal ----------------------------------------------------------------------------
class _Workspace:
    """Reusable scratch arrays (large temporaries are page-faulted afresh on every allocation)."""

    def __init__(self) -> None:
        self._bufs: dict[str, NDArray[Any]] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type) -> NDArray[Any]:
        size = math.prod(shape)
        buf = self._bufs.get(name)
        if buf is None or buf.size < size:
            buf = np.empty(max(size, 2 * (0 if buf is None else buf.size)), dtype=dtype)
            self._bufs[name] = buf
        return buf[:size].reshape(shape)

    def arange(self, k: int) -> NDArray[np.float64]:
        """(k, 1) float 0, 1, ..., k - 1."""
        table = self._bufs.get("arange")
        if table is None or table.size < k:
            table = np.arange(max(k, 2 * (0 if table is None else table.size)), dtype=float)
            self._bufs["arange"] = table
        return table[:k, None]


def _traverse(u: NDArray[np.float64], e: NDArray[np.float64], col0: int, row0: int, rows: int, cols: int,
              work: _Workspace) -> NDArray[np.intp]:
    """Flat indices (in a box of cells) of the cells every beam enters at a grid-line crossing.

    Args:
        u: (2,) the sensor in grid coordinates (x = col units, y = row units).
        e: (n, 2) the beams' end points, same frame.
        col0, row0, rows, cols: the box of cells the indices refer to. It must hold the cells of u and e
            and one spare cell around them, so that crossings rounded across a grid line stay inside.
        work: scratch buffers; the result is one of them (valid until the next call).

    Returns:
        (K, 2n) intp flat indices ``(row - row0)*cols + (col - col0)``: column j < n holds beam j's
        crossings of vertical grid lines (x = k), column n + j its crossings of horizontal ones, in order
        along the beam. Each column is padded by repeating its last crossing; a column without crossings
        holds the sensor's cell. The sensor's and end points' own cells are not included otherwise.

    For the crossing axis a (x for vertical lines) and the other axis b: a beam with da > 0 crosses the
    lines k in (ua, ea) and enters column k there; with da < 0 it crosses k in (ea, ua] (a start exactly
    on a line counts: the beam leaves that cell at once) and enters column k - 1. The cell along b is the
    one the beam is in just after the crossing: ``floor(b)`` when db >= 0 and ``ceil(b) - 1 =
    -floor(-b) - 1`` when db < 0 (the negation is folded into the per-beam constants, and is exact). All
    the per-crossing arithmetic is on whole float64 arrays (integers stay exact below 2**53).
    """
    n = e.shape[0]
    ua = np.empty(2 * n)
    ua[:n], ua[n:] = u[0], u[1]
    ub = ua[::-1].copy()  # (2n,) the other coordinate of the start: y for x-crossings, x for y-crossings
    ea = np.concatenate((e[:, 0], e[:, 1]))
    eb = np.concatenate((e[:, 1], e[:, 0]))
    da = ea - ua
    db = eb - ub
    stride_a = np.empty(2 * n)
    stride_a[:n], stride_a[n:] = 1.0, cols
    stride_b = stride_a[::-1]
    lo_a = np.empty(2 * n)
    lo_a[:n], lo_a[n:] = col0, row0
    lo_b = lo_a[::-1]

    fa = np.floor(ua)
    neg = da < 0.0
    count = np.where(neg, fa - np.floor(ea), np.ceil(ea) - 1.0 - fa)  # lines crossed
    none = (da == 0.0) | (count <= 0.0)
    count[none] = 0.0
    k0 = np.where(neg, fa, fa + 1.0)  # first line crossed
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t0 = np.where(none, 0.0, (k0 - ua) / da)  # in [0, 1]: finite even for a tiny da
        step = np.where(count > 1.0, db / np.abs(da), 0.0)  # b per line; |da| >= 1 when count > 1
    b0 = ub + t0 * db  # (2n,) b at the first crossing
    nb = (db < 0.0) & ~none
    b_off = np.where(nb, -b0, b0)
    b_step = np.where(nb, -step, step)
    a_cell0 = np.where(none, fa, np.where(neg, k0 - 1.0, k0))  # first cell entered along a
    # flat = floor(b_off + m*b_step) * b_mul + base + m * a_mul, with m clamped to count - 1
    b_mul = np.where(nb, -stride_b, stride_b)
    base = (np.where(nb, -1.0, 0.0) - lo_b) * stride_b + (a_cell0 - lo_a) * stride_a
    a_mul = np.where(neg, -stride_a, stride_a)
    last = np.maximum(count - 1.0, 0.0)

    k = max(int(count.max()), 1)
    m = work.get("m", (k, 2 * n), np.float64)
    np.minimum(work.arange(k), last, out=m)
    b = work.get("b", (k, 2 * n), np.float64)
    np.multiply(m, b_step, out=b)
    b += b_off
    np.floor(b, out=b)
    b *= b_mul
    m *= a_mul
    m += base
    b += m
    flat = work.get("flat", (k, 2 * n), np.intp)
    np.copyto(flat, b, casting="unsafe")
    return flat


def ray_cells(start: ArrayLike, ends: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Every cell each segment from ``start`` to ``ends[i]`` passes through (the mapper's traversal).

    Args:
        start: (2,) the common start point, in grid coordinates (x in column units, y in row units; cell
            (row, col) covers ``[col, col+1) x [row, row+1)``).
        ends: (n, 2) end points, same frame.

    Returns:
        (beam, row, col), each (m,): the cells, sorted and unique per beam, including the start's and the
        end point's cells. Rows and columns may be negative (the frame is unbounded).
    """
    u = np.asarray(start, dtype=float).reshape(2)
    e = np.asarray(ends, dtype=float).reshape(-1, 2)
    if not (np.isfinite(u).all() and np.isfinite(e).all()):
        raise MappingError("ray_cells: start and ends must be finite")
    n = e.shape[0]
    if n == 0:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty.copy(), empty.copy()
    lo = np.floor(np.minimum(u, e.min(axis=0))) - 1.0  # (2,) a box with one spare cell around it all
    hi = np.floor(np.maximum(u, e.max(axis=0))) + 2.0
    cols, rows = (int(v) for v in hi - lo)
    col0, row0 = int(lo[0]), int(lo[1])
    flat = _traverse(u, e, col0, row0, rows, cols, _Workspace())  # (K, 2n)
    beam = np.broadcast_to(np.tile(np.arange(n), 2), flat.shape)
    own = np.floor(np.concatenate((u[None, :], e))).astype(np.intp) - (col0, row0)  # (1 + n, 2) own cells
    own_flat = own[:, 1] * cols + own[:, 0]
    all_beam = np.concatenate((beam.ravel(), np.arange(n), np.arange(n)))
    all_flat = np.concatenate((flat.ravel(), np.full(n, own_flat[0]), own_flat[1:]))
    key = np.unique(all_beam * (rows * cols) + all_flat)
    beam_out, local = np.divmod(key, rows * cols)
    row, col = np.divmod(local, cols)
    return beam_out, row + row0, col + col0


# -- the mapper ---------------------------------------------------------------------------------------
class OccupancyMapper:
    """A log-odds occupancy grid that integrates 2D laser scans and grows as the robot explores.

    Args:
        resolution: cell edge [m/cell].
        size_m: (x, y) extent [m] of the initial grid.
        origin: world (x, y) [m] of the lower-left corner of cell (0, 0); None centres the initial grid
            on the first pose given to :meth:`integrate` (until then, on (0, 0)).
        l_occ, l_free, l_min, l_max, occupied_threshold, free_threshold, max_range, grow_margin,
            max_cells: see :class:`MapperOptions` (documented defaults there).

    Raises:
        MappingError: an invalid argument; the message names it.

    Example::

        mapper = OccupancyMapper(resolution=0.05)
        info = mapper.integrate(ranges, angles, (x, y, yaw), max_range=8.0)
        grid = mapper.to_ros_grid()          # (height, width) int8, -1 / 0 / 100
        patch = mapper.region(info.bbox)     # the part this scan changed
    """

    def __init__(
        self,
        resolution: float = 0.05,
        size_m: tuple[float, float] = (30.0, 30.0),
        origin: ArrayLike | None = None,
        *,
        l_occ: float = 0.85,
        l_free: float = -0.4,
        l_min: float = -2.0,
        l_max: float = 3.5,
        occupied_threshold: float = 0.65,
        free_threshold: float = 0.45,
        max_range: float = 8.0,
        grow_margin: float = 5.0,
        max_cells: int = 100_000_000,
    ) -> None:
        self.options = MapperOptions(
            resolution=resolution, size_m=tuple(size_m) if isinstance(size_m, list) else size_m, l_occ=l_occ,
            l_free=l_free, l_min=l_min, l_max=l_max, occupied_threshold=occupied_threshold,
            free_threshold=free_threshold, max_range=max_range, grow_margin=grow_margin, max_cells=max_cells)
        opt = self.options
        self.resolution = float(opt.resolution)
        width, height = (math.ceil(s / self.resolution - 1e-9) for s in opt.size_m)
        self._logodds = np.zeros((height, width), dtype=np.float32)  # (rows, cols) log-odds, 0 = unknown
        if origin is None:
            self._centre_on_first_pose = True
            x0, y0 = -0.5 * width * self.resolution, -0.5 * height * self.resolution
        else:
            o = np.asarray(origin, dtype=float).reshape(-1)
            if o.shape != (2,) or not np.isfinite(o).all():
                raise MappingError(f"OccupancyMapper: origin must be finite (x, y) [m] or None, got {origin!r}")
            self._centre_on_first_pose = False
            x0, y0 = float(o[0]), float(o[1])
        # origin = (x0, y0) - shift * resolution; grid coordinates are (p - (x0, y0)) / res + shift, so
        # growing never re-rounds the position of old cells
        self._x0, self._y0 = x0, y0
        self._shift_cols, self._shift_rows = 0, 0
        self._occ_logit = _logit(opt.occupied_threshold)
        self._free_logit = _logit(opt.free_threshold)
        self._work = _Workspace()
        self.scans = 0

    # -- geometry ------------------------------------------------------------------------------
    @property
    def origin(self) -> tuple[float, float]:
        """World (x, y) [m] of the lower-left corner of cell (0, 0)."""
        return (self._x0 - self._shift_cols * self.resolution, self._y0 - self._shift_rows * self.resolution)

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) = (rows, cols) of the grid."""
        return self._logodds.shape  # type: ignore[return-value]

    @property
    def metadata(self) -> MapMetadata:
        """Resolution, origin, width and height of the current grid."""
        h, w = self._logodds.shape
        return MapMetadata(self.resolution, self.origin, int(w), int(h))

    def world_to_grid(self, points: ArrayLike) -> NDArray[np.float64]:
        """(n, 2) continuous grid coordinates (col, row units) of world points (n, 2) [m]."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.stack(((p[:, 0] - self._x0) / self.resolution + self._shift_cols,
                         (p[:, 1] - self._y0) / self.resolution + self._shift_rows), axis=1)

    # -- exports -------------------------------------------------------------------------------
    @property
    def log_odds(self) -> NDArray[np.float32]:
        """(rows, cols) float32 log-odds, a read-only view (0 = never observed)."""
        view = self._logodds.view()
        view.flags.writeable = False
        return view

    def probabilities(self) -> NDArray[np.float64]:
        """(rows, cols) float64 occupancy probability of every cell (0.5 where never observed)."""
        return 1.0 / (1.0 + np.exp(-self._logodds.astype(np.float64)))

    def _int8(self, logodds: NDArray[np.float32]) -> NDArray[np.int8]:
        # the probability thresholds, compared as log-odds
        out = np.full(logodds.shape, UNKNOWN, dtype=np.int8)
        out[logodds <= self._free_logit] = FREE
        out[logodds >= self._occ_logit] = OCCUPIED
        return out

    def to_ros_grid(self) -> NDArray[np.int8]:
        """(rows, cols) int8 ROS occupancy: 100 where p >= occupied_threshold, 0 where p <= free_threshold,
        -1 elsewhere (never observed, or undecided)."""
        return self._int8(self._logodds)

    def region(self, bbox: CellBox | tuple[int, int, int, int]) -> NDArray[np.int8]:
        """int8 export of the box ``(row0, col0, row1, col1)`` (half-open), e.g. ``UpdateInfo.bbox``.

        Raises:
            MappingError: the box is not inside the grid.
        """
        b = CellBox(*(int(v) for v in bbox))
        h, w = self._logodds.shape
        if not (0 <= b.row0 <= b.row1 <= h and 0 <= b.col0 <= b.col1 <= w):
            raise MappingError(f"region: box {tuple(b)} (row0, col0, row1, col1) is not inside the {h} x {w} grid")
        return self._int8(self._logodds[b.slices])

    def save_map_server(self, path_stem: str | Path) -> tuple[Path, Path]:
        """Write ``<path_stem>.yaml`` and ``<path_stem>.pgm`` (ROS ``map_server``); see :func:`save_map_server`."""
        return save_map_server(path_stem, self.to_ros_grid(), self.resolution, self.origin)

    # -- integration ---------------------------------------------------------------------------
    def integrate(
        self,
        scan_ranges: ArrayLike,
        angles: ArrayLike,
        pose: ArrayLike,
        max_range: float | None = None,
        min_range: float = 0.0,
    ) -> UpdateInfo:
        """Integrate one scan.

        Args:
            scan_ranges: (n,) ranges [m]; ``>= max_range``, ``inf`` or ``nan`` mean no return.
            angles: (n,) beam angles [rad] in the sensor frame (counter-clockwise from its x axis).
            pose: (x [m], y [m], yaw [rad]) of the sensor in the world.
            max_range: the sensor's range [m]; None uses the mapper's ``max_range`` option.
            min_range: [m] readings below it are invalid and skipped.

        Returns:
            What changed (:class:`UpdateInfo`).

        Raises:
            MappingError: inconsistent shapes, non-finite pose or angles, bad ranges limits, or a grid
                that would exceed ``max_cells``.
        """
        r = np.asarray(scan_ranges, dtype=float).reshape(-1)
        a = np.asarray(angles, dtype=float).reshape(-1)
        if r.shape != a.shape:
            raise MappingError(f"integrate: scan_ranges {np.shape(scan_ranges)} and angles {np.shape(angles)} "
                               f"must both be (n,)")
        if not np.isfinite(a).all():
            raise MappingError(f"integrate: angles must be finite, got {a[~np.isfinite(a)][0]!r} at index "
                               f"{int(np.flatnonzero(~np.isfinite(a))[0])}")
        p = np.asarray(pose, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise MappingError(f"integrate: pose must be finite (x, y, yaw), got {pose!r}")
        rmax = self.options.max_range if max_range is None else _number("integrate", "max_range", max_range,
                                                                        positive=True)
        rmin = _number("integrate", "min_range", min_range)
        if not 0.0 <= rmin < rmax:
            raise MappingError(f"integrate: need 0 <= min_range < max_range, got min_range={min_range!r}, "
                               f"max_range={rmax!r}")
        px, py, yaw = (float(v) for v in p)
        if self._centre_on_first_pose:
            h, w = self._logodds.shape
            self._x0, self._y0 = px - 0.5 * w * self.resolution, py - 0.5 * h * self.resolution
            self._centre_on_first_pose = False
        self.scans += 1

        with np.errstate(invalid="ignore"):
            no_return = np.isnan(r) | (r >= rmax)  # +inf included
            ret = (r >= rmin) & (r > 0.0) & ~no_return
        used = ret | no_return
        n_ret, n_used = int(np.count_nonzero(ret)), int(np.count_nonzero(used))
        n_skip = r.size - n_used
        if n_used == 0:
            return UpdateInfo(EMPTY_BOX, 0, 0, 0, 0, 0, n_skip)
        if n_used < r.size:
            a, r, ret = a[used], r[used], ret[used]
        reach = np.where(ret, r, rmax) / self.resolution  # (n,) [cells]
        theta = a + yaw
        u, e = self._scan_ends(px, py, theta, reach)

        grew, shift = False, np.zeros(2)
        while True:
            lo = np.floor(np.minimum(u, e.min(axis=0))) - 1.0  # (2,) x, y: one spare cell around the scan
            hi = np.floor(np.maximum(u, e.max(axis=0))) + 2.0
            grown, added = self._ensure_inside(lo, hi, (px, py))
            if not grown:
                break
            grew, shift = True, shift + added
            u, e = self._scan_ends(px, py, theta, reach)  # same formula as before, with the new shift
        c0, r0 = int(lo[0]), int(lo[1])
        wb, hb = int(hi[0]) - c0, int(hi[1]) - r0
        flat = _traverse(u, e, c0, r0, hb, wb, self._work)  # (K, 2n) flat indices in the box

        # one value per cell: l_free where crossed, 0 where hit (occupied wins) or untouched
        n_local = hb * wb
        delta = self._work.get("delta", (n_local,), np.float32)
        delta.fill(0.0)
        opt = self.options
        l_free = np.float32(opt.l_free)
        delta[flat.ravel()] = l_free
        own = np.floor(e).astype(np.intp)  # (n, 2) end cells
        end_flat = (own[:, 1] - r0) * wb + (own[:, 0] - c0)
        delta[end_flat] = l_free
        delta[(int(u[1]) - r0) * wb + int(u[0]) - c0] = l_free
        hit = np.unique(end_flat[ret])
        delta[hit] = 0.0
        cells = delta.reshape(hb, wb)
        # every updated cell lies in local rows/cols [1, size - 1) (the start and end cells' box) but for
        # crossings rounded into the spare ring around it
        rb0 = 0 if cells[0].any() else 1
        rb1 = hb if cells[-1].any() else hb - 1
        cb0 = 0 if cells[:, 0].any() else 1
        cb1 = wb if cells[:, -1].any() else wb - 1
        n_occ = int(hit.size)
        n_free = int(np.count_nonzero(delta))

        sub = self._logodds[r0:r0 + hb, c0:c0 + wb]
        sub += cells
        np.maximum(sub, np.float32(opt.l_min), out=sub)
        if n_occ:
            hr, hc = np.divmod(hit, wb)
            hr += r0
            hc += c0
            self._logodds[hr, hc] = np.minimum(self._logodds[hr, hc] + np.float32(opt.l_occ), np.float32(opt.l_max))
        bbox = CellBox(r0 + rb0, c0 + cb0, r0 + rb1, c0 + cb1)
        return UpdateInfo(bbox, n_free, n_occ, n_used, n_ret, n_used - n_ret, n_skip, grew,
                          (int(shift[0]), int(shift[1])) if grew else (0, 0))

    def _scan_ends(self, px: float, py: float, theta: NDArray[np.float64],
                   reach: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Grid coordinates of the sensor (2,) and of the beams' end points (n, 2)."""
        u = np.array([(px - self._x0) / self.resolution + self._shift_cols,
                      (py - self._y0) / self.resolution + self._shift_rows])
        e = np.empty((theta.size, 2))
        np.multiply(np.cos(theta), reach, out=e[:, 0])
        np.multiply(np.sin(theta), reach, out=e[:, 1])
        e += u
        return u, e

    def _ensure_inside(self, lo: NDArray[np.float64], hi: NDArray[np.float64],
                       where: tuple[float, float]) -> tuple[bool, NDArray[np.float64]]:
        """Grow the grid so that cells [lo, hi) (x, y grid coordinates, floats holding integers) fit.

        Returns (grew, shift (2,) = cells added on the low-x and low-y sides, as floats).
        """
        h, w = self._logodds.shape
        need_lo = np.maximum(-lo, 0.0)  # (2,) cells missing on the low sides
        need_hi = np.maximum(hi - np.array([w, h]), 0.0)
        if not (need_lo.any() or need_hi.any()):
            return False, np.zeros(2)
        margin = math.ceil(self.options.grow_margin / self.resolution - 1e-9)
        add_lo = np.where(need_lo > 0, need_lo + margin, 0.0).astype(np.int64)
        add_hi = np.where(need_hi > 0, need_hi + margin, 0.0).astype(np.int64)
        new_w, new_h = w + int(add_lo[0] + add_hi[0]), h + int(add_lo[1] + add_hi[1])
        if new_w * new_h > self.options.max_cells:
            raise MappingError(f"integrate: a scan at ({where[0]:g}, {where[1]:g}) would grow the grid to {new_h} x "
                               f"{new_w} cells, more than max_cells={self.options.max_cells}; is the pose right?")
        grid = np.zeros((new_h, new_w), dtype=np.float32)
        grid[add_lo[1]:add_lo[1] + h, add_lo[0]:add_lo[0] + w] = self._logodds
        self._logodds = grid
        self._shift_cols += int(add_lo[0])
        self._shift_rows += int(add_lo[1])
        return True, add_lo.astype(float)

    def __repr__(self) -> str:
        h, w = self._logodds.shape
        ox, oy = self.origin
        return (f"OccupancyMapper({h} x {w} cells at {self.resolution:g} m, origin ({ox:g}, {oy:g}), "
                f"{self.scans} scans)")


# -- accuracy ---------------------------------------------------------------------------------------
def map_accuracy(
    grid_int8: ArrayLike,
    grid_origin: ArrayLike,
    resolution: float,
    truth_occupied_bool: ArrayLike,
    truth_origin: ArrayLike,
    truth_resolution: float,
    occupied_value: int = 50,
) -> float:
    """Fraction of the map's observed cells whose free/occupied state matches the ground truth.

    The truth is sampled at each map cell's centre (the truth cell holding it, floor rule); a centre
    outside the truth grid counts as free.

    Args:
        grid_int8: (rows, cols) map, ROS convention: -1 unknown (not counted), values >= ``occupied_value``
            occupied, other values free.
        grid_origin: (x, y) [m] lower-left corner of the map's cell (0, 0).
        resolution: map cell edge [m].
        truth_occupied_bool: (rows_t, cols_t) True where the world is occupied.
        truth_origin: (x, y) [m] lower-left corner of truth cell (0, 0).
        truth_resolution: truth cell edge [m].
        occupied_value: map values at or above it are occupied.

    Returns:
        Matching fraction in [0, 1]; ``nan`` when the map has no observed cell.
    """
    g = np.asarray(grid_int8)
    t = np.asarray(truth_occupied_bool, dtype=bool)
    if g.ndim != 2 or t.ndim != 2:
        raise MappingError(f"map_accuracy: grid {g.shape} and truth {t.shape} must be 2D")
    res = _number("map_accuracy", "resolution", resolution, positive=True)
    tres = _number("map_accuracy", "truth_resolution", truth_resolution, positive=True)
    go = np.asarray(grid_origin, dtype=float).reshape(2)
    to = np.asarray(truth_origin, dtype=float).reshape(2)
    rows, cols = np.nonzero(g != UNKNOWN)
    if rows.size == 0:
        return math.nan
    cx = go[0] + (cols + 0.5) * res
    cy = go[1] + (rows + 0.5) * res
    tc = np.floor((cx - to[0]) / tres).astype(np.intp)
    tr = np.floor((cy - to[1]) / tres).astype(np.intp)
    inside = (tc >= 0) & (tc < t.shape[1]) & (tr >= 0) & (tr < t.shape[0])
    truth = np.zeros(rows.size, dtype=bool)
    truth[inside] = t[tr[inside], tc[inside]]
    mapped = g[rows, cols] >= occupied_value
    return float(np.count_nonzero(mapped == truth) / rows.size)


# -- ROS map_server files -----------------------------------------------------------------------------
def save_map_server(path_stem: str | Path, grid: ArrayLike, resolution: float,
                    origin: ArrayLike) -> tuple[Path, Path]:
    """Write a ROS ``map_server`` map: ``<path_stem>.pgm`` and ``<path_stem>.yaml``.

    Args:
        path_stem: path without extension; its directory must exist.
        grid: (rows, cols) int8 occupancy (-1 unknown, 0..100); row 0 is the lowest y.
        resolution: [m/cell].
        origin: (x, y) [m] of the lower-left corner of cell (0, 0).

    The PGM is P5, 8-bit: 254 where ``0 <= value <= 19`` (free), 0 where ``value >= 65`` (occupied), 205
    elsewhere (unknown), flipped so that image row 0 is the top (largest y), like ROS ``map_saver``; the
    YAML names the image relative to itself, with ``negate: 0``, ``occupied_thresh: 0.65``,
    ``free_thresh: 0.196`` and ``mode: trinary``, so :func:`load_map_server` (and ROS) read back the
    same -1 / 0 / 100 grid.

    Returns:
        (yaml_path, pgm_path).
    """
    g = np.asarray(grid)
    if g.ndim != 2 or g.size == 0:
        raise MappingError(f"save_map_server: grid must be a non-empty 2D array, got shape {g.shape}")
    res = _number("save_map_server", "resolution", resolution, positive=True)
    o = np.asarray(origin, dtype=float).reshape(-1)
    if o.shape != (2,) or not np.isfinite(o).all():
        raise MappingError(f"save_map_server: origin must be finite (x, y) [m], got {origin!r}")
    stem = Path(path_stem)
    yaml_path, pgm_path = stem.with_name(stem.name + ".yaml"), stem.with_name(stem.name + ".pgm")
    pixels = np.full(g.shape, PGM_UNKNOWN, dtype=np.uint8)
    pixels[(g >= 0) & (g <= 19)] = PGM_FREE
    pixels[g >= 65] = PGM_OCCUPIED
    h, w = g.shape
    header = f"P5\n# CREATOR: sapling sim.mapping {res:.6f} m/pix\n{w} {h}\n255\n".encode("ascii")
    pgm_path.write_bytes(header + np.ascontiguousarray(pixels[::-1]).tobytes())
    yaml_path.write_text(
        f"image: {pgm_path.name}\n"
        f"mode: trinary\n"
        f"resolution: {res!r}\n"
        f"origin: [{float(o[0])!r}, {float(o[1])!r}, 0.0]\n"
        f"negate: 0\n"
        f"occupied_thresh: {MAP_SERVER_OCCUPIED_THRESH}\n"
        f"free_thresh: {MAP_SERVER_FREE_THRESH}\n",
        encoding="utf-8",
    )
    return yaml_path, pgm_path


_YAML_LINE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*:(?:\s+(.*))?$")


def _yaml_scalar(text: str) -> Any:
    t = text.strip()
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "'\"":
        return t[1:-1]
    low = t.lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if low in ("", "~", "null"):
        return None
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


def _strip_comment(line: str) -> str:
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i]
    return line


def _parse_flat_yaml(text: str, source: Path) -> dict[str, Any]:
    """The flat ``key: value`` YAML of map_server files (scalars and ``[a, b, c]`` lists), no dependency."""
    out: dict[str, Any] = {}
    for no, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw).rstrip()
        if not line.strip() or line.strip() in ("---", "..."):
            continue
        m = _YAML_LINE.match(line)
        if m is None:
            raise MapFileError(f"line {no}: expected 'key: value', got {raw.strip()!r}", source=source)
        key, value = m.group(1), (m.group(2) or "").strip()
        if key in out:
            raise MapFileError(f"line {no}: duplicate key", source=source, field=key)
        if value.startswith("["):
            if not value.endswith("]"):
                raise MapFileError(f"line {no}: unterminated list {value!r}", source=source, field=key)
            inner = value[1:-1].strip()
            out[key] = [_yaml_scalar(v) for v in inner.split(",")] if inner else []
        else:
            out[key] = _yaml_scalar(value)
    return out


def _field_number(doc: dict[str, Any], key: str, source: Path, lo: float, hi: float, *,
                  lo_open: bool = False) -> float:
    if key not in doc:
        raise MapFileError("missing field", source=source, field=key)
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise MapFileError(f"must be a number, got {v!r}", source=source, field=key)
    if not (lo < v if lo_open else lo <= v) or v > hi:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise MapFileError(f"must be in {rng}, got {v!r}", source=source, field=key)
    return float(v)


def _read_pgm(path: Path) -> NDArray[np.float64]:
    """(h, w) pixel values scaled to 0..255 from a P5 (8- or 16-bit) or P2 PGM."""
    data = path.read_bytes()
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:  # magic, width, height, maxval; '#' comments run to the end of the line
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if pos >= len(data):
            raise MapFileError("PGM header is truncated", source=path, field="image")
        if data[pos:pos + 1] == b"#":
            end = data.find(b"\n", pos)
            pos = len(data) if end < 0 else end + 1
            continue
        start = pos
        while pos < len(data) and not data[pos:pos + 1].isspace() and data[pos:pos + 1] != b"#":
            pos += 1
        tokens.append(data[start:pos])
    magic = tokens[0]
    if magic not in (b"P5", b"P2"):
        raise MapFileError(f"not a PGM (P5 or P2) image: magic {magic[:8]!r}", source=path, field="image")
    try:
        w, h, maxval = (int(t) for t in tokens[1:])
    except ValueError:
        raise MapFileError(f"bad PGM header {b' '.join(tokens)!r}", source=path, field="image") from None
    if w <= 0 or h <= 0 or not 0 < maxval < 65536:
        raise MapFileError(f"bad PGM size {w} x {h} or maxval {maxval}", source=path, field="image")
    if magic == b"P5":
        pos += 1  # exactly one whitespace byte ends the header
        dtype = np.dtype(np.uint8) if maxval < 256 else np.dtype(">u2")
        need = w * h * dtype.itemsize
        if len(data) - pos < need:
            raise MapFileError(f"PGM pixel data is truncated: {len(data) - pos} bytes for {w} x {h} pixels",
                               source=path, field="image")
        pix = np.frombuffer(data, dtype=dtype, count=w * h, offset=pos).astype(float)
    else:
        body = re.sub(rb"#[^\n]*", b"", data[pos:])  # comments may appear anywhere in a plain PGM
        try:
            pix = np.array([int(t) for t in body.split()], dtype=float)
        except ValueError:
            raise MapFileError("P2 PGM pixel data holds a non-integer", source=path, field="image") from None
        if pix.size < w * h:
            raise MapFileError(f"P2 PGM pixel data is truncated: {pix.size} values for {w} x {h} pixels",
                               source=path, field="image")
        pix = pix[:w * h]
    if pix.max(initial=0.0) > maxval:
        raise MapFileError(f"PGM pixel value above maxval {maxval}", source=path, field="image")
    return (pix * (255.0 / maxval)).reshape(h, w)


def _read_image(path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """(colour average 0..255 (h, w), alpha 0..255 (h, w) or None) of a map image."""
    if not path.is_file():
        raise MapFileError(f"image file {str(path)!r} does not exist", source=path, field="image")
    with path.open("rb") as f:
        magic = f.read(2)
    if magic in (b"P5", b"P2"):
        return _read_pgm(path), None
    if path.suffix.lower() == ".pgm":
        raise MapFileError(f"not a PGM (P5 or P2) image: magic {magic!r}", source=path, field="image")
    try:
        from PIL import Image
    except ImportError:
        raise MapFileError(f"reading {path.suffix or 'this'} images needs Pillow (pip install pillow); PGM "
                           f"(P5/P2) needs nothing", source=path, field="image") from None
    try:
        with Image.open(path) as im:
            im.load()
            if im.mode.startswith(("I", "F")):  # 16/32-bit grey: scale 16-bit ranges down to 0..255
                arr = np.asarray(im, dtype=float)
                return (arr * (255.0 / 65535.0) if arr.max(initial=0.0) > 255.0 else arr), None
            if im.mode in ("1", "L"):
                return np.asarray(im.convert("L"), dtype=float), None
            if im.mode == "LA":
                arr = np.asarray(im, dtype=float)
                return arr[..., 0], arr[..., 1]
            has_alpha = "A" in im.mode or "transparency" in im.info
            arr = np.asarray(im.convert("RGBA" if has_alpha else "RGB"), dtype=float)
    except Exception as exc:  # Pillow raises many types for unreadable files
        raise MapFileError(f"cannot read image: {exc}", source=path, field="image") from None
    if has_alpha:
        return arr[..., :3].mean(axis=2), arr[..., 3]
    return arr.mean(axis=2), None


def load_map_server(yaml_path: str | Path) -> tuple[NDArray[np.int8], float, tuple[float, float]]:
    """Read a ROS ``map_server`` map (YAML + PGM/PNG/...) into an int8 grid.

    Like ``map_server``: the pixel's colour average ``c`` (0..255, alpha excluded) is inverted unless
    ``negate`` (``occ = (255 - c) / 255``, or ``c / 255`` with ``negate: 1``); ``occ > occupied_thresh`` is
    100, ``occ < free_thresh`` is 0, anything else -1 (``mode: trinary``, the default), or
    ``1 + 98 * (occ - free_thresh) / (occupied_thresh - free_thresh)`` (``mode: scale``; fully transparent
    pixels stay -1), or ``c`` itself after ``negate`` (``mode: raw``). Image row 0 is the top (largest y).
    A non-zero origin yaw is ignored with a warning (as ROS does).

    Returns:
        (grid (rows, cols) int8 with row 0 the lowest y, resolution [m/cell], origin (x, y) [m]).

    Raises:
        MapFileError: the YAML cannot be read or parsed, a field is missing or invalid, or the image
            cannot be read; the message names the file and the field.
    """
    path = Path(yaml_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapFileError(f"cannot read map YAML: {exc}", source=path) from None
    doc = _parse_flat_yaml(text, path)

    image = doc.get("image")
    if "image" not in doc:
        raise MapFileError("missing field", source=path, field="image")
    if not isinstance(image, str) or not image.strip():
        raise MapFileError(f"must be an image file name, got {image!r}", source=path, field="image")
    res = _field_number(doc, "resolution", path, 0.0, math.inf, lo_open=True)
    if "origin" not in doc:
        raise MapFileError("missing field", source=path, field="origin")
    origin = doc["origin"]
    if (not isinstance(origin, list) or len(origin) not in (2, 3)
            or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) for v in origin)):
        raise MapFileError(f"must be [x, y, yaw] (numbers), got {origin!r}", source=path, field="origin")
    if len(origin) == 3 and origin[2] != 0:
        warnings.warn(f"{path}: origin yaw {origin[2]!r} is ignored (the grid is axis-aligned, as in ROS)",
                      stacklevel=2)
    if "negate" not in doc:
        raise MapFileError("missing field", source=path, field="negate")
    negate = doc["negate"]
    if negate not in (0, 1) or isinstance(negate, float):  # True/False are 1/0
        raise MapFileError(f"must be 0 or 1, got {negate!r}", source=path, field="negate")
    occ_th = _field_number(doc, "occupied_thresh", path, 0.0, 1.0)
    free_th = _field_number(doc, "free_thresh", path, 0.0, 1.0)
    if not free_th < occ_th:
        raise MapFileError(f"must be below occupied_thresh {occ_th!r}, got {free_th!r}", source=path,
                           field="free_thresh")
    mode = doc.get("mode", "trinary")
    if mode not in _MAP_SERVER_MODES:
        raise MapFileError(f"unknown mode {mode!r}; choose one of: {', '.join(_MAP_SERVER_MODES)}", source=path,
                           field="mode")

    img_path = Path(image) if Path(image).is_absolute() else path.parent / image
    colour, alpha = _read_image(img_path)
    if negate:
        colour = 255.0 - colour
    if mode == "raw":
        grid = np.clip(np.rint(colour), -128, 127).astype(np.int8)
    else:
        occ = (255.0 - colour) / 255.0
        grid = np.full(colour.shape, UNKNOWN, dtype=np.int8)
        if mode == "scale":
            mid = np.clip(np.rint(1.0 + 98.0 * (occ - free_th) / (occ_th - free_th)), 1.0, 99.0)
            grid[:] = mid if alpha is None else np.where(alpha >= 255.0, mid, UNKNOWN)
        grid[occ > occ_th] = OCCUPIED
        grid[occ < free_th] = FREE
    return grid[::-1].copy(), res, (float(origin[0]), float(origin[1]))
