"""The recorder with real processes and Zenoh sessions on loopback, and the recording library it wires up.

Process tests start ``python -m services.recorder`` connected to a listening test Node, publish a realistic
mix of messages, stop it (SIGTERM, or SIGKILL mid-run) and read the files back with the real tools:
``rerun rrd verify`` / ``rerun rrd print`` and the standard ``mcap`` reader.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader

from services.bus import BusConfig, Keys, Node, wire
from services.bus import messages as m
from services.recording import GridMirror, McapSegments, RecordingSink, RerunWriter, RobotModel, occupancy_to_grey
from services.recording import recover as rec_tools
from services.recording.mcap_writer import segment_paths
from services.recording.replay import ReadReport, ReplayError, iter_messages, list_channels, replay

from .conftest import _wait_for

ROOT = Path(__file__).resolve().parents[2]
RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def same(a: m.Message, b: m.Message) -> bool:
    """Field-by-field equality of two messages (arrays compared by value, dtype and shape; seq ignored)."""
    if type(a) is not type(b):
        return False
    for f in dataclasses.fields(a):
        if f.name == "seq":
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if x.dtype != y.dtype or x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                return False
        elif x != y:
            return False
    return True


def rerun_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([RERUN, *args], capture_output=True, text=True, timeout=60, check=False)


def standard_read(path: Path) -> list[tuple[str, str, bytes]]:
    """(topic, schema name, payload) of every message, read by the standard MCAP reader."""
    with open(path, "rb") as f:
        return [(ch.topic, schema.name, bytes(msg.data)) for schema, ch, msg in make_reader(f).iter_messages(
            log_time_order=False)]


# ------------------------------------------------------------------------------------------ a realistic mix
def scenario(n_odom: int = 20) -> list[tuple[str, m.Message]]:
    """(registry name or full key, message) in publishing order: what a short exploration run says."""
    grid = np.full((40, 60), -1, np.int8)
    grid[:, :20] = 0
    grid[10:12, :20] = 100
    boxes = np.array([[1.5, 0.0, 0.5, 3.2, 0.1, 1.0], [1.5, 2.0, 0.5, 3.2, 0.1, 1.0], [0.7, 1.0, 0.5, 0.3, 0.3, 1.0]])
    out: list[tuple[str, m.Message]] = [
        ("world", m.WorldInfo(stamp_ns=1, name="test_room", boxes=boxes)),
        ("map", m.OccupancyGrid(stamp_ns=2, resolution=0.05, origin_x=0.0, origin_y=0.0, data=grid)),
    ]
    for i in range(n_odom):
        t = 10_000_000 * (i + 1)
        out.append(("clock", m.Clock(stamp_ns=t)))
        out.append(("odom", m.Odometry(stamp_ns=t, x=0.5 + 0.02 * i, y=1.0, yaw=0.1 * i, vx=0.2)))
        out.append(("joint_states", m.JointState(stamp_ns=t, position=np.full(6, 0.01 * i), velocity=np.zeros(6))))
        if i % 5 == 0:
            ranges = np.linspace(0.5, 3.0, 90).astype(np.float32)
            ranges[::7] = np.inf
            out.append(("scan", m.LaserScan(stamp_ns=t, angle_min=-np.pi, angle_increment=2 * np.pi / 90,
                                            sensor_x=0.5, sensor_y=1.0, ranges=ranges)))
            out.append(("map_update", m.GridUpdate(stamp_ns=t, resolution=0.05, width=60, height=40, row0=5,
                                                   col0=20 + i, data=np.zeros((3, 4), np.int8))))
    t = 10_000_000 * (n_odom + 1)
    out += [
        ("path", m.Path(stamp_ns=t, points=np.array([[0.5, 1.0], [1.5, 1.2], [2.5, 1.0]]))),
        ("goal", m.Pose2D(stamp_ns=t, x=2.5, y=1.0)),
        ("sapling/ROBOT/explore/frontiers/global", m.Points(stamp_ns=t, values=np.array([0.3, 0.9]),
                                                            points=np.array([[1.0, 1.9], [2.9, 0.3]]))),
        ("sapling/ROBOT/explore/tree/global", m.TreeEdges(stamp_ns=t, segments=np.array(
            [[[0.5, 1.0], [1.0, 1.5]], [[1.0, 1.5], [1.5, 1.4]]]))),
        ("cmd_base", m.BaseCommand(stamp_ns=t, vx=0.2, wz=0.1)),
        ("collisions", m.Collision(stamp_ns=t, count=1, bodies="base_box/wall_3", x=0.9, y=1.0)),
        ("sapling/ROBOT/log/assigner", m.LogLine(stamp_ns=t, level="info", service="assigner",
                                                 text="goal chosen at (2.50, 1.00): gain 0.9")),
        ("sapling/ROBOT/stats/mapper", m.ServiceStats(stamp_ns=t, service="mapper", instance="1", pid=42, cpu_s=0.5,
                                                      rate_in={"sapling/ROBOT/sim/scan": 10.0},
                                                      timings_ms={"integrate": 2.5})),
    ]
    return out


def publish_all(node: Node, items: list[tuple[str, m.Message]]) -> list[tuple[str, m.Message, bytes]]:
    """Publish in order; returns (full key, message as published, its payload) for checking."""
    sent = []
    for key, msg in items:
        full = key.replace("ROBOT", node.keys.robot) if "/" in key else getattr(node.keys, key)
        node.publish(full, msg)
        sent.append((full, msg, wire.encode(msg)[0]))
    return sent


# --------------------------------------------------------------------------------------- the process
class Recorder:
    """``python -m services.recorder`` as a child process, joined to the test's listening endpoint."""

    def __init__(self, out: Path, cfg: BusConfig, flush_every: float = 0.3, *extra: str) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("SAPLING_")}
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        self.log_path = out.parent / f"{out.name}-recorder-{time.monotonic_ns()}.log"
        self._log = open(self.log_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "services.recorder", "--out", str(out), "--flush-every", str(flush_every),
             "--robot", cfg.robot, "--connect", ",".join(cfg.connect), *extra],
            cwd=ROOT, env=env, stdout=self._log, stderr=subprocess.STDOUT)

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 30.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        finally:
            self._log.close()

    def output(self) -> str:
        return self.log_path.read_text()


class Watch:
    """What a test node hears from the recorder: readiness, stats, log lines, recording states."""

    def __init__(self, node: Node) -> None:
        self.ready = threading.Event()
        node.subscribe_liveliness(node.keys.alive("recorder"),
                                  lambda _k, present: self.ready.set() if present else None)
        self.stats: list[m.ServiceStats] = []
        self.logs: list[m.LogLine] = []
        self.states: list[m.RecordingStatus] = []
        node.subscribe(node.keys.of("stats", "recorder"), m.ServiceStats, self.stats.append)
        node.subscribe(node.keys.of("log", "recorder"), m.LogLine, self.logs.append)
        node.subscribe("recording", m.RecordingStatus, self.states.append)


@pytest.fixture
def recorder_bus(bus_pair, tmp_path):
    """A listening test Node and a recorder process connected to it; yields (node, recorder, out dir, watch)."""
    listen_cfg, connect_cfg = bus_pair
    out = tmp_path / "run"
    with Node("tester", listen_cfg, handle_signals=False) as node:
        watch = Watch(node)
        rec = Recorder(out, connect_cfg)
        try:
            assert watch.ready.wait(30), f"the recorder never became ready:\n{rec.output()}"
            yield node, rec, out, watch
        finally:
            if rec.proc.poll() is None:
                rec.stop(signal.SIGKILL)


def _recorded(out: Path, wait_for, keys: set[str], counts: dict[str, int]) -> bool:
    return wait_for(lambda: all(sum(1 for c in list_channels(out) if c.topic == k and c.count >= counts.get(k, 1))
                                for k in keys), timeout=15)


def test_recorder_records_each_bus_message_once_as_published_and_rejects_garbage(recorder_bus, wait_for) -> None:
    node, rec, out, watch = recorder_bus
    sent = publish_all(node, scenario())
    good, enc = wire.encode(m.Odometry(x=1.0))
    for payload, att, e in ((b"garbage", None, None), (good[:-3], wire.header(1, good), enc),
                            (good, wire.header(1, good), wire.encoding_of(m.Clock))):
        node.session.put(node.keys.odom, payload, attachment=att, encoding=e)
    late = m.LogLine(level="warn", service="tester", text="still there after the garbage?")
    node.publish(node.keys.of("log", "tester"), late)
    assert wait_for(lambda: any(sum(s.rejected.values()) >= 3 for s in watch.stats)), rec.output()
    reasons = {k.split("|")[1] for s in watch.stats for k in s.rejected}
    assert reasons == {"header", "checksum", "type"}
    assert rec.proc.poll() is None, "the recorder died on garbage"
    assert any("rejected a payload on sim/odom" in line for line in rec.output().splitlines())
    assert wait_for(lambda: any(s.written >= len(sent) for s in watch.states))
    assert rec.stop() == 0, rec.output()
    assert "recorded" in rec.output()

    # --- the MCAP: complete segments; every bus message once, on a channel named by its key, with the
    # protobuf schema of its type, the payload exactly as published; nothing of the garbage
    segments = segment_paths(out)
    assert segments == [out / "run-000.mcap"]
    read = standard_read(segments[0])
    by_topic: dict[str, list[tuple[str, bytes]]] = {}
    for topic, schema, data in read:
        by_topic.setdefault(topic, []).append((schema, data))
    for key, msg, payload in sent:
        assert (wire.proto_type(type(msg)).DESCRIPTOR.full_name, payload) in by_topic[key], key
    assert len(by_topic[node.keys.odom]) == 20  # the three garbage payloads are not recorded
    assert {s for s, _ in by_topic[node.keys.scan]} == {"foxglove.LaserScan"}
    assert {s for s, _ in by_topic[node.keys.map]} == {"foxglove.Grid"}
    assert {s for s, _ in by_topic[node.keys.cmd_base]} == {"sapling.v1.BaseCommand"}
    assert by_topic[node.keys.of("log", "tester")][-1][1] == wire.encode(late)[0]

    # --- the recording decodes back to what was published (its metadata names key and encoding)
    recorded = [r for r in iter_messages(out) if r.topic == node.keys.scan]
    published_scans = [msg for key, msg, _ in sent if key == node.keys.scan]
    assert all(same(r.decoded(), p) for r, p in zip(recorded, published_scans, strict=True))
    assert recorded[0].metadata == {"zenoh_key": node.keys.scan, "encoding": wire.encoding_of(m.LaserScan)}
    assert recorded[0].publish_time_ns == published_scans[0].stamp_ns and recorded[0].log_time_ns > 1e18

    # --- the .rrd: the Rerun CLI accepts it (footer included) and it holds the entities of the blueprint
    rrd = out / "run.rrd"
    verify = rerun_cli("rrd", "verify", str(rrd))
    assert verify.returncode == 0, verify.stderr
    printed = rerun_cli("rrd", "print", str(rrd)).stdout
    entities = ("/viewport", "/map/world/grid", "/map/world/scan", "/map/world/robot/footprint",
                "/map/world/nav/path", "/map/world/explore/tree/global", "/map/world/explore/frontiers/global",
                "/world/walls", "/world/robot", "/log/assigner", "/log/tester", "/rates/mapper/in/sim/scan",
                "/timings/mapper/integrate_ms", "/health/collisions", "/commands/base", "/arm/q")
    for entity in entities:
        assert f" - {entity} " in printed, f"{entity} missing from the recording"
    if RobotModel().fk is not None:
        assert " - /world/robot/arm " in printed

    # --- and the recording replays onto the bus, re-prefixed to another robot, byte for byte, in order
    replayed: list[tuple[str, bytes]] = []
    sub = node.session.declare_subscriber("sapling/replayed/**", lambda s: replayed.append(
        (str(s.key_expr), s.payload.to_bytes())))
    try:
        result = replay(out, BusConfig(robot=node.keys.robot, listen=("tcp/127.0.0.1:0",), connect=node.bus.listen),
                        speed=None, robot="replayed")
        assert result.complete and result.heard
        assert wait_for(lambda: len(replayed) == result.sent) and result.sent >= len(sent)
    finally:
        sub.undeclare()
    ours = [(k.replace(f"sapling/{node.keys.robot}/", "sapling/replayed/"), p) for k, _, p in sent]
    assert [item for item in replayed if item in ours] == ours


@pytest.mark.slow
def test_sigkill_loses_at_most_the_last_flush_and_the_restarted_recorder_completes_the_files(
        recorder_bus, bus_pair, wait_for) -> None:
    node, rec, out, watch = recorder_bus
    sent = publish_all(node, scenario(n_odom=10))
    assert wait_for(lambda: any(s.written >= len(sent) for s in watch.states))
    flushed = len(watch.states)
    assert wait_for(lambda: len(watch.states) >= flushed + 1)  # one more flush after everything was written
    assert rec.stop(signal.SIGKILL) == -signal.SIGKILL

    segment = out / "run-000.mcap"
    with open(segment, "rb") as f, pytest.raises(McapError):
        list(make_reader(f).iter_messages())  # no footer: the standard reader refuses it ...
    report = ReadReport()
    assert len(list(iter_messages(out, report=report))) >= len(sent) and not report.complete  # ... ours reads on
    assert rerun_cli("rrd", "verify", str(out / "run.rrd")).returncode != 0  # the .rrd lacks its footer

    # a new recorder (what the supervisor restarts) completes what the killed one left, and records on
    _, connect_cfg = bus_pair
    again = Recorder(out, connect_cfg)
    try:
        assert wait_for(lambda: rec_tools.mcap_state(segment) == "complete", timeout=30), again.output()
        assert wait_for(lambda: rerun_cli("rrd", "verify", str(out / "run.rrd")).returncode == 0, timeout=60)
        assert wait_for(lambda: len(segment_paths(out)) == 2 and rec_tools.mcap_state(segment_paths(out)[1])
                        != "not mcap", timeout=30)
        node.publish("odom", m.Odometry(stamp_ns=999, x=9.0))
        assert wait_for(lambda: any(s.written >= 1 for s in watch.states[flushed + 1:]), timeout=20)
    finally:
        assert again.stop() == 0, again.output()
    read = standard_read(segment)
    payloads = {(t, p) for t, _, p in read}
    for key, _msg, payload in sent:
        assert (key, payload) in payloads, f"{key} was lost"
    second = standard_read(segment_paths(out)[1])
    assert (node.keys.odom, wire.encode(m.Odometry(stamp_ns=999, x=9.0))[0]) in {(t, p) for t, _, p in second}
    assert (out / "run.1.rrd").exists() and rerun_cli("rrd", "verify", str(out / "run.1.rrd")).returncode == 0
    printed = rerun_cli("rrd", "print", str(out / "run.rrd")).stdout
    assert " - /map/world/grid " in printed and " - /world/walls " in printed and " - /map/world/scan " in printed


def test_recover_closes_a_segment_cut_anywhere(tmp_path) -> None:
    """Cut a segment at every kind of place (inside a chunk, between records, inside the summary): recover
    keeps every whole chunk, and the standard reader reads the result."""
    with McapSegments(tmp_path) as w:
        for i in range(300):
            w.record("sapling/r/sim/odom", m.Odometry(stamp_ns=i, x=float(i)))
            if i % 50 == 49:
                w.flush()
    whole = (tmp_path / "run-000.mcap").read_bytes()
    assert len(standard_read(tmp_path / "run-000.mcap")) == 300
    for cut in sorted({len(whole) - 3, len(whole) - 200, len(whole) // 2, len(whole) // 3, 200, 9}):
        path = tmp_path / f"cut-{cut}.mcap"
        path.write_bytes(whole[:cut])
        assert rec_tools.mcap_state(path) == "incomplete"
        result = rec_tools.complete_mcap(path)
        assert result.action == "recovered", result
        assert rec_tools.mcap_state(path) == "complete"
        xs = [wire.decode(d, m.Odometry, verify_header=False).x for _, _, d in standard_read(path)]
        assert xs == [float(i) for i in range(len(xs))]
        ends = [i for i in range(50, 301, 50)]
        assert len(xs) in (*ends[:-1], 0) or len(xs) == 300 or cut < 300  # whole flushes only
    assert rec_tools.complete_mcap(tmp_path / "run-000.mcap").action == "complete"
    (tmp_path / "not.mcap").write_bytes(b"hello")
    assert rec_tools.complete_mcap(tmp_path / "not.mcap").action == "failed"


# --------------------------------------------------------------------------------------------- replay
def write_recording(folder: Path, robot: str, n: int = 12, dt_ns: int = 50_000_000) -> list[tuple[str, m.Message]]:
    """A recording made with the library directly: odometry and scans ``dt_ns`` apart in wall time."""
    keys = Keys(robot)
    sent: list[tuple[str, m.Message]] = []
    t0 = time.time_ns()
    with McapSegments(folder) as w:
        for i in range(n):
            key, msg = ((keys.odom, m.Odometry(stamp_ns=i * 1_000_000_000, seq=i + 1, x=float(i))) if i % 3 else
                        (keys.scan, m.LaserScan(stamp_ns=i * 1_000_000_000, seq=i + 1, angle_increment=0.1,
                                                ranges=np.full(8, i + 1, np.float32))))
            w.record(key, msg, wall_ns=t0 + i * dt_ns)
            sent.append((key, msg))
    return sent


def test_replay_delivers_in_order_with_timing_windows_and_robot_prefix(bus_pair, tmp_path, wait_for,
                                                                        matching) -> None:
    listen_cfg, connect_cfg = bus_pair
    sent = write_recording(tmp_path, "orig")
    channels = list_channels(tmp_path)
    assert ("sapling/orig/sim/odom", "foxglove.Odometry", "protobuf", 8) in channels
    got: list[tuple[str, m.Message]] = []
    with Node("listener", listen_cfg, handle_signals=False) as node:
        # the replayed keys only: the listener node's own stats would be counted too
        node.subscribe_checked("sapling/*/sim/**", None, lambda k, msg, _p: got.append((k, msg)))
        result = replay(tmp_path, connect_cfg, speed=2.0)
        assert result.sent == len(sent) and result.complete and result.heard
        assert result.duration_s >= 11 * 0.05 / 2 * 0.9  # 11 gaps of 50 ms at twice the speed
        assert wait_for(lambda: len(got) == len(sent))
        assert [k for k, _ in got] == [k for k, _ in sent]
        assert all(same(a, b) and a.seq == b.seq for (_, a), (_, b) in zip(got, sent, strict=True))

        for keys in (["scan"], ["sim/scan"], ["sapling/orig/sim/scan"], ["sapling/*/sim/scan"]):
            got.clear()
            result = replay(tmp_path, connect_cfg, speed=None, keys=keys, robot="other")
            assert result.sent == 4 and result.skipped == len(sent) - 4
            assert wait_for(lambda: len(got) == 4)
            assert {k for k, _ in got} == {"sapling/other/sim/scan"}
            assert [msg.seq for _, msg in got] == [1, 4, 7, 10]
        got.clear()
        result = replay(tmp_path, connect_cfg, speed=None, start_s=3.0, end_s=6.0)
        assert result.sent == 4 and wait_for(lambda: len(got) == 4)
        assert [msg.stamp_ns for _, msg in got] == [3e9, 4e9, 5e9, 6e9]
    with pytest.raises(ReplayError, match=r"--key 'scann' matches none of the recorded keys"):
        replay(tmp_path, connect_cfg, keys=["scann"])
    with pytest.raises(ReplayError, match="speed must be > 0"):
        replay(tmp_path, connect_cfg, speed=0.0)
    (tmp_path / "junk.mcap").write_bytes(os.urandom(300))
    with pytest.raises(ReplayError, match="is not an MCAP file"):
        replay(tmp_path / "junk.mcap", connect_cfg)
    with pytest.raises(ReplayError, match="holds no MCAP recording"):
        replay(tmp_path / "logs", connect_cfg) if (tmp_path / "logs").mkdir() is None else None


# ------------------------------------------------------------------------------------ the library alone
def test_grid_mirror_applies_updates_and_grows() -> None:
    g = GridMirror()
    g.apply_update(m.GridUpdate(resolution=0.1, origin_x=0.0, origin_y=0.0, width=4, height=3, row0=1, col0=2,
                                data=np.array([[0, 100]], np.int8)))
    assert g.data.shape == (3, 4) and g.data[1, 2] == 0 and g.data[1, 3] == 100 and g.data[0, 0] == -1
    # The grid grows by one cell to the left and two rows below: known cells keep their world position.
    g.apply_update(m.GridUpdate(resolution=0.1, origin_x=-0.1, origin_y=-0.2, width=5, height=5, row0=0, col0=0,
                                data=np.array([[0]], np.int8)))
    assert g.data.shape == (5, 5) and g.data[3, 3] == 0 and g.data[3, 4] == 100 and g.data[0, 0] == 0
    assert g.known_fraction() == pytest.approx(3 / 25)
    with pytest.raises(ValueError, match="does not fit the 5x5 grid"):
        g.apply_update(m.GridUpdate(resolution=0.1, width=5, height=5, row0=4, col0=0, data=np.zeros((2, 1), np.int8)))
    np.testing.assert_array_equal(occupancy_to_grey(np.array([[-1, 0, 100, 50]], np.int8)), [[128, 255, 0, 128]])


def test_arm_points_follow_the_mdh_kinematics() -> None:
    model = RobotModel()
    if model.fk is None:
        pytest.skip(f"no forward kinematics: {model.unavailable}")
    pts = model.arm_points(np.zeros(6))
    np.testing.assert_allclose(pts[0], model.mount_pos)
    _, ee = model.fk(np.zeros(6))
    np.testing.assert_allclose(pts[-1], model.mount_pos + ee[:3, 3], atol=1e-12)  # mount yaw 0
    with pytest.raises(ValueError, match="has 3 positions; the arm has 6 joints"):
        model.arm_points(np.zeros(3))


def _gate(key: str, payload: bytes, encoding: str | None, attachment: bytes | None) -> m.Message:
    return wire.decode(payload, encoding=encoding, attachment=attachment)


def _sample(msg: m.Message, seq: int = 1) -> tuple[bytes, str, bytes]:
    payload, enc = wire.encode(msg, check=False)
    return payload, enc, wire.header(seq, payload)


def test_sink_counts_rejected_payloads_and_writer_errors(tmp_path) -> None:
    reports: list[tuple[str, str]] = []
    rejects: list[tuple[str, str]] = []
    with RecordingSink(tmp_path, _gate, flush_every_s=0.1, report=lambda lvl, txt: reports.append((lvl, txt)),
                       on_reject=lambda k, e: rejects.append((k, e.kind))) as sink:
        sink.submit("sapling/r/sim/odom", *_sample(m.Odometry(x=1.0)))
        sink.submit("sapling/r/sim/scan", b"junk", None, None)
        # a grid update whose region lies outside its grid: valid on the wire ... the mirror refuses it
        bad = m.GridUpdate(width=2, height=2, row0=0, data=np.zeros((1, 1), np.int8))
        payload, enc, att = _sample(bad)
        sink.submit("sapling/r/map/update", payload, enc, att)
        sink.submit("sapling/r/sim/odom", *_sample(m.Odometry(x=2.0), seq=2))
    c = sink.counts
    assert (c.received, c.rejected, c.written) == (4, 1, 3) and rejects == [("sapling/r/sim/scan", "header")]
    assert sink.state == "closed"
    xs = [r.decoded().x for r in iter_messages(tmp_path) if r.topic == "sapling/r/sim/odom"]
    assert xs == [1.0, 2.0]
    # A second sink in the same directory (a restarted recorder) goes on in new files, never overwrites.
    with RecordingSink(tmp_path, _gate) as again:
        assert again.rrd_path.name == "run.1.rrd"
        again.submit("sapling/r/sim/odom", *_sample(m.Odometry(x=3.0)))
    assert [p.name for p in segment_paths(tmp_path)] == ["run-000.mcap", "run-001.mcap"]


def test_a_nearly_full_disk_stops_the_recording_cleanly(tmp_path) -> None:
    """The reserve is set above what the disk has free: the first flush stops the recording, both files are
    closed where they were, the state says why, and the sink goes on counting what it no longer writes."""
    states: list[str] = []
    free = shutil.disk_usage(tmp_path).free
    with RecordingSink(tmp_path, _gate, flush_every_s=0.05, disk_reserve_bytes=free + (1 << 30),
                       on_state=lambda s: states.append(s.state)) as sink:
        sink.submit("sapling/r/sim/odom", *_sample(m.Odometry(stamp_ns=7_000_000_000, x=1.0)))
        assert _wait_for(lambda: sink.state != "recording", 10)
        sink.submit("sapling/r/sim/odom", *_sample(m.Odometry(stamp_ns=8_000_000_000, x=2.0), seq=2))
    assert "truncated" in states and sink.state == "truncated"
    assert "the disk is nearly full" in sink.reason and sink.last_written_stamp_ns == 7_000_000_000
    assert sink.counts.written == 1 and sink.counts.not_written == 1
    status = sink.status()
    assert status.state == "truncated" and status.last_written_stamp_ns == 7_000_000_000
    assert [d.x for d in (r.decoded() for r in iter_messages(tmp_path))] == [1.0]
    assert rec_tools.mcap_state(tmp_path / "run-000.mcap") == "complete"
    assert rerun_cli("rrd", "verify", str(tmp_path / "run.rrd")).returncode == 0


def test_rerun_writer_without_forward_kinematics_still_records(tmp_path) -> None:
    model = RobotModel()
    model.fk = None
    with RerunWriter(tmp_path / "a.rrd", run_name="t", robot=model) as w:
        w.log_joint_state(m.JointState(position=np.zeros(6), velocity=np.zeros(6)))
        w.log_odom(m.Odometry(x=1.0))
    assert w.counts == {"joint_state": 1, "odom": 1}
    printed = rerun_cli("rrd", "print", str(tmp_path / "a.rrd")).stdout
    assert " - /arm/q " in printed and " - /world/robot/arm " not in printed


def test_a_held_arm_is_drawn_once_a_moving_one_every_time(tmp_path) -> None:
    """The arm's geometry is logged again only when a joint moved ARM_REDRAW_RAD; its joint series always."""
    if RobotModel().fk is None:
        pytest.skip("no forward kinematics")
    q0 = np.array([0.1, -0.4, 0.8, 0.0, 0.5, 0.0])
    tremble = [q0 + 2e-4 * np.sin(k) for k in range(20)]  # a held arm under a moving base
    moves = [q0 + 0.01 * (k + 1) for k in range(5)]
    states = [m.JointState(stamp_ns=(k + 1) * 10**7, position=q, velocity=np.zeros(6))
              for k, q in enumerate(tremble + moves)]
    drawn = []
    with RerunWriter(tmp_path / "a.rrd", run_name="t") as rw:
        real = rw._rec.log

        def spy(entity, *args, **kwargs):
            if entity == "world/robot/arm":
                drawn.append(entity)
            return real(entity, *args, **kwargs)

        rw._rec.log = spy  # type: ignore[method-assign]
        for msg in states:
            rw.log_joint_state(msg)
    assert rw.counts == {"joint_state": len(states)} and len(drawn) == 1 + len(moves)
    printed = rerun_cli("rrd", "print", str(tmp_path / "a.rrd")).stdout
    assert " - /world/robot/arm " in printed and " - /arm/q " in printed
