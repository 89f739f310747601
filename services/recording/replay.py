"""Read a recording back: list its channels, iterate its messages (tolerating a segment cut short by a killed
recorder), and replay the bus messages onto the bus with their original timing.

    sapling replay recordings/run1 --speed 2 --as-robot robot1 --endpoint tcp/127.0.0.1:7447
    sapling replay recordings/run1/run-000.mcap --key scan --key map/full --start 10 --end 60 --loop
    sapling replay recordings/fleet1 --as-robot robot0=r10,robot1=r11       # a fleet's: rename each robot

A recording is a run directory (its ``run-NNN.mcap`` segments, in order) or MCAP files. Each message is put
back on its recorded key with its recorded payload and Zenoh encoding, and a fresh Sapling header (sequence
number and checksum) rebuilt from the file. A fleet's recording holds several robot namespaces
(``sapling/<name>/...``); each replays under its own name, or renamed one by one (``--as-robot OLD=NEW,...``).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import zenoh
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from services.bus import BusConfig, open_session, wire
from services.bus import messages as m
from services.bus.keys import KEYS, ROOT, relative, valid_robot_name
from services.bus.session import DEFAULT_ENDPOINT

from .mcap_writer import PROTOBUF, segment_paths
from .recover import mcap_state

__all__ = ["ChannelInfo", "ReadReport", "RecordedMessage", "ReplayError", "ReplayResult", "add_arguments",
           "iter_messages", "list_channels", "main", "parse_as_robot", "recording_files", "replay",
           "robot_namespaces", "run"]


class ReplayError(ValueError):
    """A recording or option replay cannot use; the message says which and why."""


class ChannelInfo(NamedTuple):
    """One channel of a recording and how many messages it holds."""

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

    def decoded(self) -> m.Message:
        """The checked message (its type from the channel's encoding); raises DecodeError."""
        msg = wire.decode(self.data, encoding=self.metadata.get("encoding"), verify_header=False)
        msg.seq = self.sequence
        return msg


@dataclass
class ReadReport:
    """How a read ended: ``complete`` when every file had its footer; otherwise ``error`` says where and why it
    stopped (a recorder killed mid-write leaves a segment that ends after its last flushed chunk)."""

    complete: bool = True
    error: str = ""
    messages: int = 0


@dataclass(frozen=True)
class ReplayResult:
    """What :func:`replay` did: messages put on the bus, messages filtered out, wall time [s], whether every
    file was read to its footer, and whether anyone subscribed to what was sent."""

    sent: int
    skipped: int
    duration_s: float
    complete: bool
    heard: bool = True


def recording_files(path: Path | str) -> list[Path]:
    """The MCAP files of a recording: a run directory's segments (or its ``*.mcap`` files), or the file itself.
    Raises ReplayError for a path that is none of these."""
    path = Path(path)
    if path.is_dir():
        files = segment_paths(path) or sorted(path.glob("*.mcap"))
        if not files:
            raise ReplayError(f"{path} holds no MCAP recording (no run-NNN.mcap segments)")
        return files
    if not path.exists():
        raise ReplayError(f"{path} does not exist")
    if mcap_state(path) == "not mcap":
        raise ReplayError(f"{path} is not an MCAP file")
    return [path]


def _iter_file(path: Path, wanted: set[str] | None, report: ReadReport) -> Iterator[RecordedMessage]:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as f:
        records = StreamReader(f, skip_magic=False).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except Exception as exc:  # a segment cut short ends in a partial record: stop there and say so
                report.complete = False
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


def iter_messages(path: Path | str, *, topics: Iterable[str] | None = None, report: ReadReport | None = None
                  ) -> Iterator[RecordedMessage]:
    """Messages of a recording (a run directory or an MCAP file) in file order (for our recorder, receive
    order), reading linearly so that a segment without summary or footer is read up to its last whole chunk.
    ``report`` tells how it ended."""
    report = report if report is not None else ReadReport()
    wanted = set(topics) if topics is not None else None
    for f in recording_files(path):
        if mcap_state(f) != "complete":
            report.complete = False
        yield from _iter_file(f, wanted, report)


def list_channels(path: Path | str) -> list[ChannelInfo]:
    """Every channel of a recording: (topic, schema name, message encoding, message count), by topic.

    Uses each complete file's summary; scans a file without one (a killed recorder's) up to where it ends."""
    found: dict[tuple[str, str, str], int] = {}
    for f in recording_files(path):
        summary = None
        try:
            with open(f, "rb") as stream:
                summary = make_reader(stream).get_summary()
        except (McapError, ValueError, EOFError, OSError):  # no footer (a file cut short): count by reading it
            summary = None
        if summary is not None and summary.statistics is not None:
            counts = summary.statistics.channel_message_counts
            for cid, c in summary.channels.items():
                ident = (c.topic, summary.schemas[c.schema_id].name if c.schema_id else "", c.message_encoding)
                found[ident] = found.get(ident, 0) + counts.get(cid, 0)
            continue
        for rec in _iter_file(f, None, ReadReport()):
            ident = (rec.topic, rec.schema_name, rec.encoding)
            found[ident] = found.get(ident, 0) + 1
    return sorted(ChannelInfo(*ident, n) for ident, n in found.items())


def _path_test(path: str):
    return lambda key: relative(key) == path or relative(key).startswith(path + "/")


def _expr_test(expr: zenoh.KeyExpr):
    return lambda key: expr.intersects(zenoh.KeyExpr(key))


def _matcher(keys: Iterable[str] | None, topics: list[str]):
    """A predicate on recorded keys for ``--key`` values: registered names (``scan``), key paths with or
    without the ``sapling/<robot>/`` prefix (``map/full``, ``sapling/robot0/map/full``) or key expressions
    (``sapling/*/sim/**``). Raises ReplayError for a value that matches no recorded key."""
    if keys is None:
        return lambda key: True
    tests = []
    for k in keys:
        if k in KEYS:
            test = _path_test(KEYS[k].path)
        else:
            try:
                full = zenoh.KeyExpr(k if k.startswith(ROOT + "/") else f"{ROOT}/*/{k}")
            except zenoh.ZError as exc:
                raise ReplayError(f"--key {k!r} is not a key expression: {exc}") from None
            test = _expr_test(full)
        if not any(test(t) for t in topics):
            raise ReplayError(f"--key {k!r} matches none of the recorded keys ({len(topics)} recorded; see "
                              "sapling replay --list)")
        tests.append(test)
    return lambda key: any(t(key) for t in tests)


def _retarget(key: str, renames: Mapping[str, str]) -> str:
    parts = key.split("/")
    if len(parts) > 2 and parts[0] == ROOT and parts[1] in renames:
        return "/".join([ROOT, renames[parts[1]], *parts[2:]])
    return key


def robot_namespaces(topics: Iterable[str]) -> list[str]:
    """The robot namespaces of recorded keys (``sapling/<name>/...``), sorted: one for a one-robot run, the
    run's and each robot's for a fleet."""
    return sorted({t.split("/")[1] for t in topics if t.startswith(ROOT + "/") and t.count("/") >= 2})


def _renames(robot: str | Mapping[str, str] | None, topics: list[str]) -> dict[str, str]:
    """``robot`` as {recorded namespace: new name}: one name re-prefixes a one-namespace recording; a mapping
    renames the namespaces it names (the others keep theirs). Raises ReplayError when one name would merge a
    fleet's namespaces, or for a name that is not a recorded namespace or not a valid robot name."""
    if robot is None:
        return {}
    spaces = robot_namespaces(topics)
    if isinstance(robot, str):
        if len(spaces) > 1:
            pairs = ",".join(f"{ns}=NEW{i}" for i, ns in enumerate(spaces))
            raise ReplayError(f"the recording holds {len(spaces)} robot namespaces ({', '.join(spaces)}): one "
                              f"--as-robot {robot} would merge them; rename each instead: --as-robot {pairs}")
        renames = dict.fromkeys(spaces, robot)
    else:
        renames = dict(robot)
        unknown = sorted(set(renames) - set(spaces))
        if unknown:
            raise ReplayError(f"--as-robot renames {unknown[0]!r}, which is not in the recording; its robot "
                              f"namespaces: {', '.join(spaces) or 'none'}")
    for new in renames.values():
        if not valid_robot_name(new):
            raise ReplayError(f"robot name {new!r} must be letters, digits, '_' or '-'")
    return renames


def parse_as_robot(value: str | None) -> str | dict[str, str] | None:
    """``--as-robot`` as :func:`replay` takes it: ``NAME`` (one name) or ``OLD=NEW,OLD=NEW`` (a mapping)."""
    if value is None or "=" not in value:
        return value
    pairs = [p.strip() for p in value.split(",") if p.strip()]
    bad = [p for p in pairs if p.count("=") != 1 or not all(p.split("="))]
    if bad:
        raise ReplayError(f"--as-robot {value!r}: {bad[0]!r} is not OLD=NEW (e.g. robot1=r11)")
    return dict(p.split("=") for p in pairs)  # type: ignore[misc]


def replay(path: Path | str, bus: BusConfig | zenoh.Session, speed: float | None = 1.0,
           keys: Iterable[str] | None = None, *, robot: str | Mapping[str, str] | None = None,
           start_s: float | None = None, end_s: float | None = None, loop: bool = False,
           wait_for_subscribers_s: float = 2.0, stop: threading.Event | None = None) -> ReplayResult:
    """Put the bus messages of a recording back onto the bus, under their recorded keys.

    ``speed``: 1.0 replays with the recorded timing (log times), 2.0 twice as fast, None as fast as possible.
    ``keys``: only these (see :func:`_matcher`). ``robot``: re-prefix every ``sapling/<r>/...`` key to
    ``sapling/<robot>/...`` (a recording of one namespace), or ``{old: new}``: rename those namespaces (a
    fleet's: one name would merge its robots, a ReplayError says so). ``start_s``/``end_s``: only messages
    stamped in that sim-time window [s]. ``loop``: start over at the end until ``stop``. Waits up to
    ``wait_for_subscribers_s`` for a subscriber of the first key before sending (``heard`` in the result says
    whether one came). Payloads go out byte for byte as recorded."""
    if speed is not None and not speed > 0:
        raise ReplayError(f"speed must be > 0 (or None for as fast as possible); got {speed}")
    if isinstance(robot, str) and not valid_robot_name(robot):
        raise ReplayError(f"robot name {robot!r} must be letters, digits, '_' or '-'")
    if start_s is not None and end_s is not None and end_s < start_s:
        raise ReplayError(f"--end {end_s:g} is before --start {start_s:g}")
    topics = sorted({c.topic for c in list_channels(path) if c.encoding == PROTOBUF})
    renames = _renames(robot, topics)
    match = _matcher(keys, topics)
    stop = stop or threading.Event()
    own = isinstance(bus, BusConfig)
    session = open_session(bus) if isinstance(bus, BusConfig) else bus
    publishers: dict[str, zenoh.Publisher] = {}
    sent = skipped = 0
    heard = True
    complete = True
    started = time.monotonic()
    lo = None if start_s is None else int(start_s * 1e9)
    hi = None if end_s is None else int(end_s * 1e9)
    try:
        while True:
            report = ReadReport()
            t0_log: int | None = None
            t0_wall = 0.0
            for rec in iter_messages(path, report=report):
                if stop.is_set():
                    break
                if rec.encoding != PROTOBUF or not match(rec.topic):
                    skipped += 1
                    continue
                if (lo is not None and rec.publish_time_ns < lo) or (hi is not None and rec.publish_time_ns > hi):
                    skipped += 1
                    continue
                key = _retarget(rec.metadata.get("zenoh_key", rec.topic), renames)
                pub = publishers.get(key)
                if pub is None:
                    pub = publishers[key] = session.declare_publisher(
                        key, congestion_control=zenoh.CongestionControl.BLOCK)
                    if sent == 0:
                        heard = _wait_matching(pub, wait_for_subscribers_s, stop)
                if t0_log is None:
                    t0_log, t0_wall = rec.log_time_ns, time.monotonic()
                if speed is not None:
                    delay = (rec.log_time_ns - t0_log) / 1e9 / speed - (time.monotonic() - t0_wall)
                    if delay > 0 and stop.wait(delay):
                        break
                pub.put(rec.data, encoding=rec.metadata.get("encoding") or None,
                        attachment=wire.header(rec.sequence, rec.data))
                sent += 1
            complete = complete and report.complete
            if not loop or stop.is_set() or sent == 0:
                break
    finally:
        for pub in publishers.values():
            pub.undeclare()
        if own:
            session.close()
    return ReplayResult(sent, skipped, time.monotonic() - started, complete, heard)


def _wait_matching(pub: zenoh.Publisher, timeout_s: float, stop: threading.Event) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not stop.is_set():
        if pub.matching_status.matching:
            time.sleep(0.1)  # let the other subscribers of the run finish their declarations too
            return True
        time.sleep(0.02)
    return False


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `sapling replay` (and ``python -m services.recording.replay``)."""
    parser.add_argument("recording", type=Path, metavar="RUN_DIR|FILE.mcap",
                        help="a run directory (its run-NNN.mcap segments) or an MCAP file")
    parser.add_argument("--list", action="store_true", help="list the channels and message counts, then exit")
    parser.add_argument("--speed", type=float, default=1.0, help="replay speed factor; 0 = as fast as possible")
    parser.add_argument("--key", action="append", dest="keys", metavar="KEY",
                        help="replay only this key: a registered name (scan), a path with or without the "
                             "sapling/<robot>/ prefix (map/full), or a key expression (repeatable)")
    parser.add_argument("--start", type=float, default=None, metavar="S", help="from this sim time [s] on")
    parser.add_argument("--end", type=float, default=None, metavar="S", help="up to this sim time [s]")
    parser.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    parser.add_argument("--as-robot", default=None, metavar="NAME|OLD=NEW,...",
                        help="re-prefix the keys to sapling/NAME/...; a fleet's recording: rename each robot's "
                             "namespace (OLD=NEW, comma-separated; the others keep theirs)")
    parser.add_argument("--endpoint", default=DEFAULT_ENDPOINT,
                        help=f"the run to replay into: where its supervisor listens (default {DEFAULT_ENDPOINT})")
    parser.add_argument("--robot", default=None, help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    """Replay (or ``--list`` the channels of) a recording; returns the exit code."""
    try:
        if args.list:
            for ch in list_channels(args.recording):
                print(f"{ch.count:8d}  {ch.encoding:9s} {ch.schema_name:32s} {ch.topic}")
            return 0
        if not args.speed >= 0:
            raise ReplayError(f"--speed must be >= 0 (0 = as fast as possible), got {args.speed}")
        for name in ("start", "end"):
            value = getattr(args, name)
            if value is not None and not value >= 0:
                raise ReplayError(f"--{name} must be a sim time >= 0 s, got {value}")
        bus = BusConfig(robot=args.robot or "robot0", listen=(), connect=(args.endpoint,), mode="client")
        result = replay(args.recording, bus, speed=args.speed or None, keys=args.keys,
                        robot=parse_as_robot(args.as_robot),
                        start_s=args.start, end_s=args.end, loop=args.loop)
    except ReplayError as exc:
        print(f"sapling replay: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    if not result.heard:
        print(f"sapling replay: warning: nobody subscribed to what was replayed (is a run listening on "
              f"{args.endpoint}?)", file=sys.stderr)
    if not result.complete:
        print(f"sapling replay: warning: the recording ends early (a recorder was killed?); "
              f"'sapling recover {args.recording}' closes it", file=sys.stderr)
    print(f"replayed {result.sent} messages in {result.duration_s:.1f} s ({result.skipped} skipped)")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Command line: replay (or ``--list`` the channels of) a recording."""
    parser = argparse.ArgumentParser(prog="python -m services.recording.replay", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
