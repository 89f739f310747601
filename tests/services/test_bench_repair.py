"""The repair benchmark runs end to end on the default world and reports what the issue's targets need."""

from __future__ import annotations

import io

import pytest

from services import bench_repair


@pytest.mark.slow
def test_the_repair_benchmark_reports_medians_and_the_repaired_fraction() -> None:
    out = io.StringIO()
    result = bench_repair.run_trials("default", 2, seed=3, out=out)
    assert len(result["trial_records"]) == 2
    assert 0.0 <= result["repaired_fraction"] <= 1.0
    assert result["fresh_cpu_median_s"] > 0 and result["connect_cpu_median_s"] > 0
    if result["repaired_fraction"]:
        assert result["repair_cpu_median_s"] > 0 and result["ratio_cpu"] is not None
    assert '"repaired_fraction"' in out.getvalue()
