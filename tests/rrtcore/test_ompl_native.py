"""The native OMPL peer: what it says without libompl-dev, and (where it is installed) real runs whose
paths our exact checker judges."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rrtcore import PlannerError, Problem, resolve_scene
from rrtcore.bench import ompl_native
from rrtcore.bench.ompl_native import native_unavailable, run_native
from services.cli import main

needs_native = pytest.mark.skipif(native_unavailable() is not None,
                                  reason=f"{native_unavailable()} (optional system packages)")


def test_missing_compiler_and_headers_say_what_to_install(monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(ompl_native.shutil, "which", lambda _name: None)
    monkeypatch.setattr(ompl_native.Path, "glob", lambda _self, _pattern: iter(()))
    reason = native_unavailable()
    assert reason == ("the native OMPL peer needs a C++ compiler and OMPL's C++ headers and library; install "
                      "Debian's OMPL headers and a C++ compiler: apt-get install -y libompl-dev g++")
    with pytest.raises(PlannerError, match="apt-get install -y libompl-dev g"):
        run_native(Problem.from_scene(resolve_scene("seed_2d")), "rrt_connect", seeds=range(1), step=1.0)
    assert main(["bench", "--scene", "seed_2d", "--planner", "rrt_connect", "--trials", "1", "--vs",
                 "ompl-native"]) == 2
    assert "apt-get install -y libompl-dev g++" in capsys.readouterr().err


@needs_native
@pytest.mark.parametrize("scene", ["seed_2d", "boxes_3d"])
def test_native_rrt_connect_solves_and_is_seeded(scene: str) -> None:
    problem = Problem.from_scene(resolve_scene(scene))
    a = run_native(problem, "rrt_connect", seeds=range(3, 7), step=0.2 * problem.extent)
    b = run_native(problem, "rrt_connect", seeds=range(3, 7), step=0.2 * problem.extent)
    assert [t.success for t in a] == [True] * 4
    for t, u in zip(a, b, strict=True):
        np.testing.assert_allclose(t.path[0], problem.start)
        assert np.linalg.norm(t.path[-1] - problem.goal) <= problem.goal_tolerance + 1e-9
        np.testing.assert_array_equal(t.path, u.path)  # OMPL seed = seed + 1, set before each trial
        assert 0 < t.time_s <= t.elapsed_s and t.nodes >= 2
        # validated at 0.1% of the extent: the points are valid even where a segment clips a corner
        assert problem.checker.points_free(t.path).all()


@needs_native
def test_native_optimising_planner_records_cost_curve() -> None:
    problem = Problem.from_scene(resolve_scene("seed_2d"))
    (t,) = run_native(problem, "bit_star", seeds=range(1), step=1.0, time_limit=0.3, record_cost_curve=True)
    costs = [c for _, c in t.cost_curve]
    assert t.success and costs == sorted(costs, reverse=True)
    assert costs[-1] == pytest.approx(t.path_length, rel=1e-6)


@needs_native
def test_bench_vs_ompl_native_prints_three_rows(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("ompl")
    out = tmp_path / "n.json"
    assert main(["bench", "--scene", "seed_2d", "--planner", "rrt_connect", "--trials", "3", "--vs",
                 "ompl-native", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "rrtcore rrt_connect" in table and "OMPL RRTConnect" in table and "OMPL C++ RRTConnect" in table
    assert "rrtcore / OMPL C++ =" in table
    doc = json.loads(out.read_text())
    assert doc["ompl_native"]["planner"] == "RRTConnect" and len(doc["ompl_native"]["trials"]) == 3
    assert {"clips_obstacle", "exact_valid"} <= set(doc["ompl_native"]["trials"][0])
