"""The recorder process: every message on the run's keys (and its fleet's) into MCAP segments and a Rerun recording.

    python -m services.recorder --out recordings/run1 [--robots robot0,robot1] [--flush-every 1.0] [bus options]

A thin wiring of :class:`services.recording.RecordingSink` to the bus: one subscriber on the run's namespace
``sapling/<run>/**`` and one on each other robot's of the fleet (``--robots``: ``sapling/<name>/**``) hand every
sample to the sink's queue (bounded in messages and bytes); the sink's writer thread passes each through the node's
gate (size, header, type, fields, stamp: a rejected payload is counted per key and reason and never recorded),
writes ``OUT/run-NNN.mcap`` (each bus message once, as published) and ``OUT/run.rrd``, and flushes both every
``--flush-every`` seconds, so a recorder killed with SIGKILL loses at most that much. When it starts it first
closes what a killed predecessor left unfinished (:mod:`services.recording.recover`). A full or failing disk stops
the recording, never the run: the state goes out on ``rec/status`` (the supervisor's summary says when and why).
SIGTERM/SIGINT drain the queue and close both files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from services.bus import BusConfig, Node, add_bus_arguments
from services.bus.keys import ROOT, spec_of, valid_robot_name
from services.bus.messages import DecodeError
from services.recording import RecordingSink
from services.recording.mcap_writer import segment_paths
from services.recording.recover import complete_mcap, mcap_state, recover_rrd
from services.recording.rerun_writer import LiveStream

__all__ = ["build_parser", "fleet_names", "main", "namespaces"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m services.recorder", description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="the run directory: writes DIR/run-NNN.mcap segments and DIR/run.rrd (run.N.rrd after a "
                             "restart)")
    parser.add_argument("--flush-every", type=float, default=1.0, metavar="S",
                        help="flush both files every S seconds of wall time: what a killed recorder can lose "
                             "(default 1)")
    parser.add_argument("--segment-s", type=float, default=60.0, metavar="S",
                        help="start a new MCAP segment every S seconds of wall time (default 60)")
    parser.add_argument("--segment-mb", type=float, default=256.0, metavar="MB",
                        help="... or when the segment reaches MB megabytes (default 256)")
    parser.add_argument("--disk-reserve-kb", type=float, default=512.0, metavar="KB",
                        help="stop recording while the disk still has this much room, so the files close cleanly "
                             "(default 512)")
    parser.add_argument("--robots", default="", metavar="NAME,NAME,...",
                        help="the fleet's robots, the run's first (its keys live under sapling/NAME/): records each "
                             "one's namespace and draws each robot apart (default: the run's robot alone)")
    parser.add_argument("--run-name", default=None, help="recording name and Rerun recording id (default: DIR's name)")
    parser.add_argument("--live", default="", metavar="connect=URL|serve=HOST:PORT",
                        help="also stream the Rerun recording live: to a viewer's gRPC server (connect=rerun+http://"
                             "HOST:PORT/proxy), or host one that viewers connect to (serve=HOST:PORT); default off")
    add_bus_arguments(parser)
    return parser


def fleet_names(run: str, robots: str) -> list[str]:
    """The fleet's robot names from ``--robots`` (comma-separated; empty: the run's robot alone), in order,
    without repeats. Raises ValueError for a name that cannot be a key chunk."""
    names = list(dict.fromkeys(n.strip() for n in robots.split(",") if n.strip())) or [run]
    bad = [n for n in names if not valid_robot_name(n)]
    if bad:
        raise ValueError(f"--robots: robot name {bad[0]!r} must be letters, digits, '_' or '-' (got {robots!r})")
    return names


def namespaces(run: str, robots: list[str]) -> list[str]:
    """What the recorder subscribes to: the run's namespace and each robot's, once each (robot0 == run)."""
    return [f"{ROOT}/{name}/**" for name in dict.fromkeys([run, *robots])]


def _recover_previous(node: Node, mcaps: list[Path], rrds: list[Path]) -> None:
    """Close what an earlier recorder of this run left unfinished (it was killed)."""
    for path in mcaps:
        if mcap_state(path) == "incomplete":
            result = complete_mcap(path)
            (node.warn if result.action == "failed" else node.info)(
                f"previous segment {path.name}: {result.action} {result.detail}".rstrip())
    for path in rrds:
        result = recover_rrd(path)
        if result.action != "complete":
            (node.warn if result.action == "failed" else node.info)(
                f"previous recording {path.name}: {result.action} {result.detail}".rstrip())


def main(argv: list[str] | None = None) -> int:
    """Run the recorder until SIGTERM/SIGINT."""
    parser = build_parser()
    args = parser.parse_args(argv)
    for name in ("flush_every", "segment_s", "segment_mb"):
        if not getattr(args, name) > 0:
            parser.error(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)}")
    if not args.disk_reserve_kb >= 0:
        parser.error(f"--disk-reserve-kb must be >= 0, got {args.disk_reserve_kb}")
    try:
        live = LiveStream.parse(args.live)
    except ValueError as exc:
        parser.error(str(exc))
    bus = BusConfig.from_args(args)
    try:
        robots = fleet_names(bus.robot, args.robots)
    except ValueError as exc:
        parser.error(str(exc))
    args.out.mkdir(parents=True, exist_ok=True)
    previous_mcaps, previous_rrds = segment_paths(args.out), sorted(args.out.glob("*.rrd"))
    with Node("recorder", bus) as node:
        levels = {"info": node.info, "warn": node.warn}

        def report(level: str, text: str) -> None:
            levels.get(level, node.error)(text)

        def publish_state(s: RecordingSink) -> None:
            node.publish("recording", s.status())

        sink = RecordingSink(args.out, lambda k, p, e, a: node.check_payload(k, p, e, a, None),
                             run_name=args.run_name, flush_every_s=args.flush_every, segment_s=args.segment_s,
                             segment_bytes=int(args.segment_mb * 1e6),
                             disk_reserve_bytes=int(args.disk_reserve_kb * 1024), live=live, robots=robots,
                             report=report, on_reject=node.reject, on_state=publish_state).start(spawn=node.spawn)
        def submit(key: str, payload: bytes, encoding: str | None, attachment: bytes | None) -> None:
            limit = node.limit_of(spec_of(key))
            if len(payload) > limit:  # refused before it takes room in the queue
                node.reject(key, DecodeError("too_large", f"a payload of {len(payload)} bytes is over this key's "
                                                          f"limit of {limit}"))
                return
            sink.submit(key, payload, encoding, attachment)

        subscribed = namespaces(node.keys.robot, robots)
        for expr in subscribed:
            node.subscribe_raw(expr, submit)
        if previous_mcaps or previous_rrds:
            node.spawn("recover", lambda: _recover_previous(node, previous_mcaps, previous_rrds), restart=False)
        try:
            node.info(f"recording {', '.join(subscribed)} to {args.out} ({sink.rrd_path.name} and run-NNN.mcap "
                      "segments)" + (f"; live at {live.viewer_url}" if live is not None else ""))
            node.ready()
            node.spin()
        finally:
            sink.close()
            publish_state(sink)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
