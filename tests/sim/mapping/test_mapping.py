"""Tests of sim.mapping: exact ray traversal, log-odds updates, growth, exports, map files, accuracy."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim import mapping
from sim.mapping import (
    CellBox,
    MapFileError,
    MappingError,
    OccupancyMapper,
    load_map_server,
    map_accuracy,
    ray_cells,
    save_map_server,
)
from sim.mapping.images import read_pgm

EPS = 1e-9  # [cells] ties closer than this to a grid line may go either way


def test_every_public_name_exists() -> None:
    for name in mapping.__all__:
        assert hasattr(mapping, name), name


# -- exact traversal -----------------------------------------------------------------------------
def _segment_touches_box(p: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Liang-Barsky: does the closed segment p->q meet the closed box [lo, hi]?"""
    t0, t1 = 0.0, 1.0
    d = q - p
    for k in range(2):
        if d[k] == 0.0:
            if not lo[k] <= p[k] <= hi[k]:
                return False
            continue
        with np.errstate(over="ignore"):  # a tiny d[k] gives infinite parameters, which is right
            ta, tb = (lo[k] - p[k]) / d[k], (hi[k] - p[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
    return t0 <= t1


def _check_beam(start: np.ndarray, end: np.ndarray, cells: set[tuple[int, int]]) -> None:
    """Brute-force supercover check of one beam's cell set (row, col)."""
    # 1. dense sampling: every sampled point's cell is traversed (up to EPS ties on grid lines)
    n = int(np.abs(end - start).max() * 400) + 2  # <= 1/400 cell apart
    t = np.linspace(0.0, 1.0, n)
    pts = start + t[:, None] * (end - start)  # (n, 2) x, y
    keys = np.array([r * 1_000_003 + c for r, c in cells])
    ok = np.zeros(n, dtype=bool)
    for dx in (-EPS, 0.0, EPS):
        for dy in (-EPS, 0.0, EPS):
            col = np.floor(pts[:, 0] + dx).astype(np.int64)
            row = np.floor(pts[:, 1] + dy).astype(np.int64)
            ok |= np.isin(row * 1_000_003 + col, keys)
    assert ok.all(), f"sampled point {pts[~ok][0]} of {start}->{end} is in no traversed cell"
    # 2. every traversed cell is met by the segment (closed cell, EPS slack)
    ties = 0
    for r, c in cells:
        lo, hi = np.array([c - EPS, r - EPS]), np.array([c + 1 + EPS, r + 1 + EPS])
        assert _segment_touches_box(start, end, lo, hi), f"cell (row {r}, col {c}) is not on {start}->{end}"
        ties += not _segment_touches_box(start, end, lo + 2 * EPS, hi - 2 * EPS)
    # 3. apart from cells it only grazes within EPS, no more cells than grid lines crossed + 1 (a 4-connected
    # walk: no cell beside the path is taken)
    fs, fe = np.floor(start), np.floor(end)
    assert len(cells) - ties <= 1 + int(abs(fe[0] - fs[0]) + abs(fe[1] - fs[1]))


def _cells_by_beam(beam: np.ndarray, row: np.ndarray, col: np.ndarray, n: int) -> list[set[tuple[int, int]]]:
    out: list[set[tuple[int, int]]] = [set() for _ in range(n)]
    for b, r, c in zip(beam.tolist(), row.tolist(), col.tolist(), strict=True):
        out[b].add((r, c))
    return out


coord = st.floats(min_value=-40.0, max_value=40.0, allow_nan=False)
# starts and ends on exact grid lines and corners too: hypothesis tries small integers and halves
special = st.sampled_from([0.0, 1.0, 2.0, 0.5, -3.0, 7.25])


@settings(max_examples=150, deadline=None)
@given(start=st.tuples(st.one_of(coord, special), st.one_of(coord, special)),
       ends=st.lists(st.tuples(st.one_of(coord, special), st.one_of(coord, special)), min_size=1, max_size=6))
def test_traversal_equals_brute_force_supercover(start: tuple[float, float],
                                                 ends: list[tuple[float, float]]) -> None:
    s = np.array(start)
    e = np.array(ends)
    beam, row, col = ray_cells(s, e)
    for i, cells in enumerate(_cells_by_beam(beam, row, col, len(ends))):
        _check_beam(s, e[i], cells)


@settings(max_examples=60, deadline=None)
@given(start=st.tuples(coord, coord), yaw=st.floats(-4.0, 4.0), reach=st.floats(0.0, 30.0))
def test_traversal_of_lidar_like_beams(start: tuple[float, float], yaw: float, reach: float) -> None:
    """Beams built like integrate's (cos/sin of an angle), including the exact axis directions."""
    angles = np.concatenate((np.linspace(-np.pi, np.pi, 16, endpoint=False) + yaw, [0.0, np.pi / 2, np.pi]))
    s = np.array(start)
    e = s + reach * np.stack((np.cos(angles), np.sin(angles)), axis=1)
    beam, row, col = ray_cells(s, e)
    for i, cells in enumerate(_cells_by_beam(beam, row, col, len(angles))):
        _check_beam(s, e[i], cells)


def test_traversal_known_cases() -> None:
    cases = {
        # along a row, ending exactly on a grid line: the end's own cell (floor rule) is included
        ((0.5, 0.5), (3.0, 0.5)): {(0, 0), (0, 1), (0, 2), (0, 3)},
        # leftwards from a start exactly on a line: it leaves cell 2 at once
        ((2.0, 0.5), (0.5, 0.5)): {(0, 2), (0, 1), (0, 0)},
        # exact diagonal through corners: the cells it enters, not the corner-touching ones
        ((0.5, 0.5), (2.5, 2.5)): {(0, 0), (1, 1), (2, 2)},
        ((2.5, 2.5), (0.5, 0.5)): {(2, 2), (1, 1), (0, 0)},
        # lying on the grid line y = 1: the row above it (floor rule)
        ((0.5, 1.0), (2.5, 1.0)): {(1, 0), (1, 1), (1, 2)},
        ((0.3, 0.2), (0.7, 0.9)): {(0, 0)},
        # slope -1 leftwards-up through the corners (-1, 0) and (-2, 1)
        ((-0.5, -0.5), (-2.5, 1.5)): {(-1, -1), (0, -2), (1, -3)},
    }
    for (s, e), expected in cases.items():
        _, row, col = ray_cells(s, [e])
        got = set(zip(row.tolist(), col.tolist(), strict=True))
        assert got == expected, f"{s}->{e}: got {sorted(got)}, expected {sorted(expected)}"


def test_integrate_marks_exactly_the_traversed_cells(rng: np.random.Generator) -> None:
    for _ in range(20):
        mapper = OccupancyMapper(resolution=0.1, size_m=(10.0, 10.0), origin=(-5.0, -5.0))
        pose = np.array([*rng.uniform(-1.0, 1.0, 2), rng.uniform(-np.pi, np.pi)])
        angle, rng_m = rng.uniform(-np.pi, np.pi), rng.uniform(0.05, 3.5)
        mapper.integrate([rng_m], [angle], pose, max_range=4.0)
        changed = set(zip(*np.nonzero(mapper.log_odds), strict=True))
        u = mapper.world_to_grid(pose[:2])[0]
        e = mapper.world_to_grid(pose[:2] + rng_m * np.array([np.cos(angle + pose[2]), np.sin(angle + pose[2])]))
        _, row, col = ray_cells(u, e)
        assert changed == set(zip(row.tolist(), col.tolist(), strict=True))
        end_cell = tuple(np.floor(e[0, ::-1]).astype(int))
        assert mapper.log_odds[end_cell] == np.float32(mapper.options.l_occ)


# -- log-odds updates ---------------------------------------------------------------------------
def _mapper(**kw: float) -> OccupancyMapper:
    return OccupancyMapper(resolution=0.05, size_m=(10.0, 10.0), origin=(-5.0, -5.0), **kw)


def test_no_return_beams_clear_to_max_range_and_mark_nothing_occupied() -> None:
    mapper = _mapper()
    n = 90
    angles = np.linspace(-np.pi, np.pi, n, endpoint=False)
    ranges = np.full(n, np.inf)
    ranges[::3] = np.nan
    ranges[1::3] = 3.0  # == max_range: no return
    info = mapper.integrate(ranges, angles, (0.013, 0.027, 0.0), max_range=3.0)
    assert info.n_occupied == 0 and info.n_returns == 0 and info.n_no_return == n
    assert (mapper.log_odds <= 0.0).all()
    assert (mapper.to_ros_grid() != 100).all()
    # free right up to max_range along each beam, nothing beyond it
    for a in angles[:5]:
        d = np.array([np.cos(a), np.sin(a)])
        near, far = mapper.world_to_grid([np.array([0.013, 0.027]) + 2.99 * d,
                                          np.array([0.013, 0.027]) + 3.1 * d]).astype(int)
        assert mapper.log_odds[near[1], near[0]] < 0.0
        assert mapper.log_odds[far[1], far[0]] == 0.0


def test_each_cell_updated_once_per_scan() -> None:
    mapper = _mapper()
    n = 100
    angles = np.linspace(-0.05, 0.05, n)  # 100 beams through the same cells near the sensor
    info = mapper.integrate(np.full(n, 2.0), angles, (0.012, 0.024, 0.3), max_range=5.0)
    l_free = np.float32(mapper.options.l_free)
    u = mapper.world_to_grid([0.012, 0.024])[0].astype(int)
    assert mapper.log_odds[u[1], u[0]] == l_free  # crossed by all 100 beams: one l_free
    values = mapper.log_odds[mapper.log_odds != 0.0]
    assert set(np.unique(values).tolist()) <= {float(l_free), float(np.float32(mapper.options.l_occ))}
    assert info.n_free == np.count_nonzero(mapper.log_odds == l_free)
    assert info.n_occupied == np.count_nonzero(mapper.log_odds > 0.0)
    assert info.n_free + info.n_occupied == np.count_nonzero(mapper.log_odds)


def test_occupied_wins_over_free_in_one_scan() -> None:
    mapper = _mapper()
    # beam 0 ends at x = 1.025 (cell centre); beam 1 passes through that cell to x = 2
    info = mapper.integrate([1.025, 2.0], [0.0, 0.0], (0.0125, 0.0125, 0.0), max_range=5.0)
    hit = mapper.world_to_grid([1.025, 0.0125])[0].astype(int)
    assert mapper.log_odds[hit[1], hit[0]] == np.float32(mapper.options.l_occ)
    assert info.n_occupied == 2  # the two end cells
    beyond = mapper.world_to_grid([1.5, 0.0125])[0].astype(int)
    assert mapper.log_odds[beyond[1], beyond[0]] == np.float32(mapper.options.l_free)


def test_log_odds_are_clamped() -> None:
    mapper = _mapper(l_min=-1.0, l_max=2.0)
    angles = np.linspace(-np.pi, np.pi, 180, endpoint=False)
    for _ in range(12):
        mapper.integrate(np.full(180, 2.0), angles, (0.0, 0.0, 0.0), max_range=5.0)
    lo = mapper.log_odds
    assert lo.min() == np.float32(-1.0) and lo.max() == np.float32(2.0)
    u = mapper.world_to_grid([0.0, 0.0])[0].astype(int)
    assert lo[u[1], u[0]] == np.float32(-1.0)
    # one contrary scan moves a clamped cell by one step only
    mapper.integrate(np.full(180, np.inf), angles, (0.0, 0.0, 0.0), max_range=5.0)
    assert mapper.log_odds.max() == np.float32(np.float32(2.0) + np.float32(-0.4))


def test_skipped_beams_and_bad_scans() -> None:
    mapper = _mapper()
    info = mapper.integrate([0.0, -1.0, 0.05, -np.inf, 1.0], np.zeros(5), (0.0, 0.0, 0.0), 5.0, min_range=0.1)
    assert (info.n_beams, info.n_returns, info.n_skipped) == (1, 1, 4)
    with pytest.raises(MappingError, match=r"scan_ranges \(3,\) and angles \(2,\)"):
        mapper.integrate([1.0, 1.0, 1.0], [0.0, 0.1], (0.0, 0.0, 0.0))
    with pytest.raises(MappingError, match="pose must be finite"):
        mapper.integrate([1.0], [0.0], (0.0, np.nan, 0.0))
    with pytest.raises(MappingError, match="angles must be finite"):
        mapper.integrate([1.0], [np.inf], (0.0, 0.0, 0.0))
    with pytest.raises(MappingError, match="min_range < max_range"):
        mapper.integrate([1.0], [0.0], (0.0, 0.0, 0.0), max_range=1.0, min_range=2.0)
    empty = mapper.integrate([np.nan], [0.0], (0.0, 0.0, 0.0), max_range=1.0)
    assert empty.n_no_return == 1 and empty.n_occupied == 0


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"l_free": 0.4}, "l_free must be < 0"),
    ({"l_occ": -1.0}, "l_occ must be > 0"),
    ({"l_min": 1.0}, "need l_min < 0 < l_max"),
    ({"free_threshold": 0.6}, "need 0 < free_threshold < 0.5 < occupied_threshold < 1"),
    ({"resolution": 0.0}, "resolution must be a finite number > 0, got 0.0"),
    ({"size_m": (10.0,)}, "size_m must be"),
    ({"origin": (1.0, np.nan)}, "origin must be finite"),
    ({"resolution": 0.001, "max_cells": 1000}, "more than max_cells=1000"),
])
def test_bad_options_say_what_is_wrong(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(MappingError, match=message):
        OccupancyMapper(**kwargs)  # type: ignore[arg-type]


# -- growth, exports ----------------------------------------------------------------------------
def test_origin_none_centres_on_first_pose() -> None:
    mapper = OccupancyMapper(resolution=0.1, size_m=(20.0, 10.0))
    mapper.integrate([1.0], [0.0], (3.0, -2.0, 0.0))
    assert mapper.origin == pytest.approx((-7.0, -7.0))
    assert mapper.metadata == mapping.MapMetadata(0.1, mapper.origin, 200, 100)


def test_grows_when_the_robot_leaves_and_keeps_old_cells_in_place(rng: np.random.Generator) -> None:
    mapper = _mapper()  # [-5, 5]^2
    angles = np.linspace(-np.pi, np.pi, 120, endpoint=False)
    mapper.integrate(rng.uniform(1.0, 3.0, 120), angles, (0.0, 0.0, 0.2), max_range=4.0)
    before = mapper.log_odds.copy()
    old_origin = mapper.origin
    rows, cols = np.nonzero(before)
    centres = np.stack((old_origin[0] + (cols + 0.5) * 0.05, old_origin[1] + (rows + 0.5) * 0.05), axis=1)

    info = mapper.integrate(np.full(120, np.inf), angles, (-4.0, 4.5, 0.0), max_range=3.0)  # out left and top
    assert info.grew
    h, w = mapper.shape
    ox, oy = mapper.origin
    assert ox <= -4.0 - 3.0 - 5.0 + 1e-9 and oy == pytest.approx(old_origin[1])  # >= 5 m margin on the left
    assert oy + h * 0.05 >= 4.5 + 3.0 + 5.0 - 1e-9 and ox + w * 0.05 == pytest.approx(5.0)
    assert info.shift == (round((old_origin[0] - ox) / 0.05), 0)
    # old content at the same world coordinates (cells the new scan did not touch)
    g = np.floor(mapper.world_to_grid(centres)).astype(int)
    new_vals = mapper.log_odds[g[:, 1], g[:, 0]]
    b = info.bbox  # holds every cell the new scan updated (test_update_box_is_tight...)
    untouched = (g[:, 1] < b.row0) | (g[:, 1] >= b.row1) | (g[:, 0] < b.col0) | (g[:, 0] >= b.col1)
    assert untouched.sum() > 1000
    assert np.array_equal(new_vals[untouched], before[rows, cols][untouched])
    assert mapper.region(info.bbox).shape == info.bbox.shape

    info = mapper.integrate(np.full(120, np.inf), angles, (6.0, -6.0, 0.0), max_range=3.0)  # right and bottom
    assert info.grew and info.shift[0] == 0 and info.shift[1] > 0


def test_update_box_is_tight_and_region_matches_the_export(rng: np.random.Generator) -> None:
    mapper = _mapper()
    angles = np.linspace(-1.0, 2.0, 60)
    mapper.integrate(rng.uniform(0.5, 3.0, 60), angles, (0.5, 0.3, 0.0), max_range=3.5)
    before = mapper.log_odds.copy()
    info = mapper.integrate(rng.uniform(0.5, 3.0, 60), angles, (-1.0, -0.7, 2.0), max_range=3.5)
    changed = np.argwhere(mapper.log_odds != before)
    assert CellBox(*changed.min(axis=0), *(changed.max(axis=0) + 1)) == info.bbox
    assert np.array_equal(mapper.region(info.bbox), mapper.to_ros_grid()[info.bbox.slices])
    with pytest.raises(MappingError, match="is not inside the 200 x 200 grid"):
        mapper.region((0, 0, 201, 5))


def test_ros_export_thresholds() -> None:
    mapper = _mapper()
    mapper.integrate([1.0], [0.0], (0.0125, 0.0125, 0.0), max_range=5.0)
    grid = mapper.to_ros_grid()
    p = mapper.probabilities()
    assert grid.dtype == np.int8
    assert set(np.unique(grid).tolist()) == {-1, 0, 100}
    assert np.array_equal(grid == 100, p >= 0.65) and np.array_equal(grid == 0, p <= 0.45)
    assert np.all(p[grid == -1] == 0.5)


# -- accuracy on a synthetic room ---------------------------------------------------------------
def _cast(walls: np.ndarray, pose: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Exact ranges from pose along sensor angles to wall segments (m, 4) [x0, y0, x1, y1]; inf if none."""
    d = np.stack((np.cos(angles + pose[2]), np.sin(angles + pose[2])), axis=1)[:, None, :]  # (n, 1, 2)
    a, b = walls[None, :, :2], walls[None, :, 2:]
    w = b - a
    ap = a - pose[None, None, :2]
    cross = d[..., 0] * w[..., 1] - d[..., 1] * w[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ap[..., 0] * w[..., 1] - ap[..., 1] * w[..., 0]) / cross
        s = (ap[..., 0] * d[..., 1] - ap[..., 1] * d[..., 0]) / cross
    ok = (cross != 0.0) & (t > 0.0) & (s >= 0.0) & (s <= 1.0)
    return np.where(ok, t, np.inf).min(axis=1)


def _box(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]


def _rasterize_axis_walls(walls: np.ndarray, origin: tuple[float, float], res: float,
                          shape: tuple[int, int]) -> np.ndarray:
    truth = np.zeros(shape, dtype=bool)
    for x0, y0, x1, y1 in walls:
        c0, c1 = sorted((math.floor((x0 - origin[0]) / res), math.floor((x1 - origin[0]) / res)))
        r0, r1 = sorted((math.floor((y0 - origin[1]) / res), math.floor((y1 - origin[1]) / res)))
        truth[r0:r1 + 1, c0:c1 + 1] = True
    return truth


def test_synthetic_room_is_mapped_accurately() -> None:
    walls = np.array(_box(-3.013, -2.987, 3.021, 2.994) + _box(0.812, 0.633, 1.437, 1.218))
    mapper = OccupancyMapper(resolution=0.05, size_m=(10.0, 10.0), origin=(-5.0, -5.0))
    angles = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    for pose in ([0.0, 0.0, 0.0], [-2.0, -1.5, 0.7], [2.1, -1.9, 2.0], [-1.7, 2.2, -1.0], [2.3, 2.2, 3.0]):
        ranges = _cast(walls, np.array(pose), angles)
        assert np.isfinite(ranges).all() and ranges.max() < 8.0
        mapper.integrate(ranges, angles, pose, max_range=8.0)
    grid = mapper.to_ros_grid()
    truth = _rasterize_axis_walls(walls, (-5.0, -5.0), 0.05, grid.shape)
    acc = map_accuracy(grid, mapper.origin, 0.05, truth, (-5.0, -5.0), 0.05)
    observed = np.count_nonzero(grid != -1)
    assert observed > 13_000  # the room is 120 x 120 cells
    assert acc >= 0.98, f"accuracy {acc:.4f} on {observed} observed cells"
    assert np.count_nonzero((grid == 100) & truth) > 0.9 * np.count_nonzero(grid == 100)


def test_map_accuracy_resamples_truth_by_cell_centres() -> None:
    fine = np.zeros((100, 100), dtype=bool)  # 0.01 m truth over [0, 1]^2
    fine[40:60, 20:30] = True
    grid = np.full((20, 20), -1, dtype=np.int8)  # 0.05 m map over [0, 1]^2
    grid[:, :10] = 0
    grid[8:12, 4:6] = 100  # exactly the truth's block [0.2, 0.3] x [0.4, 0.6]
    assert map_accuracy(grid, (0.0, 0.0), 0.05, fine, (0.0, 0.0), 0.01) == 1.0
    grid[0, 0] = 100
    grid[8, 4] = 0
    assert map_accuracy(grid, (0.0, 0.0), 0.05, fine, (0.0, 0.0), 0.01) == pytest.approx(1 - 2 / 200)
    # a truth shifted by one map cell; outside the truth counts as free
    assert map_accuracy(grid, (0.0, 0.0), 0.05, fine[:, 5:], (0.05, 0.0), 0.01) == pytest.approx(1 - 2 / 200)
    assert math.isnan(map_accuracy(np.full((3, 3), -1, np.int8), (0, 0), 0.05, fine, (0, 0), 0.01))


# -- map_server files ---------------------------------------------------------------------------
def _scanned_mapper(rng: np.random.Generator) -> OccupancyMapper:
    mapper = OccupancyMapper(resolution=0.05, size_m=(6.0, 4.0), origin=(-3.1, -2.05))
    angles = np.linspace(-np.pi, np.pi, 180, endpoint=False)
    mapper.integrate(rng.uniform(0.5, 1.8, 180), angles, (0.3, 0.1, 0.4), max_range=2.0)
    return mapper


def test_map_server_round_trip(tmp_path: Path, rng: np.random.Generator) -> None:
    mapper = _scanned_mapper(rng)
    yaml_path, pgm_path = mapper.save_map_server(tmp_path / "room")
    assert (yaml_path.name, pgm_path.name) == ("room.yaml", "room.pgm")
    text = yaml_path.read_text()
    for line in ("image: room.pgm", "resolution: 0.05", "origin: [-3.1, -2.05, 0.0]", "negate: 0",
                 "occupied_thresh: 0.65", "free_thresh: 0.196"):
        assert line in text.splitlines()
    data = pgm_path.read_bytes()
    assert data.startswith(b"P5\n")
    header_end = data.index(b"\n255\n") + 5
    pixels = np.frombuffer(data[header_end:], dtype=np.uint8).reshape(80, 120)
    grid = mapper.to_ros_grid()
    assert set(np.unique(pixels).tolist()) == {0, 205, 254}
    assert np.array_equal(pixels[::-1] == 0, grid == 100)  # image row 0 is the top (max y)
    assert np.array_equal(pixels[::-1] == 254, grid == 0)

    loaded, res, origin = load_map_server(yaml_path)
    assert loaded.dtype == np.int8 and np.array_equal(loaded, grid)
    assert res == 0.05 and origin == (-3.1, -2.05)


def test_load_hand_written_p2_pgm_with_negate(tmp_path: Path) -> None:
    (tmp_path / "tiny.pgm").write_text("P2\n# hand-written\n3 2\n255\n0 255 128\n255 0 40\n")
    (tmp_path / "tiny.yaml").write_text(
        "# a hand-written map\nimage: tiny.pgm\nresolution: 0.5\norigin: [1.0, -2.0, 0.0]\n"
        "negate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    grid, res, origin = load_map_server(tmp_path / "tiny.yaml")
    # negate 1: occ = colour / 255; image row 0 is the top row (grid row 1)
    assert grid.tolist() == [[100, 0, 0], [0, 100, -1]]
    assert (res, origin) == (0.5, (1.0, -2.0))


def test_load_png_and_scale_mode(tmp_path: Path) -> None:
    from PIL import Image

    pixels = np.array([[0, 254, 205], [128, 100, 254]], dtype=np.uint8)
    Image.fromarray(pixels, mode="L").save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nmode: scale\nresolution: 0.1\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    grid, _, _ = load_map_server(tmp_path / "m.yaml")

    def scaled(colour: int) -> int:
        return round(1 + 98 * ((255 - colour) / 255 - 0.196) / (0.65 - 0.196))

    # 0 -> occ 1 (occupied), 254 -> occ 0.004 (free), others scaled; image row 0 is grid row 1
    assert grid.tolist() == [[scaled(128), scaled(100), 0], [100, 0, scaled(205)]]
    assert scaled(205) == 1 and scaled(128) == 66


def _write_map(tmp_path: Path, body: str, image: bytes | None = b"P5\n2 1\n255\n\x00\xfe") -> Path:
    if image is not None:
        (tmp_path / "m.pgm").write_bytes(image)
    path = tmp_path / "m.yaml"
    path.write_text(body)
    return path


GOOD = "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"


@pytest.mark.parametrize(("body", "image", "message"), [
    (GOOD.replace("resolution: 0.05\n", ""), None, r"m\.yaml: resolution: missing field"),
    (GOOD.replace("0.05", "-1"), None, r"m\.yaml: resolution: must be a finite number > 0, got -1"),
    (GOOD.replace("0.05", "fast"), None, r"resolution: must be a finite number > 0, got 'fast'"),
    (GOOD.replace("[0.0, 0.0, 0.0]", "[0.0]"), None, r"m\.yaml: origin: must be \[x, y, yaw\]"),
    (GOOD.replace("negate: 0", "negate: 2"), None, r"m\.yaml: negate: must be 0 or 1, got 2"),
    (GOOD.replace("free_thresh: 0.196", "free_thresh: 0.7"), None, "free_thresh: must be below occupied_thresh"),
    (GOOD.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5"), None,
     r"occupied_thresh: must be a finite number in \[0, 1\]"),
    (GOOD + "mode: fancy\n", None, "mode: unknown mode 'fancy'; choose one of: trinary, scale, raw"),
    (GOOD.replace("image: m.pgm\n", ""), None, r"m\.yaml: image: missing field"),
    (GOOD.replace("m.pgm", "nope.pgm"), None, r"nope\.pgm: image: image file .* does not exist"),
    (GOOD, b"P5\n4 4\n255\n\x00\x01", r"m\.pgm: image: PGM pixel data is truncated"),
    (GOOD, b"P7\n1 1\n255\n\x00", r"m\.pgm: image: not a PGM \(P5 or P2\) image"),
    (GOOD.replace("m.pgm", "m.png"), b"", r"m\.png: image: image file .* does not exist"),
    ("resolution 0.05\n", None, r"m\.yaml: line 1: expected 'key: value'"),
])
def test_bad_map_files_say_which_file_and_field(tmp_path: Path, body: str, image: bytes | None,
                                                message: str) -> None:
    path = _write_map(tmp_path, body)
    if image is not None:
        (tmp_path / "m.pgm").write_bytes(image)
    with pytest.raises(MapFileError, match=message):
        load_map_server(path)


def test_unreadable_png_and_missing_yaml(tmp_path: Path) -> None:
    (tmp_path / "m.png").write_bytes(b"\x89PNG not really")
    path = _write_map(tmp_path, GOOD.replace("m.pgm", "m.png"))
    with pytest.raises(MapFileError, match=r"m\.png: image: cannot read image"):
        load_map_server(path)
    with pytest.raises(MapFileError, match=r"missing\.yaml: cannot read map YAML"):
        load_map_server(tmp_path / "missing.yaml")
    assert issubclass(MapFileError, ValueError)


def test_save_map_server_function_validates(tmp_path: Path) -> None:
    with pytest.raises(MappingError, match="origin must be finite"):
        save_map_server(tmp_path / "x", np.zeros((2, 2), np.int8), 0.05, (0.0, np.inf))


def test_traversal_from_a_subnormal_start_at_a_grid_corner() -> None:
    """Found by hypothesis: a start 5e-324 cells from the corner (0, 0) lost the cell it enters first."""
    start, end = np.array([5e-324, 5e-324]), np.array([-2.12132034, -2.12132034])
    _, rows, cols = ray_cells(start, end[None])
    _check_beam(start, end, set(zip(rows.tolist(), cols.tolist(), strict=True)))


def test_map_yaml_is_read_by_pyyaml(tmp_path: Path) -> None:
    """Flow lists, comments, quoted names and floats without a dot (as map_server's yaml-cpp reads them)."""
    path = _write_map(tmp_path, "image: 'm.pgm'  # the image\nresolution: 5e-2\norigin: [1, -2.5, 0]\nnegate: no\n"
                                "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    grid, res, origin = load_map_server(path)
    assert res == 0.05 and origin == (1.0, -2.5) and grid.shape == (1, 2)


@pytest.mark.parametrize(("body", "message"), [
    (GOOD + "resolution: 0.1\n", r"m\.yaml: resolution: line 7: duplicate key"),
    (GOOD.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0"),
     r"m\.yaml: line 4 column 7: bad YAML: expected ',' or ']', but got ':'"),
    ("- 1\n- 2\n", r"m\.yaml: line 1: expected 'key: value', got '- 1'"),
])
def test_bad_map_yaml_says_where(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(MapFileError, match=message):
        load_map_server(_write_map(tmp_path, body))


@pytest.mark.parametrize(("header", "data", "expected"), [
    (b"P5\n3 1\n100\n", bytes([0, 50, 100]), [0.0, 128.0, 255.0]),  # an 8-bit maxval below 255: scaled to it
    (b"P5\n2 1\n65535\n", b"\x00\x80\xff\xff", [128 * 255 / 65535, 255.0]),  # 16-bit (big-endian): by maxval
    (b"P2\n2 1\n1000\n", b"0 1000\n", [0.0, 255.0]),
])
def test_pgm_pixels_are_scaled_by_their_maxval(tmp_path: Path, header: bytes, data: bytes,
                                               expected: list[float]) -> None:
    (tmp_path / "p.pgm").write_bytes(header + data)
    np.testing.assert_allclose(read_pgm(tmp_path / "p.pgm")[0], expected, atol=0.5)
