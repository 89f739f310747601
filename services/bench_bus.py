"""Bus latency between two processes on loopback, for a 360-beam scan message.

    python -m services.bench_bus [--count 2000] [--rate 200]

This process publishes scans on a test key; a second process (started here) receives each one,
notes the one-way latency from the send time carried in the message (CLOCK_MONOTONIC is shared by
processes on one machine) and echoes it back, so the round trip is measured too. Prints p50/p90/p99.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import threading
import time

import numpy as np

from .bus import BusConfig, Node, free_tcp_endpoint, wire
from .bus import messages as m

__all__ = ["main"]


def _echo(endpoint: str, robot: str, count: int) -> int:
    """The second process: receive, record one-way latency, echo."""
    one_way: list[int] = []
    got = threading.Event()
    with Node("bench_echo", BusConfig(robot=robot, listen=(), connect=(endpoint,)), handle_signals=False) as node:

        def on_ping(msg: m.LaserScan) -> None:
            one_way.append(time.monotonic_ns() - msg.stamp_ns)
            node.publish(node.keys.prefix + "/bench/pong", msg)
            if len(one_way) >= count:
                got.set()

        node.subscribe(node.keys.prefix + "/bench/ping", m.LaserScan, on_ping)
        node.ready()
        got.wait(120)
        ow = np.array(one_way) / 1e6
        print(f"ONE_WAY {np.percentile(ow, 50):.4f} {np.percentile(ow, 90):.4f} {np.percentile(ow, 99):.4f}",
              flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.bench_bus", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--count", type=int, default=2000, help="messages to send (default 2000)")
    p.add_argument("--rate", type=float, default=200.0, help="send rate [Hz] (default 200)")
    p.add_argument("--echo", default=None, help=argparse.SUPPRESS)  # internal: run as the echo process
    args = p.parse_args(argv)
    if args.echo:
        endpoint, robot = args.echo.split("|")
        return _echo(endpoint, robot, args.count)
    endpoint = free_tcp_endpoint()
    robot = "bench" + endpoint.rsplit(":", 1)[1]
    rtt: list[int] = []
    with Node("bench_ping", BusConfig(robot=robot, listen=(endpoint,), connect=()), handle_signals=False) as node:
        child = subprocess.Popen([sys.executable, "-m", "services.bench_bus", "--count", str(args.count),
                                  "--echo", f"{endpoint}|{robot}"], stdout=subprocess.PIPE, text=True)
        node.subscribe(node.keys.prefix + "/bench/pong", m.LaserScan,
                       lambda msg: rtt.append(time.monotonic_ns() - msg.stamp_ns))
        ready = threading.Event()
        token = node.session.liveliness().declare_subscriber(node.keys.alive("bench_echo"),
                                                             lambda s: ready.set(), history=True)
        if not ready.wait(30):
            child.kill()
            print("the echo process did not come up", file=sys.stderr)
            return 1
        time.sleep(0.5)
        ranges = np.linspace(0.5, 8.0, 360).astype(np.float32)
        period = 1.0 / args.rate
        for i in range(args.count):
            node.publish(node.keys.prefix + "/bench/ping",
                         m.LaserScan(stamp_ns=time.monotonic_ns(), seq=i + 1, angle_increment=0.0175, ranges=ranges))
            time.sleep(period)
        out, _ = child.communicate(timeout=120)
        token.undeclare()
        time.sleep(0.2)
    r = np.array(rtt) / 1e6
    one = next((line.split()[1:] for line in out.splitlines() if line.startswith("ONE_WAY")), None)
    size = len(wire.encode(m.LaserScan(angle_increment=0.0175, ranges=ranges))[0])
    print(f"scan message ({size} bytes), {args.count} sent at {args.rate:g} Hz, {len(rtt)} echoed back")
    if one:
        print(f"one-way latency  p50 {float(one[0]):.3f} ms  p90 {float(one[1]):.3f} ms  p99 {float(one[2]):.3f} ms")
    print(f"round trip       p50 {np.percentile(r, 50):.3f} ms  p90 {np.percentile(r, 90):.3f} ms  "
          f"p99 {np.percentile(r, 99):.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
