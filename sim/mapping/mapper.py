"""Log-odds occupancy mapping from 2D laser scans: the mapper service's core, as a plain object.

:class:`OccupancyMapper` keeps a growing grid of log-odds and integrates scans into it; it exports the
ROS ``nav_msgs/OccupancyGrid`` int8 convention (:mod:`sim.mapping.grid`: ``grid[row, col]``, row 0 the
lowest y, -1 unknown, 0 free, 100 occupied) and writes ROS ``map_server`` files. Nothing here imports
Zenoh or MuJoCo.

Scan integration (:meth:`OccupancyMapper.integrate`):

* Every beam is traversed exactly (:mod:`rrtcore.traversal`): the cells taken are those the segment from
  the sensor to the end point passes through, up to float rounding (~1e-13 of a cell). No point sampling.
* A beam with a return (``min_range <= range < max_range``) marks the cells before its end free and the
  end cell occupied; a no-return beam (``range >= max_range``, ``inf`` or ``nan``) marks every cell up
  to ``max_range`` free and nothing occupied; beams with ``range < min_range`` or ``range <= 0`` (or
  ``-inf``) are skipped.
* Each cell is updated at most once per scan (a cell crossed by 100 beams gets one ``l_free``); a cell
  both hit and crossed in one scan gets ``l_occ`` only (occupied wins). Values are clamped to
  ``[l_min, l_max]``.
* What moves away is forgotten: the clamp at ``l_max`` bounds how sure a cell can get, so a cell a person stood
  in for any number of scans is free again after ``ceil((l_max - logit(free_threshold)) / -l_free)`` scans
  whose beams cross it (10 with the defaults: 1 s at 10 Hz; ``tests/sim/mapping/test_mapper_clearing.py``).
* The grid grows when a scan reaches beyond it: it is reallocated with ``grow_margin`` [m] beyond the
  needed extent on the sides that need it; cells keep their world coordinates (``origin`` moves by whole
  cells, and :attr:`UpdateInfo.shift` says by how many).

Storage and speed: log-odds are float32 (a 30 m x 30 m grid at 5 cm is 1.4 MB); a scan's crossings are
computed in float64 into reused buffers, and the update touches only the scan's box of cells (one dense
add and clamp over it). ``python -m sim.mapping.bench`` measures it: about 1 ms per 360-beam, 8 m scan on
a 5 cm grid on a 2-core machine.

"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrtcore.traversal import Workspace, traverse

from ..errors import MappingError, check_number
from .files import save_map_server
from .grid import EMPTY_BOX, FREE, OCCUPIED, UNKNOWN, CellBox, MapMetadata
from .options import MapperOptions, UpdateInfo

__all__ = ["OccupancyMapper"]


def _logit(p: float) -> float:
    return math.log(p / (1.0 - p))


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
        self._work = Workspace()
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
        rmax = self.options.max_range if max_range is None else check_number("integrate", "max_range", max_range,
                                                                             positive=True)
        rmin = check_number("integrate", "min_range", min_range)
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
        flat = traverse(u, e, c0, r0, hb, wb, self._work)  # (K, 2n) flat indices in the box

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
