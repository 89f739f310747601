"""The recorder with real processes and Zenoh sessions on loopback, and the recording library it wires up.

Process tests start ``python -m services.recorder`` connected to a listening test Node, publish a realistic
mix of messages, stop it (SIGTERM, or SIGKILL mid-run) and read both files back with the real tools:
``rerun rrd verify`` / ``rerun rrd print`` and the ``mcap`` reader.
"""

from __future__ import annotations

import dataclasses
import json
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
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from mcap.exceptions import McapError
from mcap.reader import make_reader

from services.bus import BusConfig, Keys, Node
from services.bus import messages as m
from services.recording import GridMirror, McapWriter, RecordingSink, RerunWriter, RobotModel, occupancy_to_grey
from services.recording.replay import ReadReport, iter_messages, list_channels, replay

ROOT = Path(__file__).resolve().parents[2]
RERUN = shutil.which("rerun")
needs_rerun_cli = pytest.mark.skipif(RERUN is None, reason="the rerun CLI (from rerun-sdk) is not on PATH")




def same(a: m.Message, b: m.Message) -> bool:
    """Field-by-field equality of two messages (arrays compared by value, dtype and shape)."""
    if type(a) is not type(b):
        return False
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if x.dtype != y.dtype or x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                return False
        elif x != y:
            return False
    return True


def rerun_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([RERUN or "rerun", *args], capture_output=True, text=True, timeout=60, check=False)


# ------------------------------------------------------------------------------------------ a realistic mix
def scenario(n_odom: int = 20) -> list[tuple[str, m.Message]]:
    """(registry name or full key, message) in publishing order: what a short exploration run says."""
    grid = np.full((40, 60), -1, np.int8)
    grid[:, :20] = 0
    grid[10:12, :20] = 100
    boxes = np.array([[1.5, 0.0, 0.5, 3.2, 0.1, 1.0], [1.5, 2.0, 0.5, 3.2, 0.1, 1.0], [0.7, 1.0, 0.5, 0.3, 0.3, 1.0]])
    out: list[tuple[str, m.Message]] = [
        ("world", m.WorldInfo(stamp_ns=1, name="test_room", boxes=boxes, bounds=np.array([[0.0, 3.0], [0.0, 2.0]]))),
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
                                            range_max=8.0, sensor_x=0.5, sensor_y=1.0, ranges=ranges)))
            out.append(("map_update", m.GridUpdate(stamp_ns=t, resolution=0.05, width=60, height=40, row0=5,
                                                   col0=20 + i, data=np.zeros((3, 4), np.int8))))
    t = 10_000_000 * (n_odom + 1)
    out += [
        ("path", m.Path(stamp_ns=t, kind="plan", points=np.array([[0.5, 1.0], [1.5, 1.2], [2.5, 1.0]]))),
        ("goal", m.Points(stamp_ns=t, kind="goal", points=np.array([[2.5, 1.0]]))),
        ("sapling/ROBOT/frontier/global", m.Points(stamp_ns=t, kind="frontier", values=np.array([0.3, 0.9]),
                                                   points=np.array([[1.0, 1.9], [2.9, 0.3]]))),
        ("sapling/ROBOT/frontier/tree", m.TreeEdges(stamp_ns=t, kind="rrt", segments=np.array(
            [[[0.5, 1.0], [1.0, 1.5]], [[1.0, 1.5], [1.5, 1.4]]]))),
        ("cmd_base", m.BaseCommand(stamp_ns=t, vx=0.2, wz=0.1)),
        ("collisions", m.Collision(stamp_ns=t, count=1, bodies="base_box/wall_3", x=0.9, y=1.0)),
        ("sapling/ROBOT/log/assigner", m.LogLine(stamp_ns=t, level="info", service="assigner",
                                                 text="goal chosen at (2.50, 1.00): gain 0.9")),
        ("sapling/ROBOT/stats/mapper", m.ServiceStats(stamp_ns=t, service="mapper", instance="1", pid=42, cpu_s=0.5,
                                                      rates_json=json.dumps({"in": {"sapling/ROBOT/sim/scan": 10.0},
                                                                             "timings": {"integrate_ms": 2.5}}))),
    ]
    return out


def publish_all(node: Node, items: list[tuple[str, m.Message]]) -> list[tuple[str, m.Message]]:
    """Publish in order; returns (full key, message as published) for checking."""
    sent = []
    for key, msg in items:
        full = key.replace("ROBOT", node.keys.robot) if "/" in key else getattr(node.keys, key)
        node.publish(full, msg)
        sent.append((full, msg))
        time.sleep(0.002)
    return sent


# --------------------------------------------------------------------------------------- the process
class Recorder:
    """``python -m services.recorder`` as a child process, joined to the test's listening endpoint."""

    def __init__(self, out: Path, cfg: BusConfig, flush_every: float = 0.3) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("SAPLING_")}
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        self.log_path = out.parent / f"{out.name}-recorder.log"
        self._log = open(self.log_path, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "services.recorder", "--out", str(out), "--flush-every", str(flush_every),
             "--robot", cfg.robot, "--connect", ",".join(cfg.connect)],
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


def watch_recorder(node: Node) -> tuple[threading.Event, list[m.ServiceStats], list[m.LogLine]]:
    """(ready event, recorder's stats, recorder's log lines) seen by ``node``."""
    ready = threading.Event()
    node._keep.append(node.session.liveliness().declare_subscriber(
        node.keys.alive("recorder"), lambda s: ready.set() if "PUT" in str(s.kind) else None, history=True))
    stats: list[m.ServiceStats] = []
    logs: list[m.LogLine] = []
    node.subscribe(node.keys.of("stats", "recorder"), m.ServiceStats, stats.append)
    node.subscribe(node.keys.of("log", "recorder"), m.LogLine, logs.append)
    return ready, stats, logs


@pytest.fixture
def recorder_bus(bus_pair, tmp_path):
    """A listening test Node and a recorder process connected to it; yields (node, recorder, out dir, watch)."""
    listen_cfg, connect_cfg = bus_pair
    out = tmp_path / "run"
    with Node("tester", listen_cfg, handle_signals=False) as node:
        watch = watch_recorder(node)
        rec = Recorder(out, connect_cfg)
        try:
            assert watch[0].wait(30), f"the recorder never became ready:\n{rec.output()}"
            yield node, rec, out, watch
        finally:
            if rec.proc.poll() is None:
                rec.stop(signal.SIGKILL)


def test_recorder_records_everything_and_counts_garbage(recorder_bus, wait_for) -> None:
    node, rec, out, (_, stats, logs) = recorder_bus
    sent = publish_all(node, scenario())
    for junk in (b"garbage", m.encode(m.Odometry())[:-3], b"SPL1" + b"\x00" * 30):
        node.session.put(node.keys.scan, junk)
    late = m.LogLine(level="warn", service="tester", text="still there after the garbage?")
    node.publish(node.keys.of("log", "tester"), late)
    assert wait_for(lambda: any(s.decode_errors >= 3 for s in stats)), rec.output()
    assert rec.proc.poll() is None, "the recorder died on garbage"
    assert any("bad payload" in line.text for line in logs)
    time.sleep(0.3)
    assert rec.stop() == 0, rec.output()
    assert "recorded" in rec.output()

    # --- the .rrd: the Rerun CLI accepts it (footer included) and it holds the entities of the blueprint
    rrd = out / "run.rrd"
    if RERUN is not None:
        verify = rerun_cli("rrd", "verify", str(rrd))
        assert verify.returncode == 0, verify.stderr
        printed = rerun_cli("rrd", "print", str(rrd)).stdout
        entities = ("/viewport", "/map/world/grid", "/map/world/scan", "/map/world/robot/footprint",
                    "/map/world/nav/path", "/map/world/frontier/tree", "/map/world/frontier/global", "/world/walls",
                    "/world/robot", "/log/assigner", "/log/tester", "/rates/mapper/in/sim/scan",
                    "/timings/mapper/integrate_ms", "/health/collisions", "/commands/base", "/arm/q")
        for entity in entities:
            assert f" - {entity} " in printed, f"{entity} missing from the recording"
        if RobotModel().fk is not None:
            assert " - /world/robot/arm " in printed

    # --- the .mcap: complete (summary + footer), Foxglove channels and raw channels with counts
    mcap = out / "run.mcap"
    with open(mcap, "rb") as f:
        assert make_reader(f).get_summary() is not None
    channels = {c.topic: c for c in list_channels(mcap)}
    robot = node.keys.robot
    for topic, schema in ((f"/{robot}/map", "foxglove.Grid"), (f"/{robot}/scan", "foxglove.LaserScan"),
                          (f"/{robot}/pose", "foxglove.PoseInFrame"), ("/tf", "foxglove.FrameTransform"),
                          (f"/{robot}/scene/walls", "foxglove.SceneUpdate"), (f"/{robot}/log", "foxglove.Log")):
        assert channels[topic].schema_name == schema and channels[topic].encoding == "protobuf"
        assert channels[topic].count > 0
    for key, msg in sent:
        ch = channels[key]
        assert ch.encoding == "sapling" and ch.schema_name == f"sapling.{type(msg).__name__}.v1" and ch.count > 0
    assert channels[node.keys.odom].count == 20
    assert channels[node.keys.scan].count == 4  # the three garbage payloads are not recorded

    # --- a raw message decodes back to what was published; metadata names its key and type
    recorded = list(iter_messages(mcap, topics=[node.keys.scan, node.keys.map]))
    scans = [r for r in recorded if r.topic == node.keys.scan]
    published_scans = [msg for key, msg in sent if key == node.keys.scan]
    assert all(same(m.decode(r.data), p) for r, p in zip(scans, published_scans, strict=True))
    assert scans[0].metadata == {"zenoh_key": node.keys.scan, "sapling_type": "LaserScan", "type_id": "3",
                                 "version": "1"}
    assert scans[0].publish_time_ns == published_scans[0].stamp_ns and scans[0].log_time_ns > 1e18

    # --- the Foxglove grid carries the occupancy, row 0 = min y, after every update was applied
    grids = [r for r in iter_messages(mcap, topics=[f"/{robot}/map"])]
    last = Grid.FromString(grids[-1].data)
    cells = np.frombuffer(last.data, np.uint8).reshape(40, 60, 5)
    expected = GridMirror()
    for _, msg in sent:
        if isinstance(msg, m.OccupancyGrid):
            expected.apply_full(msg)
        elif isinstance(msg, m.GridUpdate):
            expected.apply_update(msg)
    np.testing.assert_array_equal(cells[..., 4].view(np.int8), expected.data)
    assert last.column_count == 60 and last.cell_size.x == pytest.approx(0.05) and last.cell_stride == 5

    # --- and the recording replays onto the bus, here re-prefixed to another robot, in the recorded order
    replayed: list[tuple[str, bytes]] = []
    sub = node.session.declare_subscriber("sapling/replayed/**", lambda s: replayed.append(
        (str(s.key_expr), s.payload.to_bytes())))
    try:
        result = replay(mcap, BusConfig(robot=robot, listen=("tcp/127.0.0.1:0",), connect=node.bus.listen),
                        speed=None, robot="replayed")
        assert wait_for(lambda: len(replayed) == result.sent) and result.sent >= len(sent)
    finally:
        sub.undeclare()
    ours = [(k.replace(f"sapling/{robot}/", "sapling/replayed/"), m.encode(msg)) for k, msg in sent]
    mine = [item for item in replayed if item in ours]
    assert mine == ours  # byte for byte, in order (the recorder's own logs and stats are interleaved)


@needs_rerun_cli
@pytest.mark.slow
def test_sigkill_leaves_readable_files_up_to_the_last_flush(recorder_bus, wait_for) -> None:
    node, rec, out, (_, stats, _) = recorder_bus
    sent = publish_all(node, scenario(n_odom=10))
    n0 = len(stats)
    assert wait_for(lambda: len(stats) >= n0 + 2), rec.output()  # > 1 s later: several 0.3 s flushes have passed
    assert rec.stop(signal.SIGKILL) == -signal.SIGKILL

    mcap = out / "run.mcap"
    with open(mcap, "rb") as f, pytest.raises(McapError):
        make_reader(f).get_summary()  # no footer: the standard reader refuses the summary ...
    report = ReadReport()
    got = [r for r in iter_messages(mcap, report=report) if r.encoding == "sapling"]  # ... ours reads it through
    assert not report.complete
    by_key: dict[str, list[m.Message]] = {}
    for r in got:
        by_key.setdefault(r.topic, []).append(m.decode(r.data))
    for key, msg in sent:
        assert any(same(msg, back) for back in by_key.get(key, [])), f"{type(msg).__name__} on {key} was lost"
    assert {c.topic for c in list_channels(mcap)} >= {key for key, _ in sent}

    rrd = out / "run.rrd"
    assert rerun_cli("rrd", "verify", str(rrd)).returncode != 0  # the footer is missing ...
    verify = rerun_cli("rrd", "verify", "--check-footers", "false", str(rrd))
    assert verify.returncode == 0, verify.stderr  # ... but everything before it loads
    printed = rerun_cli("rrd", "print", str(rrd)).stdout
    assert " - /map/world/grid " in printed and " - /world/walls " in printed and " - /map/world/scan " in printed


# --------------------------------------------------------------------------------------------- replay
def write_mcap(path: Path, robot: str, n: int = 12, dt_ns: int = 50_000_000) -> list[tuple[str, m.Message]]:
    """A recording made with the library directly: odometry and scans ``dt_ns`` apart in wall time."""
    keys = Keys(robot)
    sent: list[tuple[str, m.Message]] = []
    t0 = time.time_ns()
    with McapWriter(path) as w:
        for i in range(n):
            key, msg = ((keys.odom, m.Odometry(stamp_ns=i * 1000, seq=i + 1, x=float(i))) if i % 3 else
                        (keys.scan, m.LaserScan(stamp_ns=i * 1000, seq=i + 1, ranges=np.full(8, i, np.float32))))
            w.record(key, msg, m.encode(msg), wall_ns=t0 + i * dt_ns)
            sent.append((key, msg))
    return sent


def test_replay_delivers_in_order_with_timing_and_robot_prefix(bus_pair, tmp_path, wait_for) -> None:
    listen_cfg, connect_cfg = bus_pair
    path = tmp_path / "rec.mcap"
    sent = write_mcap(path, "orig")
    channels = list_channels(path)
    assert ("sapling/orig/sim/odom", "sapling.Odometry.v1", "sapling", 8) in channels
    got: list[tuple[str, m.Message]] = []
    with Node("listener", listen_cfg, handle_signals=False) as node:
        # the replayed keys only: the listener node's own stats (sapling/<robot>/stats/...) would be counted too
        sub = node.session.declare_subscriber(
            "sapling/*/sim/**", lambda s: got.append((str(s.key_expr), m.decode(s.payload.to_bytes()))))
        try:
            result = replay(path, connect_cfg, speed=2.0)
            assert result.sent == len(sent) and result.complete
            assert result.duration_s >= 11 * 0.05 / 2 * 0.9  # 11 gaps of 50 ms at twice the speed
            assert wait_for(lambda: len(got) == len(sent))
            assert [k for k, _ in got] == [k for k, _ in sent]
            assert all(same(a, b) for (_, a), (_, b) in zip(got, sent, strict=True))

            got.clear()
            result = replay(path, connect_cfg, speed=None, keys=["scan"], robot="other")
            assert result.sent == 4 and result.skipped == len(sent) - 4
            assert wait_for(lambda: len(got) == 4)
            assert {k for k, _ in got} == {"sapling/other/sim/scan"}
            assert [msg.seq for _, msg in got] == [1, 4, 7, 10]
        finally:
            sub.undeclare()
    with pytest.raises(ValueError, match=r"unknown key 'scann'.*registered name: clock, odom, scan"):
        replay(path, connect_cfg, keys=["scann"])
    with pytest.raises(ValueError, match="speed must be > 0"):
        replay(path, connect_cfg, speed=0.0)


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


def test_sink_counts_bad_payloads_and_writer_errors(tmp_path) -> None:
    reports: list[tuple[str, str]] = []
    with RecordingSink(tmp_path, flush_every_s=0.1, report=lambda lvl, txt: reports.append((lvl, txt))) as sink:
        sink.submit("sapling/r/sim/odom", m.encode(m.Odometry(x=1.0)))
        sink.submit("sapling/r/sim/scan", b"junk")
        sink.submit("sapling/r/map/update", m.encode(m.GridUpdate(width=2, height=2, row0=5, data=np.zeros((1, 1),
                                                                                                           np.int8))))
        sink.submit("sapling/r/sim/odom", m.encode(m.Odometry(x=2.0)))
    c = sink.counts
    assert (c.received, c.decode_errors, c.written) == (4, 1, 2) and c.write_errors == 2  # both writers refused it
    assert any(lvl == "warn" and "bad payload on sapling/r/sim/scan" in txt for lvl, txt in reports)
    assert any(lvl == "error" and "does not fit the 2x2 grid" in txt for lvl, txt in reports)
    # The raw channel still got the odometry on both sides of the failure, in order.
    xs = [m.decode(r.data).x for r in iter_messages(sink.mcap_path, topics=["sapling/r/sim/odom"])]
    assert xs == [1.0, 2.0]
    # A second sink in the same directory (a restarted recorder) does not overwrite the first one's files.
    with RecordingSink(tmp_path) as again:
        assert again.rrd_path.name == "run.1.rrd" and again.mcap_path.name == "run.1.mcap"


def test_rerun_writer_without_forward_kinematics_still_records(tmp_path) -> None:
    model = RobotModel()
    model.fk = None
    with RerunWriter(tmp_path / "a.rrd", run_name="t", robot=model) as w:
        w.log_joint_state(m.JointState(position=np.zeros(6), velocity=np.zeros(6)))
        w.log_odom(m.Odometry(x=1.0))
    assert w.counts == {"joint_state": 1, "odom": 1}
    if RERUN is not None:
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
    with McapWriter(tmp_path / "a.mcap") as mw:
        for msg in states:
            mw.record("sapling/r/sim/joint_states", msg)
    arm = list(iter_messages(tmp_path / "a.mcap", topics=["/r/scene/arm"]))
    raw = list(iter_messages(tmp_path / "a.mcap", topics=["sapling/r/sim/joint_states"]))
    assert len(arm) == 1 + len(moves) and len(raw) == len(states)
    with RerunWriter(tmp_path / "a.rrd", run_name="t") as rw:
        for msg in states:
            rw.log_joint_state(msg)
    assert rw.counts == {"joint_state": len(states)}
    if RERUN is not None:
        printed = rerun_cli("rrd", "print", str(tmp_path / "a.rrd")).stdout
        assert " - /world/robot/arm " in printed and " - /arm/q " in printed
