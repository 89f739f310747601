"""LiveMap's version history: a planner can judge a request on exactly the map its requester judged."""

from __future__ import annotations

import numpy as np
import pytest

from services.bus import messages as m
from services.grid_mirror import LiveMap


def _full(stamp_s: int, value: int) -> m.OccupancyGrid:
    return m.OccupancyGrid(stamp_ns=stamp_s * 10**9, resolution=0.1, data=np.full((4, 5), value, np.int8))


def _update(stamp_s: int, value: int) -> m.GridUpdate:
    return m.GridUpdate(stamp_ns=stamp_s * 10**9, resolution=0.1, width=5, height=4, row0=1, col0=1,
                        data=np.full((2, 2), value, np.int8))


def test_snapshot_at_a_stamp_gives_the_map_as_it_was_then() -> None:
    live = LiveMap(history=8)
    assert live.snapshot() is None and live.stamped_snapshot() is None
    live.on_full(_full(1, 0))
    live.on_update(_update(2, 100))
    live.on_update(_update(3, -1))
    (now, res, origin), stamp = live.stamped_snapshot()  # type: ignore[misc]
    assert stamp == 3 * 10**9 and res == pytest.approx(0.1) and origin == (0.0, 0.0)
    assert now[1, 1] == -1
    assert live.snapshot(2 * 10**9)[0][1, 1] == 100  # type: ignore[index]
    assert live.snapshot(2 * 10**9 + 5)[0][1, 1] == 100  # type: ignore[index]  # between messages: the earlier one
    assert live.snapshot(1 * 10**9)[0][1, 1] == 0  # type: ignore[index]
    assert live.snapshot(9 * 10**9)[0][1, 1] == -1  # type: ignore[index]  # newer than all: the newest
    assert live.snapshot(0)[0][1, 1] == -1  # type: ignore[index]
    older = live.snapshot(2 * 10**9)[0]  # type: ignore[index]
    older[:] = 7  # a copy: the history is not changed through it
    assert live.snapshot(2 * 10**9)[0][1, 1] == 100  # type: ignore[index]


def test_history_is_bounded_and_off_by_default() -> None:
    live = LiveMap(history=2)
    live.on_full(_full(1, 0))
    live.on_update(_update(2, 100))
    live.on_update(_update(3, -1))
    # version 1 is no longer kept: the oldest request gets the newest map rather than a wrong old one
    assert live.snapshot(1 * 10**9)[0][1, 1] == -1  # type: ignore[index]
    plain = LiveMap()
    plain.on_full(_full(1, 0))
    plain.on_update(_update(2, 100))
    assert plain.snapshot(1 * 10**9)[0][1, 1] == 100  # type: ignore[index]
    with pytest.raises(ValueError, match="history must be >= 0"):
        LiveMap(history=-1)
