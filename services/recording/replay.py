"""Read a recorded MCAP back: list its channels, iterate its messages (tolerating a file cut short by a
killed recorder), and replay the raw bus messages onto the bus with their original timing.

    python -m services.recording.replay recordings/run1/run.mcap --speed 2 --robot robot1 --connect tcp/...
"""

from __future__ import annotations

import argparse
import struct
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import zenoh
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from services.bus import BusConfig, add_bus_arguments, open_session
from services.bus.keys import KEYS, ROOT, valid_robot_name

from .mcap_writer import RAW_ENCODING
from .rerun_writer import relative_key

__all__ = [
    "ChannelInfo",
    "ReadReport",
    "RecordedMessage",
    "ReplayResult",
    "add_arguments",
    "iter_messages",
    "list_channels",
    "main",
    "replay",
    "run",
]


class ChannelInfo(NamedTuple):
    """One channel of an MCAP file and how many messages it holds."""

    topic: str
    schema_name: str
    encoding: str
    count: int


class RecordedMessage(NamedTuple):
    """One message as stored: times in [ns] (log = wall clock at recording, publish = sim stamp)."""

    topic: str
    schema_name: str
    encoding: str
    metadata: dict[str, str]
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass
class ReadReport:
    """How a read ended: ``complete`` when the file had its footer; otherwise ``error`` says where and why it
    stopped (e.g. a recorder killed mid-write leaves a file that ends after its last flushed chunk)."""

    complete: bool = False
    error: str = ""
    messages: int = 0


@dataclass(frozen=True)
class ReplayResult:
    """What :func:`replay` did: bus messages put on the bus, bus messages filtered out, wall time [s], and
    whether the file was read to its footer."""

    sent: int
    skipped: int
    duration_s: float
    complete: bool


def iter_messages(path: Path | str, *, topics: Iterable[str] | None = None, report: ReadReport | None = None
                  ) -> Iterator[RecordedMessage]:
    """Messages of an MCAP file in file order (for our recorder, receive order), reading linearly so that a
    file without summary or footer is read up to its last complete chunk. ``report`` tells how it ended."""
    report = report if report is not None else ReadReport()
    wanted = set(topics) if topics is not None else None
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as f:
        records = StreamReader(f, skip_magic=False).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                report.complete = True
                return
            except Exception as exc:  # a file cut short ends in a partial record: stop there and say so
                report.error = (f"{path}: stopped at byte {f.tell()} after {report.messages} messages: "
                                f"{type(exc).__name__}: {exc}".rstrip(": "))
                return
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    report.error = f"{path}: message on unknown channel {record.channel_id}"
                    continue
                if wanted is not None and channel.topic not in wanted:
                    continue
                schema = schemas.get(channel.schema_id)
                report.messages += 1
                yield RecordedMessage(channel.topic, schema.name if schema else "", channel.message_encoding,
                                      dict(channel.metadata), record.log_time, record.publish_time,
                                      record.sequence, bytes(record.data))


def list_channels(path: Path | str) -> list[ChannelInfo]:
    """Every channel of an MCAP file: (topic, schema name, message encoding, message count), by topic.

    Uses the summary of a complete file; scans a file without one (a killed recorder's) up to where it ends."""
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
        if summary is not None and summary.statistics is not None:
            counts = summary.statistics.channel_message_counts
            return sorted(ChannelInfo(c.topic, summary.schemas[c.schema_id].name if c.schema_id else "",
                                      c.message_encoding, counts.get(cid, 0)) for cid, c in summary.channels.items())
    except (McapError, struct.error, ValueError):  # no footer (a file cut short): count by reading it below
        pass
    found: dict[tuple[str, str, str], int] = {}
    for rec in iter_messages(path):
        ident = (rec.topic, rec.schema_name, rec.encoding)
        found[ident] = found.get(ident, 0) + 1
    return sorted(ChannelInfo(*ident, n) for ident, n in found.items())


def _matcher(keys: Iterable[str] | None):
    if keys is None:
        return lambda key: True
    exprs, paths = [], []
    for k in keys:
        if "/" in k or "*" in k:
            exprs.append(zenoh.KeyExpr(k))
        elif k in KEYS:
            paths.append(KEYS[k].path)
        else:
            raise ValueError(f"unknown key {k!r}: give a key expression (with '/') or a registered name: "
                             f"{', '.join(KEYS)}")

    def match(key: str) -> bool:
        rel = relative_key(key)
        if any(rel == p or rel.startswith(p + "/") for p in paths):
            return True
        ke = zenoh.KeyExpr(key)
        return any(e.intersects(ke) for e in exprs)

    return match


def _retarget(key: str, robot: str | None) -> str:
    if robot is None:
        return key
    parts = key.split("/")
    if len(parts) > 2 and parts[0] == ROOT:
        return "/".join([ROOT, robot, *parts[2:]])
    return key


def replay(path: Path | str, bus: BusConfig | zenoh.Session, speed: float | None = 1.0,
           keys: Iterable[str] | None = None, *, robot: str | None = None, wait_for_subscribers_s: float = 2.0,
           stop: threading.Event | None = None) -> ReplayResult:
    """Put the raw bus messages of an MCAP back onto the bus, under their recorded keys.

    ``speed``: 1.0 replays with the recorded timing (log times), 2.0 twice as fast, None as fast as possible.
    ``keys``: only these (key expressions such as ``sapling/*/sim/scan``, or registered names such as
    ``"scan"``), matched against the recorded keys. ``robot``: re-prefix every ``sapling/<r>/...`` key to
    ``sapling/<robot>/...``. Waits up to ``wait_for_subscribers_s`` for a subscriber of the first key before
    sending. ``stop`` ends the replay early. Messages go out byte for byte as recorded.
    """
    if speed is not None and not speed > 0:
        raise ValueError(f"speed must be > 0 (or None for as fast as possible); got {speed}")
    if robot is not None and not valid_robot_name(robot):
        raise ValueError(f"robot name {robot!r} must be letters, digits, '_' or '-'")
    match = _matcher(keys)
    stop = stop or threading.Event()
    own = isinstance(bus, BusConfig)
    session = open_session(bus) if isinstance(bus, BusConfig) else bus
    publishers: dict[str, zenoh.Publisher] = {}
    sent = skipped = 0
    report = ReadReport()
    started = time.monotonic()
    try:
        t0_log: int | None = None
        t0_wall = 0.0
        for rec in iter_messages(path, report=report):
            if stop.is_set():
                break
            if rec.encoding != RAW_ENCODING:
                continue  # a Foxglove view of a message, not a bus message
            if not match(rec.topic):
                skipped += 1
                continue
            key = _retarget(rec.metadata.get("zenoh_key", rec.topic), robot)
            pub = publishers.get(key)
            if pub is None:
                pub = publishers[key] = session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
                if t0_log is None:
                    _wait_matching(pub, wait_for_subscribers_s, stop)
            if t0_log is None:
                t0_log, t0_wall = rec.log_time_ns, time.monotonic()
            if speed is not None:
                delay = (rec.log_time_ns - t0_log) / 1e9 / speed - (time.monotonic() - t0_wall)
                if delay > 0 and stop.wait(delay):
                    break
            pub.put(rec.data)
            sent += 1
    finally:
        for pub in publishers.values():
            pub.undeclare()
        if own:
            session.close()
    return ReplayResult(sent, skipped, time.monotonic() - started, report.complete)


def _wait_matching(pub: zenoh.Publisher, timeout_s: float, stop: threading.Event) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not stop.is_set():
        if pub.matching_status.matching:
            time.sleep(0.1)  # let the other subscribers of the run finish their declarations too
            return
        time.sleep(0.02)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `sapling replay` (and ``python -m services.recording.replay``)."""
    parser.add_argument("mcap", type=Path, help="the recording (run.mcap)")
    parser.add_argument("--list", action="store_true", help="list the channels and message counts, then exit")
    parser.add_argument("--speed", type=float, default=1.0, help="replay speed factor; 0 = as fast as possible")
    parser.add_argument("--key", action="append", dest="keys", metavar="KEY",
                        help="replay only this key expression or registered name (repeatable)")
    parser.add_argument("--as-robot", default=None, metavar="NAME", help="re-prefix the keys to sapling/NAME/...")
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Replay (or ``--list`` the channels of) an MCAP recording; returns the exit code."""
    if not args.mcap.is_file():
        print(f"replay: {args.mcap} does not exist", file=sys.stderr)
        return 2
    if args.list:
        for ch in list_channels(args.mcap):
            print(f"{ch.count:8d}  {ch.encoding:9s} {ch.schema_name:32s} {ch.topic}")
        return 0
    try:
        result = replay(args.mcap, BusConfig.from_args(args), speed=args.speed or None, keys=args.keys,
                        robot=args.as_robot)
    except ValueError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    print(f"replayed {result.sent} messages in {result.duration_s:.1f} s ({result.skipped} skipped)"
          + ("" if result.complete else "; the file ends early (recorder killed?)"))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Command line: replay (or ``--list`` the channels of) an MCAP recording."""
    parser = argparse.ArgumentParser(prog="python -m services.recording.replay", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
