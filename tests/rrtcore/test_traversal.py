"""rrtcore.traversal: the compiled segment walk against the numpy reference (same cells, same parameters, bit for
bit), its first-flagged-cell form, the edge cases (cell boundaries, corners, zero length, the grid's edge) and the
errors for bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rrtcore.errors import OptionsError
from rrtcore.traversal import first_flagged, segment_cells, segment_cells_compiled


def assert_same(u: np.ndarray, d: np.ndarray, rows: int, cols: int, t_end: float = 1.0) -> tuple:
    t_ref, f_ref = segment_cells(u, d, rows, cols, t_end)
    t_cmp, f_cmp = segment_cells_compiled(u, d, rows, cols, t_end)
    np.testing.assert_array_equal(t_cmp, t_ref)
    np.testing.assert_array_equal(f_cmp, f_ref)
    assert f_cmp.dtype == f_ref.dtype == np.intp
    return t_ref, f_ref


def reference_first(u: np.ndarray, d: np.ndarray, flags: np.ndarray, t_end: float = 1.0) -> tuple[float, int]:
    """The first flagged cell from the reference's full list."""
    t, flat = segment_cells(u, d, flags.shape[0], flags.shape[1], t_end)
    hit = flags.reshape(-1)[flat].astype(bool)
    j = int(hit.argmax())
    return (float(t[j]), int(flat[j])) if hit[j] else (math.inf, -1)


coords = st.floats(0.0, 1.0, allow_subnormal=False)


@st.composite
def segments(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int, int, float]:
    """A grid size and a segment inside its extent: random points, or points on grid lines and corners."""
    rows, cols = draw(st.integers(1, 40)), draw(st.integers(1, 40))
    ext = np.array([cols, rows], dtype=float)
    if draw(st.booleans()):
        u = np.array([draw(coords), draw(coords)]) * ext
        w = np.array([draw(coords), draw(coords)]) * ext
    else:  # on grid lines: integer or half-integer coordinates, sometimes the same on one axis
        u = np.array([draw(st.integers(0, 2 * cols)), draw(st.integers(0, 2 * rows))]) / 2.0
        w = np.array([draw(st.integers(0, 2 * cols)), draw(st.integers(0, 2 * rows))]) / 2.0
        if draw(st.booleans()):  # along a grid line (or a segment of zero length)
            axis = draw(st.integers(0, 1))
            w[axis] = u[axis]
    t_end = 1.0 if draw(st.booleans()) else draw(st.floats(0.0, 1.0))
    return u, w - u, rows, cols, t_end


@settings(max_examples=150, deadline=None)
@given(segments())
def test_compiled_walk_equals_the_reference(case: tuple) -> None:
    u, d, rows, cols, t_end = case
    t, flat = assert_same(u, d, rows, cols, t_end)
    assert t[0] == 0.0 and np.all(np.diff(t) >= 0.0)
    assert np.all((flat >= 0) & (flat < rows * cols))


@settings(max_examples=120, deadline=None)
@given(segments(), st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.05, 0.3, 1.0]))
def test_first_flagged_equals_the_reference(case: tuple, seed: int, density: float) -> None:
    u, d, rows, cols, t_end = case
    flags = np.random.default_rng(seed).random((rows, cols)) < density
    assert first_flagged(u, d, flags, t_end) == reference_first(u, d, flags, t_end)
    assert first_flagged(u, d, flags.astype(np.uint8), t_end) == reference_first(u, d, flags, t_end)


def test_random_grids_and_long_segments() -> None:
    rng = np.random.default_rng(7)
    for _ in range(100):
        rows, cols = (int(v) for v in rng.integers(50, 400, 2))
        u = rng.uniform(0, 1, 2) * (cols, rows)
        w = rng.uniform(0, 1, 2) * (cols, rows)
        assert_same(u, w - u, rows, cols)
        flags = rng.random((rows, cols)) < 0.01
        assert first_flagged(u, w - u, flags) == reference_first(u, w - u, flags)


def test_zero_length_segment_is_its_own_cell() -> None:
    for u in ([2.5, 1.5], [2.0, 1.0], [0.0, 0.0], [4.0, 3.0]):  # inside, on a corner, the origin, the far corner
        t, flat = assert_same(np.array(u), np.zeros(2), 3, 4)
        col, row = min(math.floor(u[0]), 3), min(math.floor(u[1]), 2)
        assert t.tolist() == [0.0] and flat.tolist() == [row * 4 + col]


def test_segment_along_a_grid_line_and_through_corners() -> None:
    # along the line y = 1: the cells above it (floor rule), in order
    t, flat = assert_same(np.array([0.5, 1.0]), np.array([2.0, 0.0]), 3, 4)
    assert flat.tolist() == [4, 5, 6] and t.tolist() == [0.0, 0.25, 0.75]
    # the diagonal through corners (1, 1) and (2, 2): each corner repeats a cell (a zero-length interval)
    t, flat = assert_same(np.array([0.5, 0.5]), np.array([2.0, 2.0]), 3, 3)
    assert flat.tolist() == [0, 4, 4, 8, 8]
    # the grid's outer edge belongs to the last row / column
    _, flat = assert_same(np.array([0.0, 3.0]), np.array([4.0, 0.0]), 3, 4)
    assert flat.tolist() == [8, 9, 10, 11]
    _, flat = assert_same(np.array([4.0, 0.5]), np.array([0.0, 2.0]), 3, 4)
    assert flat.tolist() == [3, 7, 11]


def test_t_end_stops_at_the_grid_edge() -> None:
    u, d = np.array([1.5, 1.5]), np.array([10.0, 0.0])  # its end is far outside; t_end = 0.25 stops it at x = 4
    t, flat = assert_same(u, d, 3, 4, 0.25)
    assert flat.tolist() == [5, 6, 7] and t.tolist() == [0.0, 0.05, 0.15]


def test_flagged_start_and_nothing_flagged() -> None:
    flags = np.zeros((3, 4), dtype=bool)
    u, d = np.array([0.5, 0.5]), np.array([3.0, 2.0])
    assert first_flagged(u, d, flags) == (math.inf, -1)
    flags[0, 0] = True
    assert first_flagged(u, d, flags) == (0.0, 0)


@pytest.mark.parametrize(("args", "message"), [
    (([0.5, 0.5], [np.nan, 0.0], 3, 4), "u and d must be finite"),
    (([0.5, 0.5], [1.0], 3, 4), "u and d must be (x, y) pairs of numbers"),
    (([0.5, 0.5], [1.0, 0.0], 0, 4), "the grid must have rows >= 1 and cols >= 1, got 0 x 4"),
    (([0.5, 0.5], [1.0, 0.0], 3.0, 4), "rows and cols must be integers, got 3.0 and 4"),
    (([-0.5, 0.5], [1.0, 0.0], 3, 4), "the start u = (-0.5, 0.5) lies outside the 3 x 4 grid's extent [0, 4] x [0, 3]"),
    (([0.5, 0.5], [5.0, 0.0], 3, 4), "the end u + t_end d = (5.5, 0.5) lies outside the 3 x 4 grid's extent"),
    (([0.5, 0.5], [1.0, 0.0], 3, 4, -0.1), "t_end must be in [0, 1], got -0.1"),
    (([0.5, 0.5], [1.0, 0.0], 3, 4, 1.5), "t_end must be in [0, 1], got 1.5"),
])
def test_bad_input_is_refused_by_both(args: tuple, message: str) -> None:
    for fn in (segment_cells, segment_cells_compiled):
        with pytest.raises(OptionsError) as exc:
            fn(*args)
        assert message in str(exc.value) and str(exc.value).startswith(fn.__name__ + ": ")


def test_first_flagged_refuses_bad_flags_and_segments() -> None:
    with pytest.raises(OptionsError, match=r"^first_flagged: flags must be a \(rows, cols\) bool or uint8 array"):
        first_flagged([0.5, 0.5], [1.0, 0.0], np.zeros((3, 4)))
    with pytest.raises(OptionsError, match=r"^first_flagged: the end u \+ t_end d = \(4.5, 0.5\) lies outside"):
        first_flagged([0.5, 0.5], [4.0, 0.0], np.zeros((3, 4), dtype=bool))
