"""The OMPL peer runs OMPL's planners on rrtcore problems (skipped when ompl is not installed)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

pytest.importorskip("ompl")

from rrtcore.bench.ompl_peer import OMPL_PLANNERS, OmplTrial, ompl_available, run_ompl
from rrtcore.errors import PlannerError
from rrtcore.problem import Problem
from rrtcore.scene import resolve_scene


@pytest.fixture(scope="module")
def problem() -> Problem:
    return Problem.from_scene(resolve_scene("seed_2d"))


@pytest.fixture(scope="module")
def connect_trial(problem: Problem) -> OmplTrial:
    return run_ompl(problem, "rrt_connect", seed=1, step=0.2 * problem.extent)


def test_available() -> None:
    assert ompl_available()


def test_rrt_connect_solves_seed_2d(problem: Problem, connect_trial: OmplTrial) -> None:
    tr = connect_trial
    assert tr.success and tr.exact
    assert tr.time_s is not None and 0.0 < tr.time_s <= tr.elapsed_s
    assert tr.path.ndim == 2 and tr.path.shape[1] == problem.dim and tr.path.shape[0] >= 2
    np.testing.assert_allclose(tr.path[0], problem.start)
    assert np.linalg.norm(tr.path[-1] - problem.goal) <= problem.goal_tolerance
    assert tr.path_length == pytest.approx(float(np.linalg.norm(np.diff(tr.path, axis=0), axis=1).sum()))
    assert tr.nodes >= tr.path.shape[0]
    assert tr.cost_curve == ()


def test_rrt_connect_path_states_are_free(problem: Problem, connect_trial: OmplTrial) -> None:
    """What OMPL guarantees: every path vertex is a valid state."""
    assert problem.checker.points_free(connect_trial.path).all()


# Not strict: the path of a seed depends on the platform's C++ random distributions.
def test_fine_validity_resolution_reduces_corner_clipping(problem: Problem) -> None:
    """OMPL checks motions by sampling (1% of the extent by default): some of its edges clip inflated
    corners, which the exact checker sees. A 10x finer resolution must clip no more often."""
    step = 0.2 * problem.extent

    def clipped(resolution: float | None) -> int:
        bad = 0
        for seed in range(12):
            t = run_ompl(problem, "rrt_connect", seed=seed, step=step, validity_resolution=resolution)
            bad += int(not problem.checker.segments_free(t.path[:-1], t.path[1:]).all())
        return bad

    assert clipped(0.001) <= clipped(None)


def test_same_seed_same_path(problem: Problem, connect_trial: OmplTrial) -> None:
    again = run_ompl(problem, "rrt_connect", seed=1, step=0.2 * problem.extent)
    np.testing.assert_array_equal(again.path, connect_trial.path)


def test_rrt_star_cost_curve_non_increasing(problem: Problem) -> None:
    tr = run_ompl(problem, "rrt_star", seed=1, step=0.2 * problem.extent, time_limit=1.0, record_cost_curve=True)
    assert tr.success
    assert tr.elapsed_s >= 1.0
    assert len(tr.cost_curve) >= 1
    times, costs = np.array(tr.cost_curve).T  # (n,), (n,)
    assert np.all(np.diff(times) >= 0.0)
    assert np.all(np.diff(costs) <= 0.0)
    assert tr.time_s == pytest.approx(times[0])
    assert costs[-1] == pytest.approx(tr.path_length)


def test_rrt_star_node_budget(problem: Problem) -> None:
    tr = run_ompl(problem, "rrt_star", seed=2, step=0.2 * problem.extent, time_limit=30.0, max_nodes=150)
    assert tr.nodes == 150
    assert tr.elapsed_s < 30.0


def test_unknown_planner_names_the_choices(problem: Problem) -> None:
    with pytest.raises(PlannerError) as info:
        run_ompl(problem, "prm", seed=1, step=1.0)
    for name in OMPL_PLANNERS:
        assert name in str(info.value)


def test_missing_ompl_gives_install_hint(problem: Problem, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ompl", None)  # makes `import ompl` fail
    assert not ompl_available()
    with pytest.raises(PlannerError, match=r'pip install -e "\.\[peers\]"'):
        run_ompl(problem, "rrt", seed=1, step=1.0)
