"""python -m rrtcore.arm.bench_versus: a bad --other is refused; a tiny run against this very tree."""

from __future__ import annotations

from pathlib import Path

import pytest

from rrtcore.arm import bench_versus

ROOT = Path(__file__).resolve().parents[3]


def test_other_must_be_a_checkout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        bench_versus.main(["--other", str(tmp_path)])
    assert exc.value.code == 2
    assert f"--other {tmp_path}: no rrtcore/arm/pipeline.py there (give a checkout's root)" in capsys.readouterr().err


@pytest.mark.slow
def test_a_run_against_this_tree() -> None:
    res = bench_versus.run_versus(ROOT, ["report_task"], ["rrt_connect_joint"], [0, 1])
    jobs = res[("report_task", "rrt_connect_joint")]
    assert len(jobs["this"]) == len(jobs["other"]) == 2
    assert all(j["ok"] and j["plan"] > 0 and j["cpu"] > 0 for j in jobs["this"] + jobs["other"])
