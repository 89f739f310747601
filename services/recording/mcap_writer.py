"""Bus messages -> MCAP segments (``run-000.mcap``, ``run-001.mcap``, ...): each bus message once, as published.

Every message goes on a channel whose topic is its Zenoh key (``sapling/robot0/sim/scan``), with message
encoding ``protobuf`` and the schema of its wire type (``foxglove.LaserScan``, ``sapling.v1.BaseCommand``, ...:
a ``FileDescriptorSet``, as Foxglove and every MCAP tool read it), and the payload exactly as it was on the
bus. So one file opens in Foxglove (scans, the grid, poses, paths, point clouds, the walls and logs are Foxglove
well-known schemas) and replays onto the bus byte for byte (:mod:`.replay`). Record times: log time = wall
clock [ns] when the recorder received the message, publish time = its sim stamp [ns], sequence = the
publisher's sequence number on the key. Channel metadata: ``{"zenoh_key", "encoding"}`` (the sample's Zenoh
encoding, for replay).

Crash safety: chunks are small and :meth:`McapSegments.flush` (every second) closes the current one, so a
recorder killed with SIGKILL leaves the current segment whole up to its last flush, only without its summary;
:func:`services.recording.recover.recover_mcap` (run by the restarted recorder, and by ``sapling recover``)
rewrites such a segment into a complete file. Segments rotate every ``segment_s`` of wall time or
``segment_bytes`` (rosbag2's split by duration or size); each closed segment has its summary and footer.

Write errors (a full disk) raise OSError out of :meth:`McapSegments.record` / :meth:`flush`; the caller stops
recording with :meth:`McapSegments.abort`, which cuts the segment back to its last good flush and closes it
with a summary when the disk lets it (else leaves it for recovery). Not thread-safe: call from one thread.
"""

from __future__ import annotations

import contextlib
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap.writer import CompressionType
from mcap.writer import Writer as _FileWriter
from mcap_protobuf.schema import build_file_descriptor_set

from services.bus import messages as m
from services.bus import wire

__all__ = ["PROTOBUF", "SEGMENT_PATTERN", "McapSegments", "next_segment_index", "segment_paths"]

PROTOBUF = "protobuf"
SEGMENT_PATTERN = re.compile(r"^(?P<stem>.+)-(?P<index>\d{3,})\.mcap$")
"""``<stem>-<index>.mcap``: one segment of a recording."""


def segment_paths(folder: Path, stem: str = "run") -> list[Path]:
    """The segments of recording ``stem`` in ``folder``, in order."""
    found = []
    for p in Path(folder).glob(f"{stem}-*.mcap"):
        mt = SEGMENT_PATTERN.match(p.name)
        if mt and mt.group("stem") == stem:
            found.append((int(mt.group("index")), p))
    return [p for _, p in sorted(found)]


def next_segment_index(folder: Path, stem: str = "run") -> int:
    """The index after the highest existing segment (a restarted recorder goes on, never overwrites)."""
    paths = segment_paths(folder, stem)
    return int(SEGMENT_PATTERN.match(paths[-1].name).group("index")) + 1 if paths else 0  # type: ignore[union-attr]


@dataclass
class _Segment:
    path: Path
    file: IO[bytes]
    writer: _FileWriter
    opened_wall: float
    good_offset: int  # the file is whole up to here (after the last successful flush)


class McapSegments:
    """Writes bus messages into rotating MCAP segments ``<folder>/<stem>-NNN.mcap``.

    ``chunk_size`` [bytes]: a chunk closes when it grows past this (and at every :meth:`flush`).
    ``metadata``: written into every segment (a ``sapling`` metadata record), with the segment's index.
    """

    def __init__(self, folder: Path, *, stem: str = "run", segment_s: float = 60.0, segment_bytes: int = 256 << 20,
                 chunk_size: int = 256 * 1024, metadata: dict[str, str] | None = None) -> None:
        if not segment_s > 0 or segment_bytes < 1:
            raise ValueError(f"segments need a positive duration and size; got {segment_s} s, {segment_bytes} bytes")
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.stem = stem
        self.segment_s = segment_s
        self.segment_bytes = segment_bytes
        self.chunk_size = chunk_size
        self.metadata = dict(metadata or {})
        self.index = next_segment_index(self.folder, stem)
        self.closed_paths: list[Path] = []
        self.counts: dict[str, int] = {}
        self._segment: _Segment | None = None
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._closed = False

    @property
    def current_path(self) -> Path | None:
        """The segment being written (None between segments)."""
        return None if self._segment is None else self._segment.path

    @property
    def paths(self) -> list[Path]:
        """Every segment this writer made, the open one last."""
        return self.closed_paths + ([self._segment.path] if self._segment is not None else [])

    # -- segments ---------------------------------------------------------------------------------
    def _open(self) -> _Segment:
        path = self.folder / f"{self.stem}-{self.index:03d}.mcap"
        self.index += 1
        f = open(path, "wb")  # noqa: SIM115 - closed in _close
        writer = _FileWriter(f, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
        writer.start(profile="", library="sapling recorder")
        writer.add_metadata("sapling", {**self.metadata, "segment": path.name,
                                        "opened_unix_ns": str(time.time_ns())})
        self._schemas, self._channels = {}, {}
        writer.flush()
        f.flush()
        self._segment = _Segment(path, f, writer, time.monotonic(), f.tell())
        return self._segment

    def _close_segment(self) -> None:
        seg = self._segment
        if seg is None:
            return
        self._segment = None
        try:
            seg.writer.finish()
            seg.file.flush()
        finally:
            seg.file.close()
        self.closed_paths.append(seg.path)

    def _channel(self, seg: _Segment, key: str, cls: type[m.Message]) -> int:
        proto = wire.proto_type(cls)
        schema_name = proto.DESCRIPTOR.full_name
        if schema_name not in self._schemas:
            data = build_file_descriptor_set(proto).SerializeToString()
            self._schemas[schema_name] = seg.writer.register_schema(name=schema_name, encoding=PROTOBUF, data=data)
        ident = (key, schema_name)
        if ident not in self._channels:
            self._channels[ident] = seg.writer.register_channel(
                topic=key, message_encoding=PROTOBUF, schema_id=self._schemas[schema_name],
                metadata={"zenoh_key": key, "encoding": wire.encoding_of(cls)})
        return self._channels[ident]

    # -- writing ----------------------------------------------------------------------------------
    def record(self, key: str, msg: m.Message, payload: bytes | None = None, wall_ns: int | None = None) -> None:
        """Write one bus message (``payload`` exactly as received on ``key``; None: ``msg`` encoded now) received
        at ``wall_ns`` (None: now). Raises OSError on a write error."""
        if self._closed:
            raise ValueError("the MCAP writer is closed")
        if payload is None:
            payload = wire.encode(msg)[0]
        if wall_ns is None:
            wall_ns = time.time_ns()
        seg = self._segment or self._open()
        channel = self._channel(seg, key, type(msg))
        seg.writer.add_message(channel_id=channel, log_time=int(wall_ns), data=payload,
                               publish_time=max(int(msg.stamp_ns), 0), sequence=int(msg.seq) & 0xFFFFFFFF)
        name = type(msg).__name__
        self.counts[name] = self.counts.get(name, 0) + 1

    def flush(self) -> None:
        """Close the current chunk and push it to the disk; rotate the segment when it is old or big enough.
        Raises OSError on a write error."""
        seg = self._segment
        if seg is None or self._closed:
            return
        seg.writer.flush()
        seg.file.flush()
        seg.good_offset = seg.file.tell()
        if time.monotonic() - seg.opened_wall >= self.segment_s or seg.good_offset >= self.segment_bytes:
            self._close_segment()

    def close(self) -> None:
        """Finish the current segment (summary, footer); idempotent. Raises OSError on a write error."""
        if self._closed:
            return
        self._closed = True
        self._close_segment()

    def __enter__(self) -> McapSegments:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def abort(self) -> str:
        """Stop after a write error: cut the open segment back to its last good flush and close it there with a
        data end and a footer (:func:`~services.recording.recover.complete_mcap`, about 40 bytes). Returns what
        became of it (for the log); never raises."""
        from .recover import complete_mcap

        self._closed = True
        seg, self._segment = self._segment, None
        if seg is None:
            return "no segment was open"
        with contextlib.suppress(OSError):
            seg.file.close()  # its buffered tail may not fit on the disk: what lies past the last flush is cut
        try:
            os.truncate(seg.path, seg.good_offset)
        except OSError as exc:
            return f"{seg.path.name} could not be cut back to its last flush ({exc}); run sapling recover on it"
        result = complete_mcap(seg.path)
        if result.action == "failed":
            return (f"{seg.path.name} ends at its last flush but could not be closed ({result.detail}); run "
                    "sapling recover")
        self.closed_paths.append(seg.path)
        return f"{seg.path.name} was closed at its last flush"
