"""The offline frontier detector benchmark: a recording made with the real MCAP writer, replayed through the two
detectors the service runs."""

from __future__ import annotations

import numpy as np
import pytest

from services import bench_assigner, bench_frontier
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
            w.record(keys.ground_truth, m.Pose2D(stamp_ns=stamp, x=0.5, y=2.0), wall_ns=stamp)
            w.record(keys.map, m.OccupancyGrid(stamp_ns=stamp, resolution=0.05, data=_room(32 + 2 * i)),
                     wall_ns=stamp)


def test_replay_times_every_update_of_both_modes(tmp_path, capsys) -> None:
    _record(tmp_path, maps=3)
    times, found = bench_frontier.replay_updates(tmp_path, bench_frontier.detectors(50), updates=2)
    assert {k: len(v) for k, v in times.items()} == {"global": 6, "local": 6}
    assert all(t >= 0.0 for v in times.values() for t in v)
    assert found["global"] > 0 and found["local"] > 0  # the room's open side is a frontier
    assert bench_frontier.main([str(tmp_path), "--updates", "1", "--iterations", "30"]) == 0
    out = capsys.readouterr().out
    assert "frontier detector updates (30 iterations)" in out and "global" in out and "local" in out


def test_bad_input_is_a_usage_error(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        bench_frontier.main([str(tmp_path / "missing")])
    assert exc.value.code == 2
    assert "no recording at" in capsys.readouterr().err
    _record(tmp_path, maps=1)
    with pytest.raises(SystemExit):
        bench_frontier.main([str(tmp_path), "--updates", "0"])
    assert "--updates must be >= 1, got 0" in capsys.readouterr().err


def test_the_assigner_bench_replays_either_backend(tmp_path, capsys) -> None:
    _record(tmp_path, maps=2)
    assert bench_assigner.main([str(tmp_path), "--backend", "reference"]) == 0
    assert "(backend reference)" in capsys.readouterr().out
