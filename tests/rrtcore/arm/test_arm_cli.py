"""``sapling arm-plan``: exit codes, the JSON contract, one-line errors for bad scenes, the plot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import rrtcore.arm.cli as cli_module
from services.cli import main

CONTRACT = {"success", "error", "planner", "retime", "plan_time_s", "timings", "task_waypoints_raw",
            "task_waypoints", "joint_waypoints", "trajectory", "duration_s", "min_clearance_m"}


def test_every_name_in_all_imports() -> None:
    for name in cli_module.__all__:
        assert hasattr(cli_module, name), name


def test_plans_report_task_and_writes_the_contract(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plan.json"
    png = tmp_path / "plot.png"
    assert main(["arm-plan", "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "arm-plan report_task: p_rrt_star + toppra, seed 0: planned" in text
    assert "plan time" in text and "raw ->" in text and "min clearance" in text
    doc = json.loads(out.read_text())
    assert set(doc) == CONTRACT and doc["success"] is True
    assert set(doc["trajectory"]) == {"t", "q", "qd", "qdd"}
    assert set(doc["timings"]) == {"ik_s", "search_s", "smooth_s", "retime_s"}
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_shipped_scene_by_name_with_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plan.json"
    assert main(["arm-plan", "--scene", "report_task", "--planner", "rrt_connect_joint", "--retime", "lspb",
                 "--seed", "3", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["planner"] == "rrt_connect_joint" and doc["retime"] == "lspb"
    assert "orientation NOT held" in capsys.readouterr().out


def test_bad_scene_is_exit_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "b", "start": {"q": [0] * 6}, "goal": {"position": [0.3, 0.0]}}))
    assert main(["arm-plan", "--scene", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{bad}: goal.position: must be a list of 3 finite numbers" in err
    assert main(["arm-plan", "--scene", "no_such_scene"]) == 2
    assert "shipped scenes: cluttered, report_task" in capsys.readouterr().err


def test_planning_failure_is_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    far = tmp_path / "far.json"
    far.write_text(json.dumps({"name": "far", "start": {"position": [0.3, -0.2, 0.55]},
                               "goal": {"position": [0.9, 0.0, 0.5]}}))
    out = tmp_path / "far_plan.json"
    assert main(["arm-plan", "--scene", str(far), "--json", str(out)]) == 1
    assert "FAILED: goal unreachable" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert set(doc) == CONTRACT and doc["success"] is False and doc["trajectory"] is None
