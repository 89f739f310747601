"""Every planner solves every shipped scene with a path that a separate checker accepts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rrtcore import PLANNERS, OptionsError, PlannerError, Problem, get_planner, plan, resolve_scene, shipped_scenes
from rrtcore.events import EventRecorder

STATIC = ["rrt", "rrt_connect", "rrt_star", "informed_rrt_star"]
# node budgets, not time budgets: the outcome must not depend on the machine's load
FAST_OPTIONS = {"rrt_star": {"max_nodes": 2500}, "informed_rrt_star": {"max_nodes": 2500, "time_limit": None}}
# the maze's 14 narrow gaps need ~8,000 RRT* nodes before the first solution
MAZE_OPTIONS = {"rrt_star": {"max_nodes": 12_000}, "informed_rrt_star": {"max_nodes": 12_000, "time_limit": None}}


def independent_collides(scene, points: np.ndarray) -> np.ndarray:
    """Point-in-inflated-obstacle test written here, not taken from rrtcore.collision."""
    c = scene.clearance
    hit = np.zeros(len(points), bool)
    for lo, hi in zip(scene.box_lo - c, scene.box_hi + c, strict=True):
        hit |= np.all((points >= lo) & (points <= hi), axis=1)
    for centre, r in zip(scene.ball_centers, scene.ball_radii + c, strict=True):
        hit |= np.linalg.norm(points - centre, axis=1) <= r
    outside = np.any((points < scene.bounds[:, 0]) | (points > scene.bounds[:, 1]), axis=1)
    return hit | outside


def assert_valid_path(scene, path: np.ndarray, dynamic: bool = False) -> None:
    assert path.ndim == 2 and path.shape[1] == scene.dim and len(path) >= 2
    np.testing.assert_allclose(path[0], scene.start)
    assert np.linalg.norm(path[-1] - scene.goal) <= scene.goal_tolerance + 1e-9
    # dense sampling of every segment: 2 cm spacing, checked by the independent test above
    for a, b in itertools.pairwise(path):
        n = max(2, int(np.linalg.norm(b - a) / 0.02) + 2)
        t = np.linspace(0, 1, n)[:, None]
        samples = a + t * (b - a)
        if dynamic:
            dyn = type(scene)(**{**scene.__dict__, "box_lo": np.vstack([scene.box_lo, scene.dynamic_box_lo]),
                                 "box_hi": np.vstack([scene.box_hi, scene.dynamic_box_hi]),
                                 "ball_centers": np.vstack([scene.ball_centers, scene.dynamic_ball_centers]),
                                 "ball_radii": np.concatenate([scene.ball_radii, scene.dynamic_ball_radii])})
            assert not independent_collides(dyn, samples).any()
        else:
            assert not independent_collides(scene, samples).any(), f"segment {a} -> {b} collides"


@pytest.mark.parametrize("scene_name", shipped_scenes())
@pytest.mark.parametrize("planner", STATIC)
def test_every_planner_solves_every_scene(planner: str, scene_name: str) -> None:
    scene = resolve_scene(scene_name)
    budgets = MAZE_OPTIONS if scene_name == "maze_2d" else FAST_OPTIONS
    result = plan(Problem.from_scene(scene), planner, rng=7, **budgets.get(planner, {}))
    assert result.success, result.message
    assert result.time_to_first_s is not None and result.time_to_first_s <= result.elapsed_s
    assert result.nodes >= 2 and result.iterations >= 1
    assert_valid_path(scene, result.path)


@pytest.mark.parametrize("planner", [*STATIC, "dynamic_rrt"])
def test_same_seed_same_path(planner: str) -> None:
    scene = resolve_scene("seed_2d_dynamic" if planner == "dynamic_rrt" else "seed_2d")
    problem = Problem.from_scene(scene)
    opts = {"rrt_star": {"max_nodes": 800}, "informed_rrt_star": {"max_nodes": 800, "time_limit": None}}
    a = plan(problem, planner, rng=3, **opts.get(planner, {}))
    b = plan(problem, planner, rng=3, **opts.get(planner, {}))
    c = plan(problem, planner, rng=4, **opts.get(planner, {}))
    np.testing.assert_array_equal(a.path, b.path)
    assert a.path.shape != c.path.shape or not np.array_equal(a.path, c.path)


def test_rrt_star_cost_curve_decreases_and_matches_path(seed_problem: Problem) -> None:
    r = plan(seed_problem, "rrt_star", rng=1, max_nodes=3000)
    costs = [c for _, c in r.cost_curve]
    times = [t for t, _ in r.cost_curve]
    assert len(costs) >= 2
    assert all(b < a for a, b in itertools.pairwise(costs))
    assert all(b >= a for a, b in itertools.pairwise(times))
    assert r.path_length == pytest.approx(costs[-1], abs=1e-6)
    assert r.nodes == 3000
    assert "node budget" in r.message


@pytest.mark.parametrize("backend", ["reference", "compiled"])
def test_rrt_star_costs_are_exact_after_rewiring(seed_problem: Problem, backend: str) -> None:
    """cost[i] must equal the length of the tree path to i for every node (rewire propagation)."""
    from rrtcore.planners.rrt_star import RRTStarOptions, RRTStarSearch

    search = RRTStarSearch(seed_problem, RRTStarOptions(max_nodes=2000, backend=backend), np.random.default_rng(5),
                           None)
    search.run()
    tree = search.tree if backend == "reference" else search.compiled_tree
    assert tree.n == 2000
    for i in range(0, tree.n, 37):
        path = tree.path_to(i)
        assert tree.cost[i] == pytest.approx(np.linalg.norm(np.diff(path, axis=0), axis=1).sum(), abs=1e-9)


def test_rrt_star_improves_on_rrt(seed_problem: Problem) -> None:
    star = [plan(seed_problem, "rrt_star", rng=s, max_nodes=3000).path_length for s in range(3)]
    rrt = [plan(seed_problem, "rrt", rng=s).path_length for s in range(3)]
    assert np.median(star) < np.median(rrt)


def test_informed_prunes_and_stays_valid(seed_problem: Problem) -> None:
    r = plan(seed_problem, "informed_rrt_star", rng=2, max_nodes=4000, time_limit=None)
    assert r.success and r.extra["pruned"] > 0
    assert_valid_path(resolve_scene("seed_2d"), r.path)


def test_dynamic_rrt_repairs_with_the_new_obstacles() -> None:
    scene = resolve_scene("seed_2d_dynamic")
    problem = Problem.from_scene(scene)
    needed = 0
    for seed in range(8):
        r = plan(problem, "dynamic_rrt", rng=seed)
        assert r.success, r.message
        assert r.replan_time_s is not None and r.scratch_time_s is not None
        assert_valid_path(scene, r.path)
        assert_valid_path(scene, r.final_path, dynamic=True)
        assert (r.repair_stage in ("edge", "waypoint", "regrowth")) == bool(r.replan_needed)
        needed += bool(r.replan_needed)
    assert needed >= 1, "the dynamic obstacles should invalidate at least one first path"


def test_dynamic_rrt_needs_a_dynamic_scene(seed_problem: Problem) -> None:
    with pytest.raises(PlannerError, match="dynamic"):
        plan(seed_problem, "dynamic_rrt", rng=1)


def test_tree_events_record_every_edge(seed_problem: Problem) -> None:
    rec = EventRecorder()
    r = plan(seed_problem, "rrt", rng=1, on_event=rec)
    adds = [e for e in rec.events if e.kind == "add"]
    assert len(adds) == r.nodes - 1
    assert all(e.parent_point is not None for e in adds)
    rec2 = EventRecorder()
    plan(seed_problem, "rrt_star", rng=1, on_event=rec2, max_nodes=500)
    assert any(e.kind == "rewire" for e in rec2.events)


def test_3d_and_higher_dimensions() -> None:
    from rrtcore import ObstacleChecker

    bounds = np.array([[0.0, 1.0]] * 4)
    checker = ObstacleChecker(bounds, [[0.4] * 4], [[0.6] * 4])
    problem = Problem(checker, bounds, np.full(4, 0.1), np.full(4, 0.9), 0.05)
    for name in STATIC:
        r = plan(problem, name, rng=0, **FAST_OPTIONS.get(name, {}))
        assert r.success, (name, r.message)
        assert checker.segments_free(r.path[:-1], r.path[1:]).all()


def test_unknown_planner_and_option_errors(seed_problem: Problem) -> None:
    with pytest.raises(PlannerError, match="unknown planner 'rrtstar'; choose one of: rrt, rrt_connect, rrt_star"):
        get_planner("rrtstar")
    with pytest.raises(OptionsError, match=r"rrt has no option.*max_nodes"):
        plan(seed_problem, "rrt", rng=1, max_nodes=5)
    with pytest.raises(OptionsError, match=r"goal_bias must be a finite number in \[0, 1\], got 1.5"):
        plan(seed_problem, "rrt", rng=1, goal_bias=1.5)
    with pytest.raises(OptionsError, match=r"step must be a finite number > 0 or None, got -1\.0"):
        plan(seed_problem, "rrt_connect", rng=1, step=-1.0)
    with pytest.raises(OptionsError, match="unknown neighbours rule"):
        plan(seed_problem, "rrt_star", rng=1, neighbours="all")


def test_budget_exhaustion_is_a_clean_failure() -> None:
    from rrtcore import ObstacleChecker

    bounds = np.array([[0.0, 10.0], [0.0, 10.0]])
    wall = ObstacleChecker(bounds, [[4.0, -1.0]], [[6.0, 11.0]])  # splits the space in two
    problem = Problem(wall, bounds, np.array([1.0, 5.0]), np.array([9.0, 5.0]), 0.1)
    for name in STATIC:
        r = plan(problem, name, rng=0, max_iter=300, **({"max_nodes": None} if name == "rrt_star" else {}))
        assert not r.success
        assert r.path.shape == (0, 2) and r.time_to_first_s is None
        assert "no solution" in r.message


def test_registry_lists_all_six() -> None:
    assert list(PLANNERS) == ["rrt", "rrt_connect", "rrt_star", "informed_rrt_star", "dynamic_rrt", "bit_star"]


def test_rrt_connect_partial_extension_keeps_blocked_progress() -> None:
    """A blocked extension that adds a node short of the contact needs far fewer iterations in clutter
    than the classic EXTEND, and its paths are as valid (iteration counts are machine independent)."""
    scene = resolve_scene("cluttered_2d")
    problem = Problem.from_scene(scene)
    partial, classic = [], []
    for seed in range(9):
        a = plan(problem, "rrt_connect", rng=seed)
        b = plan(problem, "rrt_connect", rng=seed, partial=0.0)
        assert a.success and b.success
        assert_valid_path(scene, a.path)
        assert_valid_path(scene, b.path)
        partial.append(a.iterations)
        classic.append(b.iterations)
    assert np.median(partial) * 2 < np.median(classic)


def test_rrt_connect_partial_option_errors(seed_problem: Problem) -> None:
    with pytest.raises(OptionsError, match=r"partial must be in \[0, 1\), got 1.0"):
        plan(seed_problem, "rrt_connect", rng=1, partial=1.0)
    with pytest.raises(OptionsError, match=r"partial_min must be a finite number in \[0, 1\], got -0.1"):
        plan(seed_problem, "rrt_connect", rng=1, partial_min=-0.1)


def test_cpu_time_budgets_measure_the_planning_threads_cpu_time_with_a_wall_cap() -> None:
    """Waiting (a starved thread) spends no CPU budget, only the wall cap; working spends it."""
    import time

    from rrtcore.planners.base import Budget, cpu_time_budgets

    with cpu_time_budgets(wall_factor=3.0):
        budget = Budget(10**9, 0.2).start()
        time.sleep(0.3)  # the subject: wall time passes, this thread's CPU time does not
        assert not budget.out_of_time()
        time.sleep(0.35)  # past 3 x 0.2 s of wall time: the cap
        assert budget.out_of_time() and "CPU time" in budget.reason(0)
        busy = Budget(10**9, 0.05).start()
        end = time.thread_time() + 0.06
        while time.thread_time() < end:
            pass
        assert busy.out_of_time()
    wall = Budget(10**9, 0.2).start()  # outside the block: wall time, as before
    time.sleep(0.25)
    assert wall.out_of_time() and wall.reason(0) == "time limit of 0.2 s reached"
