"""The whole runtime through `sapling up`: real processes, real Zenoh on loopback, real MuJoCo, real files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from services.bus import free_tcp_endpoint
from services.recording.mcap_writer import segment_paths
from services.recording.replay import list_channels
from sim.mapping import load_map_server

from .vandal import attack


def up(run_dir: Path, endpoint: str, *args: str, speed: str = "max") -> subprocess.Popen[str]:
    """``sapling up --scenario tour``: the runtime's own run (the main job's exploration is tested elsewhere)."""
    return subprocess.Popen([sys.executable, "-m", "services.cli", "up", "--scenario", "tour", "--speed", speed,
                             "--record", str(run_dir), "--endpoint", endpoint, *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def status(endpoint: str) -> dict | None:
    out = subprocess.run([sys.executable, "-m", "services.cli", "status", "--json", "--endpoint", endpoint],
                         capture_output=True, text=True, timeout=30, check=False)
    return json.loads(out.stdout) if out.returncode == 0 else None


def wait_all_ready(endpoint: str, timeout: float = 90.0) -> dict:
    end = time.monotonic() + timeout
    s = None
    while time.monotonic() < end:  # each status call is a round trip of a new process: the poll needs no sleep
        s = status(endpoint)
        if s and all(x["state"] == "ready" for x in s["services"]):
            return s
    raise AssertionError(f"the run never got ready: {s}")


@pytest.mark.slow
def test_tour_maps_the_default_world_and_leaves_a_recording(tmp_path: Path) -> None:
    run = tmp_path / "run"
    proc = up(run, free_tcp_endpoint(), "--max-sim-time", "400")
    out, _ = proc.communicate(timeout=400)
    assert proc.returncode == 0, out
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["done_reason"] == "scenario tour finished", out
    tour = metrics["by_service"]["tour"]
    assert tour["done_reason"].startswith("tour complete"), tour
    assert metrics["map_accuracy"] >= 0.95
    assert metrics["collisions"] == 0
    assert metrics["real_time_factor"] > 1.0  # the figure itself is a benchmark (README), not a test
    assert all(s["restarts"] == 0 for s in metrics["services"].values())
    # the map in map_server format
    grid, resolution, _origin = load_map_server(run / "map.yaml")
    assert resolution == pytest.approx(0.05) and (grid == 100).sum() > 1000 and (grid == 0).sum() > 10_000
    # the recordings open
    verify = subprocess.run(["rerun", "rrd", "verify", str(run / "run.rrd")], capture_output=True, text=True,
                            timeout=120, check=False)
    assert verify.returncode == 0, verify.stderr
    assert segment_paths(run)
    channels = {c.topic: c for c in list_channels(run)}
    assert channels["sapling/robot0/map/full"].schema_name == "foxglove.Grid"
    assert channels["sapling/robot0/sim/scan"].schema_name == "foxglove.LaserScan"
    assert channels["sapling/robot0/map/update"].schema_name == "sapling.v1.GridUpdate"
    assert all(c.encoding == "protobuf" and c.count > 0 for c in channels.values())
    for name in ("recorder", "sim", "mapper", "tour"):
        assert (run / "logs" / f"{name}.log").stat().st_size > 0


@pytest.mark.slow
def test_a_service_killed_mid_run_is_restarted_and_the_run_completes(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    run = tmp_path / "run"
    proc = up(run, endpoint, "--world", "house_small", "--max-sim-time", "60", speed="4")  # the tour takes 40 s
    try:
        s = wait_all_ready(endpoint)
        mapper = next(x for x in s["services"] if x["name"] == "mapper")
        os.kill(mapper["pid"], signal.SIGKILL)
        out, _ = proc.communicate(timeout=300)
        assert proc.returncode == 0, out
        assert "mapper exited with code -9; restarting" in out
        metrics = json.loads((run / "metrics.json").read_text())
        assert metrics["services"]["mapper"]["restarts"] == 1
        assert metrics["done_reason"] == "scenario tour finished"
        assert metrics["map_accuracy"] >= 0.9  # the restarted mapper maps from its restart on
    finally:
        proc.kill()


@pytest.mark.slow
def test_garbage_on_every_key_crashes_nothing(tmp_path: Path) -> None:
    """Random bytes, truncations and nan copies on every key, garbage queries and fake tokens: nothing restarts,
    the rejections are counted, the run completes."""
    endpoint = free_tcp_endpoint()
    proc = up(tmp_path / "run", endpoint, "--world", "house_small", "--max-sim-time", "60", speed="3")
    try:
        before = wait_all_ready(endpoint)
        sent = attack(endpoint, 5.0, at_least=51)
        assert sent["random"] > 50 and sent["nan"] > 50 and sent["truncated"] > 50 and sent["token"] > 0
        after = status(endpoint)
        assert after is not None, "the supervisor stopped answering"
        pids = {s["name"]: s["pid"] for s in before["services"]}
        for s in after["services"]:
            assert s["state"] in ("ready", "exited"), s
            assert s["restarts"] == 0 and (s["pid"] == pids[s["name"]] or s["state"] == "exited"), s
        assert sum(s["rejected"] for s in after["services"]) > 100
        assert after["foreign_tokens"] > 0
        out, _ = proc.communicate(timeout=200)
        assert proc.returncode == 0, out
    finally:
        proc.kill()


def test_bad_world_file_gets_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0]\nnegate: 0\n"
                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    out = subprocess.run([sys.executable, "-m", "services.cli", "up", "--world", str(bad), "--endpoint",
                          free_tcp_endpoint()], capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 2
    assert out.stderr.startswith("sapling up: error: --world") and str(bad) in out.stderr
    assert "Traceback" not in out.stderr
