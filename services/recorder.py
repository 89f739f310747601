"""The recorder process: everything on the robot's keys into ``OUT/run.rrd`` and ``OUT/run.mcap``.

    python -m services.recorder --out recordings/run1 [--flush-every 1.0] [bus options]

A thin wiring of :class:`services.recording.RecordingSink` to the bus: one subscriber on
``sapling/<robot>/**`` hands every payload (with its key) to the sink's queue; the sink's writer thread
decodes and writes both files and flushes them every ``--flush-every`` seconds, so a recorder killed with
SIGKILL leaves both files readable up to the last flush. SIGTERM/SIGINT drain the queue and close both
files cleanly. Undecodable payloads are counted (``decode_errors`` in the recorder's stats) and logged.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from services.bus import BusConfig, Node, add_bus_arguments
from services.recording import RecordingSink

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m services.recorder", description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="the run directory: writes DIR/run.rrd and DIR/run.mcap (run.N.* if they exist)")
    parser.add_argument("--flush-every", type=float, default=1.0, metavar="S",
                        help="flush both files every S seconds of wall time (default 1.0)")
    parser.add_argument("--run-name", default=None, help="recording name and Rerun recording id (default: DIR's name)")
    add_bus_arguments(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the recorder until SIGTERM/SIGINT."""
    args = build_parser().parse_args(argv)
    if not args.flush_every > 0:
        raise SystemExit(f"recorder: --flush-every must be > 0, got {args.flush_every}")
    with Node("recorder", BusConfig.from_args(args)) as node:
        levels = {"info": node.info, "warn": node.warn}

        def report(level: str, text: str) -> None:
            levels.get(level, node.error)(text)

        sink = RecordingSink(args.out, run_name=args.run_name, flush_every_s=args.flush_every, report=report,
                             on_decode_error=node.count_decode_error).start()
        # the exact bytes and the key of everything: the sink decodes (and counts errors) on its own thread
        node.subscribe_raw(node.keys.everything, sink.submit)
        try:
            node.info(f"recording {node.keys.everything} to {sink.rrd_path} and {sink.mcap_path}")
            node.ready()
            node.spin()
        finally:
            sink.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
