"""The recorder's core: received payloads are queued, one writer thread decodes them in batches and writes
both files (Rerun and MCAP), flushing them every ``flush_every_s``.

Nothing here raises into the bus: a payload that does not decode, a writer that fails on one message, or a
full queue is counted and reported (rate limited) through ``report(level, text)``, and recording goes on.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from services.bus import messages as m

from .mcap_writer import McapWriter
from .rerun_writer import RerunWriter

__all__ = ["RecordingSink", "SinkCounts", "free_stem"]

_STOP = object()
_log = logging.getLogger("sapling.recording")


def free_stem(out_dir: Path, stem: str = "run") -> str:
    """``run`` if neither ``run.rrd`` nor ``run.mcap`` exists in ``out_dir``, else ``run.1``, ``run.2``, ...:
    a restarted recorder adds files to the run instead of overwriting the previous ones."""
    candidate, n = stem, 0
    while (out_dir / f"{candidate}.rrd").exists() or (out_dir / f"{candidate}.mcap").exists():
        n += 1
        candidate = f"{stem}.{n}"
    return candidate


@dataclass
class SinkCounts:
    """Counters of a :class:`RecordingSink` (read them any time; written by one thread each)."""

    received: int = 0
    written: int = 0
    decode_errors: int = 0
    write_errors: int = 0
    dropped: int = 0
    flushes: int = 0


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
    """Records bus payloads into ``out_dir/run.rrd`` and ``out_dir/run.mcap`` (``run.N.*`` if those exist).

    :meth:`submit` never blocks (callable from Zenoh callbacks); :meth:`close` drains the queue and finishes
    both files. ``report(level, text)`` (level "info", "warn" or "error") receives what went wrong;
    ``on_decode_error()`` is called for each payload that does not decode.
    """

    def __init__(self, out_dir: Path, *, run_name: str | None = None, flush_every_s: float = 1.0,
                 max_queue: int = 50_000, grid_period_s: float = 0.5, batch: int = 256,
                 report: Callable[[str, str], None] | None = None,
                 on_decode_error: Callable[[], None] | None = None) -> None:
        if not flush_every_s > 0:
            raise ValueError(f"flush_every_s must be > 0; got {flush_every_s}")
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        stem = free_stem(self.out_dir)
        self.rrd_path = self.out_dir / f"{stem}.rrd"
        self.mcap_path = self.out_dir / f"{stem}.mcap"
        self.run_name = run_name or self.out_dir.resolve().name
        self.flush_every_s = flush_every_s
        self.batch = batch
        self.counts = SinkCounts()
        self._report = report or _default_report
        self._on_decode_error = on_decode_error
        self._limiter = _Limiter()
        self._queue: queue.Queue[object] = queue.Queue(maxsize=max_queue)
        self.rerun = RerunWriter(self.rrd_path, run_name=self.run_name, grid_period_s=grid_period_s)
        self.mcap = McapWriter(self.mcap_path, grid_period_s=grid_period_s,
                               metadata={"run_name": self.run_name, "started_unix_ns": str(time.time_ns())})
        self._thread = threading.Thread(target=self._run, name="recorder-writer", daemon=True)
        self._closed = False

    # -- feeding ----------------------------------------------------------------------------------
    def start(self) -> RecordingSink:
        self._thread.start()
        return self

    def submit(self, key: str, payload: bytes, wall_ns: int | None = None) -> bool:
        """Queue one received payload (stamped with the wall clock now); False if the queue was full."""
        self.counts.received += 1
        try:
            self._queue.put_nowait((key, payload, time.time_ns() if wall_ns is None else wall_ns))
            return True
        except queue.Full:
            self.counts.dropped += 1
            self._say("warn", "queue", f"the writer is behind: dropped a message on {key} "
                                       f"({self.counts.dropped} dropped so far)")
            return False

    # -- the writer thread ------------------------------------------------------------------------
    def _run(self) -> None:
        next_flush = time.monotonic() + self.flush_every_s
        stopping = False
        while not stopping:
            try:
                item = self._queue.get(timeout=max(0.0, min(0.25, next_flush - time.monotonic())))
            except queue.Empty:
                item = None
            items = [] if item is None else [item]
            while len(items) < self.batch:
                try:
                    items.append(self._queue.get_nowait())
                except queue.Empty:
                    break
            for it in items:
                if it is _STOP:
                    stopping = True
                else:
                    self._write(*it)  # type: ignore[misc]
            if stopping or time.monotonic() >= next_flush:
                self._flush()
                next_flush = time.monotonic() + self.flush_every_s

    def _write(self, key: str, payload: bytes, wall_ns: int) -> None:
        try:
            msg = m.decode(payload)
        except m.DecodeError as exc:
            self.counts.decode_errors += 1
            if self._on_decode_error is not None:
                self._on_decode_error()
            self._say("warn", f"decode:{key}", f"dropped a bad payload on {key}: {exc} "
                                               f"({self.counts.decode_errors} so far)")
            return
        ok = True
        for name, write in (("mcap", lambda: self.mcap.record(key, msg, payload, wall_ns)),
                            ("rerun", lambda: self.rerun.record(key, msg, wall_ns))):
            try:
                write()
            except Exception as exc:  # one bad message must not stop the recording: count, report, go on
                ok = False
                self.counts.write_errors += 1
                self._say("error", f"{name}:{type(msg).__name__}",
                          f"{name} writer failed on a {type(msg).__name__} from {key}: {exc!r} "
                          f"({self.counts.write_errors} write errors so far)\n{traceback.format_exc(limit=3)}")
        if ok:
            self.counts.written += 1

    def _flush(self) -> None:
        for name, writer in (("mcap", self.mcap), ("rerun", self.rerun)):
            try:
                writer.flush()
            except Exception as exc:  # keep the other file and the next flush going
                self.counts.write_errors += 1
                self._say("error", f"flush:{name}", f"flushing the {name} file failed: {exc!r}")
        self.counts.flushes += 1

    def _say(self, level: str, topic: str, text: str) -> None:
        if self._limiter.allow(topic):
            held = self._limiter.held.pop(topic, 0)
            self._report(level, text + (f" (+{held} similar not shown)" if held else ""))

    # -- closing ----------------------------------------------------------------------------------
    def close(self, timeout_s: float = 60.0) -> None:
        """Write everything still queued, then finish both files (footers); idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._thread.is_alive():
            self._report("info", f"closing: {self._queue.qsize()} queued messages still to write")
            self._queue.put(_STOP, timeout=timeout_s)
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                self._report("error", f"the writer thread did not finish within {timeout_s:g} s; "
                                      f"{self._queue.qsize()} messages not written")
        for name, writer in (("mcap", self.mcap), ("rerun", self.rerun)):
            try:
                writer.close()
            except Exception as exc:  # the other file still gets closed
                self.counts.write_errors += 1
                self._report("error", f"closing the {name} file failed: {exc!r}")
        c = self.counts
        self._report("info", f"recorded {c.written} messages to {self.rrd_path.name} and {self.mcap_path.name} "
                             f"({c.decode_errors} undecodable, {c.write_errors} write errors, {c.dropped} dropped)")

    def __enter__(self) -> RecordingSink:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
