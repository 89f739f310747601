"""A fleet explores the default world end to end: two robots in one MuJoCo world, people walking, one map."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from services.bus import free_tcp_endpoint

FLEET_FIELDS = {"robots", "robot_robot_collisions", "mover_collisions", "plan_repairs", "repair_time_median_s",
                "fresh_plan_time_median_s", "final_coverage", "t95_s", "collisions", "coordination"}


@pytest.mark.slow
def test_two_robots_explore_the_default_world_with_people_walking(tmp_path: Path) -> None:
    out = tmp_path / "explore.json"
    proc = subprocess.run([sys.executable, "-m", "services.cli", "explore", "--world", "default", "--robots", "2",
                           "--movers", "2", "--max-sim-time", "500", "--record", str(tmp_path / "run"),
                           "--json", str(out), "--endpoint", free_tcp_endpoint(), "--max-wall-time", "1500"],
                          capture_output=True, text=True, timeout=1600, check=False)
    assert out.exists(), (proc.stdout + proc.stderr)[-3000:]
    doc = json.loads(out.read_text())
    assert set(doc) >= FLEET_FIELDS
    assert [r["name"] for r in doc["robots"]] == ["robot0", "robot1"]
    assert doc["coordination"] == "fleet"
    assert all(r["distance_m"] > 3.0 and r["goals_reached"] >= 1 for r in doc["robots"]), doc["robots"]
    assert doc["robots"][0]["start"] != doc["robots"][1]["start"]
    # the run ends by itself (no deadlock), the map is shared: the fleet's coverage is the one map's
    assert not doc["done_reason"].startswith("max sim time"), doc["done_reason"]
    assert doc["final_coverage"] >= 0.9, doc["done_reason"]
    assert doc["robot_robot_collisions"] == 0 and doc["collisions"] == 0, proc.stdout[-3000:]
    assert doc["mover_collisions"] == 0
    logs = tmp_path / "run" / "logs"
    assert (logs / "controller-robot0.log").exists() and (logs / "controller-robot1.log").exists()
    sim = json.loads((tmp_path / "run" / "metrics" / "sim.json").read_text())
    assert [r["name"] for r in sim["robots"]] == ["robot0", "robot1"]
