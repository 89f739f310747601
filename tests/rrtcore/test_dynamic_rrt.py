"""Dynamic RRT's cheap repair steps: one free edge, one waypoint, two waypoints between the two trees.

The worlds are built so that only the step under test can join the trees; the paths are checked by
dense sampling against obstacles written here, not by the checker the code used.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rrtcore.collision import ObstacleChecker
from rrtcore.planners import dynamic_rrt
from rrtcore.tree import Tree

BOUNDS = np.array([[0.0, 10.0], [0.0, 10.0]])


def boxes_free(path: np.ndarray, boxes: list[tuple[float, float, float, float]]) -> bool:
    """Dense samples (1 cm) of every segment lie outside every closed box (x0, y0, x1, y1)."""
    for a, b in itertools.pairwise(path):
        t = np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b - a) / 0.01) + 2))[:, None]
        p = a + t * (b - a)
        for x0, y0, x1, y1 in boxes:
            if np.any((p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)):
                return False
    return True


def world(boxes: list[tuple[float, float, float, float]]) -> ObstacleChecker:
    arr = np.array(boxes, dtype=float)
    return ObstacleChecker(BOUNDS, arr[:, :2], arr[:, 2:])


def two_roots(a: list[float], b: list[float]) -> tuple[Tree, Tree]:
    return Tree(np.array(a, float)), Tree(np.array(b, float), tree_id=1)


def test_direct_bridge_takes_the_cheapest_free_edge() -> None:
    boxes = [(4.0, 0.0, 6.0, 6.0)]  # a wall from the floor; over it is free
    ts, tg = two_roots([1.0, 1.0], [9.0, 1.0])
    ts.add(np.array([1.0, 8.0]), 0, 7.0)
    ts.add(np.array([1.0, 9.0]), 1, 1.0)
    tg.add(np.array([9.0, 8.0]), 0, 7.0)
    path = dynamic_rrt._bridge(ts, tg, world(boxes))
    assert path is not None and boxes_free(path, boxes)
    # (1, 8) -> (9, 8) is free and cheaper than going on to (1, 9)
    np.testing.assert_allclose(path, [[1, 1], [1, 8], [9, 8], [9, 1]])
    blocked = [(4.0, 0.0, 6.0, 10.0)]  # a wall across the whole space: no edge can join
    assert dynamic_rrt._bridge(ts, tg, world(blocked)) is None


def via_paths(chk: ObstacleChecker, a: list[float], b: list[float], draws: int = 10) -> list[np.ndarray]:
    """The via bridge's paths between two single-root trees at a and b, one try per seed 0..draws-1."""
    paths = []
    for seed in range(draws):
        ts, tg = two_roots(a, b)
        assert dynamic_rrt._bridge(ts, tg, chk) is None  # no direct edge: only waypoints can join them
        path = dynamic_rrt._via_bridge(ts, tg, chk, BOUNDS, np.random.default_rng(seed))
        if path is not None:
            np.testing.assert_allclose(path[[0, -1]], [a, b])
            paths.append(path)
    return paths


def test_via_bridge_finds_one_waypoint_both_trees_see() -> None:
    boxes = [(4.5, 4.0, 5.5, 6.0)]  # the roots cannot see each other; most points above or below see both
    paths = via_paths(world(boxes), [1.0, 5.0], [9.0, 5.0])
    assert all(len(path) == 3 and boxes_free(path, boxes) for path in paths)
    assert len(paths) >= 9, f"a waypoint that sees both roots was found in only {len(paths)} of 10 draws"


def test_via_bridge_goes_through_two_waypoints_when_no_one_sees_both(monkeypatch: pytest.MonkeyPatch) -> None:
    # each root sits in a slot between the outer wall and a high inner wall: it sees a strip up to the
    # top, never past its inner wall, so no point sees both; two points over the walls do
    boxes = [(2.0, 0.0, 3.0, 8.0), (7.0, 0.0, 8.0, 8.0)]
    chk = world(boxes)
    paths = via_paths(chk, [1.0, 1.0], [9.0, 1.0])
    assert all(len(path) == 4 and boxes_free(path, boxes) for path in paths)
    assert len(paths) >= 5, f"two waypoints over the walls were found in only {len(paths)} of 10 draws"
    monkeypatch.setattr(dynamic_rrt, "VIA_PAIRS", 0)  # without the waypoint pairs: nothing
    assert via_paths(chk, [1.0, 1.0], [9.0, 1.0]) == []


def test_via_bridge_skips_large_trees(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(dynamic_rrt, "VIA_MAX_NODES", 1)
    ts, tg = two_roots([1.0, 5.0], [9.0, 5.0])
    assert dynamic_rrt._via_bridge(ts, tg, world([(4.0, 2.0, 6.0, 8.0)]), BOUNDS, np.random.default_rng(0)) is None
