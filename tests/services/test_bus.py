"""The bus layer with real Zenoh sessions on loopback: checked pub/sub, the gate's reasons, requests, the guard,
heartbeats, liveliness, size limits."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from services.bus import Node, RequestError, wire
from services.bus import messages as m
from services.bus.session import BusConfig, parse_payload_limits


def scan(stamp: int = 0, n: int = 360) -> m.LaserScan:
    return m.LaserScan(stamp_ns=stamp, angle_min=-np.pi, angle_increment=2 * np.pi / n,
                       ranges=np.linspace(0.5, 8.0, n).astype(np.float32))


def test_typed_pubsub_and_every_kind_of_garbage_is_rejected_and_counted(bus_pair, wait_for, matching) -> None:
    a_cfg, b_cfg = bus_pair
    got: list[m.LaserScan] = []
    with Node("listener", a_cfg, handle_signals=False) as a, Node("talker", b_cfg, handle_signals=False) as b:
        a.subscribe("scan", m.LaserScan, got.append)
        assert matching(b, "scan")
        b.publish("scan", scan(42))
        good, enc = wire.encode(scan(43))
        junk = [
            (b"", None, None),                                              # no header
            (b"not a message", wire.header(1, b"not a message"), enc),     # parse
            (good[:-5], wire.header(1, good), enc),                         # cut short: checksum
            (good, wire.header(1, good), wire.encoding_of(m.Odometry)),    # another type on the key
            (good, b"\x01\x02", enc),                                       # a broken header
        ]
        for payload, att, e in junk:
            b.session.put(b.keys.scan, payload, attachment=att, encoding=e)
        b.publish("scan", scan(45))
        assert wait_for(lambda: len(got) == 2 and a.rejected_total == 5)
        assert got[0].stamp_ns == 42 and got[0].seq == 1 and got[1].seq == 2
        np.testing.assert_array_equal(got[0].ranges, scan().ranges)
        reasons = {why for (_key, why) in a.rejected}
        assert reasons == {"header", "parse", "checksum", "type"}
        assert all(key == "sim/scan" for key, _ in a.rejected)


def test_nan_and_truncations_with_a_valid_header_are_rejected_by_the_field_checks(bus_pair, wait_for, matching) -> None:
    """A header recomputed for bad bytes gets past the checksum; the field checks still refuse them."""
    a_cfg, b_cfg = bus_pair
    got: list[m.Message] = []
    with Node("listener", a_cfg, handle_signals=False) as a, Node("talker", b_cfg, handle_signals=False) as b:
        a.subscribe("cmd_base", m.BaseCommand, got.append)
        assert matching(b, "cmd_base")
        payload, enc = wire.encode(m.BaseCommand(vx=0.3, vy=0.1, wz=0.2))
        nan = wire.proto_type(m.BaseCommand)()
        nan.ParseFromString(payload)
        nan.wz = float("nan")
        bad = [nan.SerializeToString(), payload[: len(payload) - 9]]  # nan; the last field (wz) cut off
        for p in bad:
            b.session.put(b.keys.cmd_base, p, encoding=enc, attachment=wire.header(1, p))
        b.publish("cmd_base", m.BaseCommand(vx=0.1))
        assert wait_for(lambda: len(got) == 1 and a.rejected_total == 2)
        assert dict(a.rejected) == {("cmd/base", "nonfinite"): 1, ("cmd/base", "missing"): 1}


def test_a_publisher_cannot_send_an_invalid_message(bus_pair) -> None:
    a_cfg, _ = bus_pair
    with Node("talker", a_cfg, handle_signals=False) as a:
        with pytest.raises(m.DecodeError, match=r"BaseCommand.vx is nan"):
            a.publish("cmd_base", m.BaseCommand(vx=float("nan")))
        with pytest.raises(m.DecodeError, match=r"JointState.position holds 100, outside"):
            a.publish("joint_states", m.JointState(position=np.full(6, 100.0), velocity=np.zeros(6)))


def test_a_stamp_from_the_future_is_rejected(bus_pair, wait_for, matching) -> None:
    """Five clocks stamped 1000 s once ended a run at sim 32 s; now the jump is refused."""
    a_cfg, b_cfg = bus_pair
    odom: list[m.Odometry] = []
    with Node("listener", a_cfg, handle_signals=False) as a, Node("sim", b_cfg, handle_signals=False) as b:
        a.subscribe("odom", m.Odometry, odom.append)
        assert matching(b, "clock") and matching(b, "odom")
        b.publish("clock", m.Clock(stamp_ns=32_000_000_000))
        assert wait_for(lambda: a.now_ns() == 32_000_000_000)
        for _ in range(5):
            b.publish("clock", m.Clock(stamp_ns=1000_000_000_000))
        b.publish("odom", m.Odometry(stamp_ns=999_000_000_000, x=1.0))
        b.publish("odom", m.Odometry(stamp_ns=32_100_000_000, x=2.0))  # a normal one: heard
        assert wait_for(lambda: len(odom) == 1 and a.rejected_total == 6)
        assert a.now_ns() == 32_000_000_000 and odom[0].x == 2.0
        assert {why for _, why in a.rejected} == {"stamp"}


def test_payload_limits_drop_unread_and_count(bus_pair, wait_for, matching) -> None:
    a_cfg, b_cfg = bus_pair
    limited = BusConfig(robot=a_cfg.robot, listen=a_cfg.listen, connect=(), payload_limits={"scan": 1000})
    got: list[m.LaserScan] = []
    with Node("listener", limited, handle_signals=False) as a, Node("talker", b_cfg, handle_signals=False) as b:
        a.subscribe("scan", m.LaserScan, got.append)
        assert matching(b, "scan")
        b.publish("scan", scan(1, n=400))  # 3.2 kB of ranges
        b.publish("scan", scan(2, n=50))
        assert wait_for(lambda: len(got) == 1 and a.rejected_total == 1)
        assert got[0].ranges.size == 50 and dict(a.rejected) == {("sim/scan", "too_large"): 1}
    assert parse_payload_limits("map=32MiB, scan=1.5kB") == {"map": 32 << 20, "scan": 1500}
    with pytest.raises(ValueError, match="KEY one of clock"):
        parse_payload_limits("mapp=1MiB")
    with pytest.raises(ValueError, match="size must be a number"):
        parse_payload_limits("map=lots")


def test_a_handler_that_raises_is_counted_the_thread_goes_on_and_health_says_failing(bus_pair, wait_for,
                                                                                        matching) -> None:
    a_cfg, b_cfg = bus_pair
    seen: list[int] = []

    def flaky(msg: m.Odometry) -> None:
        seen.append(msg.seq)
        if msg.seq == 1:
            raise ValueError("boom")

    with Node("listener", a_cfg, handle_signals=False) as a, Node("talker", b_cfg, handle_signals=False) as b:
        a.subscribe("odom", m.Odometry, flaky)
        assert matching(b, "odom")
        b.publish("odom", m.Odometry(x=1.0))
        b.publish("odom", m.Odometry(x=2.0))
        assert wait_for(lambda: seen == [1, 2])
        assert a.handler_errors == 1 and a.handled == 1
        state, reason = a.health()
        assert state == "failing" and "ValueError('boom')" in reason


def test_a_worker_that_dies_is_restarted_and_health_is_unhealthy_until_then(bus_pair, wait_for) -> None:
    a_cfg, _ = bus_pair
    runs: list[float] = []
    release = threading.Event()

    def worker() -> None:
        runs.append(time.monotonic())
        if len(runs) == 1:
            raise RuntimeError("worker fell over")
        release.wait(10)

    with Node("svc", a_cfg, handle_signals=False) as a:
        a.spawn("work", worker)
        assert wait_for(lambda: a.health()[0] == "unhealthy")
        assert "thread work died: RuntimeError('worker fell over'); restarting in 0.5 s" in a.health()[1]
        assert wait_for(lambda: len(runs) == 2)
        assert wait_for(lambda: a.health()[0] in ("ok", "failing"))
        assert runs[1] - runs[0] >= 0.45
        release.set()


def test_request_reply_error_and_timeout(bus_pair, serving) -> None:
    a_cfg, b_cfg = bus_pair

    def plan(req: m.PlanRequest) -> m.Message:
        if req.goal_x < 0:
            return m.ErrorReply(reason=f"goal is outside the map at ({req.goal_x}, {req.goal_y})")
        if req.goal_x == 0:
            raise ValueError("need a goal away from the start")
        return m.PlanReply(planner="line", length=1.0, path=np.array([[req.start_x, req.start_y],
                                                                      [req.goal_x, req.goal_y]]))

    with Node("server", a_cfg, handle_signals=False) as a, Node("client", b_cfg, handle_signals=False) as b:
        a.serve("plan", plan)
        assert serving(b, "plan")
        ok = b.request("plan", m.PlanRequest(start_x=0, start_y=0, goal_x=2, goal_y=3))
        assert isinstance(ok, m.PlanReply)
        np.testing.assert_array_equal(ok.path, [[0.0, 0.0], [2.0, 3.0]])
        with pytest.raises(RequestError, match=r"goal is outside the map at \(-1.0, 2.0\)"):
            b.request("plan", m.PlanRequest(goal_x=-1, goal_y=2))
        with pytest.raises(RequestError, match="server failed: need a goal away from the start"):
            b.request("plan", m.PlanRequest(goal_x=0))
        with pytest.raises(RequestError, match=r"bad request: .*expected PlanRequest"):
            payload, _ = wire.encode(m.Odometry())
            _raise_first(b, "plan", payload, wire.encoding_of(m.Odometry))
        with pytest.raises(RequestError, match=r"no reply within 0\.3 s"):
            b.request("arm_plan", m.ArmPlanRequest(), timeout_s=0.3)  # registered, but nobody serves it here
        with pytest.raises(AttributeError, match="no query endpoint 'nobody_serves_this'; registered: plan"):
            b.request("nobody_serves_this", m.PlanRequest(), timeout_s=0.3)
        assert a.handler_errors == 1 and a.rejected[("rpc/plan", "type")] >= 1


def _raise_first(node: Node, name: str, payload: bytes, encoding: str) -> None:
    """Send raw bytes as a request and raise the reply's reason as a RequestError (what Node.request does)."""
    for reply in node.session.get(node.keys.query(name), payload=payload, encoding=encoding,
                                  attachment=wire.header(0, payload), timeout=5):
        ok = reply.ok
        err = wire.decode(ok.payload.to_bytes(), m.ErrorReply, encoding=str(ok.encoding),
                          attachment=ok.attachment.to_bytes())
        raise RequestError(err.reason)


def test_serve_with_worker_threads_answers_concurrent_requests(bus_pair, serving) -> None:
    a_cfg, b_cfg = bus_pair
    with Node("server", a_cfg, handle_signals=False) as a, Node("client", b_cfg, handle_signals=False) as b:
        started = threading.Barrier(2, timeout=5)

        def slow(req: m.PlanRequest) -> m.PlanReply:
            started.wait()  # both requests are inside the handler at once: two workers really run
            return m.PlanReply(planner=req.planner, path=np.zeros((1, 2)))

        a.serve("plan", slow, workers=2)
        assert serving(b, "plan")
        out: list[str] = []
        threads = [threading.Thread(target=lambda i=i: out.append(
            b.request("plan", m.PlanRequest(planner=f"p{i}"), timeout_s=5).planner)) for i in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert sorted(out) == ["p0", "p1"]


def test_a_pace_hold_is_repeated_until_the_node_closes(bus_pair, wait_for, matching) -> None:
    """The hold must stand while its process is busy (the sim drops holds it has not heard for 10 s)."""
    a_cfg, b_cfg = bus_pair
    got: list[m.PaceHold] = []
    with Node("sim", a_cfg, handle_signals=False) as a:
        a.subscribe(a.keys.of("pace", "**"), m.PaceHold, got.append)
        with Node("decider", b_cfg, handle_signals=False) as b:
            assert matching(b, b.keys.of("pace", "decider"))
            b.hold_sim(5_000_000_000, 2.0)
            assert wait_for(lambda: len(got) >= 4)  # the caller is "busy": it sends nothing more itself
            assert {(c.stamp_ns, c.lead_s) for c in got} == {(5_000_000_000, 2.0)}
            b.hold_sim(6_000_000_000, 2.0)
            assert wait_for(lambda: got[-1].stamp_ns == 6_000_000_000)
        n = len(got)
        assert not wait_for(lambda: len(got) > n + 1, timeout=0.8)  # closed: no more holds


def test_liveliness_token_appears_and_vanishes(bus_pair, wait_for) -> None:
    a_cfg, b_cfg = bus_pair
    with Node("watcher", a_cfg, handle_signals=False) as watcher:
        events: list[tuple[str, bool]] = []
        watcher.subscribe_liveliness(watcher.keys.alive("mapper"), lambda key, present: events.append((key, present)))
        with Node("mapper", b_cfg, handle_signals=False, instance="i1") as mapper:
            mapper.ready()
            assert wait_for(lambda: any(p and key.endswith("alive/mapper/i1") for key, p in events))
        assert wait_for(lambda: any(not p and key.endswith("alive/mapper/i1") for key, p in events))


def test_stats_and_heartbeats_are_published(bus_pair, wait_for, matching) -> None:
    a_cfg, b_cfg = bus_pair
    stats: list[m.ServiceStats] = []
    beats: list[m.Heartbeat] = []
    with Node("observer", a_cfg, handle_signals=False) as a, \
            Node("busy", b_cfg, handle_signals=False, stats_period_s=0.2, impl="test") as b:
        a.subscribe(a.keys.of("stats", "busy"), m.ServiceStats, stats.append)
        a.subscribe(a.keys.of("health", "busy"), m.Heartbeat, beats.append)
        b.subscribe("odom", m.Odometry, lambda msg: None)
        assert matching(b, "odom")
        for i in range(5):
            b.publish("odom", m.Odometry(stamp_ns=1000 + i))
            b.timing("work", 0.002)
        assert wait_for(lambda: any(s.impl == "test" and b.keys.odom in s.rate_out for s in stats))
        assert wait_for(lambda: any(s.timings_ms.get("work") == 2.0 for s in stats))
        assert stats[-1].service == "busy" and stats[-1].pid > 0
        assert wait_for(lambda: any(h.handled == 5 and h.last_handled_stamp_ns == 1004 for h in beats))
        assert beats[-1].state == "ok" and beats[-1].instance == b.instance


def test_every_message_type_round_trips_and_its_schema_matches() -> None:
    assert wire._field_types_agree() == []
    for cls in m.MESSAGE_TYPES:
        assert wire.encoding_of(cls).startswith("application/protobuf;")
    grid = m.OccupancyGrid(stamp_ns=5, resolution=0.05, origin_x=-1.5, data=np.full((3, 4), -1, np.int8))
    payload, enc = wire.encode(grid)
    back = wire.decode(payload, m.OccupancyGrid, encoding=enc, attachment=wire.header(9, payload))
    assert back.data.dtype == np.int8 and back.data.shape == (3, 4) and back.origin_x == -1.5 and back.seq == 9


def test_a_burst_of_sigterms_stops_a_node(tmp_path) -> None:
    """Signals arrive while the main thread waits on ``stopping``: the node stops (the handler only writes to a
    pipe; the deadlock it avoids, a second signal inside Event.set, is too timing-dependent to force here)."""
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
