"""The bus layer with real Zenoh sessions on loopback: typed pub/sub, garbage, requests, liveliness."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from services.bus import Node, RequestError
from services.bus import messages as m


def test_typed_pubsub_and_garbage_is_counted(bus_pair, wait_for) -> None:
    a_cfg, b_cfg = bus_pair
    got: list[m.LaserScan] = []
    with Node("listener", a_cfg, handle_signals=False) as a, Node("talker", b_cfg, handle_signals=False) as b:
        a.subscribe("scan", m.LaserScan, got.append)
        time.sleep(0.3)
        ranges = np.linspace(0.5, 8.0, 360).astype(np.float32)
        b.publish("scan", m.LaserScan(stamp_ns=42, range_max=8.0, ranges=ranges))
        for junk in (b"", b"not a message", m.encode(m.Odometry(x=1.0)), m.encode(m.LaserScan())[:-1]):
            b.session.put(b.keys.scan, junk)
        b.publish("scan", m.LaserScan(stamp_ns=43, ranges=ranges))
        assert wait_for(lambda: len(got) == 2 and a.decode_errors == 4)
        assert got[0].stamp_ns == 42 and got[0].seq == 1 and got[1].seq == 2
        np.testing.assert_array_equal(got[0].ranges, ranges)


def test_handler_exception_does_not_kill_the_subscriber(bus_pair, wait_for) -> None:
    a_cfg, b_cfg = bus_pair
    seen: list[int] = []

    def flaky(msg: m.Odometry) -> None:
        seen.append(msg.seq)
        if msg.seq == 1:
            raise ValueError("boom")

    with Node("listener", a_cfg, handle_signals=False) as a, Node("talker", b_cfg, handle_signals=False) as b:
        a.subscribe("odom", m.Odometry, flaky)
        time.sleep(0.3)
        b.publish("odom", m.Odometry(x=1.0))
        b.publish("odom", m.Odometry(x=2.0))
        assert wait_for(lambda: seen == [1, 2])
        assert a.handler_errors == 1


def test_request_reply_error_and_timeout(bus_pair) -> None:
    a_cfg, b_cfg = bus_pair

    def plan(req: m.Path) -> m.Message:
        if req.points.shape[0] < 2:
            raise ValueError(f"need a start and a goal, got {req.points.shape[0]} points")
        if np.any(req.points < 0):
            return m.ErrorReply(reason=f"goal is outside the map at {tuple(req.points[-1].tolist())}")
        return m.Path(kind="plan", points=req.points[[0, -1]])

    with Node("server", a_cfg, handle_signals=False) as a, Node("client", b_cfg, handle_signals=False) as b:
        a.serve("plan", m.Path, plan)
        time.sleep(0.3)
        ok = b.request("plan", m.Path(points=np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 3.0]])), m.Path)
        np.testing.assert_array_equal(ok.points, [[0.0, 0.0], [2.0, 3.0]])
        with pytest.raises(RequestError, match=r"goal is outside the map at \(-1.0, 2.0\)"):
            b.request("plan", m.Path(points=np.array([[0.0, 0.0], [-1.0, 2.0]])), m.Path)
        with pytest.raises(RequestError, match="need a start and a goal, got 1 points"):
            b.request("plan", m.Path(points=np.array([[0.0, 0.0]])), m.Path)
        with pytest.raises(RequestError, match="bad request: expected Path, got Odometry"):
            b.request("plan", m.Odometry(), m.Path)
        with pytest.raises(RequestError, match=r"no reply within 0\.3 s"):
            b.request("arm_plan", m.Path(), m.Path, timeout_s=0.3)  # registered, but nobody serves it here
        with pytest.raises(AttributeError, match="no query endpoint 'nobody_serves_this'; registered: plan"):
            b.request("nobody_serves_this", m.Path(), m.Path, timeout_s=0.3)


def test_serve_with_worker_threads_answers_concurrent_requests(bus_pair) -> None:
    a_cfg, b_cfg = bus_pair
    with Node("server", a_cfg, handle_signals=False) as a, Node("client", b_cfg, handle_signals=False) as b:
        started = threading.Barrier(2, timeout=5)

        def slow(req: m.JsonText) -> m.JsonText:
            started.wait()  # both requests are inside the handler at once: two workers really run
            return m.JsonText(text=req.text)

        a.serve("arm_plan", m.JsonText, slow, workers=2)
        time.sleep(0.3)
        out: list[str] = []
        threads = [threading.Thread(target=lambda i=i: out.append(
            b.request("arm_plan", m.JsonText(text=f'{{"i": {i}}}'), m.JsonText, timeout_s=5).text)) for i in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert sorted(out) == ['{"i": 0}', '{"i": 1}']


def test_a_pace_hold_is_repeated_until_the_node_closes(bus_pair, wait_for) -> None:
    """The hold must stand while its process is busy (the sim drops holds it has not heard for 10 s)."""
    a_cfg, b_cfg = bus_pair
    got: list[m.Clock] = []
    with Node("sim", a_cfg, handle_signals=False) as a:
        a.subscribe(a.keys.of("pace", "**"), m.Clock, got.append)
        with Node("decider", b_cfg, handle_signals=False) as b:
            time.sleep(0.3)
            b.hold_sim(5_000_000_000, 2.0)
            time.sleep(1.2)  # the caller is "busy": it sends nothing more itself
            assert len(got) >= 4
            assert {(c.stamp_ns, c.speed) for c in got} == {(5_000_000_000, 2.0)}
            b.hold_sim(6_000_000_000, 2.0)
            assert wait_for(lambda: got[-1].stamp_ns == 6_000_000_000)
        n = len(got)
        time.sleep(0.8)
        assert len(got) <= n + 1  # closed: no more heartbeats


def test_liveliness_token_appears_and_vanishes(bus_pair, wait_for) -> None:
    a_cfg, b_cfg = bus_pair
    with Node("watcher", a_cfg, handle_signals=False) as watcher:
        events: list[tuple[str, str]] = []
        lock = threading.Lock()

        def on_alive(sample) -> None:
            with lock:
                events.append((str(sample.kind), str(sample.key_expr)))

        watcher._keep.append(watcher.session.liveliness().declare_subscriber(
            watcher.keys.alive("mapper"), on_alive, history=True))
        with Node("mapper", b_cfg, handle_signals=False, instance="i1") as mapper:
            mapper.ready()
            assert wait_for(lambda: any("PUT" in kind and key.endswith("alive/mapper/i1") for kind, key in events))
        assert wait_for(lambda: any("DELETE" in kind and key.endswith("alive/mapper/i1") for kind, key in events))


def test_stats_are_published(bus_pair, wait_for) -> None:
    a_cfg, b_cfg = bus_pair
    stats: list[m.ServiceStats] = []
    with Node("observer", a_cfg, handle_signals=False) as a, \
            Node("busy", b_cfg, handle_signals=False, stats_period_s=0.2, impl="test") as b:
        a.subscribe(a.keys.of("stats", "busy"), m.ServiceStats, stats.append)
        time.sleep(0.3)
        for _ in range(5):
            b.publish("odom", m.Odometry())
            b.timing("work", 0.002)
        assert wait_for(lambda: any(s.impl == "test" and b.keys.odom in s.rates_json for s in stats))
        assert wait_for(lambda: any(json.loads(s.rates_json).get("timings", {}).get("work_ms") == 2.0 for s in stats))
        assert stats[-1].service == "busy" and stats[-1].pid > 0


def test_message_round_trip_for_every_type() -> None:
    for cls in m.MESSAGE_TYPES.values():
        msg = cls(stamp_ns=123, seq=7)
        back = m.decode(m.encode(msg), cls)
        assert type(back) is cls and back.stamp_ns == 123 and back.seq == 7
    grid = m.OccupancyGrid(resolution=0.05, origin_x=-1.5, data=np.full((3, 4), -1, np.int8))
    back = m.decode(m.encode(grid), m.OccupancyGrid)
    assert back.data.dtype == np.int8 and back.data.shape == (3, 4) and back.origin_x == -1.5


@pytest.mark.parametrize("mutate", ["type_id", "version", "float_field", "meta"])
def test_decode_rejects_tampered_payloads(mutate: str) -> None:
    good = bytearray(m.encode(m.Odometry(x=1.0)))
    if mutate == "type_id":
        good[4:6] = (999).to_bytes(2, "little")
        match = "unknown message type id 999"
    elif mutate == "version":
        good[6:8] = (9).to_bytes(2, "little")
        match = "version 9 is not the supported version 1"
    elif mutate == "float_field":
        good = bytearray(good.replace(b'"x":1.0', b'"x":"a"'.ljust(7)))
        match = "bad metadata|expected float"
    else:
        good[24:26] = b"{{"
        match = "bad metadata"
    with pytest.raises(m.DecodeError, match=match):
        m.decode(bytes(good))


def test_a_burst_of_sigterms_stops_a_node(tmp_path) -> None:
    """Signals arrive while the main thread waits on ``stopping``: the node stops (the handler only writes to a
    pipe; the deadlock it avoids, a second signal inside Event.set, is too timing-dependent to force here)."""
    import subprocess
    import sys

    script = tmp_path / "node_under_signals.py"
    script.write_text(
        "import os, signal, threading, time\n"
        "from services.bus import BusConfig, Node, free_tcp_endpoint\n"
        "with Node('t', BusConfig(robot='sig', listen=(free_tcp_endpoint(),), connect=())) as node:\n"
        "    def burst():\n"
        "        for _ in range(300):\n"
        "            os.kill(os.getpid(), signal.SIGTERM)\n"
        "            time.sleep(0.0005)\n"
        "    threading.Thread(target=burst, daemon=True).start()\n"
        "    while not node.stopping.is_set():\n"
        "        node.stopping.wait(0.0001)\n"
        "print('stopped')\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=30, check=False)
    assert out.returncode == 0 and "stopped" in out.stdout, out.stderr
