"""The end-of-run verdict and summary of `sapling up`, and the progress line, from a run's files and messages."""

from __future__ import annotations

import io
import json
from pathlib import Path

from services.bus import messages as m
from services.explorer import run_failure
from services.supervisor.progress import RunProgress, run_verdict, summary_lines


def _write(run: Path, name: str, doc: dict) -> None:
    path = run / "metrics" / f"{name}.json" if name != "metrics" else run / "metrics.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc))


def test_the_scenario_fails_when_the_time_runs_out_or_the_arm_task_fails() -> None:
    assert run_failure("exploration done: nothing reachable of use is left", 0.97, 1.0, "done (tracking ...)") == ""
    assert run_failure("coverage 0.950 reached the target 0.95", 0.95, 0.95, None) == ""
    why = run_failure("max sim time 600 s reached", 0.92, 1.0, "failed: the sim time ran out in state start")
    assert "max sim time 600 s reached before exploration was done (coverage 0.920)" in why
    assert "the arm task failed: the sim time ran out in state start" in why
    assert run_failure("max sim time 600 s reached", 0.96, 0.95, None) == ""  # the target was met first


def test_verdict_and_summary_from_the_run_files(tmp_path: Path) -> None:
    assert run_verdict(tmp_path) == (True, "")  # a launch file without a scenario's figures: nothing to judge
    _write(tmp_path, "explore", {"outcome": "failed", "failure": "max sim time 60 s reached before exploration was "
                                 "done (coverage 0.610)", "final_coverage": 0.61, "t95_s": None, "distance_m": 12.5,
                                 "goals_reached": 4, "goals_assigned": 6, "plan_requests": 7, "plan_failures": 0,
                                 "arm_task": {"result": "failed: the sim time ran out in state start"}})
    _write(tmp_path, "metrics", {"collisions": 0, "sim_time_s": 60.0, "real_time_factor": 5.0,
                                 "services": {"mapper": {"restarts": 1}, "sim": {"restarts": 0}},
                                 "recording": {"state": "truncated", "last_written_sim_s": 41.5,
                                               "reason": "the disk is nearly full"}})
    ok, why = run_verdict(tmp_path)
    assert not ok and why.startswith("max sim time 60 s reached")
    text = "\n".join(summary_lines(tmp_path))
    for expected in ("coverage", "0.610", "not reached", "12.5 m", "4 of 6", "7 / 0", "failed: the sim time ran out",
                     "collisions  ", "mapper 1", "truncated at sim time 41.5 s (the disk is nearly full)"):
        assert expected in text, (expected, text)


def test_the_progress_line_says_where_the_run_is() -> None:
    out = io.StringIO()
    progress = RunProgress("robot0", "tcp/127.0.0.1:1", out=out)
    assert progress.line().endswith("starting")
    progress._on_clock(m.Clock(stamp_ns=12_300_000_000))
    progress._on_collision(m.Collision(count=1))
    progress._on_progress(m.Progress(phase="exploring", coverage=0.42, goals_reached=3, goals_assigned=5,
                                     plan_failures=0, detail="goal (1.00, 2.00)"))
    line = progress.line()
    assert "sim   12.3 s" in line and "exploring" in line and "coverage 42.0%" in line and "goals 3/5" in line
    assert "collisions 1" in line and "goal (1.00, 2.00)" in line
    progress._show()
    assert out.getvalue().endswith(line + "\n")  # not a terminal: plain lines
