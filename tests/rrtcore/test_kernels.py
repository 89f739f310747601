"""The compiled core against the numpy reference: the same draws, the same trees, the same paths.

The checks themselves are compared with the reference in ``test_collision.py`` (every exactness test
there runs the compiled checker too); here: the k-d tree against brute force, the Generator bridge,
the fused planner loops against the reference loops for the same seed, and the backend switch.
"""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore import OptionsError, PlannerError, Problem, plan, resolve_scene
from rrtcore.grid import OccupancyGridChecker
from rrtcore.kernels import ENV_VAR, default_backend
from rrtcore.kernels.kdtree import kd_depth, kd_insert, kd_k_nearest, kd_nearest, kd_within
from rrtcore.kernels.rng import handle, next_double
from rrtcore.planners.rrt_star import RRTStarOptions, RRTStarSearch


def _same(a, b) -> None:
    assert a.success == b.success
    assert (a.iterations, a.nodes) == (b.iterations, b.nodes)
    np.testing.assert_array_equal(a.path, b.path)


# -- the random stream ---------------------------------------------------------------------------------
def test_next_double_advances_the_callers_generator() -> None:
    from numba import njit

    @njit
    def draw(h, n):  # pragma: no cover - compiled
        out = np.empty(n)
        for i in range(n):
            out[i] = next_double(h)
        return out

    for bits in (np.random.PCG64, np.random.MT19937, np.random.Philox):
        ours, ref = np.random.Generator(bits(7)), np.random.Generator(bits(7))
        a = draw(handle(ours), 5)
        np.testing.assert_array_equal(a, ref.random(5))
        assert ours.random() == ref.random()  # Python and compiled draws interleave on one state
        np.testing.assert_array_equal(draw(handle(ours), 3), ref.random(3))


# -- the k-d tree against brute force ---------------------------------------------------------------------------
@pytest.mark.parametrize("d", [2, 3, 5])
def test_kdtree_queries_match_brute_force(d: int) -> None:
    rng = np.random.default_rng(d)
    n = 700
    pts = rng.random((n, d)) * 10
    pts[1::7] = pts[0::7][: pts[1::7].shape[0]]  # duplicates exercise the >= branch
    left, right, axis = (np.empty(n, dtype=np.int64) for _ in range(3))
    for i in range(n):
        kd_insert(pts, left, right, axis, i)
    assert kd_depth(left, right, n) < 40  # random insertion order: O(log n) deep
    alive = rng.random(n) > 0.2
    alive[0] = True
    stack, bounds = np.empty(n + 1, dtype=np.int64), np.empty(n + 1)
    out_i, out_d2 = np.empty(n, dtype=np.int64), np.empty(n)
    for q in rng.random((200, d)) * 12 - 1:
        d2 = ((pts - q) ** 2).sum(axis=1)
        d2[~alive] = np.inf
        i, best = kd_nearest(pts, left, right, axis, alive, q, stack, bounds)
        assert best == pytest.approx(d2.min(), abs=1e-12) and d2[i] == pytest.approx(d2.min(), abs=1e-12)
        k = 9
        m = kd_k_nearest(pts, left, right, axis, alive, q, k, out_i, out_d2, stack, bounds)
        assert m == k
        np.testing.assert_allclose(np.sort(out_d2[:m]), np.sort(d2)[:k], atol=1e-12)
        assert alive[out_i[:m]].all()
        r2 = float(np.sort(d2)[20])
        m = kd_within(pts, left, right, axis, alive, q, r2, out_i, stack)
        assert sorted(out_i[:m].tolist()) == sorted(np.flatnonzero(d2 <= r2).tolist())


# -- the fused planners against the reference loops ---------------------------------------------------------------
@pytest.mark.parametrize("scene", ["seed_2d", "cluttered_2d", "boxes_3d", "seed_3d"])
def test_rrt_connect_compiled_equals_reference(scene: str) -> None:
    problem = Problem.from_scene(resolve_scene(scene))
    for seed in range(4):
        _same(plan(problem, "rrt_connect", rng=seed, backend="reference"),
              plan(problem, "rrt_connect", rng=seed, backend="compiled"))


def test_rrt_connect_compiled_equals_reference_classic_extend_and_small_step() -> None:
    problem = Problem.from_scene(resolve_scene("seed_2d"))
    for opts in ({"partial": 0.0}, {"step": 1.0, "greedy": 0.5}):
        _same(plan(problem, "rrt_connect", rng=3, backend="reference", **opts),
              plan(problem, "rrt_connect", rng=3, backend="compiled", **opts))


@pytest.mark.parametrize(("scene", "options"), [
    ("seed_2d", {"max_nodes": 1500}),
    ("seed_2d", {"max_nodes": 1200, "neighbours": "radius"}),
    ("seed_2d", {"max_nodes": 3000, "stop_at_first": True}),
    ("seed_2d", {"max_nodes": None, "max_iter": 2500}),  # no node budget: the arrays grow past 1024
    ("boxes_3d", {"max_nodes": 800}),
])
def test_rrt_star_compiled_equals_reference(scene: str, options: dict) -> None:
    problem = Problem.from_scene(resolve_scene(scene))
    for seed in (0, 5):
        a = plan(problem, "rrt_star", rng=seed, backend="reference", **options)
        b = plan(problem, "rrt_star", rng=seed, backend="compiled", **options)
        _same(a, b)
        assert [c for _, c in a.cost_curve] == [c for _, c in b.cost_curve]
        assert a.message == b.message


@pytest.mark.parametrize("scene", ["seed_2d", "seed_3d"])
def test_informed_rrt_star_compiled_equals_reference(scene: str) -> None:
    """Informed sampling (drawn in Python between kernel calls) and pruning give the reference's tree."""
    problem = Problem.from_scene(resolve_scene(scene))
    a = plan(problem, "informed_rrt_star", rng=2, backend="reference", max_nodes=2500, time_limit=None)
    b = plan(problem, "informed_rrt_star", rng=2, backend="compiled", max_nodes=2500, time_limit=None)
    _same(a, b)
    assert a.extra["pruned"] == b.extra["pruned"] > 0


def test_compiled_rrt_star_times_are_ordered() -> None:
    problem = Problem.from_scene(resolve_scene("seed_2d"))
    r = plan(problem, "rrt_star", rng=1, max_nodes=3000, backend="compiled")
    times = [t for t, _ in r.cost_curve]
    assert times == sorted(times) and 0.0 <= times[0] == r.time_to_first_s <= r.elapsed_s
    limited = plan(problem, "rrt_star", rng=1, max_nodes=None, time_limit=0.05, backend="compiled")
    assert limited.success and "time limit" in limited.message and 0.05 <= limited.elapsed_s < 0.5


# -- the switch ---------------------------------------------------------------------------------------------
def test_environment_selects_the_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    problem = Problem.from_scene(resolve_scene("seed_2d"))
    monkeypatch.setenv(ENV_VAR, "reference")
    assert default_backend() == "reference"
    assert not RRTStarSearch(problem, RRTStarOptions(), np.random.default_rng(0), None).compiled
    # an explicit option still wins over the environment
    assert RRTStarSearch(problem, RRTStarOptions(backend="compiled"), np.random.default_rng(0), None).compiled
    import rrtcore.kernels.rrt_connect as kc

    def boom(*_a: object, **_k: object) -> None:
        raise AssertionError("the compiled loop ran")

    monkeypatch.setattr(kc, "run_connect", boom)
    assert plan(problem, "rrt_connect", rng=1).success  # auto -> reference: the kernel is not called
    monkeypatch.setenv(ENV_VAR, "fast")
    with pytest.raises(OptionsError, match="RRTCORE_BACKEND='fast' is not a backend; choose one of: compiled, "
                                           "reference"):
        default_backend()
    monkeypatch.delenv(ENV_VAR)
    assert RRTStarSearch(problem, RRTStarOptions(), np.random.default_rng(0), None).compiled


def test_backend_errors_name_the_choices() -> None:
    with pytest.raises(OptionsError, match="unknown backend 'numba'; choose one of: auto, compiled, reference"):
        RRTStarOptions(backend="numba")
    grid = OccupancyGridChecker(np.zeros((20, 20), dtype=np.int8), 0.1, (0.0, 0.0))
    problem = Problem(grid, np.array([[0.0, 2.0], [0.0, 2.0]]), np.array([0.2, 0.2]), np.array([1.8, 1.8]))
    with pytest.raises(PlannerError, match=r"need an ObstacleChecker .* not a OccupancyGridChecker"):
        plan(problem, "rrt_connect", rng=0, backend="compiled")
    assert plan(problem, "rrt_connect", rng=0).success  # auto falls back to the reference


@pytest.mark.parametrize("scene", ["seed_2d", "cluttered_2d", "boxes_3d"])
def test_rrt_compiled_equals_reference(scene: str) -> None:
    problem = Problem.from_scene(resolve_scene(scene))
    for seed, opts in ((0, {}), (1, {"goal_bias": 0.0, "step": 2.0}), (2, {"goal_bias": 0.3})):
        _same(plan(problem, "rrt", rng=seed, backend="reference", **opts),
              plan(problem, "rrt", rng=seed, backend="compiled", **opts))


def test_dynamic_rrt_compares_its_repair_with_a_reference_fresh_plan() -> None:
    """The repair runs the numpy planners, so the fresh plan of the repair/fresh ratio must too."""
    from rrtcore.planners import DynamicRRTOptions

    assert DynamicRRTOptions().rrt().backend == "reference"


def test_every_public_name_imports() -> None:
    import importlib

    for name in ("backend", "bit_star", "checker", "geometry", "kdtree", "rng", "rrt", "rrt_connect", "rrt_star"):
        module = importlib.import_module(f"rrtcore.kernels.{name}")
        for public in module.__all__:
            assert hasattr(module, public), f"rrtcore.kernels.{name}.__all__ names {public!r}, which it lacks"
    from rrtcore import kernels
    from rrtcore.bench import ompl_native

    for module in (kernels, ompl_native):
        for public in module.__all__:
            assert hasattr(module, public), (module.__name__, public)
