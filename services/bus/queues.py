"""A queue bounded in items and in bytes, that never blocks its producer and counts what it drops.

Bus callbacks run on Zenoh's receive threads, which must never wait on a consumer; whatever hands work from
them to a service's own thread goes through one of these. A flood (a stranger sending 50 MB messages, a
writer that fell behind) then costs at most ``max_bytes`` of memory and shows up as a drop count.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from typing import Generic, TypeVar

__all__ = ["BoundedQueue"]

T = TypeVar("T")


class BoundedQueue(Generic[T]):
    """FIFO of at most ``max_items`` items and ``max_bytes`` bytes (as the producer states each item's size).

    ``policy`` "drop-new" refuses an item that does not fit (:meth:`put` returns False); "drop-old" makes
    room by discarding the oldest items (for commands, where the newest matters). Either way ``dropped``
    counts the items lost and ``dropped_bytes`` their size.
    """

    def __init__(self, max_items: int, max_bytes: int, policy: str = "drop-new") -> None:
        if max_items < 1 or max_bytes < 1:
            raise ValueError(f"a queue needs room for at least one item and one byte; got {max_items}, {max_bytes}")
        if policy not in ("drop-new", "drop-old"):
            raise ValueError(f"policy must be 'drop-new' or 'drop-old', got {policy!r}")
        self.max_items = max_items
        self.max_bytes = max_bytes
        self.policy = policy
        self.dropped = 0
        self.dropped_bytes = 0
        self._items: deque[tuple[T, int]] = deque()
        self._bytes = 0
        self._cond = threading.Condition()

    def put(self, item: T, nbytes: int = 0) -> bool:
        """Queue ``item`` of ``nbytes``; never blocks. False if it was dropped (too big, or the queue full and
        the policy drop-new)."""
        with self._cond:
            if nbytes > self.max_bytes:
                self._drop(nbytes)
                return False
            while len(self._items) >= self.max_items or self._bytes + nbytes > self.max_bytes:
                if self.policy == "drop-new":
                    self._drop(nbytes)
                    return False
                _, old = self._items.popleft()
                self._bytes -= old
                self._drop(old)
            self._items.append((item, nbytes))
            self._bytes += nbytes
            self._cond.notify()
            return True

    def _drop(self, nbytes: int) -> None:
        self.dropped += 1
        self.dropped_bytes += nbytes

    def get(self, timeout: float | None = None) -> T | None:
        """The oldest item, waiting up to ``timeout`` [s] (None: forever); None when none came."""
        end = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            while not self._items:
                left = None if end is None else end - time.monotonic()
                if left is not None and left <= 0:
                    return None
                self._cond.wait(left)
            item, nbytes = self._items.popleft()
            self._bytes -= nbytes
            return item

    def get_nowait(self) -> T | None:
        """The oldest item, or None when empty."""
        return self.get(0.0)

    def __len__(self) -> int:
        with self._cond:
            return len(self._items)

    @property
    def nbytes(self) -> int:
        """Bytes queued now."""
        with self._cond:
            return self._bytes
