"""The offline cycle benchmark: a recording made with the real MCAP writer, replayed through the assigner."""

from __future__ import annotations

import numpy as np
import pytest

from services import bench_assigner
from services.bus import messages as m
from services.bus.keys import Keys
from services.recording.mcap_writer import McapSegments


def _room(known_cols: int) -> np.ndarray:
    """A 4 m x 4 m room at 0.05 m: walls around, the left ``known_cols`` columns seen free, the rest unknown."""
    g = np.full((80, 80), -1, dtype=np.int8)
    g[:, :known_cols] = 0
    g[0, :known_cols] = g[-1, :known_cols] = 100
    g[:, 0] = 100
    return g


def _record(folder, maps: int) -> None:
    keys = Keys("robot0")
    with McapSegments(folder) as w:
        for i in range(maps):
            stamp = (i + 1) * 2_000_000_000
            pose = m.Pose2D(stamp_ns=stamp, x=0.5, y=2.0)
            points = m.Points(stamp_ns=stamp, points=np.array([[1.5 + 0.1 * i, 2.0]]))
            grid = m.OccupancyGrid(stamp_ns=stamp, resolution=0.05, data=_room(32 + 2 * i))
            for key, msg in ((keys.ground_truth, pose), (keys.frontiers + "/global", points), (keys.map, grid)):
                w.record(key, msg, wall_ns=stamp)
            if i == 1:  # from here on a goal is being followed: the cycles re-decide
                goal = m.Pose2D(stamp_ns=stamp, x=1.6, y=2.0)
                w.record(keys.goal, goal, wall_ns=stamp)


def test_replay_times_each_cycle_by_kind(tmp_path, capsys) -> None:
    _record(tmp_path, maps=5)
    cycles = bench_assigner.replay_cycles(tmp_path,
                                          bench_assigner.Assigner(bench_assigner.assigner_options(
                                              "revenue", 0.3, 0.5, 15)))
    assert len(cycles["decide"]) == 2 and len(cycles["reconsider"]) == 3
    assert all(t >= 0.0 for t in cycles["decide"] + cycles["reconsider"])
    assert bench_assigner.main([str(tmp_path), "--every", "2"]) == 0
    out = capsys.readouterr().out
    assert "revenue, CPU time per cycle" in out and "decide" in out and "reconsider" in out


def test_bad_input_is_a_usage_error(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        bench_assigner.main([str(tmp_path / "missing")])
    assert exc.value.code == 2
    assert "no recording at" in capsys.readouterr().err
    _record(tmp_path, maps=1)
    with pytest.raises(SystemExit):
        bench_assigner.main([str(tmp_path), "--every", "0"])
    assert "--every must be >= 1, got 0" in capsys.readouterr().err
