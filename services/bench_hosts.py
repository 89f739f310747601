"""The bus and the exploration across two hosts, beside one: network namespaces made here (as root), TLS with
mutual authentication and the run's access control on the two-host side.

    python -m services.bench_hosts [--scans 1000] [--grids 60] [--seeds 0,1,2] [--no-explore]

Bus: on two hosts joined by a veth link, a sender on host A (with the sim's certificate for scans, the
mapper's for full grids) and a receiver on host B (the ``viewer`` identity, as a watching workstation); the
same pair on loopback without TLS beside it. Scans go at 10 Hz (the sim's rate); full grids (the largest
message) at 10 Hz (the map's rate at ``--speed max``), then back to back: what arrives of a burst, and at what
rate, is the most the link carries (the map key drops what it cannot carry rather than block the mapper).
The one-way latency is exact: namespaces share the machine's monotonic clock. Prints p50/p90/p99 per kind
and the burst rate.

Exploration (unless ``--no-explore``): ``sapling explore`` on one host (loopback) and on two (the planners,
the detectors and the explorer placed on the workstation's agent, TLS and access control), per seed; prints
each run's coverage and T95 and the ratio of the medians (the target: within 10%).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from .bus import BusConfig, Node, free_tcp_endpoint
from .bus import messages as m
from .netns import Hosts, netns_unavailable

__all__ = ["main"]

PORT_SCAN, PORT_GRID = 7451, 7452
GRID_PERIOD_S = 0.1
"""Full grids at 10 Hz: the mapper's 0.5 Hz of sim time at --speed max (about 20x real time here)."""
GRID_SHAPES = {"default world 16 x 12 m": (240, 320), "a 40 x 30 m building": (600, 800)}


def _wait_matching(node: Node, key: str, timeout: float) -> bool:
    pub = node.session.declare_publisher(key)
    try:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pub.matching_status.matching:
                return True
            time.sleep(0.05)
        return False
    finally:
        pub.undeclare()


def _send(args: argparse.Namespace) -> int:
    """The sender: ``--send scan|grid`` as the sim or the mapper, listening on ``--at``."""
    kind = args.send
    identity = "sim" if kind == "scan" else "mapper"
    bus = BusConfig(robot=args.robot, listen=(args.at,), connect=(), keys=Path(args.keys) if args.keys else None)
    with Node(identity, bus, handle_signals=False) as node:
        key = "scan" if kind == "scan" else "map"
        if not _wait_matching(node, getattr(node.keys, key), 60):
            print("no receiver came", file=sys.stderr)
            return 1
        time.sleep(0.5)  # the receiver's other subscriptions settle
        if kind == "scan":
            ranges = np.linspace(0.5, 8.0, 360).astype(np.float32)
            for i in range(args.count):
                node.publish(key, m.LaserScan(stamp_ns=time.monotonic_ns(), seq=i + 1, angle_increment=0.0175,
                                              ranges=ranges))
                time.sleep(0.1)
        else:
            for shape in GRID_SHAPES.values():  # the receiver tells sizes by shape, phases by origin_x
                data = np.full(shape, -1, np.int8)
                data[: shape[0] // 2] = 0
                for phase, period in ((0.0, GRID_PERIOD_S), (1.0, 0.0)):
                    for _ in range(args.count):
                        node.publish(key, m.OccupancyGrid(stamp_ns=time.monotonic_ns(), origin_x=phase, data=data))
                        time.sleep(period)
                    time.sleep(2.0)
        time.sleep(1.0)
    return 0


def _receive(args: argparse.Namespace) -> int:
    """The receiver (viewer identity): one-way latencies of scans and grids, grid arrival times; JSON out."""
    bus = BusConfig(robot=args.robot, listen=(args.at,), connect=tuple(args.connect.split(",")),
                    keys=Path(args.keys) if args.keys else None)
    scans: list[float] = []
    grids: dict[str, list[tuple[float, float]]] = {f"{name}|{phase}": [] for name in GRID_SHAPES
                                                  for phase in ("paced", "burst")}
    by_shape = {shape: name for name, shape in GRID_SHAPES.items()}
    done = threading.Event()
    want = (args.count, args.grids)

    def on_scan(msg: m.LaserScan) -> None:
        scans.append((time.monotonic_ns() - msg.stamp_ns) / 1e6)
        check()

    def on_grid(msg: m.OccupancyGrid) -> None:
        now = time.monotonic_ns()
        name = by_shape.get(tuple(msg.data.shape))
        if name is not None:
            grids[f"{name}|{'burst' if msg.origin_x else 'paced'}"].append(((now - msg.stamp_ns) / 1e6, now / 1e9))
        check()

    def check() -> None:
        if len(scans) >= want[0] and all(len(g) >= want[1] for g in grids.values()):
            done.set()

    with Node("viewer", bus, handle_signals=False) as node:
        node.subscribe("scan", m.LaserScan, on_scan)
        node.subscribe("map", m.OccupancyGrid, on_grid)
        done.wait(args.timeout)
    out = {"scan_ms": scans, "grids": {name: g for name, g in grids.items()}}
    print(json.dumps(out), flush=True)
    return 0


def _pct(values: list[float]) -> str:
    if not values:
        return "none received"
    p50, p90, p99 = np.percentile(values, [50, 90, 99])
    return f"p50 {p50:7.3f} ms  p90 {p90:7.3f} ms  p99 {p99:7.3f} ms"


def _report(label: str, doc: dict, scans: int, grids: int) -> None:
    print(f"{label}:")
    print(f"  scan (360 beams) one-way   {_pct(doc['scan_ms'])}   ({len(doc['scan_ms'])}/{scans} arrived)")
    for kind, got in doc["grids"].items():
        name, phase = kind.split("|")
        lat = [g[0] for g in got]
        times = sorted(g[1] for g in got)
        rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and times[-1] > times[0] else 0.0
        cells = int(np.prod(GRID_SHAPES[name]))
        how = f"at {1 / GRID_PERIOD_S:g} Hz" if phase == "paced" else "back to back"
        print(f"  full grid, {name} ({cells / 1e3:.0f} k cells), {how}: one-way {_pct(lat)}; {len(got)}/{grids} "
              f"arrived" + (f", {rate:.0f} grids/s ({rate * cells / 1e6:.0f} MB/s)" if phase == "burst" else ""))


def _bus_pair(net: Hosts | None, keys: Path | None, scans: int, grids: int) -> dict:
    """One sender pair (scan, grid) and a receiver: across the namespaces' link (``net``) or on loopback."""
    me = [sys.executable, "-m", "services.bench_hosts"]
    robot = f"bh{int(time.time() * 1000) % 100000}"
    key_args = ["--keys", str(keys)] if keys else []
    if net is not None:
        a, b = net.lan("a", "b", subnet=5)
        proto, here, there = "tls", a.address, b.address
        start = net.popen
        side_a, side_b = a, b
    else:
        proto, here, there = "tcp", "127.0.0.1", "127.0.0.1"
        start = lambda _host, argv: subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,  # noqa: E731
                                                     text=True)
        side_a = side_b = None
    if net is None:
        ep_scan, ep_grid = free_tcp_endpoint(), free_tcp_endpoint()
    else:
        ep_scan, ep_grid = f"{proto}/{here}:{PORT_SCAN}", f"{proto}/{here}:{PORT_GRID}"
    common = ["--robot", robot, *key_args]
    senders = [start(side_a, [*me, "--send", "scan", "--at", ep_scan, "--count", str(scans), *common]),
               start(side_a, [*me, "--send", "grid", "--at", ep_grid, "--count", str(grids), *common])]
    recv = start(side_b, [*me, "--receive", "--at", f"{proto}/{there}:0", "--connect", f"{ep_scan},{ep_grid}",
                          "--count", str(scans), "--grids", str(grids), "--timeout", str(scans / 10 + 120), *common])
    out, _ = recv.communicate(timeout=scans / 10 + 200)
    for s in senders:
        s.communicate(timeout=60)
    line = next((x for x in reversed(out.splitlines()) if x.startswith("{")), None)
    if line is None:
        raise RuntimeError(f"the receiver printed no figures:\n{out[-2000:]}")
    return json.loads(line)


def _explore(net: Hosts | None, keys: Path | None, seed: int, work: Path) -> dict:
    """One `sapling explore` (the default world), on loopback or across two namespaces."""
    out = work / f"explore-{'two' if net else 'one'}-{seed}.json"
    cli = [sys.executable, "-m", "services.cli"]
    base = ["explore", "--speed", "max", "--seed", str(seed), "--json", str(out), "--max-wall-time", "900",
            "--record", str(work / f"run-{'two' if net else 'one'}-{seed}")]
    if net is None:
        ep = free_tcp_endpoint()
        proc = subprocess.run([*cli, *base, "--endpoint", ep], capture_output=True, text=True, timeout=1000,
                              check=False)
        text = proc.stdout + proc.stderr
    else:
        robot, ws = net.lan("robot", "ws", subnet=6 + seed % 100)
        endpoint = f"tls/{robot.address}:7447"
        agent = net.popen(ws, [*cli, "agent", "--name", "ws", "--endpoint", endpoint, "--keys", str(keys),
                               "--work", str(work / f"ws-{seed}")])
        proc = net.popen(robot, [*cli, *base, "--endpoint", endpoint, "--keys", str(keys), "--place",
                                 "explorer=ws,global_planner=ws,frontier_global=ws,frontier_local=ws"])
        text, _ = proc.communicate(timeout=1000)
        agent.terminate()
        agent.communicate(timeout=60)
    if not out.exists():
        raise RuntimeError(f"the exploration wrote no figures:\n{text[-3000:]}")
    return json.loads(out.read_text())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.bench_hosts", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scans", type=int, default=600, help="scans to send at 10 Hz (default 600: one minute)")
    p.add_argument("--grids", type=int, default=60, help="full grids of each size to send back to back (default 60)")
    p.add_argument("--seeds", default="0,1,2", help="exploration seeds (default 0,1,2)")
    p.add_argument("--no-explore", action="store_true", help="only the bus figures")
    p.add_argument("--send", choices=("scan", "grid"), help=argparse.SUPPRESS)  # internal: a sender
    p.add_argument("--receive", action="store_true", help=argparse.SUPPRESS)  # internal: the receiver
    p.add_argument("--at", help=argparse.SUPPRESS)
    p.add_argument("--connect", help=argparse.SUPPRESS)
    p.add_argument("--count", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--timeout", type=float, default=300.0, help=argparse.SUPPRESS)
    p.add_argument("--robot", default="bench", help=argparse.SUPPRESS)
    p.add_argument("--keys", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.send:
        return _send(args)
    if args.receive:
        return _receive(args)
    if args.scans < 10 or args.grids < 2:
        p.error(f"--scans must be >= 10 and --grids >= 2, got {args.scans} and {args.grids}")
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        p.error(f"--seeds must be comma-separated integers, got {args.seeds!r}")
    reason = netns_unavailable()
    if reason is not None:
        print(f"bench_hosts: {reason} (run it as root on Linux)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="sapling-bench-hosts-") as tmp:
        work = Path(tmp)
        keys = work / "keys"
        subprocess.run([sys.executable, "-m", "services.cli", "keys", "init", str(keys), "--hosts", "robot,ws"],
                       check=True, capture_output=True)
        print(f"bus: {args.scans} scans at 10 Hz, {args.grids} full grids of each size back to back", flush=True)
        _report("one host (loopback, plain TCP)", _bus_pair(None, None, args.scans, args.grids), args.scans,
                args.grids)
        with Hosts() as net:
            _report("two hosts (network namespaces, veth link, TLS + mutual auth + access control)",
                    _bus_pair(net, keys, args.scans, args.grids), args.scans, args.grids)
        if args.no_explore:
            return 0
        rows: dict[str, list[dict]] = {"one host": [], "two hosts": []}
        for seed in seeds:
            rows["one host"].append(_explore(None, None, seed, work))
            with Hosts() as net:
                rows["two hosts"].append(_explore(net, keys, seed, work))
            for label, docs in rows.items():
                d = docs[-1]
                print(f"explore seed {seed} {label:9s}: coverage {d['final_coverage']:.3f}  T95 {d['t95_s']} s  "
                      f"plan failures {d['plan_failures']}  collisions {d['collisions']}", flush=True)
        med = {label: (statistics.median(d["final_coverage"] for d in docs),
                       statistics.median(d["t95_s"] if d["t95_s"] is not None else float("inf") for d in docs))
               for label, docs in rows.items()}
        (c1, t1), (c2, t2) = med["one host"], med["two hosts"]
        print(f"median over seeds {seeds}: one host coverage {c1:.3f} T95 {t1:.1f} s; two hosts coverage {c2:.3f} "
              f"T95 {t2:.1f} s; ratio two/one: coverage {c2 / c1:.3f}, T95 {t2 / t1:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
