"""The nearest-neighbour index against brute force, with points added and removed in any order."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rrtcore.nearest import NearestIndex
from rrtcore.tree import Tree


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), dim=st.integers(2, 4), n=st.integers(1, 900),
       removals=st.integers(0, 6))
def test_queries_match_brute_force_after_removals(seed: int, dim: int, n: int, removals: int) -> None:
    rng = np.random.default_rng(seed)
    index = NearestIndex(dim, capacity=16, min_buffer=32)  # small buffer: many rebuilds, grown arrays
    pts = rng.uniform(-5, 5, (n, dim))
    gone = np.zeros(n, bool)
    cut_points = sorted(rng.integers(0, n, removals).tolist())
    for i, p in enumerate(pts):
        index.add(p)
        while cut_points and cut_points[0] == i:  # remove a random handful of the points so far
            cut_points.pop(0)
            ids = rng.choice(i + 1, size=rng.integers(1, i + 2), replace=False)
            index.remove(ids)
            gone[ids] = True
    live = np.flatnonzero(~gone)
    for q in rng.uniform(-6, 6, (5, dim)):
        d = np.linalg.norm(pts - q, axis=1)
        i, dist = index.nearest(q)
        if live.size == 0:
            assert i == -1
            continue
        assert not gone[i] and np.isclose(dist, d[live].min()) and np.isclose(d[i], dist)
        ds = np.sort(d)
        r = float(ds[n // 2] + ds[n // 2 - 1]) / 2 if n > 1 else float(ds[0]) + 1.0  # no point on the sphere
        np.testing.assert_array_equal(np.sort(index.within(q, r)), live[d[live] <= r])
        k = min(7, live.size)
        got = index.k_nearest(q, 7)
        assert len(got) == k and not gone[got].any()
        np.testing.assert_allclose(d[got], np.sort(d[live])[:k])


def test_tree_nearest_skips_removed_subtrees() -> None:
    tree = Tree(np.zeros(2))
    a = tree.add(np.array([1.0, 0.0]), 0, 1.0)
    b = tree.add(np.array([2.0, 0.0]), a, 1.0)
    tree.add(np.array([0.0, 3.0]), 0, 3.0)
    assert tree.nearest_alive(np.array([2.1, 0.0]))[0] == b
    assert sorted(tree.remove_subtree(a)) == [a, b]
    i, dist = tree.nearest_alive(np.array([2.1, 0.0]))
    assert i == 0 and np.isclose(dist, 2.1)
    tree.remove_subtree(3)
    assert tree.nearest_alive(np.array([5.0, 5.0]))[0] == 0


def test_tree_grows_past_its_capacity_like_a_fresh_tree() -> None:
    tree = Tree(np.zeros(2), capacity=4)
    for k in range(1, 10):
        tree.add(np.array([float(k), 0.0]), k - 1, 1.0)
    assert tree.n == 10 and tree.parent.shape[0] >= 10
    np.testing.assert_array_equal(tree.parent[:10], [-1, 0, 1, 2, 3, 4, 5, 6, 7, 8])
    np.testing.assert_allclose(tree.cost[:10], np.arange(10.0))
    assert tree.alive[:10].all() and not tree.alive[10:].any()
    assert (tree.parent[10:] == -1).all() and (tree.cost[10:] == 0).all()
    np.testing.assert_array_equal(tree.path_to(9)[:, 0], np.arange(10.0))
