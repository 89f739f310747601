"""`sapling explore` end to end: every exploration process, real MuJoCo, real Zenoh on loopback."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from services.bus import free_tcp_endpoint

FIELDS = {"world", "assigner", "planner", "seed", "done_reason", "final_coverage", "t90_s", "t95_s", "sim_time_s",
          "wall_time_s", "distance_m", "goals_assigned", "goals_reached", "goals_failed", "plan_requests",
          "plan_failures", "collisions", "coverage_curve"}


def _sapling(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "services.cli", *args], capture_output=True, text=True,
                          timeout=timeout, check=False)


@pytest.mark.slow
def test_explore_the_default_world_swapping_the_planner_six_times(tmp_path: Path, cpu_burners) -> None:
    """The whole exploration stack, with two CPU burners beside it (a loaded machine); meanwhile the global
    planner is swapped back and forth six times and not one plan request may fail."""
    out = tmp_path / "explore.json"
    endpoint = free_tcp_endpoint()
    # the default world in real time: two to three minutes of exploring, time for six
    # swaps of 4-13 s each (a loaded machine); at least five must happen while it explores
    proc = subprocess.Popen([sys.executable, "-m", "services.cli", "explore", "--world", "default",
                             "--speed", "1", "--pace-lead", "2", "--max-sim-time", "400",
                             "--record", str(tmp_path / "run"),
                             "--json", str(out),
                             "--endpoint", endpoint, "--max-wall-time", "400"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        swaps: list[str] = []
        end = time.monotonic() + 240
        while time.monotonic() < end and len(swaps) < 6 and proc.poll() is None:
            st = _sapling("status", "--json", "--endpoint", endpoint, timeout=20)
            if st.returncode != 0 or json.loads(st.stdout)["services"][-1]["state"] != "ready":
                continue  # each status call is a new process's round trip: the poll needs no sleep
            impl = ("rrt_connect", "rrt_star")[len(swaps) % 2]
            done = _sapling("swap", "global_planner", impl, "--endpoint", endpoint, timeout=120)
            ended = "not ready" in done.stderr or "no run is listening" in done.stderr
            if done.returncode != 0 and ended and len(swaps) >= 5:
                break  # the exploration finished before a sixth swap
            assert done.returncode == 0, done.stderr
            swaps.append(done.stdout.strip())
        stdout, _ = proc.communicate(timeout=500)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert len(swaps) >= 5, (swaps, stdout[-2000:])
    assert "FATAL" not in stdout
    assert proc.returncode == 0, stdout[-3000:]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["services"]["global_planner"]["swaps"] == len(swaps)
    assert metrics["router"]["failed"] == {}
    doc = json.loads(out.read_text())
    assert doc["plan_requests"] >= 3 and doc["plan_failures"] == 0, doc["done_reason"]
    assert set(doc) >= FIELDS
    assert doc["world"] == "default" and doc["assigner"] == "revenue"
    # the swaps took effect (plan requests name no planner) and explore.json names what answered
    assert set(doc["plans_by_planner"]) == {"rrt_connect", "rrt_star"}, doc["plans_by_planner"]
    assert doc["planner"] in doc["plans_by_planner"]
    assert doc["wall_time_s"] == metrics["wall_time_s"]  # the run's one wall time
    # a smoke test of the whole loop; coverage targets are benchmarks (README), not assertions here
    assert doc["final_coverage"] >= 0.6, doc["done_reason"]
    assert doc["goals_reached"] >= 3
    assert doc["goals_seen_early"] >= 1  # a goal whose frontier the lidar saw on the way ends there
    # with --pace-lead 2 the robot drives on while a plan is made (lock-step, the default, would stop the world
    # meanwhile): the new path is joined from where it is
    assert doc["rejoins"] >= 1
    curve = doc["coverage_curve"]
    assert all(b[0] >= a[0] for a, b in itertools.pairwise(curve))
    assert "[explore" in stdout  # progress lines while it runs
