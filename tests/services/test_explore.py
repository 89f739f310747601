"""`sapling explore` end to end: every exploration process, real MuJoCo, real Zenoh on loopback."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

from services.bus import free_tcp_endpoint

FIELDS = {"world", "assigner", "planner", "seed", "done_reason", "final_coverage", "t90_s", "t95_s", "sim_time_s",
          "wall_time_s", "distance_m", "goals_assigned", "goals_reached", "goals_failed", "plan_requests",
          "plan_failures", "collisions", "coverage_curve"}


def test_explore_a_small_house(tmp_path: Path) -> None:
    out = tmp_path / "explore.json"
    proc = subprocess.run([sys.executable, "-m", "services.cli", "explore", "--world", "house_small",
                           "--max-sim-time", "400", "--record", str(tmp_path / "run"), "--json", str(out),
                           "--endpoint", free_tcp_endpoint(), "--max-wall-time", "400"],
                          capture_output=True, text=True, timeout=500, check=False)
    assert proc.returncode == 0, proc.stdout[-3000:]
    doc = json.loads(out.read_text())
    assert set(doc) >= FIELDS
    assert doc["world"] == "house_small" and doc["assigner"] == "revenue"
    # a smoke test of the whole loop; coverage targets are benchmarks (README), not assertions here
    assert doc["final_coverage"] >= 0.6, doc["done_reason"]
    assert doc["goals_reached"] >= 3
    curve = doc["coverage_curve"]
    assert all(b[0] >= a[0] for a, b in itertools.pairwise(curve))
    assert "[explore" in proc.stdout  # progress lines while it runs
