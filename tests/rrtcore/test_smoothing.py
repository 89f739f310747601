"""Shortcutting never lengthens a path and never makes it collide."""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore import Problem, greedy_shortcut, path_length, plan, random_shortcut, resolve_scene, smooth_path
from rrtcore.smoothing import farthest_first, greedy_shortcut_indices


@pytest.mark.parametrize("scene_name", ["seed_2d", "maze_2d", "cluttered_2d", "boxes_3d"])
@pytest.mark.parametrize("seed", range(4))
def test_smoothing_is_shorter_and_free(scene_name: str, seed: int) -> None:
    problem = Problem.from_scene(resolve_scene(scene_name))
    r = plan(problem, "rrt", rng=seed, step=problem.extent * 0.05)
    assert r.success
    rng = np.random.default_rng(seed)
    for out in (greedy_shortcut(r.path, problem.checker), random_shortcut(r.path, problem.checker, rng),
                smooth_path(r.path, problem.checker, rng)):
        assert path_length(out) <= r.path_length + 1e-9
        assert problem.checker.segments_free(out[:-1], out[1:]).all()
        np.testing.assert_allclose(out[0], r.path[0])
        np.testing.assert_allclose(out[-1], r.path[-1])


def test_greedy_shortcut_keeps_a_straight_free_path_to_two_points(seed_problem: Problem) -> None:
    path = np.array([[2.0, 2.0], [3.0, 2.5], [4.0, 3.0], [5.0, 3.5]])
    out = greedy_shortcut(path, seed_problem.checker)
    np.testing.assert_allclose(out, path[[0, -1]])


def test_greedy_shortcut_goes_around_an_obstacle(seed_problem: Problem) -> None:
    # around the circle at (7, 12) r 3 (+0.5): the direct segment is blocked
    path = np.array([[2.0, 12.0], [2.0, 17.0], [7.0, 17.0], [12.0, 17.0], [12.0, 12.0]])
    assert not seed_problem.checker.segment_free(path[0], path[-1])
    out = greedy_shortcut(path, seed_problem.checker)
    assert len(out) >= 3 and path_length(out) <= path_length(path)
    assert seed_problem.checker.segments_free(out[:-1], out[1:]).all()


def _naive_keep(joins: np.ndarray) -> list[int]:
    """The greedy shortcut written out: from each kept point, scan every later point, keep the last joined."""
    n, keep, i = joins.shape[0], [0], 0
    while i < n - 1:
        later = [j for j in range(i + 2, n) if joins[i, j]]
        i = later[-1] if later else i + 1
        keep.append(i)
    return keep


def test_greedy_shortcut_indices_keep_the_farthest_joined_point() -> None:
    rng = np.random.default_rng(4)
    for n in (1, 2, 3, 8, 30):
        joins = rng.random((n, n)) < 0.3
        tried: list[tuple[int, int]] = []

        def one(i: int, j: int, joins: np.ndarray = joins, tried: list[tuple[int, int]] = tried) -> bool:
            tried.append((i, j))
            return bool(joins[i, j])

        keep = greedy_shortcut_indices(n, farthest_first(one))
        assert keep == _naive_keep(joins) and keep[0] == 0 and keep[-1] == n - 1
        # one at a time, farthest first, stopping at the first joined one
        for i in {i for i, _ in tried}:
            js = [j for k, j in tried if k == i]
            assert js == sorted(js, reverse=True) and all(not joins[i, j] for j in js[:-1])


def test_farthest_first_tries_nothing_after_its_deadline() -> None:
    calls = []
    keep = greedy_shortcut_indices(6, farthest_first(lambda i, j: calls.append((i, j)) or True, deadline=0.0))
    assert keep == [0, 1, 2, 3, 4, 5] and calls == []
