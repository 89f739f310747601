"""The recorder's core: received samples are queued, one writer thread checks them at the bus's gate, writes
the valid ones to both files (MCAP segments and a Rerun ``.rrd``) and flushes them every ``flush_every_s``.

Nothing here raises into the bus. A payload the gate rejects is counted and reported by the gate's owner; a
message one writer fails on is counted and reported (rate limited) and recording goes on; a full queue drops
(counted). A **write error or a nearly full disk** stops the recording cleanly: both files are closed where
their last flush left them (the MCAP segment with a footer, the ``.rrd`` with its own), the state turns
``truncated`` with the reason and the sim stamp of the last message written, and the sink goes on receiving
(and counting) so that the run is not disturbed. ``status()`` reports all of it.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from services.bus import BoundedQueue
from services.bus import messages as m

from .mcap_writer import McapSegments
from .rerun_writer import LiveStream, RerunWriter

__all__ = ["DISK_RESERVE_BYTES", "RecordingSink", "SinkCounts", "free_stem"]

_log = logging.getLogger("sapling.recording")

DISK_RESERVE_BYTES = 512 * 1024
"""[bytes] recording stops while the disk still has this much room (plus what the last second wrote), so both
files can still be closed with their footers."""

Gate = Callable[[str, bytes, "str | None", "bytes | None"], m.Message]
"""``gate(key, payload, encoding, attachment)`` -> the checked message, or raises DecodeError."""


def free_stem(out_dir: Path, stem: str = "run") -> str:
    """``run`` if no ``run.rrd`` exists in ``out_dir``, else ``run.1``, ``run.2``, ...: a restarted recorder adds
    a file to the run instead of overwriting the previous one."""
    candidate, n = stem, 0
    while (out_dir / f"{candidate}.rrd").exists():
        n += 1
        candidate = f"{stem}.{n}"
    return candidate


@dataclass
class SinkCounts:
    """Counters of a :class:`RecordingSink` (read them any time; written by one thread each)."""

    received: int = 0
    written: int = 0
    rejected: int = 0
    write_errors: int = 0
    dropped: int = 0
    flushes: int = 0
    not_written: int = 0  # valid messages that came after the recording stopped


class _Limiter:
    """At most one report per topic every ``period_s``; counts what it held back."""

    def __init__(self, period_s: float = 5.0) -> None:
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self.held: dict[str, int] = {}

    def allow(self, topic: str) -> bool:
        now = time.monotonic()
        if now - self._last.get(topic, -1e9) >= self.period_s:
            self._last[topic] = now
            return True
        self.held[topic] = self.held.get(topic, 0) + 1
        return False


def _default_report(level: str, text: str) -> None:
    _log.log({"info": logging.INFO, "warn": logging.WARNING}.get(level, logging.ERROR), text)


class RecordingSink:
    """Records bus samples into ``out_dir/run-NNN.mcap`` segments and ``out_dir/run.rrd`` (``run.N.rrd`` if that
    exists).

    :meth:`submit` never blocks (callable from Zenoh callbacks); :meth:`close` drains the queue and finishes
    both files. ``gate`` checks each sample (the node's gate: size, header, type, fields, stamp) and raises
    ``DecodeError`` for a bad one, which goes to ``on_reject(key, error)``. ``report(level, text)`` (level
    "info", "warn" or "error") receives what went wrong. ``on_state(sink)`` is called when the state changes.
    ``robots``: the fleet's names, in order, for the Rerun view (None or one name: a one-robot recording).
    """

    def __init__(self, out_dir: Path, gate: Gate, *, run_name: str | None = None, flush_every_s: float = 1.0,
                 max_queue: int = 50_000, max_queue_bytes: int = 128 << 20, grid_period_s: float = 0.5,
                 batch: int = 256, segment_s: float = 60.0, segment_bytes: int = 256 << 20,
                 disk_reserve_bytes: int = DISK_RESERVE_BYTES, live: LiveStream | None = None,
                 robots: Sequence[str] | None = None,
                 report: Callable[[str, str], None] | None = None,
                 on_reject: Callable[[str, m.DecodeError], None] | None = None,
                 on_state: Callable[[RecordingSink], None] | None = None) -> None:
        if not flush_every_s > 0:
            raise ValueError(f"flush_every_s must be > 0; got {flush_every_s}")
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        stem = free_stem(self.out_dir)
        self.rrd_path = self.out_dir / f"{stem}.rrd"
        self.run_name = run_name or self.out_dir.resolve().name
        self.flush_every_s = flush_every_s
        self.batch = batch
        self.disk_reserve_bytes = disk_reserve_bytes
        self.counts = SinkCounts()
        self.state = "recording"
        self.reason = ""
        self.last_written_stamp_ns = 0
        self._gate = gate
        self._report = report or _default_report
        self._on_reject = on_reject
        self._on_state = on_state
        self._limiter = _Limiter()
        self._queue: BoundedQueue[tuple[str, bytes, str | None, bytes | None, int]] = BoundedQueue(
            max_queue, max_queue_bytes)
        self.rerun = RerunWriter(self.rrd_path, run_name=self.run_name, grid_period_s=grid_period_s, live=live,
                                 robots=robots)
        self.mcap = McapSegments(self.out_dir, segment_s=segment_s, segment_bytes=segment_bytes,
                                 metadata={"run_name": self.run_name, "started_unix_ns": str(time.time_ns())})
        self._thread: threading.Thread | None = None
        self._done = threading.Event()
        self._closing = threading.Event()
        self._closed = False
        self._last_flush_bytes = 0

    # -- feeding ----------------------------------------------------------------------------------
    def start(self, spawn: Callable[[str, Callable[[], None]], Any] | None = None) -> RecordingSink:
        """Start the writer thread (with ``spawn(name, target)``, e.g. a node's guarded spawn, if given)."""
        if spawn is not None:
            spawn("recorder-writer", self._run)
        else:
            self._thread = threading.Thread(target=self._run, name="recorder-writer", daemon=True)
            self._thread.start()
        return self

    def submit(self, key: str, payload: bytes, encoding: str | None = None, attachment: bytes | None = None,
               wall_ns: int | None = None) -> bool:
        """Queue one received sample (stamped with the wall clock now); False if the queue was full."""
        self.counts.received += 1
        item = (key, payload, encoding, attachment, time.time_ns() if wall_ns is None else wall_ns)
        if self._queue.put(item, len(payload) + 256):
            return True
        self.counts.dropped += 1
        self._say("warn", "queue", f"the writer is behind: dropped a message on {key} "
                                   f"({self.counts.dropped} dropped so far)")
        return False

    # -- the writer thread ------------------------------------------------------------------------
    def _run(self) -> None:
        if self._done.is_set():
            return
        next_flush = time.monotonic() + self.flush_every_s
        while True:
            item = self._queue.get(timeout=max(0.0, min(0.25, next_flush - time.monotonic())))
            items = [] if item is None else [item]
            while len(items) < self.batch and (more := self._queue.get_nowait()) is not None:
                items.append(more)
            for it in items:
                self._write(*it)
            if self._closing.is_set() and len(self._queue) == 0:
                self._flush()
                break
            if time.monotonic() >= next_flush:
                self._flush()
                next_flush = time.monotonic() + self.flush_every_s
        self._done.set()

    def _write(self, key: str, payload: bytes, encoding: str | None, attachment: bytes | None, wall_ns: int) -> None:
        try:
            msg = self._gate(key, payload, encoding, attachment)
        except m.DecodeError as exc:
            self.counts.rejected += 1
            if self._on_reject is not None:
                self._on_reject(key, exc)
            return
        if self.state != "recording":
            self.counts.not_written += 1
            return
        try:
            self.mcap.record(key, msg, payload, wall_ns)
        except OSError as exc:
            self._truncate(f"writing {self.mcap.current_path} failed: {exc.strerror or exc}")
            return
        except Exception as exc:  # one bad message must not stop the recording: count, report, go on
            self._writer_failed("mcap", key, msg, exc)
            return
        try:
            self.rerun.record(key, msg, wall_ns)
        except Exception as exc:  # the Rerun view of one message failed; the MCAP has it
            self._writer_failed("rerun", key, msg, exc)
        self.counts.written += 1
        self.last_written_stamp_ns = max(self.last_written_stamp_ns, msg.stamp_ns)

    def _writer_failed(self, name: str, key: str, msg: m.Message, exc: Exception) -> None:
        self.counts.write_errors += 1
        self._say("error", f"{name}:{type(msg).__name__}",
                  f"{name} writer failed on a {type(msg).__name__} from {key}: {exc!r} "
                  f"({self.counts.write_errors} write errors so far)\n{traceback.format_exc(limit=3)}")

    def _free_bytes(self) -> int:
        return shutil.disk_usage(self.out_dir).free

    def _flush(self) -> None:
        if self.state != "recording":
            return
        try:
            before = self._file_bytes()
            self.mcap.flush()
            self.rerun.flush()
            self._last_flush_bytes = max(0, self._file_bytes() - before)
            free = self._free_bytes()
        except OSError as exc:
            self._truncate(f"flushing the recording failed: {exc.strerror or exc}")
            return
        except Exception as exc:  # keep the next flush going
            self.counts.write_errors += 1
            self._say("error", "flush", f"flushing the recording failed: {exc!r}")
            return
        self.counts.flushes += 1
        if free < self.disk_reserve_bytes + 2 * self._last_flush_bytes:
            self._truncate(f"the disk is nearly full ({free // 1024} KiB free in {self.out_dir})")
        elif self._on_state is not None:
            self._on_state(self)

    def _file_bytes(self) -> int:
        total = 0
        for p in [*self.mcap.paths[-1:], self.rrd_path]:
            with contextlib.suppress(OSError):
                total += p.stat().st_size
        return total

    def _truncate(self, reason: str) -> None:
        """Stop recording: close both files where their last flush left them, say why, go on counting."""
        if self.state != "recording":
            return
        self.state, self.reason = "truncated", reason
        mcap_note = self.mcap.abort()
        try:
            self.rerun.close()
            rrd_note = f"{self.rrd_path.name} closed"
        except Exception as exc:  # the disk may refuse even the footer; sapling recover rewrites it later
            rrd_note = f"{self.rrd_path.name} could not be closed ({exc!r}): run sapling recover"
        self._report("error", f"recording stopped at sim time {self.last_written_stamp_ns / 1e9:.2f} s: {reason}; "
                              f"{mcap_note}; {rrd_note}. The run goes on; nothing more is recorded")
        if self._on_state is not None:
            self._on_state(self)

    def _say(self, level: str, topic: str, text: str) -> None:
        if self._limiter.allow(topic):
            held = self._limiter.held.pop(topic, 0)
            self._report(level, text + (f" (+{held} similar not shown)" if held else ""))

    # -- state and closing ------------------------------------------------------------------------
    def status(self) -> m.RecordingStatus:
        """The recording's state, for the bus."""
        c = self.counts
        return m.RecordingStatus(state=self.state, reason=self.reason,
                                 last_written_stamp_ns=self.last_written_stamp_ns, written=c.written,
                                 rejected=c.rejected, dropped=c.dropped, write_errors=c.write_errors,
                                 segments=len(self.mcap.paths), directory=str(self.out_dir))

    def close(self, timeout_s: float = 60.0) -> None:
        """Write everything still queued, then finish both files (footers); idempotent."""
        if self._closed:
            return
        self._report("info", f"closing: {len(self._queue)} queued messages still to write")
        self._closed = True
        self._closing.set()
        if not self._done.wait(timeout_s):
            self._report("error", f"the writer thread did not finish within {timeout_s:g} s; "
                                  f"{len(self._queue)} messages not written")
        if self.state == "recording":
            for name, writer in (("mcap", self.mcap), ("rerun", self.rerun)):
                try:
                    writer.close()
                except Exception as exc:  # the other file still gets closed
                    self.counts.write_errors += 1
                    self._report("error", f"closing the {name} file failed: {exc!r}")
            self.state = "closed"
        c = self.counts
        self._report("info", f"recorded {c.written} messages to {', '.join(p.name for p in self.mcap.paths)} and "
                             f"{self.rrd_path.name} ({c.rejected} rejected, {c.write_errors} write errors, "
                             f"{c.dropped} dropped, {c.not_written} after the recording stopped)"
                             + (f"; truncated: {self.reason}" if self.state == "truncated" else ""))

    def __enter__(self) -> RecordingSink:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
