"""OccupancyGridChecker: exact cell traversal, inflation, unknown cells, bounds, batching, errors, rasterize.

The oracles here are independent of rrtcore.grid: cells are located by flooring sampled points, cell boxes
are intersected with segments by a slab test written below, and inflation is brute force over cell pairs.
Which cells a segment crosses is observed through the public API only: a probe grid with exactly one
occupied cell reports a hit exactly when the segment's traversal contains that cell.
"""

from __future__ import annotations

import math
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rrtcore.grid as grid_module
from rrtcore.collision import CollisionChecker, ObstacleChecker
from rrtcore.errors import OptionsError
from rrtcore.grid import OccupancyGridChecker, rasterize

N_FINE = 20000  # samples per segment of the brute-force supercover
TOL = 1e-9  # [cells] slack of the touch test


# -- independent helpers ---------------------------------------------------------------------------------
def cell_boxes(rows: int, cols: int, res: float, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols, 2) lower and upper corners (x, y) [m] of every cell."""
    c, r = np.meshgrid(np.arange(cols), np.arange(rows))
    lo = np.stack([origin[0] + c * res, origin[1] + r * res], axis=2)
    return lo, lo + res


def slab(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval [t_in, t_out] of the closed segment a->b inside each closed box lo/hi (..., 2).

    Returns (t_in, t_out) arrays of the boxes' shape; t_in > t_out where the segment misses the box.
    Zero direction components are handled by an explicit membership test (no huge-number trick).
    """
    t_in = np.zeros(lo.shape[:-1])
    t_out = np.ones(lo.shape[:-1])
    for k in range(2):
        d = b[k] - a[k]
        if d == 0.0:
            miss = (a[k] < lo[..., k]) | (a[k] > hi[..., k])
            t_in = np.where(miss, np.inf, t_in)
            continue
        with np.errstate(over="ignore"):
            t1, t2 = (lo[..., k] - a[k]) / d, (hi[..., k] - a[k]) / d
        t_in = np.maximum(t_in, np.minimum(t1, t2))
        t_out = np.minimum(t_out, np.maximum(t1, t2))
    return t_in, t_out


def sampled_cells(a: np.ndarray, b: np.ndarray, res: float, origin: np.ndarray, rows: int, cols: int,
                  n: int = N_FINE) -> set[tuple[int, int]]:
    """(row, col) of the cells holding n + 1 evenly spaced points of the closed segment (floor rule)."""
    ts = np.linspace(0.0, 1.0, n + 1)[:, None]
    pts = a + ts * (b - a)
    pts[0], pts[-1] = a, b  # exactly (a + 1 * (b - a) may differ from b by an ulp)
    u = (pts - origin) / res
    inside = (u[:, 0] >= 0) & (u[:, 0] <= cols) & (u[:, 1] >= 0) & (u[:, 1] <= rows)
    col = np.minimum(np.floor(u[inside, 0]).astype(int), cols - 1)
    row = np.minimum(np.floor(u[inside, 1]).astype(int), rows - 1)
    return set(zip(row.tolist(), col.tolist(), strict=True))


def brute_blocked(g: np.ndarray, res: float, radius: float, unknown_is_free: bool, threshold: int) -> np.ndarray:
    """Blocked cells by definition: occupied, unknown (unless free), or centre within radius of an occupied centre."""
    occ = g >= threshold
    blocked = occ.copy()
    if not unknown_is_free:
        blocked |= g == -1
    rr, cc = np.nonzero(occ)
    if rr.size:
        r, c = np.mgrid[0:g.shape[0], 0:g.shape[1]]
        for orow, ocol in zip(rr, cc, strict=True):
            dist = np.sqrt(((r - orow) * res) ** 2 + ((c - ocol) * res) ** 2)
            blocked |= dist <= radius * (1 + 1e-9)
    return blocked


def traversal(rows: int, cols: int, res: float, origin: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(n, rows, cols) cells each segment passes through, observed with one-occupied-cell probe grids.

    Also asserts that the one-segment and batched methods agree on every probe.
    """
    out = np.zeros((A.shape[0], rows, cols), dtype=bool)
    for r in range(rows):
        for c in range(cols):
            g = np.zeros((rows, cols), dtype=np.int8)
            g[r, c] = 100
            probe = OccupancyGridChecker(g, res, origin)
            batched = probe.segments_first_hit(A, B)
            single = np.array([probe.segment_first_hit(a, b) for a, b in zip(A, B, strict=True)])
            np.testing.assert_array_equal(single, batched)
            out[:, r, c] = batched <= 1.0
    return out


# -- strategies ------------------------------------------------------------------------------------------
resolutions = st.one_of(st.sampled_from([0.05, 0.1, 0.25, 1.0]), st.floats(0.01, 2.0))
origins = st.tuples(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0)).map(np.array)
# no subnormal fractions: forcing the numpy one-segment path (see below) on a 1e-312 m segment overflows 1/d
# harmlessly (t = inf, filtered) but warns; the real dispatch never sends such a segment to numpy.
unit = st.floats(0.0, 1.0, allow_subnormal=False)


@st.composite
def grid_and_segments(draw: st.DrawFn, max_side: int = 6, max_segments: int = 4,
                      overshoot: float = 0.0) -> tuple[int, int, float, np.ndarray, np.ndarray, np.ndarray]:
    """A grid shape, resolution and origin, and segments with end points inside the grid
    (b up to ``overshoot`` extents beyond it)."""
    rows, cols = draw(st.integers(1, max_side)), draw(st.integers(1, max_side))
    res, origin = draw(resolutions), draw(origins)
    ext = np.array([cols * res, rows * res])
    n = draw(st.integers(1, max_segments))
    ends = st.floats(-overshoot, 1.0 + overshoot, allow_subnormal=False)
    A = np.array([[draw(unit), draw(unit)] for _ in range(n)]) * ext + origin
    B = np.array([[draw(ends), draw(ends)] for _ in range(n)]) * ext + origin
    # keep the end points strictly inside where the fractions say so (rounding of origin + f * ext)
    lo, hi = origin, origin + ext
    A = np.clip(A, lo, hi)
    if overshoot == 0.0:
        B = np.clip(B, lo, hi)
    return rows, cols, res, origin, A, B


@st.composite
def occupancy(draw: st.DrawFn, rows: int, cols: int) -> np.ndarray:
    values = st.sampled_from([-1, 0, 0, 0, 10, 49, 50, 51, 100, 100])
    return np.array([[draw(values) for _ in range(cols)] for _ in range(rows)], dtype=np.int8)


# -- exact traversal -----------------------------------------------------------------------------------------
@settings(max_examples=150, deadline=None)
@given(grid_and_segments())
def test_traversal_is_the_supercover(case: tuple) -> None:
    """Fine-sampled cells are a subset of the traversal; every traversed cell is touched by the segment;
    every cell the segment spends more than a sample spacing in is traversed."""
    rows, cols, res, origin, A, B = case
    crossed = traversal(rows, cols, res, origin, A, B)
    lo, hi = cell_boxes(rows, cols, res, origin)
    tol = TOL * res
    for i, (a, b) in enumerate(zip(A, B, strict=True)):
        exact = {(int(r), int(c)) for r, c in np.argwhere(crossed[i])}
        sampled = sampled_cells(a, b, res, origin, rows, cols)
        assert sampled <= exact, f"a={a.tolist()} b={b.tolist()}: sampled cells {sorted(sampled - exact)} missed"
        t_in, t_out = slab(a, b, lo - tol, hi + tol)
        touched = t_in <= t_out
        for r, c in exact:
            assert touched[r, c], f"a={a.tolist()} b={b.tolist()}: cell {(r, c)} reported but not touched"
        # the converse, up to slivers: a cell whose interior is crossed over more than 3 sample spacings
        # has samples inside (the interior: a point on a cell's lower/left edge belongs to the neighbour)
        t_in0, t_out0 = slab(a, b, lo + tol, hi - tol)
        long_ = np.argwhere(t_out0 - t_in0 > 3.0 / N_FINE)
        for r, c in long_:
            assert (int(r), int(c)) in exact, f"a={a.tolist()} b={b.tolist()}: cell {(r, c)} crossed, not reported"


def _grid_1m(rows: int, cols: int, blocked: list[tuple[int, int]]) -> OccupancyGridChecker:
    g = np.zeros((rows, cols), dtype=np.int8)
    for r, c in blocked:
        g[r, c] = 100
    return OccupancyGridChecker(g, 1.0, (0.0, 0.0))


def hits(chk: OccupancyGridChecker, a: list[float], b: list[float]) -> tuple[float, float]:
    """(one-segment, batched) first hit; they must agree."""
    av, bv = np.array(a, float), np.array(b, float)
    one, batch = chk.segment_first_hit(av, bv), float(chk.segments_first_hit(av[None], bv[None])[0])
    assert one == batch or (math.isnan(one) and math.isnan(batch)), (one, batch)
    return one, batch


@pytest.mark.parametrize(("blocked", "a", "b", "expected"), [
    # along the grid line y = 1: under the floor rule the line belongs to row 1
    ([(0, 1)], [0.5, 1.0], [2.5, 1.0], math.inf),
    ([(1, 1)], [0.5, 1.0], [2.5, 1.0], 0.25),
    ([(1, 1)], [2.5, 1.0], [0.5, 1.0], 0.25),
    # along the right outer edge x = 3: it belongs to the last column
    ([(1, 2)], [3.0, 0.5], [3.0, 2.5], 0.25),
    # a (+, +) diagonal through the corner (1, 1) does not touch the two cells meeting there diagonally
    ([(0, 1), (1, 0)], [0.5, 0.5], [1.5, 1.5], math.inf),
    ([(1, 1)], [0.5, 0.5], [1.5, 1.5], 0.5),
    # a (+, -) diagonal through the corners (1, 2) and (2, 1): the corner points belong to the cells
    # (row 2, col 1) and (row 1, col 2) by the floor rule, so these count as touched
    ([(2, 1)], [0.5, 2.5], [2.5, 0.5], 0.25),
    ([(1, 2)], [0.5, 2.5], [2.5, 0.5], 0.75),
    ([(0, 1), (1, 0)], [0.5, 2.5], [2.5, 0.5], math.inf),
    # axis-parallel through cell interiors
    ([(1, 2)], [0.5, 1.5], [2.5, 1.5], 0.75),
    ([(1, 2)], [2.5, 1.5], [0.5, 1.5], 0.0),
    ([(2, 1)], [1.5, 0.5], [1.5, 2.9], 1.5 / 2.4),
    # ending exactly on the boundary of a blocked cell: the end point is in it (floor rule)
    ([(1, 2)], [0.5, 1.5], [2.0, 1.5], 1.0),
    ([(1, 0)], [2.5, 1.5], [1.0, 1.5], math.inf),  # ends on x = 1, which belongs to column 1
    # starting on the lower boundary of a blocked cell, moving away: the start point is in it
    ([(1, 1)], [1.0, 1.5], [0.2, 1.5], 0.0),
    # zero-length segments
    ([(1, 1)], [1.5, 1.5], [1.5, 1.5], 0.0),
    ([(1, 1)], [0.5, 1.5], [0.5, 1.5], math.inf),
])
def test_lattice_cases(blocked: list[tuple[int, int]], a: list[float], b: list[float], expected: float) -> None:
    chk = _grid_1m(3, 3, blocked)
    for t in hits(chk, a, b):
        assert t == pytest.approx(expected, abs=1e-12) if math.isfinite(expected) else t == expected


# -- first hit ------------------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(grid_and_segments(max_side=8, max_segments=5, overshoot=0.6), st.data())
def test_first_hit_enters_a_blocked_cell(case: tuple, data: st.DataObject) -> None:
    """First hit = entry into the first blocked cell the segment crosses (or where it leaves the grid),
    bracketed by two slab oracles; the point there lies on a blocked cell's boundary (or the grid's edge);
    the segment is free before it."""
    rows, cols, res, origin, A, B = case
    g = data.draw(occupancy(rows, cols))
    unknown_is_free = data.draw(st.booleans())
    chk = OccupancyGridChecker(g, res, origin, unknown_is_free=unknown_is_free)
    blocked = brute_blocked(g, res, 0.0, unknown_is_free, 50)
    lo, hi = cell_boxes(rows, cols, res, origin)
    glo, ghi = origin, origin + np.array([cols, rows]) * res
    tol = TOL * res
    got = chk.segments_first_hit(A, B)
    for a, b, t in zip(A, B, got, strict=True):
        assert t == chk.segment_first_hit(a, b)
        # the first blocked cell by the slab test, counting (upper bound) only cells whose interior is
        # crossed over > 1e-9, (lower bound) every cell touched within tol
        t_in, t_out = slab(a, b, lo + tol, hi - tol)
        upper = np.where(blocked & (t_out - t_in > 1e-9), t_in, np.inf).min()
        t_in_t, t_out_t = slab(a, b, lo - tol, hi + tol)
        lower = np.where(blocked & (t_in_t <= t_out_t), t_in_t, np.inf).min()
        # leaving the grid: where it leaves the closed grid (upper bound); by the floor rule a point on the
        # grid's upper edge is already off it, so the lower bound is where it leaves the grid shrunk by tol
        # (0 when it starts within tol of an edge)
        if not (np.all(b >= glo) and np.all(b <= ghi)):
            _, e_out = slab(a, b, glo[None], ghi[None])
            upper = min(upper, e_out[0])
        inner_lo, inner_hi = glo + tol, ghi - tol
        if not (np.all(a > inner_lo) and np.all(a < inner_hi)):
            lower = 0.0
        elif not (np.all(b > inner_lo) and np.all(b < inner_hi)):
            _, s_out = slab(a, b, inner_lo[None], inner_hi[None])
            lower = min(lower, s_out[0])
        assert lower - 1e-9 <= t <= upper + 1e-9 or (math.isinf(upper) and math.isinf(t)), (a, b, t, lower, upper)
        if math.isinf(t):
            continue
        p = a + t * (b - a)
        if t > 0.0:
            u = (p - origin) / res
            on_line = np.min(np.abs(u - np.round(u))) <= 1e-7
            assert on_line, f"first hit at t={t}, p={p.tolist()} is not on a cell boundary"
            near_blocked = blocked & np.all((p >= lo - 1e-7 * res) & (p <= hi + 1e-7 * res), axis=2)
            at_edge = np.any(np.abs(p - glo) <= 1e-7 * res) or np.any(np.abs(p - ghi) <= 1e-7 * res)
            assert near_blocked.any() or at_edge
        ts = np.linspace(0.0, 1.0, 4001)
        before = ts[ts < t - 1e-7]
        pts = a + before[:, None] * (b - a)
        # a point on a cell boundary belongs to a cell by the floor rule, while the traversal counts only cells
        # whose interior the segment crosses: a segment through a corner (or along an edge) of a blocked cell
        # touches it without entering; those boundary points are not checked
        u = (pts - origin) / res
        pts = pts[np.all(np.abs(u - np.round(u)) > 1e-7, axis=1)]
        if before.size:
            assert chk.points_free(pts).all()
            assert chk.segment_free(a, a + (t - 1e-7) * (b - a)) or t - 1e-7 <= 0.0


def test_segment_starting_in_blocked_cell_or_outside_hits_at_zero() -> None:
    chk = _grid_1m(3, 3, [(1, 1)])
    assert hits(chk, [1.5, 1.5], [2.9, 2.9]) == (0.0, 0.0)
    assert hits(chk, [-0.1, 0.5], [0.5, 0.5]) == (0.0, 0.0)
    assert hits(chk, [0.5, 3.0 + 1e-9], [0.5, 0.5]) == (0.0, 0.0)
    assert hits(chk, [math.nan, 0.5], [0.5, 0.5]) == (0.0, 0.0)
    assert hits(chk, [0.5, 0.5], [math.inf, 0.5]) == (0.0, 0.0)
    t, _ = hits(chk, [0.5, 0.5], [1.7e308, 0.5])  # far away: leaves the grid at once
    assert 0.0 < t < 1e-300
    fine = OccupancyGridChecker(np.zeros((3, 3), dtype=np.int8), 0.05, (0.0, 0.0))
    assert hits(fine, [0.05, 0.05], [1.7e308, 0.05]) == (0.0, 0.0)  # grid units overflow: treated as not free


def test_segment_leaving_the_grid() -> None:
    chk = _grid_1m(3, 3, [])
    assert hits(chk, [0.5, 0.5], [4.5, 0.5]) == (0.625, 0.625)  # leaves through x = 3 at t = 2.5 / 4
    assert hits(chk, [2.5, 2.5], [2.5, -1.5]) == (0.625, 0.625)  # leaves through y = 0
    assert hits(chk, [0.5, 0.5], [3.0, 3.0])[0] == math.inf  # ends on the outer corner: inside (closed)
    assert hits(chk, [0.5, 0.5], [1e6, 0.5])[0] == pytest.approx(2.5 / (1e6 - 0.5), rel=1e-12)  # no huge loop
    assert chk.segments_free(np.array([[0.5, 0.5], [0.5, 0.5]]), np.array([[2.5, 2.5], [-0.5, 0.5]])).tolist() == [
        True, False]


# -- inflation and unknown cells -------------------------------------------------------------------------------
@settings(max_examples=80, deadline=None)
@given(st.integers(1, 12), st.integers(1, 12), resolutions, st.data())
def test_inflation_against_brute_force(rows: int, cols: int, res: float, data: st.DataObject) -> None:
    g = data.draw(occupancy(rows, cols))
    radius = data.draw(st.one_of(st.integers(0, 8).map(lambda k: k * res / 2), st.floats(0.0, 5.0 * res)))
    unknown_is_free = data.draw(st.booleans())
    threshold = data.draw(st.sampled_from([1, 50, 51, 100]))
    origin = data.draw(origins)
    chk = OccupancyGridChecker(g, res, origin, inflation_radius=radius, unknown_is_free=unknown_is_free,
                               occupied_threshold=threshold)
    expected = brute_blocked(g, res, radius, unknown_is_free, threshold)
    np.testing.assert_array_equal(chk.blocked, expected)
    centres = (np.stack(np.meshgrid(np.arange(cols) + 0.5, np.arange(rows) + 0.5), axis=2) * res + origin)
    np.testing.assert_array_equal(chk.points_free(centres.reshape(-1, 2)), ~expected.reshape(-1))
    assert [chk.point_free(p) for p in centres.reshape(-1, 2)] == (~expected.reshape(-1)).tolist()


def test_inflation_radius_boundary_is_inclusive() -> None:
    g = np.zeros((7, 7), dtype=np.int8)
    g[3, 3] = 100
    chk = OccupancyGridChecker(g, 0.05, (0.0, 0.0), inflation_radius=0.1)  # exactly 2 cells
    assert chk.blocked[3, 1] and chk.blocked[3, 5] and chk.blocked[1, 3] and chk.blocked[5, 3]
    assert chk.blocked[2, 2] and not chk.blocked[1, 2]  # sqrt(2) cells in, sqrt(5) cells out
    assert int(chk.blocked.sum()) == 13  # the lattice points within distance 2
    np.testing.assert_allclose(chk.distance[3, 0], 0.15)
    assert np.isinf(OccupancyGridChecker(np.zeros((2, 2), np.int8), 0.05, (0, 0), inflation_radius=1.0).distance).all()


def test_unknown_cells_both_ways_and_never_inflated() -> None:
    g = np.zeros((5, 5), dtype=np.int8)
    g[2, 2] = -1
    blocking = OccupancyGridChecker(g, 1.0, (0.0, 0.0), inflation_radius=1.5)
    assert blocking.blocked.sum() == 1 and blocking.blocked[2, 2]  # blocked itself, neighbours not inflated
    assert not blocking.point_free(np.array([2.5, 2.5])) and blocking.point_free(np.array([1.5, 2.5]))
    assert hits(blocking, [0.5, 2.5], [4.5, 2.5]) == (0.375, 0.375)  # enters x = 2 at 1.5 / 4
    free = OccupancyGridChecker(g, 1.0, (0.0, 0.0), inflation_radius=1.5, unknown_is_free=True)
    assert not free.blocked.any()
    assert hits(free, [0.5, 2.5], [4.5, 2.5]) == (math.inf, math.inf)
    # an occupied cell next to the unknown one is inflated, over it as well
    g[2, 3] = 100
    inflated = OccupancyGridChecker(g, 1.0, (0.0, 0.0), inflation_radius=1.0, unknown_is_free=True)
    assert inflated.blocked[2, 2] and inflated.blocked[2, 4] and inflated.blocked[1, 3] and not inflated.blocked[1, 2]


def test_occupied_threshold() -> None:
    g = np.array([[0, 49, 50, 65, 100, -1]], dtype=np.int8)
    assert OccupancyGridChecker(g, 1.0, (0, 0)).blocked.tolist() == [[False, False, True, True, True, True]]
    assert OccupancyGridChecker(g, 1.0, (0, 0), occupied_threshold=65).blocked.tolist() == [
        [False, False, False, True, True, True]]
    assert OccupancyGridChecker(g, 1.0, (0, 0), occupied_threshold=65, unknown_is_free=True).blocked.tolist() == [
        [False, False, False, True, True, False]]


# -- points and bounds -----------------------------------------------------------------------------------
def test_points_and_bounds() -> None:
    g = np.zeros((2, 4), dtype=np.int8)  # 2 rows (y) x 4 cols (x)
    g[1, 3] = 100  # the top-right cell
    chk = OccupancyGridChecker(g, 0.5, (-1.0, 2.0))
    np.testing.assert_array_equal(chk.bounds, [[-1.0, 1.0], [2.0, 3.0]])
    pts = np.array([
        [-1.0, 2.0],  # lower-left corner: inside
        [1.0, 2.0],  # lower-right corner: inside (closed extent)
        [0.9, 2.9],  # in the occupied cell (row 1, col 3)
        [0.49, 2.9],  # in col 2
        [-1.0 - 1e-9, 2.5], [0.0, 3.0 + 1e-9], [1.0 + 1e-9, 2.2], [0.0, 1.99],  # just outside
        [math.nan, 2.5], [math.inf, 2.5],
    ])
    expected = [True, True, False, True, False, False, False, False, False, False]
    assert chk.points_free(pts).tolist() == expected
    assert [chk.point_free(p) for p in pts] == expected
    assert chk.cell_of(pts[:4]).tolist() == [[0, 0], [0, 3], [1, 3], [1, 2]]
    assert chk.cell_of(pts[4:5]).tolist() == [[-1, -1]]
    assert chk.points_free(np.empty((0, 2))).shape == (0,)
    assert chk.segments_first_hit(np.empty((0, 2)), np.empty((0, 2))).shape == (0,)
    assert isinstance(chk, CollisionChecker) and chk.dim == 2
    assert "2x4 cells" in repr(chk)
    centres = chk.cell_centers()
    assert centres.shape == (2, 4, 2) and centres[1, 3].tolist() == [0.75, 2.75]


# -- batched vs one-segment, and the scalar vs numpy one-segment paths -------------------------------------------
@settings(max_examples=150, deadline=None)
@given(grid_and_segments(max_side=30, max_segments=12, overshoot=0.5), st.data())
def test_batched_and_single_paths_agree(case: tuple, data: st.DataObject) -> None:
    rows, cols, res, origin, A, B = case
    g = data.draw(occupancy(rows, cols)) if rows * cols <= 64 else np.where(
        np.random.default_rng(data.draw(st.integers(0, 2**32 - 1))).random((rows, cols)) < 0.05, 100, 0
    ).astype(np.int8)
    chk = OccupancyGridChecker(g, res, origin, inflation_radius=data.draw(st.sampled_from([0.0, res, 2.2 * res])))
    batched = chk.segments_first_hit(A, B)
    single = np.array([chk.segment_first_hit(a, b) for a, b in zip(A, B, strict=True)])
    np.testing.assert_array_equal(single, batched)
    with mock.patch.object(grid_module, "SCALAR_MAX_CROSSINGS", 10**9):  # all one-segment queries: float loop
        scalar = np.array([chk.segment_first_hit(a, b) for a, b in zip(A, B, strict=True)])
    with mock.patch.object(grid_module, "SCALAR_MAX_CROSSINGS", -1):  # all one-segment queries: the long path
        vector = np.array([chk.segment_first_hit(a, b) for a, b in zip(A, B, strict=True)])
        with mock.patch.object(chk, "_compiled", not chk._compiled):  # the other of compiled walk / numpy
            other = np.array([chk.segment_first_hit(a, b) for a, b in zip(A, B, strict=True)])
    with mock.patch.object(grid_module, "_BATCH_ELEMENTS", 7):  # many small chunks
        chunked = chk.segments_first_hit(A, B)
    np.testing.assert_array_equal(scalar, batched)
    np.testing.assert_array_equal(vector, batched)
    np.testing.assert_array_equal(other, batched)
    np.testing.assert_array_equal(chunked, batched)
    np.testing.assert_array_equal(chk.segments_free(A, B), batched > 1.0)
    assert [chk.segment_free(a, b) for a, b in zip(A, B, strict=True)] == (batched > 1.0).tolist()


def test_long_segment_uses_numpy_path_and_agrees() -> None:
    rng = np.random.default_rng(3)
    g = np.where(rng.random((200, 200)) < 0.002, 100, 0).astype(np.int8)
    chk = OccupancyGridChecker(g, 0.05, (-5.0, -5.0), inflation_radius=0.1)
    A = rng.uniform(-4.9, 4.9, (64, 2))
    ang = rng.uniform(0, 2 * np.pi, 64)
    B = A + 8.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    batched = chk.segments_first_hit(A, B)
    single = np.array([chk.segment_first_hit(a, b) for a, b in zip(A, B, strict=True)])
    np.testing.assert_array_equal(single, batched)
    assert np.isfinite(batched).any() and np.isinf(batched).any()


# -- constructor errors ----------------------------------------------------------------------------------
GOOD = {"grid": np.zeros((2, 3), dtype=np.int8), "resolution": 0.05, "origin": (-1.0, 2.0)}


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"grid": np.zeros(4, dtype=np.int8)}, "grid must be a non-empty 2D (rows, cols) array, got shape (4,)"),
    ({"grid": np.zeros((0, 3), dtype=np.int8)}, "grid must be a non-empty 2D (rows, cols) array, got shape (0, 3)"),
    ({"grid": np.zeros((2, 2))}, "grid must hold integers (ROS int8 occupancy: -1 unknown, 0..100), got dtype "
                                 "float64"),
    ({"grid": np.array([[0, 101]])}, "grid values must be -1 (unknown) or 0..100, got 101 at grid[0, 1]"),
    ({"grid": np.array([[0, 0], [-2, 0]], dtype=np.int8)}, "got -2 at grid[1, 0] (1 bad cell(s))"),
    ({"resolution": 0.0}, "resolution must be a finite number > 0 [m/cell], got 0.0"),
    ({"resolution": -0.05}, "resolution must be a finite number > 0 [m/cell], got -0.05"),
    ({"resolution": math.nan}, "resolution must be a finite number > 0 [m/cell], got nan"),
    ({"resolution": "0.05"}, "resolution must be a finite number > 0 [m/cell], got '0.05'"),
    ({"origin": (1.0, 2.0, 3.0)}, "origin must be (x, y) [m], got (1.0, 2.0, 3.0)"),
    ({"origin": 1.0}, "origin must be (x, y) [m], got 1.0"),
    ({"origin": (0.0, math.inf)}, "origin[1] must be a finite number [m], got inf"),
    ({"inflation_radius": -0.1}, "inflation_radius must be a finite number >= 0 [m], got -0.1"),
    ({"inflation_radius": None}, "inflation_radius must be a finite number >= 0 [m], got None"),
    ({"unknown_is_free": "yes"}, "unknown_is_free must be a bool, got 'yes'"),
    ({"occupied_threshold": 0}, "occupied_threshold must be an integer in [1, 100], got 0"),
    ({"occupied_threshold": 101}, "occupied_threshold must be an integer in [1, 100], got 101"),
    ({"occupied_threshold": 0.5}, "occupied_threshold must be an integer in [1, 100], got 0.5"),
])
def test_constructor_errors(kwargs: dict, message: str) -> None:
    with pytest.raises(OptionsError) as info:
        OccupancyGridChecker(**{**GOOD, **kwargs})
    assert message in str(info.value)
    assert str(info.value).startswith("OccupancyGridChecker: ")
    assert isinstance(info.value, ValueError)


def test_grid_is_copied_and_read_only() -> None:
    g = np.zeros((2, 2), dtype=np.int8)
    chk = OccupancyGridChecker(g, 1.0, (0.0, 0.0))
    g[0, 0] = 100
    assert chk.point_free(np.array([0.5, 0.5]))
    with pytest.raises(ValueError, match="read-only"):
        chk.blocked[0, 0] = True


# -- rasterize -------------------------------------------------------------------------------------------
def test_rasterize_matches_cell_centres() -> None:
    world = ObstacleChecker([[0.0, 4.0], [-1.0, 1.0]], box_lo=[[1.0, -0.5]], box_hi=[[2.0, 0.5]],
                            ball_centers=[[3.0, 0.0]], ball_radii=[0.4])
    grid, origin = rasterize(world, 0.1)
    assert grid.dtype == np.int8 and grid.shape == (20, 40) and origin == (0.0, -1.0)
    assert set(np.unique(grid).tolist()) == {0, 100}
    for r in range(20):
        for c in range(40):
            x, y = 0.05 + 0.1 * c, -0.95 + 0.1 * r
            inside = (1.0 <= x <= 2.0 and -0.5 <= y <= 0.5) or math.hypot(x - 3.0, y) <= 0.4
            assert (grid[r, c] == 100) == inside, (r, c)
    chk = OccupancyGridChecker(grid, 0.1, origin)
    np.testing.assert_allclose(chk.bounds, world.bounds)
    assert chk.segment_first_hit(np.array([0.5, 0.0]), np.array([1.5, 0.0])) == pytest.approx(0.5)
    assert chk.segment_free(np.array([0.5, 0.8]), np.array([3.5, 0.8]))


def test_rasterize_partial_last_cells_and_errors() -> None:
    world = ObstacleChecker([[0.0, 1.05], [0.0, 0.5]])
    grid, _ = rasterize(world, 0.1)
    assert grid.shape == (5, 11)
    assert (grid[:, -1] == 0).all()  # the centre 1.05 of the last column is on the bound: free
    grid, _ = rasterize(ObstacleChecker([[0.0, 1.02], [0.0, 0.5]]), 0.1)
    assert grid.shape == (5, 11) and (grid[:, -1] == 100).all() and (grid[:, :-1] == 0).all()
    with pytest.raises(OptionsError, match="checker must be 2D, got dim 3"):
        rasterize(ObstacleChecker(np.tile([0.0, 1.0], (3, 1))), 0.1)
    with pytest.raises(OptionsError, match=r"resolution must be a finite number > 0 \[m/cell\], got -1"):
        rasterize(world, -1)


def test_a_segment_along_the_grids_upper_edge_is_off_the_grid_from_its_start() -> None:
    """Found by hypothesis: y = 4.4 is the upper edge of an 8-row grid at 0.05 m from y = 4; by the floor rule
    that row is the ninth, off the grid, so the segment along it leaves the grid at once."""
    g = np.full((8, 8), -1, dtype=np.int8)
    chk = OccupancyGridChecker(g, 0.05, (0.0, 4.0), unknown_is_free=True)
    assert chk.segment_first_hit(np.array([0.0, 4.4]), np.array([0.6, 4.4])) == 0.0
    assert chk.segment_first_hit(np.array([0.0, 4.2]), np.array([0.6, 4.2])) == pytest.approx(0.4 / 0.6)


def test_clear_of_is_what_that_inflation_would_leave_unblocked() -> None:
    rng = np.random.default_rng(7)
    g = np.where(rng.random((30, 40)) < 0.05, 100, 0).astype(np.int8)
    base = OccupancyGridChecker(g, 0.1, (0.0, 0.0), inflation_radius=0.2)
    for radius in (0.0, 0.1, 0.2, 0.35, 0.5):
        other = OccupancyGridChecker(g, 0.1, (0.0, 0.0), inflation_radius=radius)
        np.testing.assert_array_equal(base.clear_of(radius), ~other.blocked)
    empty = OccupancyGridChecker(np.zeros((4, 4), np.int8), 0.1, (0.0, 0.0))
    assert empty.clear_of(1.0).all()
