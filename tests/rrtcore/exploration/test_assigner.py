"""Frontier filter and assigner: pure functions against brute force, choices on crafted maps, options.

The oracles are written here independently of rrtcore.exploration: information gain counts unknown cells by
a double loop, inflation compares every cell pair, travel cost is a heapq Dijkstra, clusters come from a
breadth-first search over all point pairs.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rrtcore.errors import OptionsError
from rrtcore.exploration import (
    DROP_BLACKLISTED,
    DROP_EXPLORED,
    DROP_INFLATED,
    DROP_LOW_GAIN,
    DROP_OCCUPIED,
    DROP_UNREACHABLE,
    Assigner,
    AssignerOptions,
    cluster_points,
    information_gain,
    open_tour_lengths,
    reachable_within,
    region_gain,
    snap_to_free,
    travel_cost,
    traversable_mask,
    visible_gain,
)
from rrtcore.exploration.cells import fmt_xy
from rrtcore.exploration.visibility import visible_unknown

RES = 0.1  # [m/cell] of the crafted maps
ORIGIN = (0.0, 0.0)


# -- independent helpers ---------------------------------------------------------------------------------
def random_grid(rng: np.random.Generator, rows: int, cols: int, p_unknown: float = 0.3,
                p_occupied: float = 0.15) -> np.ndarray:
    u = rng.random((rows, cols))
    g = np.zeros((rows, cols), dtype=np.int8)
    g[u < p_unknown] = -1
    g[(u >= p_unknown) & (u < p_unknown + p_occupied)] = 100
    return g


def centre(row: int, col: int, res: float = RES, origin: tuple[float, float] = ORIGIN) -> tuple[float, float]:
    return origin[0] + (col + 0.5) * res, origin[1] + (row + 0.5) * res


def brute_gain(g: np.ndarray, res: float, origin: tuple[float, float], p: np.ndarray, radius: float) -> float:
    col, row = math.floor((p[0] - origin[0]) / res), math.floor((p[1] - origin[1]) / res)
    cx, cy = origin[0] + (col + 0.5) * res, origin[1] + (row + 0.5) * res
    n = 0
    for r in range(g.shape[0]):
        for c in range(g.shape[1]):
            x, y = origin[0] + (c + 0.5) * res, origin[1] + (r + 0.5) * res
            if g[r, c] == -1 and math.hypot(x - cx, y - cy) <= radius * (1 + 1e-9):
                n += 1
    return n * res * res


def brute_free(g: np.ndarray, res: float, inflation: float) -> np.ndarray:
    occ = np.argwhere(g >= 50)
    free = g == 0
    for r, c in np.argwhere(free):
        if occ.size and (np.hypot(occ[:, 0] - r, occ[:, 1] - c) * res <= inflation * (1 + 1e-9)).any():
            free[r, c] = False
    return free


def brute_dijkstra(free: np.ndarray, res: float, start: tuple[int, int]) -> np.ndarray:
    rows, cols = free.shape
    dist = np.full(free.shape, np.inf)
    if not free[start]:
        return dist
    dist[start] = 0.0
    heap = [(0.0, start)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if d > dist[r, c]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                nr, nc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= nr < rows and 0 <= nc < cols) or not free[nr, nc]:
                    continue
                if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                    continue  # no corner cutting
                nd = d + res * (math.sqrt(2) if dr and dc else 1.0)
                if nd < dist[nr, nc]:
                    dist[nr, nc] = nd
                    heapq.heappush(heap, (nd, (nr, nc)))
    return dist


def brute_components(p: np.ndarray, radius: float) -> list[set[int]]:
    n, seen, comps = len(p), set(), []
    for i in range(n):
        if i in seen:
            continue
        comp, todo = {i}, [i]
        while todo:
            j = todo.pop()
            for k in range(n):
                if k not in comp and np.linalg.norm(p[j] - p[k]) <= radius:
                    comp.add(k)
                    todo.append(k)
        seen |= comp
        comps.append(comp)
    return comps


def room(rows: int = 60, cols: int = 100) -> np.ndarray:
    """A known free room with a one-cell wall around it."""
    g = np.zeros((rows, cols), dtype=np.int8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 100
    return g


# -- information gain -----------------------------------------------------------------------------------
def test_information_gain_matches_brute_force(rng: np.random.Generator) -> None:
    for _ in range(25):
        rows, cols = (int(v) for v in rng.integers(3, 18, size=2))
        res = float(rng.uniform(0.05, 0.5))
        origin = tuple(rng.uniform(-3, 3, size=2))
        g = random_grid(rng, rows, cols, p_unknown=float(rng.uniform(0.1, 0.9)))
        radius = float(rng.uniform(0.3, 6.0)) * res
        # points on, near and off the grid
        pts = np.asarray(origin) + rng.uniform(-3, np.array([cols, rows]) + 3, size=(12, 2)) * res
        got = information_gain(g, res, origin, pts, radius)
        want = [brute_gain(g, res, origin, p, radius) for p in pts]
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_information_gain_is_area_in_square_metres() -> None:
    g = np.full((101, 101), -1, dtype=np.int8)
    gain = information_gain(g, 0.05, (0, 0), [[2.525, 2.525]], 2.0)[0]
    assert gain == pytest.approx(math.pi * 2.0 ** 2, rel=0.01)  # a disk of 2 m radius
    assert information_gain(np.zeros_like(g), 0.05, (0, 0), [[2.5, 2.5]], 2.0)[0] == 0.0
    assert information_gain(g, 0.05, (0, 0), np.empty((0, 2)), 1.0).shape == (0,)


def test_max_gain_is_the_gain_of_a_goal_in_unknown_space() -> None:
    g = np.full((101, 101), -1, dtype=np.int8)
    for r in (1.0, 2.0):
        top = AssignerOptions(info_radius=r).max_gain  # area gain: the unknown disc of info_radius
        assert information_gain(g, 0.05, (0, 0), [[2.525, 2.525]], r)[0] == pytest.approx(top, rel=0.01)
    assert AssignerOptions(gain_mode="visible", info_radius=3.0).max_gain == pytest.approx(math.pi * 9.0)
    assert AssignerOptions(gain_mode="region", info_radius=1.0, region_radius=2.0).max_gain == \
        pytest.approx(math.pi * 4.0)


def test_visible_gain_bounded_by_area_and_blocked_by_walls(rng: np.random.Generator) -> None:
    for _ in range(10):
        g = random_grid(rng, 15, 15, p_unknown=0.5)
        pts = rng.uniform(0, 1.5, size=(6, 2))
        vis = visible_gain(g, 0.1, (0, 0), pts, 0.6, n_rays=90)
        assert np.all(vis <= information_gain(g, 0.1, (0, 0), pts, 0.6) + 1e-12)
    unknown = np.full((41, 41), -1, dtype=np.int8)
    p = np.array([centre(20, 20)])
    area = information_gain(unknown, RES, ORIGIN, p, 1.5)
    assert visible_gain(unknown, RES, ORIGIN, p, 1.5, n_rays=720) == pytest.approx(area, rel=0.02)
    walled = unknown.copy()
    walled[:, 22] = 100  # a wall 0.15 m to the right: nothing behind it is visible
    vis = visible_gain(walled, RES, ORIGIN, p, 1.5, n_rays=720)[0]
    left_of_wall = information_gain(walled[:, :22], RES, ORIGIN, p, 1.5)[0]
    assert vis <= left_of_wall + 1e-12
    assert vis >= 0.9 * left_of_wall


def brute_visible(g: np.ndarray, res: float, p: np.ndarray, radius: float, n_rays: int) -> float:
    """Ray by ray, step by step: rays leave the centre of p's cell at equal angles, in quarter-cell steps out to
    the radius; each stops at its first occupied cell or the grid's edge; unknown cells whose centre is within
    the radius count once."""
    row0, col0 = math.floor((p[1] - ORIGIN[1]) / res), math.floor((p[0] - ORIGIN[0]) / res)
    r_cells = radius / res
    seen = set()
    # the same angles and the same sin/cos as the code, so that steps landing exactly on a cell edge agree
    for ang in np.linspace(0.0, 2.0 * math.pi, n_rays, endpoint=False):
        sin, cos = float(np.sin(ang)), float(np.cos(ang))
        for k in range(1, math.floor(4.0 * r_cells) + 1):
            s = 0.25 * k
            row, col = row0 + math.floor(0.5 + sin * s), col0 + math.floor(0.5 + cos * s)
            if not (0 <= row < g.shape[0] and 0 <= col < g.shape[1]) or g[row, col] >= 50:
                break
            if g[row, col] == -1 and (row - row0) ** 2 + (col - col0) ** 2 <= (r_cells * (1 + 1e-9)) ** 2:
                seen.add((row, col))
    return len(seen) * res ** 2


def test_visible_gain_matches_a_ray_by_ray_march(rng: np.random.Generator) -> None:
    for _ in range(8):
        g = random_grid(rng, 30, 40, p_unknown=0.5, p_occupied=0.1)
        pts = rng.uniform([-0.3, -0.3], [4.3, 3.3], size=(5, 2))  # on, near and off the grid
        for radius, n_rays in ((0.8, 90), (1.5, 36)):
            got = visible_gain(g, RES, ORIGIN, pts, radius, n_rays=n_rays)
            want = [brute_visible(g, RES, q, radius, n_rays) for q in pts]
            np.testing.assert_allclose(got, want, atol=1e-12)
    assert visible_gain(g, RES, ORIGIN, np.empty((0, 2)), 1.0).shape == (0,)
    assert visible_gain(g, RES, ORIGIN, [[1.0, 1.0]], 0.02).tolist() == [0.0]  # shorter than a quarter cell


def brute_region(g: np.ndarray, res: float, p: np.ndarray, radius: float, seeds: set) -> float:
    """Breadth-first fill from the seed cells through 4-connected unknown cells within the radius."""
    row, col = math.floor(p[1] / res), math.floor(p[0] / res)

    def ok(r: int, c: int) -> bool:
        return (0 <= r < g.shape[0] and 0 <= c < g.shape[1] and g[r, c] == -1
                and (r - row) ** 2 + (c - col) ** 2 <= (radius / res) ** 2 * (1 + 1e-9))

    seen = set(seeds)
    todo = list(seen)
    while todo:
        r, c = todo.pop()
        for n in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if n not in seen and ok(*n):
                seen.add(n)
                todo.append(n)
    return len(seen) * res ** 2


def test_region_gain_matches_a_flood_fill_from_the_visible_cells(rng: np.random.Generator) -> None:
    for _ in range(20):
        g = random_grid(rng, 40, 50, p_unknown=0.5, p_occupied=0.15)
        pts = rng.uniform([-0.5, -0.5], [5.5, 4.5], size=(6, 2))  # on, near and off the grid
        got = region_gain(g, 0.1, ORIGIN, pts, 1.2, 0.5, gap_radius=0.0)
        idx, rows, cols = visible_unknown(g, 0.1, ORIGIN, pts, 0.5, 180, 50)
        for i, p in enumerate(pts):
            seeds = {(int(r), int(c)) for r, c in zip(rows[idx == i], cols[idx == i], strict=True)}
            assert got[i] == pytest.approx(brute_region(g, 0.1, p, 1.2, seeds), abs=1e-12)
        assert np.all(got >= visible_gain(g, 0.1, ORIGIN, pts, 0.5) - 1e-12)
        assert np.all(got <= information_gain(g, 0.1, ORIGIN, pts, 1.2) + 1e-12)
    assert region_gain(g, 0.1, ORIGIN, np.empty((0, 2)), 1.0, 0.5).shape == (0,)


def test_region_gain_does_not_leak_through_the_unseen_cells_of_a_drawn_wall() -> None:
    """A wall the lidar has drawn but for two cells: the unknown outside is not the frontier's region."""
    g = np.full((80, 80), -1, dtype=np.int8)
    g[40:, :] = 0  # known free above y = 4 m
    g[40, :] = 100  # the building's outer wall along y = 4 m ...
    g[40, 30:32] = -1  # ... with two unseen cells
    p = [centre(48, 31)]  # 0.8 m inside, in front of the gap
    leak = region_gain(g, RES, ORIGIN, p, 3.0, 1.0, gap_radius=0.0)[0]
    assert leak > 5.0  # the fill pours out through the gap
    assert region_gain(g, RES, ORIGIN, p, 3.0, 1.0)[0] == 0.0
    assert visible_gain(g, RES, ORIGIN, p, 1.0)[0] > 0.0  # what the visible gain would still count


def test_region_gain_tells_a_doorway_into_a_room_from_a_nook() -> None:
    """Both look alike from the corridor within 1 m (an opening 0.8 m wide into unknown space); behind the
    doorway is an unexplored room, behind the nook a wall the lidar has already drawn."""
    g = np.full((80, 120), -1, dtype=np.int8)
    g[10:20, 5:115] = 0  # a known corridor along y = 1..2 m
    g[9, 5:115] = g[20, 5:115] = 100  # its walls
    g[20, 20:28] = -1  # a doorway (x 2.0..2.8 m) into the unknown room above
    g[20, 90:98] = -1  # the nook's opening (x 9.0..9.8 m) ...
    g[21:29, 89:99] = -1
    g[29, 89:99] = g[21:30, 89] = g[21:30, 98] = 100  # ... and the walls around it (0.8 m deep)
    door, nook = centre(17, 24), centre(17, 94)
    vis = visible_gain(g, RES, ORIGIN, [door, nook], 1.0)
    assert vis[1] < vis[0] < 1.5 * vis[1]
    region = region_gain(g, RES, ORIGIN, [door, nook], 3.0, 1.0)
    # the nook and its opening (8 x 9 cells) without the cells next to its walls (the gap rule)
    assert region[1] == pytest.approx(6 * 8 * RES ** 2)
    assert region[0] > 5 * region[1]


# -- inflation and travel cost --------------------------------------------------------------------------
def test_traversable_mask_matches_brute_force(rng: np.random.Generator) -> None:
    for _ in range(10):
        g = random_grid(rng, 12, 14, p_occupied=0.05)
        infl = float(rng.uniform(0, 0.35))
        np.testing.assert_array_equal(traversable_mask(g, 0.1, infl), brute_free(g, 0.1, infl))


def test_travel_cost_matches_heapq_dijkstra(rng: np.random.Generator) -> None:
    for _ in range(20):
        rows, cols = (int(v) for v in rng.integers(4, 20, size=2))
        g = random_grid(rng, rows, cols, p_unknown=0.15, p_occupied=0.1)
        infl = float(rng.choice([0.0, 0.1, 0.15]))
        free = brute_free(g, 0.1, infl)
        if not free.any():
            continue
        r, c = (int(v) for v in np.argwhere(free)[rng.integers(free.sum())])
        got = travel_cost(g, 0.1, ORIGIN, centre(r, c), infl)
        want = brute_dijkstra(free, 0.1, (r, c))
        np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
        np.testing.assert_allclose(got[np.isfinite(want)], want[np.isfinite(want)], atol=1e-9)


def test_travel_cost_does_not_cross_unknown_and_escapes_inflation() -> None:
    g = room(20, 40)
    g[1:19, 20] = -1  # an unknown strip cuts the room in two
    d = travel_cost(g, RES, ORIGIN, centre(10, 5), 0.0)
    assert np.isinf(d[:, 21:]).all() and np.isinf(d[:, 20]).all()
    assert d[10, 15] == pytest.approx(1.0)
    # the robot slightly inside the inflation of the wall still gets a distance field
    d = travel_cost(g, RES, ORIGIN, centre(2, 5), 0.2)
    assert np.isfinite(d).sum() > 100


# -- clustering, snapping -------------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 5), st.floats(0, 5)), min_size=1, max_size=25), st.floats(0.1, 1.5))
def test_cluster_points_are_connected_components(pts: list[tuple[float, float]], radius: float) -> None:
    p = np.array(pts)
    got = cluster_points(p, radius)
    comps = brute_components(p, radius)
    want = np.array([p[sorted(c)].mean(axis=0) for c in sorted(comps, key=min)])
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_cluster_points_simple() -> None:
    got = cluster_points([[0, 0], [0.3, 0], [0.6, 0], [5, 5], [5.2, 5]], 0.35)
    np.testing.assert_allclose(got, [[0.3, 0], [5.1, 5]])
    assert cluster_points(np.empty((0, 2)), 1.0).shape == (0, 2)
    # on an arc the mean lies inside the arc; the member representative is a point of the cluster
    ang = np.linspace(0, np.pi, 30)
    arc = np.stack([np.cos(ang), np.sin(ang)], axis=1) * 2.0
    assert np.linalg.norm(cluster_points(arc, 0.3)[0]) < 1.5
    member = cluster_points(arc, 0.3, representative="member")[0]
    assert any(np.array_equal(member, q) for q in arc) and member[1] > 1.9
    with pytest.raises(OptionsError, match="unknown representative 'median'; choose one of: mean, member"):
        cluster_points(arc, 0.3, representative="median")
    with pytest.raises(OptionsError, match="radius must be > 0"):
        cluster_points([[0, 0]], 0.0)


def test_snap_never_returns_a_blocked_cell(rng: np.random.Generator) -> None:
    for _ in range(30):
        g = random_grid(rng, 16, 16, p_unknown=0.2, p_occupied=0.08)
        infl = float(rng.uniform(0, 0.2))
        free = brute_free(g, 0.1, infl)
        p = rng.uniform(0, 1.6, size=2)
        got = snap_to_free(g, 0.1, ORIGIN, p, infl, max_radius=0.5)
        if got is None:
            continue
        col, row = (int(v) for v in np.floor(got / 0.1))
        assert free[row, col], (got, p)
        assert np.linalg.norm(got - (np.floor(p / 0.1) + 0.5) * 0.1) <= 0.5 + 1e-9


def test_snap_takes_the_nearest_cell_that_fits_and_sees_the_point(rng: np.random.Generator) -> None:
    from rrtcore.grid import OccupancyGridChecker

    for _ in range(40):
        g = random_grid(rng, 16, 16, p_unknown=0.2, p_occupied=0.1)
        infl = float(rng.uniform(0, 0.15))
        free = brute_free(g, 0.1, infl)
        los = OccupancyGridChecker(g, 0.1, ORIGIN, unknown_is_free=True)
        p = rng.uniform(0, 1.6, size=2)
        here = (np.floor(p / 0.1) + 0.5) * 0.1
        best = math.inf
        for r, c in np.argwhere(free):  # every cell that fits, within the radius, whose segment to p is clear
            q = np.array(centre(r, c, 0.1))
            d = float(np.linalg.norm(q - here))
            if d <= 0.5 * (1 + 1e-9) and los.segment_first_hit(q, p) >= 1.0:
                best = min(best, d)
        got = snap_to_free(g, 0.1, ORIGIN, p, infl, max_radius=0.5)
        if math.isinf(best):
            assert got is None
        else:
            assert got is not None and float(np.linalg.norm(got - here)) == pytest.approx(best, abs=1e-9)


def test_snap_moves_off_walls_but_not_through_them() -> None:
    g = room(30, 30)
    g[:, 15] = 100  # a wall down the middle
    got = snap_to_free(g, RES, ORIGIN, centre(10, 14), 0.25, max_radius=1.0)
    assert got is not None and got[0] < 1.5  # stays on the left side, 0.25 m+ from the wall
    assert got[0] <= 1.5 - 0.25 and np.floor(got[0] / RES) <= 12
    reach = travel_cost(g, RES, ORIGIN, centre(10, 20), 0.25)  # the robot is on the right
    assert snap_to_free(g, RES, ORIGIN, centre(10, 14), 0.25, reachable=reach, max_radius=1.0) is None
    assert snap_to_free(np.full((5, 5), 100, dtype=np.int8), RES, ORIGIN, (0.2, 0.2), 0.0) is None


# -- assigner on crafted maps -----------------------------------------------------------------------------
def two_frontier_map(left_rows: tuple[int, int], right_rows: tuple[int, int]) -> np.ndarray:
    """A 6 x 10 m room, known free in columns 20..79, with unknown pockets left and right of that."""
    g = room(60, 100)
    g[1:-1, 1:20] = 0
    g[left_rows[0]:left_rows[1], 1:20] = -1
    g[right_rows[0]:right_rows[1], 80:99] = -1
    return g


def left_right_points() -> np.ndarray:
    return np.array([centre(30, 20), centre(31, 20), centre(30, 79), centre(31, 79)])


def test_revenue_prefers_bigger_gain_when_costs_are_similar() -> None:
    g = two_frontier_map((1, 59), (28, 34))  # big unknown left, a small pocket right
    a = Assigner(AssignerOptions(hysteresis_radius=0.0, min_gain=0.05))
    d = a.decide(g, RES, ORIGIN, centre(30, 50), left_right_points(), 0.0)
    assert d.goal is not None and d.goal[0] < 3.0, d.reason
    gains = sorted(c.gain for c in d.candidates)
    assert len(d.candidates) == 2 and gains[1] > 1.5 * gains[0]
    costs = [c.cost for c in d.candidates]
    assert abs(costs[0] - costs[1]) < 0.5
    assert d.revenue == pytest.approx(3.0 * d.gain - d.cost)
    assert "revenue" in d.reason and "path cost" in d.reason


def test_revenue_prefers_nearer_when_gains_are_similar() -> None:
    g = two_frontier_map((1, 59), (1, 59))
    a = Assigner(AssignerOptions(hysteresis_radius=0.0))
    d = a.decide(g, RES, ORIGIN, centre(30, 62), left_right_points(), 0.0)
    assert d.goal is not None and d.goal[0] > 7.0, d.reason
    assert d.candidates[0].gain == pytest.approx(d.candidates[1].gain, rel=0.05)


def test_hysteresis_prefers_candidate_near_robot() -> None:
    g = two_frontier_map((1, 59), (25, 36))  # the right pocket is smaller but the robot is next to it
    robot = centre(30, 70)  # 0.9 m from the right frontier, 5 m from the left one
    no_h = Assigner(AssignerOptions(hysteresis_gain=1.0, hysteresis_radius=2.0, gain_weight=10.0))
    d = no_h.decide(g, RES, ORIGIN, robot, left_right_points(), 0.0)
    assert d.goal is not None and d.goal[0] < 3.0, d.reason
    with_h = Assigner(AssignerOptions(hysteresis_gain=3.0, hysteresis_radius=2.0, gain_weight=10.0))
    d = with_h.decide(g, RES, ORIGIN, robot, left_right_points(), 0.0)
    assert d.goal is not None and d.goal[0] > 7.0, d.reason
    best = d.candidates[0]
    assert best.hysteresis == 3.0 and d.candidates[1].hysteresis == 1.0


def test_reconsider_switches_to_a_clearly_better_goal_only() -> None:
    g = two_frontier_map((1, 59), (1, 59))  # the same gain left and right; the robot is nearer the right one
    robot = centre(30, 62)
    first = Assigner(AssignerOptions(hysteresis_radius=0.0)).decide(g, RES, ORIGIN, robot, left_right_points(), 0.0)
    right, left = first.candidates[0], first.candidates[1]
    assert right.goal[0] > 7.0 and left.goal[0] < 3.0
    margin = (right.revenue - left.revenue) / 2  # about 2.4 m: the left goal's path is that much longer, twice
    a = Assigner(AssignerOptions(hysteresis_radius=0.0, switch_margin=margin))
    d = a.reconsider(g, RES, ORIGIN, robot, left_right_points(), 1.0, left.goal)
    assert d is not None and d.goal == right.goal
    assert f"replaces {fmt_xy(left.goal)}" in d.reason and "beats its revenue" in d.reason
    assert a.current_goal == right.goal
    assert a.reconsider(g, RES, ORIGIN, robot, left_right_points(), 2.0, right.goal) is None  # it is the best
    close = Assigner(AssignerOptions(hysteresis_radius=0.0, switch_margin=3 * margin))
    assert close.reconsider(g, RES, ORIGIN, robot, left_right_points(), 1.0, left.goal) is None


def test_reconsider_scores_a_goal_whose_cell_fell_off_the_map_by_its_frontier() -> None:
    # the goal cell is no longer traversable (here: unknown; in a run, inside the newest inflation), so its own
    # path cost is inf; its frontier's candidate, snapped afresh 0.3 m away, is what it is worth
    g = two_frontier_map((1, 59), (1, 59))
    robot = centre(30, 62)
    first = Assigner(AssignerOptions(hysteresis_radius=0.0)).decide(g, RES, ORIGIN, robot, left_right_points(), 0.0)
    right, left = first.candidates[0], first.candidates[1]
    off = (left.goal[0] - 0.3, left.goal[1])
    a = Assigner(AssignerOptions(hysteresis_radius=0.0, switch_margin=2 * (right.revenue - left.revenue)))
    assert a.reconsider(g, RES, ORIGIN, robot, left_right_points(), 1.0, off) is None
    eager = Assigner(AssignerOptions(hysteresis_radius=0.0, switch_margin=0.5 * (right.revenue - left.revenue)))
    d = eager.reconsider(g, RES, ORIGIN, robot, left_right_points(), 1.0, off)
    assert d is not None and d.goal == right.goal and f"beats its revenue {left.revenue:.2f}" in d.reason
    # cut off, and no candidate of its frontier: kept (a reachable set flickering at a narrow passage made a
    # run switch away and back every cycle); the explorer's blocked / unreachable / budget rules end it
    cut_off = (left.goal[0] - 1.0, left.goal[1])
    assert eager.reconsider(g, RES, ORIGIN, robot, left_right_points(), 2.0, cut_off) is None


def test_reconsider_pools_the_points_and_does_not_count_towards_the_end() -> None:
    g = two_frontier_map((1, 59), (1, 59))
    robot, pts = centre(30, 62), left_right_points()
    keep = Assigner(AssignerOptions(switch_margin=None))
    assert keep.reconsider(g, RES, ORIGIN, robot, pts, 0.0, centre(30, 20)) is None
    assert keep.pool.shape == (4, 2)  # kept for the next decision
    explored = room(60, 100)
    explored[1:-1, 1:-1] = 0  # no unknown cell left: no candidate
    a = Assigner(AssignerOptions(switch_margin=1.0, done_cycles=2))
    for t in range(3):
        assert a.reconsider(explored, RES, ORIGIN, robot, pts, float(t), centre(30, 20)) is None
    d = a.decide(explored, RES, ORIGIN, robot, pts, 3.0)
    assert d.cycles_without_goal == 1 and not d.done


def brute_nn_tour(first: list[float], pair: list[list[float]], i: int) -> float:
    total, at, left = first[i], i, set(range(len(first))) - {i}
    while left:
        nxt = min(sorted(left), key=lambda j: pair[at][j])  # ties: the lowest index, as argmin
        total, at = total + pair[at][nxt], nxt
        left.remove(nxt)
    return total


def test_open_tour_lengths_match_a_plain_nearest_neighbour_tour(rng: np.random.Generator) -> None:
    for _ in range(20):
        k = int(rng.integers(1, 9))
        pts = rng.random((k, 2)) * 10
        pair = np.linalg.norm(pts[:, None] - pts[None], axis=2)
        first = rng.random(k) * 5
        got = open_tour_lengths(first, pair)
        assert got == pytest.approx([brute_nn_tour(first.tolist(), pair.tolist(), i) for i in range(k)])
    with pytest.raises(ValueError, match=r"pair must be \(2, 2\)"):
        open_tour_lengths([1.0, 2.0], np.zeros((3, 3)))


def test_a_tour_counts_the_way_back_to_what_a_goal_leaves_behind() -> None:
    # on a line: the robot at 0, frontiers at -1, 1 and 2. The nearest (1 or -1) is a tie by path cost, but
    # going to 1 first leaves -1 behind: 1 + 1 + 3 = 5 against -1 first: 1 + 2 + 1 = 4
    x = np.array([-1.0, 1.0, 2.0])
    got = open_tour_lengths(np.abs(x), np.abs(x[:, None] - x[None]))
    assert got.tolist() == [4.0, 5.0, 5.0]


def test_tour_cost_is_the_path_plus_the_tour_through_the_other_candidates() -> None:
    g = two_frontier_map((1, 59), (25, 36))
    robot = centre(30, 62)
    pts = np.vstack([left_right_points(), [centre(45, 79), centre(46, 79)]])
    g[40:50, 80:99] = -1
    a = Assigner(AssignerOptions(cost_mode="tour", hysteresis_radius=0.0, min_gain=0.05))
    d = a.decide(g, RES, ORIGIN, robot, pts, 0.0)
    assert len(d.candidates) >= 3 and "tour cost (path" in d.reason
    goals = np.array([c.goal for c in d.candidates])
    path = np.array([c.path_cost for c in d.candidates])
    free_cost = [travel_cost(g, RES, ORIGIN, goal, 0.3) for goal in goals]  # independent Dijkstra from each goal
    cells = np.floor((goals - np.array(ORIGIN)) / RES).astype(int)
    pair = np.array([[f[r, c] for r, c in cells[:, ::-1]] for f in free_cost])
    assert pair == pytest.approx(pair.T, abs=1e-9)
    expect = open_tour_lengths(path, pair)
    assert [c.cost for c in d.candidates] == pytest.approx(expect.tolist(), abs=1e-9)
    assert d.revenue == pytest.approx(3.0 * d.gain - d.cost)
    # driving to the worst candidate, reconsider scores it by the same round (path, then the tour from it)
    worst = d.candidates[-1]
    b = Assigner(AssignerOptions(cost_mode="tour", hysteresis_radius=0.0, min_gain=0.05, switch_margin=0.0))
    switch = b.reconsider(g, RES, ORIGIN, robot, pts, 1.0, worst.goal)
    assert switch is not None and switch.goal == d.goal
    assert f"beats its revenue {worst.revenue:.2f} = 3 x 1 x {worst.gain:.2f} m^2 - {worst.cost:.2f} m tour" in \
        switch.reason


def wall_map() -> np.ndarray:
    """A room split by a thick wall with a gap at the top; unknown beyond the right side's far end."""
    g = room(60, 100)
    g[1:50, 48:53] = 100  # wall from the bottom up to row 49; the gap is rows 50..58
    g[1:10, 60:99] = -1  # unknown pocket right of the wall, near the bottom
    g[1:10, 1:20] = -1  # unknown pocket at the far left, near the bottom
    return g


def test_strategies_differ_on_a_wall_map() -> None:
    g = wall_map()
    pts = np.array([centre(10, 62), centre(10, 63), centre(10, 8), centre(10, 9)])
    robot = centre(12, 45)  # the right pocket: 1.7 m in a line, ~10 m by path; the left: 3.7 m
    d_rev = Assigner(AssignerOptions(strategy="revenue", hysteresis_radius=0.0)).decide(g, RES, ORIGIN, robot, pts, 0)
    d_um = Assigner(AssignerOptions(strategy="umari", hysteresis_radius=0.0)).decide(g, RES, ORIGIN, robot, pts, 0)
    d_nn = Assigner(AssignerOptions(strategy="nearest")).decide(g, RES, ORIGIN, robot, pts, 0)
    assert d_rev.goal[0] < 2.0 and d_nn.goal[0] < 2.0  # the left pocket, reachable directly
    assert d_um.goal[0] > 5.3  # straight-line distance is fooled by the wall
    assert "straight-line" in d_um.reason and "nearest" in d_nn.reason
    right = next(c for c in d_rev.candidates if c.goal[0] > 5.3)
    assert right.path_cost > 8.0 and right.cost == right.path_cost


def test_unreachable_frontier_behind_a_wall_is_dropped() -> None:
    g = room(60, 100)
    g[1:-1, 48:53] = 100  # a full-height wall: the right half cannot be reached
    g[20:40, 80:99] = -1
    pts = np.array([centre(30, 79), centre(30, 19)])
    g[20:40, 1:19] = -1
    d = Assigner().decide(g, RES, ORIGIN, centre(30, 30), pts, 0.0)
    reasons = {r.reason for r in d.dropped if r.point[0] > 5.0}
    assert reasons == {DROP_UNREACHABLE}, d.dropped
    assert d.goal is not None and d.goal[0] < 2.5


def test_filter_drops_occupied_explored_inflated_and_low_gain() -> None:
    g = room(60, 100)
    g[20:40, 1:10] = -1  # unknown on the left
    g[50:59, 90:99] = -1
    g[30:35, 40:45] = 100  # a pillar
    g[45:52, 60:64] = 100  # a narrow slot between two blocks, open to unknown beyond
    g[45:52, 66:70] = 100
    g[52, 64:66] = -1  # a single pair of unknown cells at the back of the slot: low gain anyway
    pts = np.array([
        centre(32, 42),  # in the pillar: occupied
        centre(10, 50),  # far from unknown: explored
        centre(51, 64),  # in the slot: the robot (r = 0.3 m) fits nowhere near -> inflated
        centre(30, 10),  # a real frontier
    ])
    a = Assigner(AssignerOptions(snap_radius=0.15, min_gain=0.25))
    d = a.decide(g, RES, ORIGIN, centre(30, 50), pts, 0.0)
    by = {r.point: r.reason for r in d.dropped}
    assert by[centre(32, 42)] == DROP_OCCUPIED
    assert by[centre(10, 50)] == DROP_EXPLORED
    assert by[centre(51, 64)] == DROP_INFLATED
    assert d.goal is not None and d.goal[0] < 1.5
    assert a.pool.shape[0] == 2  # occupied and explored points are removed from the pool for good
    # low gain: a single unknown cell in a known room
    g2 = room(30, 30)
    g2[15, 15] = -1
    d = Assigner().decide(g2, RES, ORIGIN, centre(5, 5), [centre(15, 16)], 0.0)
    assert [r.reason for r in d.dropped] == [DROP_LOW_GAIN] and d.goal is None
    assert "low gain" in d.reason


def test_pool_is_refiltered_against_the_current_map() -> None:
    g = two_frontier_map((1, 59), (1, 59))
    a = Assigner()
    d = a.decide(g, RES, ORIGIN, centre(30, 50), left_right_points(), 0.0)
    assert len(d.candidates) == 2 and a.pool.shape[0] == 4
    a.decide(g, RES, ORIGIN, centre(30, 50), left_right_points() + 0.01, 0.5)  # the same cells again
    assert a.pool.shape[0] == 4
    g2 = g.copy()
    g2[1:59, 1:20] = 0  # the left side got mapped
    d = a.decide(g2, RES, ORIGIN, centre(30, 50), np.empty((0, 2)), 1.0)
    assert len(d.candidates) == 1 and d.goal[0] > 7.0
    assert sum(r.reason == DROP_EXPLORED for r in d.dropped) == 2 and a.pool.shape[0] == 2


def test_blacklist_expires_when_map_near_it_changes() -> None:
    g = two_frontier_map((1, 59), (1, 59))
    opts = AssignerOptions(hysteresis_radius=0.0, blacklist_timeout_s=None, blacklist_min_change=10)
    a = Assigner(opts)
    robot = centre(30, 62)
    d = a.decide(g, RES, ORIGIN, robot, left_right_points(), 0.0)
    failed = d.goal
    assert failed[0] > 7.0
    a.report_result(failed, reached=False, now_s=1.0, why="base controller blocked")
    d = a.decide(g, RES, ORIGIN, robot, np.empty((0, 2)), 2.0)
    assert d.goal[0] < 3.0
    bl = [r for r in d.dropped if r.reason == DROP_BLACKLISTED]
    assert len(bl) == 1 and "blocked" in bl[0].detail
    # a small change (fewer than 10 cells) keeps it blacklisted
    g2 = g.copy()
    g2[30, 80:85] = 0
    d = a.decide(g2, RES, ORIGIN, robot, np.empty((0, 2)), 3.0)
    assert d.goal[0] < 3.0 and len(a.blacklist) == 1
    g3 = g.copy()
    g3[28:33, 80:85] = 0  # 25 cells near the failed goal became known
    d = a.decide(g3, RES, ORIGIN, robot, [centre(30, 85)], 4.0)  # the detector sees the new frontier there
    assert a.blacklist == [] and any("released" in n and "map near it changed" in n for n in d.notes)
    assert d.goal[0] > 7.0


def test_a_place_where_goals_keep_ending_is_blacklisted_for_good() -> None:
    """The livelock of a CI run: two frontiers whose cells the lidar kept seeing and losing again drew the robot
    back and forth for 500 s. After ``max_visits`` goals ended at one place it stays blacklisted, past the
    timeout that releases a failed goal."""
    g = two_frontier_map((1, 59), (1, 59))
    robot = centre(30, 62)
    for max_visits in (3, None):
        a = Assigner(AssignerOptions(hysteresis_radius=0.0, blacklist_timeout_s=5.0, max_visits=max_visits))
        right = a.decide(g, RES, ORIGIN, robot, left_right_points(), 0.0).goal
        assert right[0] > 7.0
        for k in range(2):  # seen on the way twice (about the same goal): still a candidate
            a.report_result((right[0] + 0.1 * k, right[1]), reached=True, now_s=1.0 + k)
        assert a.decide(g, RES, ORIGIN, robot, np.empty((0, 2)), 3.0).goal[0] > 7.0
        a.report_result(right, reached=True, now_s=4.0)  # the third time
        d = a.decide(g, RES, ORIGIN, robot, np.empty((0, 2)), 100.0)
        if max_visits is None:
            assert d.goal[0] > 7.0 and not a.blacklist
        else:
            assert d.goal[0] < 3.0
            bl = [r for r in d.dropped if r.reason == DROP_BLACKLISTED]
            assert len(bl) == 1 and "3 goals ended here" in bl[0].detail
    with pytest.raises(OptionsError, match="max_visits must be an integer >= 1 or None, got 0"):
        AssignerOptions(max_visits=0)


def test_blacklist_expires_after_timeout_and_goal_time_budget() -> None:
    g = two_frontier_map((1, 59), (1, 59))
    a = Assigner(AssignerOptions(hysteresis_radius=0.0, blacklist_timeout_s=10.0, goal_timeout_s=5.0))
    robot = centre(30, 62)
    d = a.decide(g, RES, ORIGIN, robot, left_right_points(), 0.0)
    first = d.goal
    d = a.decide(g, RES, ORIGIN, robot, np.empty((0, 2)), 6.0)  # the goal was not reached in 5 s
    assert any("timed out" in n for n in d.notes) and d.goal[0] < 3.0 and first[0] > 7.0
    d = a.decide(g, RES, ORIGIN, robot, np.empty((0, 2)), 17.0)
    assert any("after" in n and "released" in n for n in d.notes)


def test_done_after_k_cycles_without_useful_candidates() -> None:
    g = room(30, 30)
    a = Assigner(AssignerOptions(done_cycles=3))
    for k in range(1, 3):
        d = a.decide(g, RES, ORIGIN, centre(15, 15), np.empty((0, 2)), float(k))
        assert not d.done and d.goal is None and d.cycles_without_goal == k
    d = a.decide(g, RES, ORIGIN, centre(15, 15), [centre(10, 10)], 3.0)
    assert d.done and d.done_reason == "no reachable frontier of useful gain for 3 cycles"
    # a useful frontier resets the count
    g[10:20, 1:8] = -1
    d = a.decide(g, RES, ORIGIN, centre(15, 15), [centre(15, 8)], 4.0)
    assert not d.done and d.goal is not None and d.cycles_without_goal == 0


def test_visible_gain_mode_runs() -> None:
    g = two_frontier_map((1, 59), (28, 34))
    d = Assigner(AssignerOptions(gain_mode="visible", hysteresis_radius=0.0, min_gain=0.05)).decide(
        g, RES, ORIGIN, centre(30, 50), left_right_points(), 0.0)
    assert d.goal is not None and d.goal[0] < 3.0


@pytest.mark.parametrize("mode", ["area", "visible", "region"])
def test_gain_at_scores_the_goal_as_decide_did_and_falls_once_seen(mode: str) -> None:
    """The explorer re-checks the goal it drives to with gain_at: the same figure the decision used, and below
    min_gain once the frontier has been seen on the way."""
    g = two_frontier_map((1, 59), (28, 34))
    a = Assigner(AssignerOptions(gain_mode=mode, hysteresis_radius=0.0, min_gain=0.05))
    d = a.decide(g, RES, ORIGIN, centre(30, 50), left_right_points(), 0.0)
    assert d.goal is not None
    assert a.gain_at(g, RES, ORIGIN, d.goal) == pytest.approx(d.gain)
    seen = g.copy()
    seen[1:59, 1:20] = 0  # the left pocket is now known free
    assert a.gain_at(seen, RES, ORIGIN, d.goal) < a.options.min_gain


# -- options, exports ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(("kwargs", "message"), [
    ({"strategy": "rrt"}, "unknown strategy 'rrt'; choose one of: revenue, umari, nearest"),
    ({"gain_mode": "fov"}, "unknown gain_mode 'fov'; choose one of: area, visible, region"),
    ({"region_radius": 0}, r"region_radius must be a finite number > 0 \[m\], got 0"),
    ({"gain_weight": 0.0}, r"gain_weight must be a finite number > 0 \[m/m\^2\], got 0.0"),
    ({"hysteresis_gain": 0.5}, "hysteresis_gain must be a finite number >= 1, got 0.5"),
    ({"info_radius": -1}, r"info_radius must be a finite number > 0 \[m\], got -1"),
    ({"robot_radius": math.nan}, "robot_radius must be a finite number >= 0"),
    ({"min_gain": "big"}, r"min_gain must be a finite number >= 0 \[m\^2\], got 'big'"),
    ({"done_cycles": 0}, "done_cycles must be an integer >= 1, got 0"),
    ({"done_cycles": True}, "done_cycles must be an integer >= 1, got True"),
    ({"blacklist_timeout_s": 0}, r"blacklist_timeout_s must be a finite number > 0 \[s\] or None, got 0"),
    ({"cost_mode": "flight"}, "unknown cost_mode 'flight'; choose one of: path, tour"),
    ({"cost_mode": "tour", "strategy": "nearest"}, "cost_mode 'tour' is revenue's; strategy 'nearest' scores"),
    ({"switch_margin": -1.0}, r"switch_margin must be a finite number >= 0 \[m\] or None, got -1.0"),
    ({"occupied_threshold": 101}, r"occupied_threshold must be an integer in \[1, 100\], got 101"),
])
def test_option_validation_messages(kwargs: dict, message: str) -> None:
    with pytest.raises(OptionsError, match=message):
        AssignerOptions(**kwargs)


def test_options_are_frozen_and_all_is_complete() -> None:
    o = AssignerOptions()
    with pytest.raises(AttributeError):
        o.strategy = "nearest"  # type: ignore[misc]
    assert Assigner().options == o


def test_reachable_within_the_goal_snap() -> None:
    g = np.zeros((40, 80), dtype=np.int8)  # 8 x 4 m at 0.1 m, walls around, a full wall at x = 4 m
    g[0, :] = g[-1, :] = 100
    g[:, 0] = g[:, -1] = 100
    g[:, 40] = 100
    robot = (1.0, 2.0)
    assert reachable_within(g, 0.1, (0.0, 0.0), robot, (3.0, 2.0), 0.3, 0.5)  # in the robot's room
    assert reachable_within(g, 0.1, (0.0, 0.0), robot, (4.5, 2.0), 0.3, 1.0)  # 0.8 m past the last reachable cell
    assert not reachable_within(g, 0.1, (0.0, 0.0), robot, (4.5, 2.0), 0.3, 0.5)
    assert not reachable_within(g, 0.1, (0.0, 0.0), robot, (7.0, 2.0), 0.3, 1.0)  # the other room
    assert not reachable_within(g, 0.1, (0.0, 0.0), robot, (50.0, 2.0), 0.3, 1.0)  # off the map
    # a goal the latest scans put inside a wall: the planner refuses it instead of moving it
    assert not reachable_within(g, 0.1, (0.0, 0.0), robot, (4.05, 2.0), 0.3, 1.0)
    assert reachable_within(g, 0.1, (0.0, 0.0), robot, (3.85, 2.0), 0.3, 1.0)


def _pocket_world(gap_cells: int) -> np.ndarray:
    """10 x 10 m at 5 cm: a 2.5 x 2.5 m pocket in the lower-left corner, its wall's door ``gap_cells`` wide."""
    g = np.zeros((200, 200), dtype=np.int8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 100
    g[50, :51] = 100  # the pocket's top wall (y = 2.5 m)
    g[:51, 50] = 100  # its right wall (x = 2.5 m)
    g[20:20 + gap_cells, 50] = 0  # the door in the right wall, from y = 1.0 m
    return g


def test_escape_target_leads_a_trapped_robot_out_through_a_door_too_narrow_for_the_inflation() -> None:
    from rrtcore.exploration import escape_target

    res = 0.05
    g = _pocket_world(gap_cells=17)  # 0.9 m between the jambs' cell centres: shut at 0.45, open at 0.40
    assert not reachable_within(g, res, (0, 0), (1.2, 1.4), (6.0, 6.0), 0.45, 0.5)
    found = escape_target(g, res, (0, 0), (1.2, 1.4), 0.45, 0.40)
    assert found is not None
    (x, y), cost = found
    assert x > 2.5 and 0.8 < y < 2.5  # outside the door, in the big room
    assert np.hypot(x - 2.5, y - 1.425) > 0.45 + 0.2  # clear of the jambs' inflation by more than a goal tolerance
    assert np.isfinite(travel_cost(g, res, (0, 0), (x, y), 0.45)[150, 150])  # from there the room is reachable
    assert 1.3 < cost < 2.5  # the way out through the door at 0.40
    assert escape_target(g, res, (0, 0), (6.0, 6.0), 0.45, 0.40) is None  # in the big room: not trapped
    sealed = _pocket_world(gap_cells=0)
    assert escape_target(sealed, res, (0, 0), (1.2, 1.4), 0.45, 0.40) is None  # no way out at any inflation
    narrow = _pocket_world(gap_cells=14)  # 0.75 m: too narrow at 0.40 as well
    assert escape_target(narrow, res, (0, 0), (1.2, 1.4), 0.45, 0.40) is None


# -- a fleet's coordination --------------------------------------------------------------------------------
@pytest.mark.parametrize("strategy", ["revenue", "umari", "nearest"])
def test_two_robots_are_not_sent_to_the_same_frontier_when_another_of_similar_value_exists(strategy: str) -> None:
    """Both robots stand nearer the right frontier; alone, each would take it. With the first robot's goal
    claimed, the second takes the left one (similar gain), for every strategy."""
    g = two_frontier_map((1, 59), (1, 59))
    first, second = centre(30, 62), centre(25, 60)
    opts = AssignerOptions(strategy=strategy, hysteresis_radius=0.0, gain_mode="area", info_radius=1.0)
    a = Assigner(opts).decide(g, RES, ORIGIN, first, left_right_points(), 0.0)
    assert a.goal is not None and a.goal[0] > 7.0, a.reason
    alone = Assigner(opts).decide(g, RES, ORIGIN, second, left_right_points(), 0.0)
    assert alone.goal is not None and alone.goal[0] > 7.0, alone.reason  # uncoordinated: the same frontier
    b = Assigner(opts)
    b.set_claims([a.goal])
    d = b.decide(g, RES, ORIGIN, second, left_right_points(), 0.0)
    assert d.goal is not None and d.goal[0] < 3.0, d.reason
    assert b.claim_discount([a.goal])[0] == pytest.approx(1.0)
    assert b.claim_discount([(a.goal[0] + opts.claim_radius, a.goal[1])])[0] == pytest.approx(0.0)


def test_a_claim_only_discounts_so_a_robot_still_goes_where_all_that_is_left_is_claimed() -> None:
    g = two_frontier_map((1, 59), (1, 2))  # only the left frontier has anything to see
    b = Assigner(AssignerOptions(hysteresis_radius=0.0, min_gain=0.05))
    b.set_claims([centre(30, 21)])
    d = b.decide(g, RES, ORIGIN, centre(30, 50), left_right_points(), 0.0)
    assert d.goal is not None and d.goal[0] < 3.0, d.reason
