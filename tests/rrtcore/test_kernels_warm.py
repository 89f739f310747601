"""`python -m rrtcore.kernels.warm`: every part runs through its public entry point and reports its time."""

from __future__ import annotations

from rrtcore.kernels.warm import PARTS, warm


def test_each_part_warms_and_reports_its_time() -> None:
    said: list[str] = []
    took = warm(["traversal", "exploration"], say=said.append)
    assert set(took) == {"traversal", "exploration"} and all(t >= 0.0 for t in took.values())
    assert [s.split(":")[0] for s in said] == ["traversal", "exploration"]
    assert set(PARTS) == {"planners", "exploration", "traversal", "arm"}
