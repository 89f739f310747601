"""What a run survives, end to end with real processes: a stranger attacking every key, a killed recorder,
a full disk, a huge payload. Each checks that the run goes on and that nothing recorded is lost."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh
from mcap.reader import make_reader

from services.bus import BusConfig, free_tcp_endpoint
from services.recording.mcap_writer import segment_paths
from services.recording.recover import mcap_state

from .conftest import _wait_for
from .test_runtime import status, up, wait_all_ready
from .vandal import Vandal

RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def rrd_ok(path: Path) -> bool:
    """Whether ``rerun rrd verify`` accepts the file."""
    return subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, timeout=120,
                          check=False).returncode == 0


def standard_messages(run: Path) -> list[tuple[str, int]]:
    """(topic, log time [ns]) of every message of every segment, read by the standard MCAP reader."""
    out = []
    for seg in segment_paths(run):
        with open(seg, "rb") as f:
            out += [(ch.topic, msg.log_time) for _s, ch, msg in make_reader(f).iter_messages(log_time_order=False)]
    return out


@pytest.mark.slow
def test_an_attack_on_every_key_for_20_s_changes_nothing(tmp_path: Path) -> None:
    """A plain Zenoh peer sends random bytes, truncations and nan copies of real payloads on every key, garbage
    queries to every rpc endpoint and fake liveliness tokens for every service, for 20 s of an exploration:
    the exploration reaches its coverage with 0 collisions and 0 failed plans, nothing restarts, and the
    recording goes on through and after the attack."""
    endpoint = free_tcp_endpoint()
    run = tmp_path / "run"
    out = tmp_path / "explore.json"
    proc = subprocess.Popen([sys.executable, "-m", "services.cli", "explore", "--world", "default", "--speed", "2",
                             "--record", str(run), "--json", str(out), "--endpoint", endpoint,
                             "--max-wall-time", "600"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        wait_all_ready(endpoint)
        t0 = time.time_ns()
        with Vandal(endpoint) as vandal:
            during = status(endpoint)  # the supervisor answers while under attack
            vandal.wait(20.0)
        sent = vandal.sent
        t1 = time.time_ns()
        stdout, _ = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stdout[-3000:]
    assert min(sent[k] for k in ("random", "truncated", "truncated+header", "nan", "query")) > 100, sent
    assert during is not None and during["foreign_tokens"] > 0
    doc = json.loads(out.read_text())
    assert doc["final_coverage"] >= 0.95 and doc["t95_s"] is not None, doc["done_reason"]
    assert doc["collisions"] == 0 and doc["plan_failures"] == 0
    metrics = json.loads((run / "metrics.json").read_text())
    assert all(s["restarts"] == 0 for s in metrics["services"].values()), metrics["services"]
    assert sum(s["rejected"] for s in metrics["services"].values()) > 1000
    assert metrics["recording"]["state"] == "closed" and metrics["recording"]["rejected"] > 100
    times = [t for topic, t in standard_messages(run) if topic.endswith("sim/odom")]
    assert any(t0 < t < t1 for t in times) and any(t > t1 + 5e9 for t in times)  # through and after
    assert rrd_ok(run / "run.rrd")


@pytest.mark.slow
def test_a_killed_recorder_loses_at_most_a_second_and_every_segment_is_readable(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    run = tmp_path / "run"
    proc = up(run, endpoint, "--world", "house_small", "--max-sim-time", "60", speed="2")
    try:
        s = wait_all_ready(endpoint)
        recorder = next(x for x in s["services"] if x["name"] == "recorder")
        # let it record a while: a segment of 300 kB (a few seconds of the run)
        assert _wait_for(lambda: bool(segment_paths(run)) and segment_paths(run)[0].stat().st_size > 300_000, 60)
        killed_at = time.time_ns()
        os.kill(recorder["pid"], signal.SIGKILL)
        stdout, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stdout[-3000:]
    assert "recorder exited with code -9; restarting" in stdout
    segments = segment_paths(run)
    assert len(segments) >= 2 and all(mcap_state(p) == "complete" for p in segments), segments
    times = sorted(t for topic, t in standard_messages(run) if topic.endswith("sim/odom"))
    before = [t for t in times if t < killed_at]
    assert before and killed_at - before[-1] < 1.5e9  # at most about a second (the flush period) was lost
    assert any(t > killed_at for t in times)  # and the restarted recorder went on
    for rrd in sorted(run.glob("*.rrd")):
        assert rrd_ok(rrd)


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 3 MB tmpfs: a disk that fills up during a short run."""
    where = tmp_path / "disk"
    where.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(where)], capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root): {done.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


@pytest.mark.slow
def test_a_full_disk_ends_the_recording_not_the_run(small_disk: Path) -> None:
    endpoint = free_tcp_endpoint()
    run = small_disk / "run"
    proc = up(run, endpoint, "--world", "house_small", "--max-sim-time", "60", speed="3")
    stdout, _ = proc.communicate(timeout=300)
    assert proc.returncode == 3, stdout[-3000:]  # the run completed; its recording did not
    assert "scenario tour finished" in stdout
    assert "the recording is truncated: it stopped at sim time" in stdout
    assert "Traceback" not in stdout
    segments = segment_paths(run)
    assert segments and all(mcap_state(p) == "complete" for p in segments)
    assert len(standard_messages(run)) > 100
    assert rrd_ok(run / "run.rrd")


def test_an_unwritable_record_directory_is_refused_before_anything_starts(tmp_path: Path) -> None:
    target = tmp_path / "ro"
    target.mkdir()
    target.chmod(0o500)
    if os.access(target, os.W_OK):  # root writes anywhere: a path under a file cannot be created by anyone
        target = tmp_path / "a-file"
        target.write_text("x")
        target = target / "run"
    out = subprocess.run([sys.executable, "-m", "services.cli", "up", "--scenario", "tour", "--record", str(target),
                          "--endpoint", free_tcp_endpoint()], capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "--record" in out.stderr and "is not writable" in out.stderr and "Traceback" not in out.stderr
    assert "starting" not in out.stdout


@pytest.mark.slow
def test_a_50_mb_payload_is_dropped_and_the_recorder_stays_small(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    run = tmp_path / "run"
    proc = up(run, endpoint, "--world", "house_small", "--max-sim-time", "60", speed="2")
    try:
        s = wait_all_ready(endpoint)
        recorder = next(x for x in s["services"] if x["name"] == "recorder")

        def rss() -> int:
            return int(Path(f"/proc/{recorder['pid']}/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")

        before = rss()
        conf = BusConfig(robot="robot0", listen=(), connect=(endpoint,)).zenoh_config()
        conf.insert_json5("transport/link/rx/max_message_size", str(1 << 30))  # the sender's side allows it
        with zenoh.open(conf) as stranger:
            pub = stranger.declare_publisher("sapling/robot0/sim/scan",
                                             congestion_control=zenoh.CongestionControl.BLOCK)
            for _ in range(3):
                pub.put(os.urandom(50 << 20))
            for _ in range(5):
                pub.put(os.urandom(10 << 20))  # under Zenoh's limit, over the scan key's: refused unread
        grown = rss() - before
        after = status(endpoint)
        assert after is not None and all(x["restarts"] == 0 for x in after["services"])
        stdout, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stdout[-3000:]
    assert grown < 100 << 20, f"the recorder grew by {grown / 1e6:.0f} MB"
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["services"]["recorder"]["rejected"] >= 5
    sizes = []
    for seg in segment_paths(run):
        with open(seg, "rb") as f:
            sizes += [len(msg.data) for _s, ch, msg in make_reader(f).iter_messages() if ch.topic.endswith("sim/scan")]
    assert sizes and max(sizes) < 1 << 20  # only real scans were recorded
