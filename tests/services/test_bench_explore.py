"""`python -m services.bench_explore --merge`: benches of other seeds are tabled together."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.bench_explore import main


def _run(world: str, assigner: str, seed: int, t95: float) -> dict:
    return {"world": world, "assigner": assigner, "seed": seed, "final_coverage": 0.98, "t90_s": t95 - 10,
            "t95_s": t95, "sim_time_s": t95 + 20, "wall_time_s": 30.0, "distance_m": 40.0, "goals_reached": 15,
            "plan_failures": 0, "collisions": 0, "coverage_curve": [[0.0, 0.1], [t95, 0.95], [t95 + 20, 0.98]]}


def _summary(path: Path, runs: list[dict]) -> Path:
    path.write_text(json.dumps({"runs": runs, "rows": []}))
    return path


def test_merge_tables_the_runs_of_two_benches_together(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a = _summary(tmp_path / "a.json", [_run("default", "revenue", 0, 100), _run("default", "nearest", 0, 130)])
    b = _summary(tmp_path / "b.json", [_run("default", "revenue", 1, 110), _run("default", "nearest", 1, 150)])
    assert main(["--merge", str(a), str(b), "--out", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert "median 105 s vs 140 s" in out and "25% less sim time than nearest" in out
    merged = json.loads((tmp_path / "m" / "summary.json").read_text())
    assert len(merged["runs"]) == 4 and {r["runs"] for r in merged["rows"]} == {2}
    assert (tmp_path / "m" / "coverage.png").stat().st_size > 0


def test_merge_refuses_a_run_that_is_in_two_benches(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a = _summary(tmp_path / "a.json", [_run("default", "revenue", 0, 100)])
    b = _summary(tmp_path / "b.json", [_run("default", "revenue", 0, 120)])
    assert main(["--merge", str(a), str(b), "--out", str(tmp_path / "m")]) == 2
    assert "seed 0 is in more than one summary" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{not json")
    assert main(["--merge", str(tmp_path / "bad.json"), "--out", str(tmp_path / "m")]) == 2
    assert "cannot read the runs of" in capsys.readouterr().err
