"""Arc length along a polyline: known values, clamping, and the batched form against the scalar one."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rrtcore.polyline import arc_lengths, point_at, points_at

L_PATH = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [3.0, 4.0], [0.0, 0.0]])  # a repeated vertex


def test_arc_lengths_and_points_on_a_known_path() -> None:
    cum = arc_lengths(L_PATH)
    np.testing.assert_allclose(cum, [0.0, 3.0, 7.0, 7.0, 12.0])
    assert point_at(L_PATH, cum, 1.5)[0] == 0
    np.testing.assert_allclose(point_at(L_PATH, cum, 1.5)[1], [1.5, 0.0])
    i, q = point_at(L_PATH, cum, 5.0)
    assert i == 1 and np.allclose(q, [3.0, 2.0])
    i, q = point_at(L_PATH, cum, 9.5)  # on the last leg, past the zero-length one
    assert i == 3 and np.allclose(q, [1.5, 2.0])


def test_point_at_clamps_to_the_ends() -> None:
    cum = arc_lengths(L_PATH)
    np.testing.assert_array_equal(point_at(L_PATH, cum, -2.0)[1], L_PATH[0])
    np.testing.assert_array_equal(point_at(L_PATH, cum, 99.0)[1], L_PATH[-1])
    one = np.array([[1.0, 2.0]])
    i, q = point_at(one, arc_lengths(one), 0.7)
    assert i == 0 and np.array_equal(q, one[0]) and q is not one[0]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(2, 12), dim=st.integers(2, 3))
def test_points_at_matches_point_at(seed: int, k: int, dim: int) -> None:
    rng = np.random.default_rng(seed)
    path = rng.uniform(-5, 5, (k, dim))
    path[rng.random(k) < 0.2] = path[0]  # some repeated vertices: zero-length legs
    cum = arc_lengths(path)
    s = np.concatenate([rng.random(20) * cum[-1], cum])  # inside the legs and exactly at the vertices
    batch = points_at(path, cum, s)
    for j, sj in enumerate(s):
        np.testing.assert_allclose(batch[j], point_at(path, cum, float(sj))[1], atol=1e-12)
