"""`sapling bench`: the JSON contract, the table, sweeps, plots and clear errors — through the real CLI."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from services.cli import main

TRIAL_FIELDS = {"seed", "success", "time_s", "elapsed_s", "iterations", "nodes", "path", "path_length",
                "smoothed_path", "smoothed_length", "cost_curve", "replan_time_s", "scratch_time_s", "final_path"}
SUMMARY_FIELDS = {"success_rate", "time_median_s", "time_p90_s", "length_median", "smoothed_length_median"}


def test_bench_json_has_the_contract_fields(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "b.json"
    assert main(["bench", "--scene", "seed_2d", "--planner", "rrt", "--trials", "3", "--seed", "5",
                 "--goal-bias", "0.1", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["scene"] == "seed_2d" and doc["planner"] == "rrt"
    assert doc["params"]["goal_bias"] == 0.1
    assert [t["seed"] for t in doc["trials"]] == [5, 6, 7]
    for t in doc["trials"]:
        assert set(t) >= TRIAL_FIELDS
        assert t["success"] and t["path"][0] == [2.0, 2.0]
        assert t["smoothed_length"] <= t["path_length"] + 1e-9
    assert set(doc["summary"]) >= SUMMARY_FIELDS
    assert doc["summary"]["success_rate"] == 1.0
    table = capsys.readouterr().out
    assert "rrtcore rrt" in table and "success" in table and "100%" in table


def test_bench_optimising_planner_records_cost_curve_and_plot(tmp_path: Path) -> None:
    out, png = tmp_path / "s.json", tmp_path / "s.png"
    assert main(["bench", "--scene", "seed_2d", "--planner", "rrt_star", "--trials", "2", "--max-nodes", "600",
                 "--json", str(out), "--plot", str(png)]) == 0
    doc = json.loads(out.read_text())
    assert all(len(t["cost_curve"]) >= 1 for t in doc["trials"])
    assert all(t["nodes"] == 600 for t in doc["trials"])
    assert png.stat().st_size > 10_000


def test_bench_dynamic_reports_replan_and_scratch(tmp_path: Path) -> None:
    out = tmp_path / "d.json"
    assert main(["bench", "--scene", "seed_2d_dynamic", "--planner", "dynamic_rrt", "--trials", "4",
                 "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    for t in doc["trials"]:
        assert t["replan_time_s"] is not None and t["scratch_time_s"] is not None and t["final_path"]
        assert (t["repair_stage"] in ("edge", "waypoint", "regrowth")) == t["replan_needed"]
    stages = [t["repair_stage"] for t in doc["trials"] if t["replan_needed"]]
    assert doc["summary"]["repair_stages"] == {s: stages.count(s) / len(stages)
                                               for s in ("edge", "waypoint", "regrowth") if s in stages}


def test_bench_sweep_goal_bias(tmp_path: Path) -> None:
    out, png = tmp_path / "w.json", tmp_path / "w.png"
    assert main(["bench", "--scene", "seed_2d", "--planner", "rrt", "--trials", "2",
                 "--sweep", "goal-bias=0,0.2,0.5", "--json", str(out), "--plot", str(png)]) == 0
    doc = json.loads(out.read_text())
    assert [r["value"] for r in doc["sweep"]["results"]] == [0.0, 0.2, 0.5]
    assert doc["sweep"]["results"][1]["params"]["goal_bias"] == 0.2
    assert png.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--scene", "nope", "--planner", "rrt"], "no shipped scene of that name; shipped scenes: boxes_3d"),
        (["--scene", "seed_2d", "--planner", "rrt", "--max-nodes", "5"], "--max-nodes applies to rrt_star"),
        (["--scene", "seed_2d", "--planner", "rrt", "--goal-bias", "2"], r"goal_bias must be a finite number in"),
        (["--scene", "seed_2d", "--planner", "dynamic_rrt"], "needs a scene with a 'dynamic' section"),
        (["--scene", "seed_2d", "--planner", "rrt", "--sweep", "speed=1,2"], "--sweep must look like"),
        (["--scene", "seed_2d", "--planner", "rrt", "--trials", "0"], "--trials must be at least 1"),
    ],
)
def test_bench_errors_are_clear(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sapling bench: error:")
    assert re.search(message, err), err


def test_bad_scene_file_error_names_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"dim": 2, "bounds": [[0, 10], [0, 10]], "start": [1, 1], "goal": [9, 9], "circles": [[5, 5, -1]]}')
    assert main(["bench", "--scene", str(bad), "--planner", "rrt"]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "circles[0]" in err and "radius must be positive" in err


def test_console_script_runs_as_a_process(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "services.cli", "bench", "--scene", "seed_2d", "--planner",
                           "rrt_connect", "--trials", "2"], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "rrtcore rrt_connect" in proc.stdout
    helptext = subprocess.run([sys.executable, "-m", "services.cli", "bench", "--help"], capture_output=True,
                              text=True, timeout=60, check=False).stdout
    for flag in ("--scene", "--planner", "--trials", "--seed", "--goal-bias", "--step", "--max-iter", "--max-nodes",
                 "--time-limit", "--json", "--plot", "--vs", "--sweep"):
        assert flag in helptext


@pytest.mark.parametrize("planner", ["rrt", "rrt_connect", "rrt_star"])
def test_the_plot_draws_the_scene_with_the_tree_for_every_planner(planner: str, tmp_path: Path) -> None:
    """rrt_connect's plot was once empty (it has no cost curve); every planner's shows its tree and path."""
    from rrtcore.bench.plot import record_tree
    from rrtcore.planners import get_planner
    from rrtcore.scene import resolve_scene

    png = tmp_path / "p.png"
    extra = ["--max-nodes", "300"] if planner == "rrt_star" else []
    assert main(["bench", "--scene", "seed_2d", "--planner", planner, "--trials", "2", "--plot", str(png),
                 *extra]) == 0
    assert png.stat().st_size > 20_000
    options = get_planner(planner).make_options(**({"max_nodes": 300} if extra else {}))
    edges, note = record_tree(resolve_scene("seed_2d"), planner, options, seed=0)
    assert edges.shape[0] >= 3 and edges.shape[1:] == (2, 2) and "edges" in note


def test_the_json_records_the_step_actually_used(tmp_path: Path) -> None:
    from rrtcore.planners.base import resolve_step
    from rrtcore.problem import Problem
    from rrtcore.scene import resolve_scene

    out = tmp_path / "s.json"
    assert main(["bench", "--scene", "seed_2d", "--planner", "rrt_connect", "--trials", "1", "--json", str(out)]) == 0
    step = json.loads(out.read_text())["params"]["step"]
    assert step == resolve_step(None, Problem.from_scene(resolve_scene("seed_2d"))) > 0


def test_a_sweep_against_ompl_runs_ompl_for_every_value(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("ompl")  # an optional peer (pip install -e ".[peers]"), not one of our modules
    out = tmp_path / "w.json"
    assert main(["bench", "--scene", "seed_2d", "--planner", "rrt", "--trials", "2", "--sweep", "goal-bias=0.05,0.5",
                 "--vs", "ompl", "--json", str(out)]) == 0
    results = json.loads(out.read_text())["sweep"]["results"]
    assert [r["ompl"]["planner"] for r in results] == ["RRT", "RRT"]
    assert all(len(r["ompl"]["trials"]) == 2 for r in results)
    assert capsys.readouterr().out.count("OMPL RRT") == 2
