"""FrontierDetector: frontier points on synthetic grids, global vs local trees, map growth, determinism, errors.

Oracles are independent of the detector's traversal: cells are classified straight from the grid with
numpy, 8-neighbourhoods are checked by slicing, and segments are checked with
:class:`~rrtcore.grid.OccupancyGridChecker` (whose exact traversal is tested in test_grid.py) and by dense
point sampling.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rrtcore.exploration.frontier_detector as frontier_module
from rrtcore.errors import OptionsError
from rrtcore.exploration import FrontierDetector, FrontierDetectorOptions, FrontierUpdate
from rrtcore.grid import OccupancyGridChecker

RES = 0.1  # [m/cell]
ORIGIN = (-1.0, -2.0)  # [m]
DOOR_ROWS = (18, 23)  # doorway rows [lo, hi) in the wall column
WALL_COL = 30


def room_grid() -> np.ndarray:
    """(40, 60) int8: a walled free room in columns 0..29, a wall in column 30 with a doorway in rows 18..22,
    and unknown space in columns 31..59 beyond it."""
    g = np.full((40, 60), -1, dtype=np.int8)
    g[:, :WALL_COL] = 0
    g[0, : WALL_COL + 1] = 100
    g[-1, : WALL_COL + 1] = 100
    g[:, 0] = 100
    g[:, WALL_COL] = 100
    g[DOOR_ROWS[0]:DOOR_ROWS[1], WALL_COL] = 0
    return g


ROBOT = np.array([0.5, 0.0])  # [m], inside the room


def centre(row: int, col: int, res: float = RES, origin: tuple[float, float] = ORIGIN) -> np.ndarray:
    return np.array([origin[0] + (col + 0.5) * res, origin[1] + (row + 0.5) * res])


def assert_frontiers_valid(grid: np.ndarray, res: float, origin: tuple[float, float], upd: FrontierUpdate,
                           point_kind: str, step: float) -> None:
    """Every frontier point: its cell is unknown and 8-adjacent to a free cell, it lies in that cell, its
    source node is in a free cell, and (boundary points) the edge source -> point crosses only free cells
    before reaching the point."""
    o = np.asarray(origin)
    assert upd.points.shape == upd.sources.shape == upd.cells.shape == (upd.points.shape[0], 2)
    known_free = (grid >= 0) & (grid < 50)
    strict = OccupancyGridChecker(grid, res, origin)  # unknown and occupied blocked
    no_walls = OccupancyGridChecker(grid, res, origin, unknown_is_free=True)  # occupied blocked only
    for p, s, (r, c) in zip(upd.points, upd.sources, upd.cells, strict=True):
        assert grid[r, c] == -1, f"frontier {p} in a known cell ({r}, {c}) = {grid[r, c]}"
        assert known_free[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2].any(), f"frontier {p} not next to free space"
        lo = o + np.array([c, r]) * res
        assert np.all(p >= lo - 1e-9) and np.all(p <= lo + res + 1e-9), f"frontier {p} outside its cell ({r}, {c})"
        assert strict.point_free(s), f"source {s} of frontier {p} is not in a free cell"
        if point_kind == "cell_center":
            np.testing.assert_allclose(p, centre(r, c, res, origin), atol=1e-12)
            assert np.linalg.norm(p - s) <= step + res
        else:
            assert np.linalg.norm(p - s) <= step + 1e-9
            assert no_walls.segment_free(s, p), f"edge {s} -> {p} crosses an occupied cell"
            assert strict.segment_first_hit(s, p) >= 1.0 - 1e-9, f"edge {s} -> {p} meets unknown before its end"
            ts = np.linspace(0.0, 1.0, 401)[:-1, None]  # dense samples strictly before the point
            assert strict.points_free(s + ts * (p - s)).all()


# -- the room with a doorway --------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["global", "local"])
@pytest.mark.parametrize("kind", ["cell_center", "boundary"])
def test_room_frontiers_only_beyond_the_doorway(mode: str, kind: str) -> None:
    grid = room_grid()
    step = 0.5
    det = FrontierDetector(FrontierDetectorOptions(mode=mode, step=step, iterations=1200, frontier_point=kind), rng=3)
    upd = det.grow(grid, RES, ORIGIN, ROBOT)
    assert upd.points.shape[0] > 0
    assert_frontiers_valid(grid, RES, ORIGIN, upd, kind, step)
    # the only unknown cells next to free space are the ones just past the doorway: column 31, rows 17..23
    assert np.all(upd.cells[:, 1] == WALL_COL + 1)
    assert np.all((upd.cells[:, 0] >= DOOR_ROWS[0] - 1) & (upd.cells[:, 0] <= DOOR_ROWS[1]))
    if kind == "boundary":  # entered through the vertical grid line x = 31 (or a corner on it)
        np.testing.assert_allclose(upd.points[:, 0], ORIGIN[0] + (WALL_COL + 1) * RES, atol=1e-9)
    assert upd.iterations == 1200
    assert upd.reason is None
    assert len({tuple(c) for c in upd.cells.tolist()}) == upd.points.shape[0]  # deduped per call
    assert upd.detections >= upd.points.shape[0]


def test_no_dedupe_reports_every_detection() -> None:
    opts = FrontierDetectorOptions(step=0.5, iterations=1200, dedupe=False)
    upd = FrontierDetector(opts, rng=3).grow(room_grid(), RES, ORIGIN, ROBOT)
    assert upd.points.shape[0] == upd.detections > len({tuple(c) for c in upd.cells.tolist()})


def test_tree_edges_are_free_and_short_on_a_static_map() -> None:
    grid = room_grid()
    det = FrontierDetector(FrontierDetectorOptions(step=0.4, iterations=600), rng=5)
    upd = det.grow(grid, RES, ORIGIN, ROBOT)
    edges = det.tree_edges()
    assert edges.shape == (det.node_count - 1, 2, 2) == (upd.nodes - 1, 2, 2)
    assert upd.added == upd.nodes - 1
    assert upd.added + upd.blocked + upd.detections + upd.stale <= upd.iterations
    strict = OccupancyGridChecker(grid, RES, ORIGIN)
    assert strict.segments_free(edges[:, 0], edges[:, 1]).all()
    assert np.all(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1) <= 0.4 + 1e-12)
    np.testing.assert_array_equal(det.nodes[0], ROBOT)
    assert FrontierDetector().tree_edges().shape == (0, 2, 2)


@pytest.mark.parametrize("mode", ["global", "local"])
def test_fully_known_map_yields_no_frontiers(mode: str) -> None:
    walled = room_grid()[:, : WALL_COL + 1].copy()
    walled[:, WALL_COL] = 100  # close the doorway: no unknown cell at all
    walled[10:12, 5:25] = 100  # and an obstacle inside
    open_map = np.zeros((30, 30), dtype=np.int8)  # free up to the grid's edge: the edge is not a frontier
    for grid in (walled, open_map):
        det = FrontierDetector(FrontierDetectorOptions(mode=mode, step=1.0, iterations=3000), rng=0)
        upd = det.grow(grid, RES, ORIGIN, ROBOT)
        assert upd.points.shape == (0, 2)
        assert upd.detections == 0
        assert upd.added > 100


@pytest.mark.parametrize("mode", ["global", "local"])
def test_first_non_free_cell_decides(mode: str) -> None:
    """Free | unknown | occupied: frontiers in the unknown column. Free | occupied | unknown: none (the
    unknown space is behind a closed wall)."""
    grid = np.zeros((12, 20), dtype=np.int8)
    grid[:, 10] = -1
    grid[:, 11:] = 100
    opts = FrontierDetectorOptions(mode=mode, step=3.0, iterations=500, frontier_point="boundary")
    upd = FrontierDetector(opts, rng=1).grow(grid, RES, (0.0, 0.0), (0.25, 0.55))
    assert upd.points.shape[0] > 0 and np.all(upd.cells[:, 1] == 10)
    assert upd.blocked == 0
    assert_frontiers_valid(grid, RES, (0.0, 0.0), upd, "boundary", 3.0)
    grid[:, 10] = 100
    grid[:, 11:] = -1
    upd = FrontierDetector(opts, rng=1).grow(grid, RES, (0.0, 0.0), (0.25, 0.55))
    assert upd.points.shape == (0, 2) and upd.detections == 0 and upd.blocked > 0


# -- global vs local --------------------------------------------------------------------------------------
def test_global_tree_keeps_growing_and_never_resets() -> None:
    grid = room_grid()
    det = FrontierDetector(FrontierDetectorOptions(mode="global", step=0.5, iterations=150), rng=7)
    before = np.empty((0, 2))
    total = 0
    for k in range(6):
        robot = ROBOT + np.array([0.2 * k, 0.1 * k])  # the robot moves; the root does not
        upd = det.grow(grid, RES, ORIGIN, robot)
        nodes = det.nodes
        assert nodes.shape[0] >= before.shape[0]
        np.testing.assert_array_equal(nodes[: before.shape[0]], before)  # old nodes are kept as they were
        np.testing.assert_array_equal(det.root, ROBOT)
        assert upd.resets == 0
        total += upd.points.shape[0]
        before = nodes
    assert before.shape[0] > 200
    assert total > 0
    assert det.total_frontiers == total
    assert det.total_iterations == 6 * 150
    assert det.total_resets == 0


def test_local_tree_is_rerooted_at_the_robot_after_a_detection() -> None:
    grid = room_grid()
    det = FrontierDetector(FrontierDetectorOptions(mode="local", step=0.5, iterations=1), rng=11)
    robot = np.array([1.2, 0.1])  # near the doorway
    grown = False
    for _ in range(2000):
        n_before = det.node_count
        upd = det.grow(grid, RES, ORIGIN, robot)
        if upd.points.shape[0]:
            assert grown, "the test wants a tree that had grown before it detected"
            assert upd.resets == 1
            assert det.node_count == 1
            np.testing.assert_array_equal(det.root, robot)
            break
        grown |= det.node_count > 1
        assert det.node_count >= n_before  # no reset without a detection
    else:
        pytest.fail("no frontier detected in 2000 iterations")

    det = FrontierDetector(FrontierDetectorOptions(mode="local", step=0.5, iterations=800), rng=11)
    other = np.array([0.8, -0.3])
    det.grow(grid, RES, ORIGIN, robot)
    upd = det.grow(grid, RES, ORIGIN, other)
    assert upd.detections > 1
    assert upd.resets == upd.detections  # one re-root per detection
    np.testing.assert_array_equal(det.root, other)


def test_local_reset_waits_for_a_free_robot_cell() -> None:
    grid = room_grid()
    det = FrontierDetector(FrontierDetectorOptions(mode="local", step=0.5, iterations=800), rng=2)
    det.grow(grid, RES, ORIGIN, ROBOT)
    in_wall = centre(20, 0)  # the robot reported inside the outer wall (e.g. a stale pose)
    root = det.root
    upd = det.grow(grid, RES, ORIGIN, in_wall)
    assert upd.detections > 0
    assert upd.resets == 0
    np.testing.assert_array_equal(det.root, root)  # the old tree kept growing
    upd = det.grow(grid, RES, ORIGIN, ROBOT + 0.3)
    assert upd.resets >= 1
    np.testing.assert_array_equal(det.root, ROBOT + 0.3)


def test_waits_for_a_robot_in_a_known_free_cell() -> None:
    unknown = np.full((20, 20), -1, dtype=np.int8)
    det = FrontierDetector(FrontierDetectorOptions(iterations=50), rng=0)
    upd = det.grow(unknown, RES, (0.0, 0.0), (1.0, 1.0))
    assert upd.iterations == 0
    assert upd.points.shape == (0, 2)
    assert upd.reason is not None and "waiting: robot at (1.000, 1.000) is not in a known free cell" in upd.reason
    assert det.root is None and det.node_count == 0
    upd = det.grow(room_grid(), RES, ORIGIN, (50.0, 0.0))  # off the map
    assert upd.reason is not None and "20x20" not in upd.reason and "40x60" in upd.reason
    upd = det.grow(room_grid(), RES, ORIGIN, ROBOT)
    assert upd.reason is None and det.node_count >= 1
    det.reset()
    assert det.root is None


# -- map changes between calls ---------------------------------------------------------------------------
def test_map_growth_keeps_world_coordinates() -> None:
    small = room_grid()
    det = FrontierDetector(FrontierDetectorOptions(mode="global", step=0.5, iterations=600), rng=4)
    det.grow(small, RES, ORIGIN, ROBOT)
    old_nodes = det.nodes

    # the mapper grows the grid by 20 cells on the left and bottom (origin shifts by -2 m) and 20 on the
    # right, and has seen a second room beyond the doorway (columns 31..49 of the old grid)
    pad = 20
    big = np.full((small.shape[0] + pad, small.shape[1] + 2 * pad), -1, dtype=np.int8)
    big[pad:, pad:pad + small.shape[1]] = small
    big[pad + 1:pad + 39, pad + 31:pad + 50] = 0
    big[pad:pad + 40, pad + 50] = 100
    big[pad, pad + 30:pad + 51] = 100
    big[pad + 39, pad + 30:pad + 51] = 100
    big[pad + 25:pad + 28, pad + 50] = 0  # a second doorway to unknown space
    origin2 = (ORIGIN[0] - pad * RES, ORIGIN[1] - pad * RES)
    upd = det.grow(big, RES, origin2, ROBOT + 1.0)
    np.testing.assert_array_equal(det.nodes[: old_nodes.shape[0]], old_nodes)
    assert_frontiers_valid(big, RES, origin2, upd, "cell_center", 0.5)
    upd2 = det.grow(big, RES, origin2, ROBOT + 1.0)
    assert_frontiers_valid(big, RES, origin2, upd2, "cell_center", 0.5)
    cells = np.concatenate([upd.cells, upd2.cells])
    assert np.any(cells[:, 1] == pad + 51)  # found the second doorway
    new = det.nodes[old_nodes.shape[0]:]
    assert np.any(new[:, 0] > ORIGIN[0] + (WALL_COL + 1) * RES)  # the tree grew into the second room

    # a grid that no longer holds the old nodes (shifted away): extensions from them are stale, no crash
    shifted_origin = (ORIGIN[0] + 100.0, ORIGIN[1])
    upd3 = det.grow(small, RES, shifted_origin, ROBOT)
    assert upd3.points.shape == (0, 2)
    assert upd3.stale == upd3.iterations


# -- random grids ---------------------------------------------------------------------------------------------
@st.composite
def blob_grids(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float, tuple[float, float]]:
    rows, cols = draw(st.integers(6, 24)), draw(st.integers(6, 24))
    seed = draw(st.integers(0, 2**32 - 1))
    r = np.random.default_rng(seed)
    coarse = r.choice(np.array([-1, 0, 0, 100], dtype=np.int8), size=(rows // 3 + 1, cols // 3 + 1))
    g = np.kron(coarse, np.ones((3, 3), dtype=np.int8))[:rows, :cols].copy()  # blobs of 3x3 cells
    noise = r.random((rows, cols)) < 0.1
    g[noise] = r.choice(np.array([-1, 0, 100], dtype=np.int8), size=int(noise.sum()))
    free = np.argwhere(g == 0)
    if free.size == 0:
        g[0, 0] = 0
        free = np.array([[0, 0]])
    res = draw(st.sampled_from([0.05, 0.1, 0.25]))
    origin = (draw(st.floats(-5, 5)), draw(st.floats(-5, 5)))
    rr, cc = free[r.integers(free.shape[0])]
    robot = np.array([origin[0] + (cc + r.random()) * res, origin[1] + (rr + r.random()) * res])
    return g, robot, res, origin


@settings(max_examples=40, deadline=None)
@given(blob_grids(), st.sampled_from(["global", "local"]), st.sampled_from(["cell_center", "boundary"]),
       st.integers(0, 1000))
def test_random_grids_frontiers_are_valid(case: tuple, mode: str, kind: str, seed: int) -> None:
    grid, robot, res, origin = case
    step = 4 * res
    det = FrontierDetector(FrontierDetectorOptions(mode=mode, step=step, iterations=60, frontier_point=kind),
                           rng=seed)
    upd = det.grow(grid, res, origin, robot)
    assert_frontiers_valid(grid, res, origin, upd, kind, step)
    if not (grid == -1).any():
        assert upd.detections == 0


@settings(max_examples=60, deadline=None)
@given(blob_grids(), st.integers(0, 1000))
def test_traversal_agrees_with_the_grid_checker(case: tuple, seed: int) -> None:
    """The first non-free cell: same entry parameter as OccupancyGridChecker with unknown blocked, and it
    is occupied exactly when the occupied-only checker enters a blocked cell at the same parameter."""
    grid, robot, res, origin = case
    strict = OccupancyGridChecker(grid, res, origin)
    no_walls = OccupancyGridChecker(grid, res, origin, unknown_is_free=True)
    g = frontier_module._Grid(strict)
    r = np.random.default_rng(seed)
    lo, hi = strict.bounds[:, 0], strict.bounds[:, 1]
    for b in r.uniform(lo, hi, size=(20, 2)):
        ua, w = g.grid_xy(*robot), g.grid_xy(*b)
        assert ua is not None and w is not None
        t, cell = g.first_nonfree(*ua, *w)
        t_ref = strict.segment_first_hit(robot, b)
        assert t == t_ref or (t_ref > 1.0 and t == np.inf)
        if cell >= 0:
            row, col = divmod(cell, grid.shape[1])
            occupied = grid[row, col] >= 50
            assert occupied == (no_walls.segment_first_hit(robot, b) == t)
            assert (grid[row, col] == -1) != occupied


# -- determinism, errors, API -------------------------------------------------------------------------------
def test_same_seed_same_result() -> None:
    grid = room_grid()
    runs = []
    for seed in (9, 9, 10):
        det = FrontierDetector(FrontierDetectorOptions(mode="local", step=0.5, iterations=400),
                               rng=np.random.default_rng(seed))
        pts = [det.update(grid, RES, ORIGIN, ROBOT) for _ in range(3)]
        runs.append((np.concatenate(pts), det.tree_edges()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert runs[0][1].shape != runs[2][1].shape or not np.array_equal(runs[0][1], runs[2][1])


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"mode": "both"}, "unknown mode 'both'; choose one of: global, local"),
    ({"frontier_point": "centroid"}, "unknown frontier_point 'centroid'; choose one of: cell_center, boundary"),
    ({"step": 0.0}, "step must be a finite number > 0 [m], got 0.0"),
    ({"step": float("nan")}, "step must be a finite number > 0 [m], got nan"),
    ({"step": "1"}, "step must be a finite number > 0 [m], got '1'"),
    ({"iterations": 0}, "iterations must be an integer >= 1, got 0"),
    ({"iterations": 2.5}, "iterations must be an integer >= 1, got 2.5"),
    ({"occupied_threshold": 101}, "occupied_threshold must be an integer in [1, 100], got 101"),
    ({"dedupe": 1}, "dedupe must be a bool, got 1"),
])
def test_option_validation(kwargs: dict, message: str) -> None:
    with pytest.raises(OptionsError) as exc:
        FrontierDetectorOptions(**kwargs)
    assert str(exc.value) == f"FrontierDetectorOptions: {message}"


def test_options_are_frozen_and_checked_by_the_detector() -> None:
    opts = FrontierDetectorOptions()
    with pytest.raises(AttributeError):
        opts.step = 2.0  # type: ignore[misc]
    with pytest.raises(OptionsError, match="options must be a FrontierDetectorOptions, got dict"):
        FrontierDetector({"mode": "local"})  # type: ignore[arg-type]
    assert FrontierDetector().options == FrontierDetectorOptions()
    assert "mode='global'" in repr(FrontierDetector())


@pytest.mark.parametrize("backend", ["compiled", "reference"])
def test_update_input_errors(backend: str) -> None:
    det = FrontierDetector(FrontierDetectorOptions(backend=backend), rng=0)
    bad = room_grid()
    bad[3, 4] = 7 - 120
    with pytest.raises(OptionsError, match=r"^FrontierDetector.update: (OccupancyGridChecker: )?grid values must be "
                                           r"-1 \(unknown\) or 0..100, got -113 at grid\[3, 4\] \(1 bad cell\(s\)\)"):
        det.update(bad, RES, ORIGIN, ROBOT)
    with pytest.raises(OptionsError, match=r"grid must hold integers"):
        det.update(room_grid().astype(float), RES, ORIGIN, ROBOT)
    with pytest.raises(OptionsError, match=r"origin must be \(x, y\) \[m\], got 3.0"):
        det.update(room_grid(), RES, 3.0, ROBOT)
    with pytest.raises(OptionsError, match=r"resolution must be a finite number > 0"):
        det.update(room_grid(), -0.1, ORIGIN, ROBOT)
    with pytest.raises(OptionsError, match=r"robot_xy must be a finite \(x, y\) \[m\], got \(1.0, nan\)"):
        det.update(room_grid(), RES, ORIGIN, (1.0, float("nan")))
    with pytest.raises(OptionsError, match=r"robot_xy must be a finite \(x, y\) \[m\], got 'here'"):
        det.update(room_grid(), RES, ORIGIN, "here")  # type: ignore[arg-type]


def test_update_returns_the_points_array() -> None:
    det = FrontierDetector(FrontierDetectorOptions(step=0.5, iterations=1000), rng=3)
    pts = det.update(room_grid(), RES, ORIGIN, ROBOT)
    assert isinstance(pts, np.ndarray) and pts.dtype == np.float64 and pts.ndim == 2 and pts.shape[1] == 2


# -- the compiled backend against the reference loop -----------------------------------------------------------
def _grown_room(step: int) -> np.ndarray:
    """The room, and from the third update on the space beyond the doorway explored (a bigger map too)."""
    g = room_grid()
    if step < 2:
        return g
    big = np.full((50, 70), -1, dtype=np.int8)
    big[:40, :60] = g
    big[:40, 31:45] = 0
    big[6, 31:45] = 100
    return big


@pytest.mark.parametrize("mode", ["global", "local"])
@pytest.mark.parametrize("point_kind", ["cell_center", "boundary"])
@pytest.mark.parametrize("dedupe", [True, False])
def test_compiled_backend_equals_the_reference(mode: str, point_kind: str, dedupe: bool) -> None:
    """Same seed, same maps: the same frontier points, sources, cells, counts and tree, update by update (a map
    that grows, a robot that leaves the free space for one update: the local tree's reset waits)."""
    for seed in range(2):
        runs = []
        for backend in ("reference", "compiled"):
            det = FrontierDetector(FrontierDetectorOptions(mode=mode, step=0.7, iterations=200,
                                                           frontier_point=point_kind, dedupe=dedupe,
                                                           backend=backend), rng=seed)
            ups = [det.grow(_grown_room(k), RES, ORIGIN, ROBOT if k != 3 else (2.0, 1.9)) for k in range(6)]
            runs.append((det, ups))
        (ref, ref_ups), (cmp, cmp_ups) = runs
        for a, b in zip(ref_ups, cmp_ups, strict=True):
            for f in ("points", "sources", "cells"):
                np.testing.assert_array_equal(getattr(b, f), getattr(a, f))
            assert (b.iterations, b.added, b.blocked, b.stale, b.detections, b.resets, b.nodes, b.reason) == (
                a.iterations, a.added, a.blocked, a.stale, a.detections, a.resets, a.nodes, a.reason)
        assert sum(u.points.shape[0] for u in ref_ups) > 0
        np.testing.assert_array_equal(cmp.nodes, ref.nodes)
        np.testing.assert_array_equal(cmp.tree_edges(), ref.tree_edges())
        assert (cmp.total_iterations, cmp.total_frontiers, cmp.total_resets) == (
            ref.total_iterations, ref.total_frontiers, ref.total_resets)


def test_compiled_backend_waits_for_a_free_robot_and_grows_past_its_capacity() -> None:
    for backend in ("reference", "compiled"):
        det = FrontierDetector(FrontierDetectorOptions(step=0.3, iterations=1500, backend=backend), rng=5)
        up = det.grow(room_grid(), RES, ORIGIN, (-0.95, 0.0))  # in the wall column
        assert up.iterations == 0 and up.reason is not None and "not in a known free cell" in up.reason
        free = room_grid()
        free[free == -1] = 0  # nothing unknown: every extension that misses a wall joins the tree
        for _ in range(3):
            det.grow(free, RES, ORIGIN, ROBOT)
        assert det.node_count > 1024  # past the compiled tree's first capacity
    assert FrontierDetector(FrontierDetectorOptions(backend="reference"))._compiled is False


def test_backend_option_is_checked() -> None:
    with pytest.raises(OptionsError, match=r"^FrontierDetectorOptions: unknown backend 'fast'; choose one of: auto, "
                                           r"compiled, reference$"):
        FrontierDetectorOptions(backend="fast")
