"""BIT*: valid paths to the goal point, costs that only fall, determinism under a batch budget, errors."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rrtcore import OptionsError, PlannerError, Problem, plan, resolve_scene
from rrtcore.bench.optimum import visibility_optimum
from rrtcore.grid import OccupancyGridChecker


def _check_path(scene_name: str, path: np.ndarray) -> None:
    scene = resolve_scene(scene_name)
    problem = Problem.from_scene(scene)
    np.testing.assert_array_equal(path[0], scene.start)
    np.testing.assert_array_equal(path[-1], scene.goal)  # a goal state, as OMPL's BITstar
    assert problem.checker.segments_free(path[:-1], path[1:]).all()
    # and by dense sampling, with the reference checker's point test
    for a, b in itertools.pairwise(path):
        t = np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / 0.02) + 2))[:, None]
        assert problem.checker.points_free(a + t * (b - a)).all()


@pytest.mark.parametrize("scene", ["seed_2d", "seed_3d", "boxes_3d", "maze_2d"])
def test_bit_star_solves_with_valid_paths(scene: str) -> None:
    r = plan(Problem.from_scene(resolve_scene(scene)), "bit_star", rng=3, max_batches=40, time_limit=None)
    assert r.success, r.message
    _check_path(scene, r.path)
    costs = [c for _, c in r.cost_curve]
    assert costs and all(b < a for a, b in itertools.pairwise(costs))
    assert costs[-1] == pytest.approx(r.path_length, rel=1e-9)
    times = [t for t, _ in r.cost_curve]
    assert times == sorted(times) and r.time_to_first_s == times[0] <= r.elapsed_s
    assert r.extra["batches"] == 40 and "batch budget of 40" in r.message


def test_bit_star_converges_toward_the_optimum() -> None:
    """More batches, lower cost; 60 batches (6,000 samples) come within 0.5% of the exact optimum to the
    goal point (the visibility graph's, plus the goal tolerance it subtracts; 0.28-0.33% on seeds 1-3)."""
    scene = resolve_scene("seed_2d")
    problem = Problem.from_scene(scene)
    few = plan(problem, "bit_star", rng=1, max_batches=5, time_limit=None)
    many = plan(problem, "bit_star", rng=1, max_batches=60, time_limit=None)
    optimum = visibility_optimum(scene) + scene.goal_tolerance
    assert optimum <= many.path_length <= few.path_length
    assert many.path_length <= optimum * 1.005


def test_bit_star_same_seed_same_path() -> None:
    problem = Problem.from_scene(resolve_scene("boxes_3d"))
    a = plan(problem, "bit_star", rng=4, max_batches=15, time_limit=None)
    b = plan(problem, "bit_star", rng=4, max_batches=15, time_limit=None)
    c = plan(problem, "bit_star", rng=5, max_batches=15, time_limit=None)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.path.shape != c.path.shape or not np.array_equal(a.path, c.path)


def test_bit_star_time_budget() -> None:
    r = plan(Problem.from_scene(resolve_scene("seed_2d")), "bit_star", rng=0, time_limit=0.2)
    assert r.success and "time limit of 0.2 s" in r.message and 0.2 <= r.elapsed_s < 1.0


def test_bit_star_options_and_problem_errors() -> None:
    with pytest.raises(OptionsError, match="bit_star needs a budget: set time_limit or max_batches"):
        plan(Problem.from_scene(resolve_scene("seed_2d")), "bit_star", time_limit=None)
    with pytest.raises(OptionsError, match="batch_size must be a positive integer, got 0"):
        plan(Problem.from_scene(resolve_scene("seed_2d")), "bit_star", batch_size=0)
    with pytest.raises(OptionsError, match=r"bit_star has no option.* step"):
        plan(Problem.from_scene(resolve_scene("seed_2d")), "bit_star", step=1.0)
    grid = OccupancyGridChecker(np.zeros((20, 20), dtype=np.int8), 0.1, (0.0, 0.0))
    problem = Problem(grid, np.array([[0.0, 2.0], [0.0, 2.0]]), np.array([0.2, 0.2]), np.array([1.8, 1.8]))
    with pytest.raises(PlannerError, match="bit_star cannot run this problem: the compiled planners need an "
                                           "ObstacleChecker"):
        plan(problem, "bit_star", rng=0)
