"""The decision cycle's compiled kernels against their numpy/scipy references: the inflation masks, the travel
costs, the visible gain, the goal snapping and the pool's explored test, on random grids; and the whole
Assigner, reference against compiled, on maps recorded from a default-world run (``data/default_run_maps.npz``:
every 8th map of ``sapling explore --speed max`` at commit 671a02e, with the frontier points, true poses and
goals of the run) and on synthetic rooms: the same decisions, candidates, drops and reasons."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from rrtcore.errors import OptionsError
from rrtcore.exploration import Assigner, AssignerOptions
from rrtcore.exploration.gain import visible_gain
from rrtcore.exploration.pool import filter_pool
from rrtcore.exploration.snapping import snap_many
from rrtcore.exploration.travel import clear_masks, travel_from_mask
from rrtcore.grid import OccupancyGridChecker

DATA = Path(__file__).parent.parent / "data" / "default_run_maps.npz"


def random_map(rng: np.random.Generator, rows: int, cols: int, p_occ: float = 0.03,
               p_unknown: float = 0.2) -> np.ndarray:
    """(rows, cols) int8: blobs of unknown, scattered occupied cells and a few walls."""
    u = rng.random((rows, cols))
    g = np.where(u < p_occ, 100, np.where(u < p_occ + p_unknown, -1, 0)).astype(np.int8)
    for _ in range(3):
        r = int(rng.integers(0, rows))
        g[r, int(rng.integers(0, cols // 2)):int(rng.integers(cols // 2, cols))] = 100
    g[rng.random((rows, cols)) < 0.01] = int(rng.integers(1, 99))  # some in-between values
    return g


@pytest.mark.parametrize("seed", range(6))
def test_clear_masks_equal_the_distance_transform(seed: int) -> None:
    rng = np.random.default_rng(seed)
    g = random_map(rng, int(rng.integers(5, 90)), int(rng.integers(5, 90)), p_occ=[0.0, 0.01, 0.05, 0.4][seed % 4])
    res = float(rng.choice([0.05, 0.1, 0.025, 0.07]))
    radii = (0.0, 0.45, 0.55, 3 * res, 2.5 * res, float(rng.uniform(0.01, 0.6)))
    ref = clear_masks(g, res, radii, 50, "reference")
    cmp = clear_masks(g, res, radii, 50, "compiled")
    for r, a, b in zip(radii, ref, cmp, strict=True):
        np.testing.assert_array_equal(b, a, err_msg=f"radius {r}")
    checker = OccupancyGridChecker(g, res, (0.0, 0.0), inflation_radius=0.45)
    np.testing.assert_array_equal(cmp[1] & (g != -1), ~checker.blocked)


def test_clear_masks_on_many_obstacles_take_the_separable_path() -> None:
    rng = np.random.default_rng(3)
    g = np.where(rng.random((120, 130)) < 0.45, 100, 0).astype(np.int8)  # border cells everywhere
    for a, b in zip(clear_masks(g, 0.05, (0.3, 0.5), 50, "reference"), clear_masks(g, 0.05, (0.3, 0.5), 50, "compiled"),
                    strict=True):
        np.testing.assert_array_equal(b, a)


@pytest.mark.parametrize("seed", range(8))
def test_travel_costs_equal_scipy_dijkstra_bit_for_bit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    g = random_map(rng, int(rng.integers(3, 80)), int(rng.integers(3, 80)))
    res, origin = 0.05, np.array([-1.3, 0.7])
    free = ~OccupancyGridChecker(g, res, (0.0, 0.0), inflation_radius=[0.0, 0.05, 0.12][seed % 3]).blocked
    for _ in range(4):  # on a free cell, on a blocked one (the escape seeds), off the grid
        robot = origin + rng.uniform(-0.2, 1.1, 2) * np.array(g.shape[::-1]) * res
        for escape in (0.1, 0.4):
            ref = travel_from_mask(free, res, origin, robot, escape, "reference")
            cmp = travel_from_mask(free, res, origin, robot, escape, "compiled")
            np.testing.assert_array_equal(cmp, ref)


@pytest.mark.parametrize("seed", range(6))
def test_visible_gain_equals_the_numpy_march(seed: int) -> None:
    rng = np.random.default_rng(seed)
    g = random_map(rng, int(rng.integers(10, 90)), int(rng.integers(10, 90)), p_unknown=0.4)
    res, origin = 0.1, np.array([0.5, -2.0])
    ext = np.array(g.shape[::-1]) * res
    pts = origin + rng.uniform(-0.1, 1.1, (40, 2)) * ext  # some off the grid
    for radius, rays in ((1.0, 180), (0.35, 16), (2.5, 90)):
        ref = visible_gain(g, res, origin, pts, radius, rays, 50, "reference")
        cmp = visible_gain(g, res, origin, pts, radius, rays, 50, "compiled")
        np.testing.assert_array_equal(cmp, ref)
    assert visible_gain(g, res, origin, np.zeros((0, 2)), 1.0, backend="compiled").shape == (0,)


@pytest.mark.parametrize("seed", range(6))
def test_snap_many_equals_the_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    g = random_map(rng, int(rng.integers(10, 70)), int(rng.integers(10, 70)), p_occ=0.08)
    res, origin = 0.1, np.array([-3.0, 1.0])
    good = ~OccupancyGridChecker(g, res, (0.0, 0.0), inflation_radius=0.1).blocked & (rng.random(g.shape) < 0.5)
    los = OccupancyGridChecker(g, res, origin, unknown_is_free=True)
    pts = origin + rng.uniform(-0.05, 1.05, (60, 2)) * np.array(g.shape[::-1]) * res
    for radius in (0.3, 1.0):
        for checker in (los, None):
            ref = snap_many(good, checker, res, origin, pts, radius, "reference")
            cmp = snap_many(good, checker, res, origin, pts, radius, "compiled")
            np.testing.assert_array_equal(cmp, ref)


@pytest.mark.parametrize("seed", range(6))
def test_filter_pool_equals_the_distance_transform(seed: int) -> None:
    rng = np.random.default_rng(seed)
    g = random_map(rng, int(rng.integers(4, 60)), int(rng.integers(4, 60)), p_unknown=[0.0, 0.02, 0.3][seed % 3])
    res, origin = 0.05, np.array([2.0, -1.0])
    pool = origin + rng.uniform(-0.1, 1.1, (300, 2)) * np.array(g.shape[::-1]) * res
    for radius in (0.0, 0.05, 0.15, 0.4):
        ref, ref_drop = filter_pool(pool, g, res, origin, radius, 50, "reference")
        cmp, cmp_drop = filter_pool(pool, g, res, origin, radius, 50, "compiled")
        np.testing.assert_array_equal(cmp, ref)
        assert cmp_drop == ref_drop


def _replay(options: AssignerOptions, grids: np.ndarray, res: float, origin: np.ndarray, poses: np.ndarray,
            points: list[np.ndarray], goals: np.ndarray, stamps: np.ndarray, decide_only: bool = False) -> list:
    """Every cycle's answers, as the explorer asks them (decide without a goal, else gain_at and reconsider), or
    a decision every cycle."""
    a = Assigner(options)
    out = []
    for grid, pose, new, goal, now in zip(grids, poses, points, goals, stamps, strict=True):
        if decide_only or np.isnan(goal).any():
            d = a.decide(grid, res, origin, pose, new, now)
            out.append(dataclasses.replace(d, elapsed_s=0.0))
        else:
            gain = a.gain_at(grid, res, origin, goal)
            d = a.reconsider(grid, res, origin, pose, new, now, goal)
            out.append((gain, None if d is None else dataclasses.replace(d, elapsed_s=0.0)))
    return out


def _recorded(every: int = 1) -> tuple:
    """The recorded cycles' inputs, every ``every``-th map (the points of the skipped ones come with the next)."""
    z = np.load(DATA)
    points = np.split(z["points"], np.cumsum(z["counts"])[:-1])
    keep = np.arange(0, len(points), every)
    merged = [np.vstack(points[max(0, i - every + 1) if i else 0:i + 1]) for i in keep]
    return (z["grids"][keep], float(z["res"]), z["origin"], z["poses"][keep], merged, z["goals"][keep],
            z["stamps"][keep])


@pytest.mark.parametrize("assigner", ["revenue", pytest.param("umari", marks=pytest.mark.slow),
                                      pytest.param("nearest", marks=pytest.mark.slow)])
def test_the_compiled_cycle_decides_as_the_reference_on_recorded_maps(assigner: str) -> None:
    from services.explorer import assigner_options
    from sim.worlds.constants import BASE_INFLATION

    base = assigner_options(assigner, BASE_INFLATION, AssignerOptions.min_gain, AssignerOptions.done_cycles)
    grids, res, origin, poses, points, goals, stamps = _recorded(1 if assigner == "revenue" else 2)
    for decide_only in (False, True):
        ref = _replay(dataclasses.replace(base, backend="reference"), grids, res, origin, poses, points, goals,
                      stamps, decide_only)
        cmp = _replay(dataclasses.replace(base, backend="compiled"), grids, res, origin, poses, points, goals,
                      stamps, decide_only)
        assert cmp == ref
    assert sum(d.goal is not None and len(d.candidates) > 1 for d in ref) >= 3  # the replay made real choices


@pytest.mark.parametrize("seed", range(3))
def test_the_compiled_cycle_decides_as_the_reference_on_synthetic_maps(seed: int) -> None:
    """A room map whose unknown part shrinks cycle by cycle, a robot that moves, decide only (every option that
    changes the path through the kernels: no snap margin, the tour cost, region gain)."""
    rng = np.random.default_rng(seed)
    rows, cols, res, origin = 60, 90, 0.1, np.array([-2.0, -3.0])
    g0 = np.full((rows, cols), -1, dtype=np.int8)
    g0[5:55, 5:40] = 0
    g0[5, 5:40] = g0[54, 5:40] = 100
    g0[5:55, 5] = 100
    g0[20:30, 20:23] = 100
    grids, poses, pts = [], [], []
    for k in range(5):
        g = g0.copy()
        g[5:55, 40:40 + 8 * k] = 0
        g[rng.random(g.shape) < 0.01] = 100
        grids.append(g)
        poses.append(origin + np.array([1.0 + 0.4 * k, 2.5]))
        edge = np.stack([np.full(30, 40 + 8 * k + 0.5), rng.uniform(6, 54, 30)], axis=1)[:, ::-1]  # (row, col)
        pts.append(origin + (edge[:, ::-1] + rng.uniform(-0.4, 0.4, edge.shape)) * res)
    goals = np.full((5, 2), np.nan)
    stamps = np.arange(5) * 2.0
    for extra in ({}, {"snap_margin": 0.0}, {"cost_mode": "tour"}, {"gain_mode": "region"},
                  {"gain_mode": "visible", "info_radius": 1.5}, {"robot_radius": 0.0}):
        base = AssignerOptions(robot_radius=extra.pop("robot_radius", 0.2), min_gain=0.05, **extra)
        ref = _replay(dataclasses.replace(base, backend="reference"), grids, res, origin, poses, pts, goals, stamps)
        cmp = _replay(dataclasses.replace(base, backend="compiled"), grids, res, origin, poses, pts, goals, stamps)
        assert cmp == ref, extra
        assert any(d.goal is not None for d in ref), extra


def test_backend_option_is_checked_and_errors_are_the_same() -> None:
    with pytest.raises(OptionsError, match=r"^AssignerOptions: unknown backend 'gpu'; choose one of: auto, compiled, "
                                           r"reference$"):
        AssignerOptions(backend="gpu")
    bad = np.zeros((10, 10), dtype=np.int8)
    bad[2, 3] = 120
    for backend in ("reference", "compiled"):
        with pytest.raises(OptionsError, match=r"OccupancyGridChecker: grid values must be -1 \(unknown\) or 0..100, "
                                               r"got 120 at grid\[2, 3\]"):
            Assigner(AssignerOptions(backend=backend)).decide(bad, 0.1, (0.0, 0.0), (0.5, 0.5), [(0.35, 0.25)], 0.0)
