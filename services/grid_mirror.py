"""A local copy of the mapper's occupancy grid, kept current from full grids and region updates.

Both recording writers need the whole grid to draw it while the mapper sends mostly small
:class:`~services.bus.messages.GridUpdate` regions; :class:`GridMirror` applies them (growing the grid when the
update's metadata says it grew) and renders the cells as grey levels (-1 unknown grey, 0 free white,
100 occupied black, values in between shaded).
"""

from __future__ import annotations

import threading
import time
from collections import deque

import numpy as np
from numpy.typing import NDArray

from services.bus import Node, RequestError
from services.bus import messages as m

__all__ = ["UNKNOWN_GREY", "GridMirror", "LiveMap", "Snapshot", "occupancy_to_grey"]

UNKNOWN_GREY = 128
"""Grey level (0-255) of an unknown cell."""


def _grey_lut() -> NDArray[np.uint8]:
    lut = np.full(256, UNKNOWN_GREY, np.uint8)  # indexed by the cell's int8 value viewed as uint8
    values = np.arange(101)
    lut[values] = np.round(255.0 - values * 2.55).astype(np.uint8)  # 0 free -> 255 white, 100 -> 0 black
    return lut


_LUT = _grey_lut()


def occupancy_to_grey(data: NDArray[np.int8]) -> NDArray[np.uint8]:
    """(h, w) int8 occupancy (-1, 0..100) -> (h, w) uint8 grey, same row order (row 0 = min y)."""
    return _LUT[np.ascontiguousarray(data, dtype=np.int8).view(np.uint8)]


class GridMirror:
    """The latest known grid: ``data`` (height, width) int8, row = y, column = x (ROS convention).

    ``version`` increases with every change; ``stamp_ns`` is the sim stamp of the latest message applied.
    """

    def __init__(self) -> None:
        self.data: NDArray[np.int8] = np.zeros((0, 0), np.int8)
        self.resolution = 0.05  # [m] per cell
        self.origin_x = 0.0  # [m] world position of cell (0, 0)'s lower-left corner
        self.origin_y = 0.0
        self.version = 0
        self.stamp_ns = 0

    @property
    def empty(self) -> bool:
        return self.data.size == 0

    def apply_full(self, msg: m.OccupancyGrid) -> None:
        """Replace the grid with a whole one."""
        data = np.asarray(msg.data, dtype=np.int8)
        if data.ndim != 2:
            raise ValueError(f"occupancy grid data must be 2D (height, width); got shape {data.shape}")
        if not msg.resolution > 0:
            raise ValueError(f"occupancy grid resolution must be > 0; got {msg.resolution}")
        self.data = data.copy()
        self.resolution, self.origin_x, self.origin_y = float(msg.resolution), float(msg.origin_x), float(msg.origin_y)
        self.stamp_ns = msg.stamp_ns
        self.version += 1

    def apply_update(self, msg: m.GridUpdate) -> None:
        """Paste a region; first resize (keeping the known cells in place) when the grid's metadata changed."""
        patch = np.asarray(msg.data, dtype=np.int8)
        if patch.ndim != 2:
            raise ValueError(f"grid update data must be 2D (h, w); got shape {patch.shape}")
        if msg.width <= 0 or msg.height <= 0 or not msg.resolution > 0:
            raise ValueError(f"grid update describes a {msg.width}x{msg.height} grid at resolution "
                             f"{msg.resolution}; all must be > 0")
        h, w = patch.shape
        if msg.row0 < 0 or msg.col0 < 0 or msg.row0 + h > msg.height or msg.col0 + w > msg.width:
            raise ValueError(f"grid update of {h}x{w} cells at row {msg.row0}, column {msg.col0} does not fit "
                             f"the {msg.height}x{msg.width} grid it describes")
        self._reshape(float(msg.resolution), float(msg.origin_x), float(msg.origin_y), msg.height, msg.width)
        self.data[msg.row0 : msg.row0 + h, msg.col0 : msg.col0 + w] = patch
        self.stamp_ns = msg.stamp_ns
        self.version += 1

    def _reshape(self, resolution: float, origin_x: float, origin_y: float, height: int, width: int) -> None:
        same_res = np.isclose(resolution, self.resolution, rtol=1e-9, atol=0.0)
        if (same_res and self.data.shape == (height, width) and origin_x == self.origin_x
                and origin_y == self.origin_y):
            return
        grown = np.full((height, width), -1, np.int8)
        if same_res and not self.empty:
            # Where the old cell (0, 0) lands in the new grid, in whole cells.
            dc = round((self.origin_x - origin_x) / resolution)
            dr = round((self.origin_y - origin_y) / resolution)
            oh, ow = self.data.shape
            r0, r1 = max(dr, 0), min(dr + oh, height)
            c0, c1 = max(dc, 0), min(dc + ow, width)
            if r0 < r1 and c0 < c1:
                grown[r0:r1, c0:c1] = self.data[r0 - dr : r1 - dr, c0 - dc : c1 - dc]
        self.data = grown
        self.resolution, self.origin_x, self.origin_y = resolution, origin_x, origin_y

    def grey(self) -> NDArray[np.uint8]:
        """(height, width) uint8 grey image of the grid, row 0 = min y."""
        return occupancy_to_grey(self.data)

    def known_fraction(self) -> float:
        """Fraction of cells that are known (not -1), 0 for an empty grid."""
        return float(np.count_nonzero(self.data != -1)) / self.data.size if self.data.size else 0.0

    def known_area_m2(self) -> float:
        """Known area [m^2]."""
        return float(np.count_nonzero(self.data != -1)) * self.resolution**2


Snapshot = tuple[NDArray[np.int8], float, tuple[float, float]]
"""``(data, resolution, (origin_x, origin_y))``: a copy of the grid."""


class LiveMap:
    """A :class:`GridMirror` kept current from the bus, safe to read from another thread.

    ``attach(node)`` subscribes to the mapper's full grids and region updates; :meth:`snapshot` gives a
    consistent copy ``(data, resolution, (origin_x, origin_y))``, or None before the first grid.
    ``history``: also keep copies of the last this many versions, so :meth:`snapshot` can return the map as
    it was at an earlier stamp (the global planner plans on exactly the map its requester judged).
    """

    def __init__(self, history: int = 0) -> None:
        if history < 0:
            raise ValueError(f"history must be >= 0 versions; got {history}")
        self.mirror = GridMirror()
        self.lock = threading.Lock()
        self._history: deque[tuple[int, Snapshot]] = deque(maxlen=history)

    def attach(self, node: Node, *, fetch: bool = True, fetch_timeout_s: float = 10.0) -> LiveMap:
        """Follow the mapper's grids; with ``fetch``, also ask the mapper (``rpc/map``) for the current grid
        in the background, so a service that starts late (a restart, a swap) has a map at once."""
        node.subscribe("map", m.OccupancyGrid, self.on_full)
        node.subscribe("map_update", m.GridUpdate, self.on_update)
        if fetch:
            threading.Thread(target=self._fetch, args=(node, fetch_timeout_s), name="map-fetch", daemon=True).start()
        return self

    def _fetch(self, node: Node, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not node.stopping.is_set():
            with self.lock:
                if not self.mirror.empty:
                    return  # a full grid came on the topic first
            try:
                grid = node.request("map", m.MapRequest(), timeout_s=1.0)
            except RequestError:
                node.stopping.wait(0.5)  # no mapper yet
                continue
            with self.lock:
                if self.mirror.empty:
                    self.mirror.apply_full(grid)
            return

    def wait(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for the first grid; True once there is one."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with self.lock:
                if not self.mirror.empty:
                    return True
            time.sleep(0.05)
        with self.lock:
            return not self.mirror.empty

    @property
    def stamp_ns(self) -> int:
        """The stamp of the newest map message applied (0 before the first)."""
        with self.lock:
            return 0 if self.mirror.empty else int(self.mirror.stamp_ns)

    def wait_until(self, stamp_ns: int, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` until a map message stamped ``stamp_ns`` or later has been applied."""
        end = time.monotonic() + timeout_s
        while self.stamp_ns < stamp_ns:
            if time.monotonic() >= end:
                return False
            time.sleep(0.01)
        return True

    def on_full(self, msg: m.OccupancyGrid) -> None:
        with self.lock:
            self.mirror.apply_full(msg)
            self._remember()

    def on_update(self, msg: m.GridUpdate) -> None:
        with self.lock:
            self.mirror.apply_update(msg)
            self._remember()

    def _copy(self) -> Snapshot:
        g = self.mirror  # callers hold the lock
        return g.data.copy(), g.resolution, (g.origin_x, g.origin_y)

    def _remember(self) -> None:
        if self._history.maxlen:
            self._history.append((int(self.mirror.stamp_ns), self._copy()))

    def snapshot(self, at_stamp_ns: int = 0) -> Snapshot | None:
        """A copy of the newest grid, or None before the first one. ``at_stamp_ns`` > 0 (with ``history``):
        the newest kept version stamped at or before it, i.e. the map as a requester that had applied the
        message stamped ``at_stamp_ns`` saw it; the newest grid when no kept version is that old."""
        with self.lock:
            if self.mirror.empty:
                return None
            if at_stamp_ns > 0 and self._history and self._history[-1][0] > at_stamp_ns:
                older = [snap for stamp, snap in self._history if stamp <= at_stamp_ns]
                if older:
                    data, res, origin = older[-1]
                    return data.copy(), res, origin
            return self._copy()

    def stamped_snapshot(self) -> tuple[Snapshot, int] | None:
        """The newest grid's copy and the stamp of the message that made it (None before the first grid)."""
        with self.lock:
            if self.mirror.empty:
                return None
            return self._copy(), int(self.mirror.stamp_ns)
