"""The arm planner process on a real bus: plans, errors that say why, and the main job's arm task."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from services.bus import BusConfig, Node, RequestError, free_tcp_endpoint
from services.bus import messages as m

from .conftest import wait_queryable

CONTRACT = {"success", "error", "planner", "retime", "plan_time_s", "timings", "task_waypoints_raw", "task_waypoints",
            "joint_waypoints", "trajectory", "duration_s", "min_clearance_m"}


@pytest.fixture(scope="module")
def arm_planner():
    """An arm planner process and a client node on a fresh loopback bus."""
    ep = free_tcp_endpoint()
    robot = "arm" + ep.rsplit(":", 1)[1]
    env_cfg = BusConfig(robot=robot, listen=("tcp/127.0.0.1:0",), connect=(ep,))
    with Node("client", BusConfig(robot=robot, listen=(ep,), connect=()), handle_signals=False) as client:
        import os

        proc = subprocess.Popen([sys.executable, "-m", "services.arm_planner"], env={**os.environ, **env_cfg.env()},
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            assert wait_queryable(client.session, client.keys.query("arm_plan"), 60), "the arm planner never came up"
            with pytest.raises(RequestError, match="bad scene"):
                client.request("arm_plan", m.ArmPlanRequest(scene="nope"), timeout_s=30)
            yield client
        finally:
            proc.terminate()
            proc.wait(10)


def ask(client: Node, **request) -> dict:
    scene = request.pop("scene", "report_task")
    if isinstance(scene, dict):
        request["scene_json"] = json.dumps(scene)
    else:
        request["scene"] = scene
    return client.request("arm_plan", m.ArmPlanRequest(**request), timeout_s=60).to_dict()


def test_a_plan_comes_back_with_the_contract_fields(arm_planner) -> None:
    doc = ask(arm_planner, scene="report_task", planner="p_rrt_star", seed=1)
    assert set(doc) >= CONTRACT and doc["success"] and doc["planner"] == "p_rrt_star"
    assert doc["duration_s"] > 0 and len(doc["trajectory"]["t"]) >= 2


def test_errors_say_what_was_wrong(arm_planner) -> None:
    with pytest.raises(RequestError, match="unknown planner 'rrt'; choose one of: p_rrt_star, p_rrt"):
        ask(arm_planner, scene="report_task", planner="rrt")
    with pytest.raises(RequestError, match=r"give a scene name or a scene document, not both"):
        arm_planner.request("arm_plan", m.ArmPlanRequest(scene="report_task", scene_json="{}"), timeout_s=20)
    with pytest.raises(RequestError, match=r"bad scene: the scene document is not JSON"):
        arm_planner.request("arm_plan", m.ArmPlanRequest(scene_json="{nope"), timeout_s=20)
    bad = {"name": "bad", "start": {"position": [0.3, -0.2, 0.55]}, "goal": {"position": [0.3, 0.2]}}
    with pytest.raises(RequestError, match=r"bad scene: .*goal\.position"):
        ask(arm_planner, scene=bad)
    far = {"name": "far", "start": {"position": [0.3, -0.2, 0.55]}, "goal": {"position": [1.5, 0.0, 0.5]}}
    with pytest.raises(RequestError, match=r"(?i)reach"):
        ask(arm_planner, scene=far)


@pytest.mark.slow
def test_the_main_job_explores_then_runs_the_arm_task(tmp_path: Path) -> None:
    """`sapling up` (the README's first command, on a small world): exploration, then the arm task."""
    run = tmp_path / "run"
    out = subprocess.run([sys.executable, "-m", "services.cli", "up", "--world", "house_small", "--speed", "max",
                          "--record", str(run), "--endpoint", free_tcp_endpoint(), "--max-wall-time", "400"],
                         capture_output=True, text=True, timeout=500, check=False)
    assert out.returncode == 0, out.stdout[-3000:]
    metrics = json.loads((run / "metrics.json").read_text())
    explore = json.loads((run / "metrics" / "explore.json").read_text())
    assert explore["arm_task"]["result"] == "done", explore["arm_task"]
    runs = json.loads((run / "metrics" / "sim.json").read_text())["arm_trajectories"]
    assert len(runs) == 1 and runs[0]["tracking_error_max_rad"] < 0.05
    assert metrics["services"]["arm_planner"]["state"] == "stopped"
    assert (run / "run.rrd").stat().st_size > 0
    # the task's obstacles were real bodies (a touch would be a counted collision) and went to the recording
    assert "placed the arm task's 1 obstacle(s) in the world" in (run / "logs" / "sim.log").read_text()
    assert metrics["collisions"] == 0
    topics = set()
    for segment in sorted(run.glob("run-*.mcap")):
        with segment.open("rb") as f:
            summary = make_reader(f).get_summary()
            topics |= {c.topic for c in summary.channels.values()} if summary else set()
    assert "sapling/robot0/sim/arm_obstacles" in topics, sorted(topics)
