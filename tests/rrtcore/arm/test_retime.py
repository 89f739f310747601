"""Retiming of joint polylines: LSPB against its analytic profiles, TOPPRA against LSPB on the same path, limits
checked sample by sample and by finite differences, corner deviation against brute force, and bad input."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from rrtcore.arm import retime as retime_module
from rrtcore.arm.constants import ARM_ACCEL_LIMITS, ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, ARM_VELOCITY_LIMITS
from rrtcore.arm.errors import ArmPlanningError
from rrtcore.arm.retime import RETIME_METHODS, lspb, polyline_deviation, retime, toppra_retime
from rrtcore.arm.trajectory import JointTrajectory, sample_times

V, A = ARM_VELOCITY_LIMITS, ARM_ACCEL_LIMITS
DT = 0.01


def _random_paths(seed: int, count: int, kind: str) -> list[np.ndarray]:
    """``count`` paths of 5-15 points: uniform over the joint range ("full") or a random walk of ~0.3 rad steps."""
    rng = np.random.default_rng(seed)
    paths = []
    for _ in range(count):
        n = int(rng.integers(5, 16))
        if kind == "full":
            paths.append(rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (n, 6)))
        else:
            steps = rng.normal(0.0, 0.3, (n - 1, 6))
            start = rng.uniform(0.5 * ARM_LOWER_LIMITS, 0.5 * ARM_UPPER_LIMITS)
            paths.append(np.vstack([start, start + np.cumsum(steps, axis=0)]))
    return paths


FULL = _random_paths(1, 5, "full")
WALK = _random_paths(2, 4, "walk")


def _trapezoid_time(q0: np.ndarray, q1: np.ndarray) -> float:
    """Analytic rest-to-rest time along the straight line q0 -> q1, joints synchronised."""
    d = np.abs(q1 - q0)
    moving = d > 0
    vs = np.min(V[moving] / d[moving])  # [1/s] top speed in s in [0, 1]
    acc = np.min(A[moving] / d[moving])  # [1/s^2]
    return 1 / vs + vs / acc if vs * vs / acc <= 1 else 2 / math.sqrt(acc)


def _assert_valid(traj: JointTrajectory, waypoints: np.ndarray, tol: float) -> None:
    """Sampling, exact ends at rest, and limits within ``tol`` on samples and by finite differences of q."""
    h = np.diff(traj.t)
    assert traj.t[0] == 0.0 and traj.t[-1] == traj.duration and np.all(h > 0) and np.all(h <= DT + 1e-12)
    assert np.array_equal(traj.q[0], waypoints[0]) and np.array_equal(traj.q[-1], waypoints[-1])
    assert np.all(traj.qd[0] == 0) and np.all(traj.qd[-1] == 0)
    assert traj.max_velocity_ratio(V) <= 1 + tol and traj.max_accel_ratio(A) <= 1 + tol
    assert np.all(np.abs(traj.qd) <= (1 + tol) * V) and np.all(np.abs(traj.qdd) <= (1 + tol) * A)
    fd_v = np.diff(traj.q, axis=0) / h[:, None]
    fd_a = np.diff(traj.q, 2, axis=0) / (h[1:, None] * h[:-1, None])
    assert np.all(np.abs(fd_v) <= (1 + tol) * V) and np.all(np.abs(fd_a) <= (1 + tol) * A)
    # qd and qdd are the derivatives of q: trapezoid-rule integration reproduces q to O(h^2)
    q_int = traj.q[0] + np.concatenate([np.zeros((1, 6)), np.cumsum(0.5 * (traj.qd[1:] + traj.qd[:-1]) * h[:, None],
                                                                    axis=0)])
    assert np.max(np.abs(q_int - traj.q)) < 1e-3
    assert polyline_deviation(traj.q, waypoints) <= traj.path_deviation + 1e-9


# ---------------------------------------------------------------------------------------------- straight lines
@pytest.mark.parametrize("goal", [[3.0, 1.0, 0, 0, 0, 0], [0.2, -0.1, 0.3, 0, 0, 0.05], [0, 0, 0, 0, 0, -6.0],
                                  [1e-3, 0, 0, 0, 0, 0]], ids=["trapezoid", "triangle", "one-joint", "tiny"])
def test_two_points_match_the_analytic_profile(goal: list[float]) -> None:
    q0, q1 = np.array([0.1, -0.2, 0.3, 0.0, 0.5, -0.4]), np.array([0.1, -0.2, 0.3, 0.0, 0.5, -0.4]) + goal
    expect = _trapezoid_time(q0, q1)
    path = np.array([q0, q1])
    ls, tp = lspb(path), toppra_retime(path)
    assert ls.duration == pytest.approx(expect, rel=1e-9)
    assert tp.duration == pytest.approx(expect, rel=0.01)
    for traj in (ls, tp):
        _assert_valid(traj, path, 0.01)
        assert traj.path_deviation == 0.0 and polyline_deviation(traj.q, path) < 1e-9  # on the line
        assert max(traj.max_velocity_ratio(V), traj.max_accel_ratio(A)) == pytest.approx(1.0, abs=0.01)


def test_collinear_vias_do_not_slow_the_motion() -> None:
    q0, q1 = np.zeros(6), np.array([2.0, -1.0, 0.5, 0, 0, 0])
    path = np.array([q0, 0.3 * q1, 0.7 * q1, q1])
    assert lspb(path).duration == pytest.approx(_trapezoid_time(q0, q1), rel=1e-9)
    assert toppra_retime(path).duration == pytest.approx(_trapezoid_time(q0, q1), rel=0.01)


def test_a_full_reversal_stops_at_the_via() -> None:
    path = np.array([np.zeros(6), [1.0, 0, 0, 0, 0, 0], np.zeros(6)])
    for traj in (lspb(path), toppra_retime(path)):
        _assert_valid(traj, path, 0.01)
        assert traj.path_deviation == pytest.approx(0.0, abs=1e-12)
    # TOPPRA splits the path at the reversal and runs two trapezoids; LSPB turns around inside its blend
    assert toppra_retime(path).duration == pytest.approx(2 * _trapezoid_time(np.zeros(6), path[1]), rel=0.01)


# ------------------------------------------------------------------------------------------------ random paths
@pytest.mark.parametrize("path", FULL + WALK, ids=[f"full{i}" for i in range(len(FULL))] +
                         [f"walk{i}" for i in range(len(WALK))])
def test_random_paths_respect_the_limits_and_toppra_is_not_slower(path: np.ndarray) -> None:
    ls, tp = lspb(path), toppra_retime(path)
    _assert_valid(ls, path, 1e-6)
    _assert_valid(tp, path, 0.01)
    assert tp.path_deviation == pytest.approx(ls.path_deviation, abs=1e-12)  # the same geometric path
    # TOPPRA is time-optimal on that path: never slower than LSPB beyond its grid error
    assert tp.duration <= ls.duration * (1 + 2e-4)
    # ... and saturating some limit almost all the time
    ratio = np.maximum(np.max(np.abs(tp.qd) / V, axis=1), np.max(np.abs(tp.qdd) / A, axis=1))
    assert np.mean(ratio >= 0.99) >= 0.9


@pytest.mark.parametrize("path", WALK, ids=[f"walk{i}" for i in range(len(WALK))])
def test_toppra_is_shorter_where_lspb_slows_segments_for_its_blends(path: np.ndarray) -> None:
    assert toppra_retime(path).duration < lspb(path).duration * (1 - 2e-4)


def test_toppra_traces_lspbs_geometric_path() -> None:
    path = FULL[0]
    tp = toppra_retime(path)
    dense = lspb(path, dt=1e-3).q  # LSPB's path, densely
    far, _ = cKDTree(dense).query(tp.q)  # (m,) [rad]
    assert far.max() < 0.5e-3 * np.linalg.norm(V)  # within half a dense step


@pytest.mark.parametrize("cap", [0.1, 0.05, 0.02])
def test_max_deviation_bounds_the_blends_and_toppra_wins(cap: float) -> None:
    for path in FULL[:3]:
        ls, tp = lspb(path, max_deviation=cap), toppra_retime(path, max_deviation=cap)
        _assert_valid(ls, path, 1e-6)
        _assert_valid(tp, path, 0.01)
        for traj in (ls, tp):
            assert traj.path_deviation <= cap * (1 + 1e-9)
            assert polyline_deviation(traj.q, path) <= cap * (1 + 1e-9)
        # LSPB slows whole segments to shrink a blend, TOPPRA only the corner
        assert tp.duration < 0.9 * ls.duration


def test_stop_at_vias_traces_the_polyline_at_rest_at_each_via() -> None:
    path = FULL[1]
    ls = lspb(path, stop_at_vias=True)
    tp = retime(path, "toppra", stop_at_vias=True)
    seg_times = [_trapezoid_time(a, b) for a, b in itertools.pairwise(path)]
    assert ls.duration == pytest.approx(sum(seg_times), rel=1e-9)
    assert tp.duration == pytest.approx(sum(seg_times), rel=0.01)
    assert (ls.method, tp.method) == ("lspb_stop", "toppra_stop")
    for traj in (ls, tp):
        _assert_valid(traj, path, 0.01)
        assert traj.path_deviation == 0.0 and polyline_deviation(traj.q, path) < 1e-9
        for via in path[1:-1]:  # the nearest sample is within dt / 2 of the stop at the via
            k = int(np.argmin(np.linalg.norm(traj.q - via, axis=1)))
            assert np.max(np.abs(traj.q[k] - via)) < 0.5 * A.max() * (DT / 2) ** 2 * 1.01
            assert np.all(np.abs(traj.qd[k]) <= A * DT / 2 * 1.01)
    assert lspb(path, max_deviation=0.0).duration == ls.duration
    assert lspb(path).duration < ls.duration


def test_the_blend_passes_the_via_as_documented() -> None:
    path = np.array([np.zeros(6), [2.0, 0, 0, 0, 0, 0], [2.0, 2.0, 0, 0, 0, 0]])
    traj = lspb(path, dt=1e-4)
    dv, tb = np.hypot(2.0, 2.0), 2.0 / 6.0  # joints 1 and 2 at 2 rad/s, turn at 6 rad/s^2
    assert np.min(np.linalg.norm(traj.q - path[1], axis=1)) == pytest.approx(dv * tb / 8, rel=1e-4)
    # distance to the polyline: the bisector point of the parabola, ab sin(theta) / (sqrt(a) + sqrt(b))^2
    legs = 2.0 * tb / 2
    assert traj.path_deviation == pytest.approx(legs * legs / (2 * math.sqrt(legs)) ** 2, rel=1e-9)
    assert polyline_deviation(traj.q, path) == pytest.approx(traj.path_deviation, rel=1e-4)


def test_path_deviation_against_dense_sampling() -> None:
    for path in FULL[:3]:
        traj = lspb(path, dt=5e-4)
        assert polyline_deviation(traj.q, path) == pytest.approx(traj.path_deviation, rel=2e-3)


def test_other_limits_and_dt() -> None:
    path = WALK[0]
    v, a = 0.5 * V, 2.0 * A
    for traj in (lspb(path, v, a, dt=0.004), toppra_retime(path, v, a, dt=0.004)):
        assert traj.max_dt <= 0.004 + 1e-12
        assert traj.max_velocity_ratio(v) <= 1.01 and traj.max_accel_ratio(a) <= 1.01
        assert traj.max_velocity_ratio(v) > 0.99


# ------------------------------------------------------------------------------------------- JointTrajectory
def test_trajectory_json_round_trip_and_sampling() -> None:
    traj = toppra_retime(WALK[1])
    data = json.loads(json.dumps(traj.to_dict()))
    assert sorted(data) == ["q", "qd", "qdd", "t"] and len(data["q"][0]) == 6
    back = JointTrajectory.from_dict(data)
    assert np.array_equal(back.q, traj.q) and back.duration == traj.duration and math.isnan(back.path_deviation)
    exact = traj.sample(traj.t[5])
    assert np.allclose(exact.q, traj.q[5]) and np.allclose(exact.qd, traj.qd[5]) and exact.q.shape == (6,)
    fine = toppra_retime(WALK[1], dt=0.002)  # the same trajectory, sampled 5x finer
    mid = traj.sample(fine.t)
    assert np.max(np.abs(mid.q - fine.q)) < 1e-4 and np.max(np.abs(mid.qd - fine.qd)) < 0.05
    assert np.array_equal(traj.sample(-1.0).q, traj.q[0]) and np.array_equal(traj.sample(1e9).q, traj.q[-1])
    with pytest.raises(ValueError, match="read-only"):
        traj.q[0, 0] = 1.0


def test_trajectory_validation() -> None:
    t = np.array([0.0, 0.1])
    z = np.zeros((2, 6))
    with pytest.raises(ArmPlanningError, match=r"q must have shape \(2, 6\)"):
        JointTrajectory(t, np.zeros((2, 5)), z, z)
    with pytest.raises(ArmPlanningError, match="t must start at 0"):
        JointTrajectory(np.array([0.0, 0.0]), z, z, z)
    with pytest.raises(ArmPlanningError, match="lacks"):
        JointTrajectory.from_dict({"t": [0, 1]})
    with pytest.raises(ArmPlanningError, match="velocity limits must be"):
        JointTrajectory(t, z, z, z).max_velocity_ratio([1.0, 1.0])
    assert np.all(np.diff(sample_times(1.0, 0.3)) <= 0.3) and sample_times(1.0, 0.3)[-1] == 1.0


# ----------------------------------------------------------------------------------------------- bad input
GOOD = np.array([np.zeros(6), np.ones(6)])


@pytest.mark.parametrize("func", [lspb, toppra_retime])
@pytest.mark.parametrize(("kwargs", "message"), [
    ({"waypoints": np.zeros((1, 6))}, "at least 2 waypoints .* got 1"),
    ({"waypoints": np.zeros((3, 5))}, r"shape \(n, 6\), got \(3, 5\)"),
    ({"waypoints": np.zeros(6)}, r"shape \(n, 6\), got \(6,\)"),
    ({"waypoints": np.array([np.zeros(6), [0, 0, np.nan, 0, 0, 0]])}, r"waypoints\[1\] is not finite"),
    ({"waypoints": np.array([np.zeros(6), np.ones(6), np.ones(6)])}, "waypoints 1 and 2 coincide"),
    ({"waypoints": np.zeros((2, 6))}, "waypoints 0 and 1 coincide"),
    ({"waypoints": np.array([np.zeros(6), np.ones(6), [1 + 5e-5, 1, 1, 1, 1, 1], 2 * np.ones(6)])},
     r"waypoints 1 and 2 coincide \(\|dq\| = 5e-05 rad < 0.0001 rad\)"),
    ({"velocity": [2, 2, 0, 3, 3, 4]}, "velocity limit of joint 3 must be finite and > 0 rad/s, got 0.0"),
    ({"acceleration": [6, 6, 8, 10, -1, 12]}, "acceleration limit of joint 5 must be .* got -1.0"),
    ({"velocity": [1.0, 2.0]}, r"velocity limits must have shape \(6,\), got \(2,\)"),
    ({"dt": 0.0}, "dt must be a finite positive time"),
    ({"max_deviation": -0.1}, "max_deviation must be a finite distance >= 0 rad"),
    ({"stop_at_vias": True, "max_deviation": 0.1}, "stop_at_vias=True contradicts max_deviation=0.1"),
])
def test_bad_input_is_named(func, kwargs: dict, message: str) -> None:
    args = {"waypoints": GOOD, **kwargs}
    with pytest.raises(ArmPlanningError, match=message):
        func(**args)


def test_nearly_repeated_waypoints_just_above_the_threshold_work() -> None:
    path = FULL[2]
    rng = np.random.default_rng(4)
    step = rng.normal(size=6)
    step *= 1.01e-4 / np.linalg.norm(step)
    for near in (np.vstack([path[0], path[0] + step, path[1:]]), np.vstack([path[:3], path[2] + step, path[3:]])):
        ls, tp = lspb(near), toppra_retime(near)
        _assert_valid(ls, near, 1e-6)
        _assert_valid(tp, near, 0.01)
        assert tp.duration <= ls.duration * (1 + 2e-4)


def test_retime_dispatches_and_names_the_methods() -> None:
    assert RETIME_METHODS == ("toppra", "lspb")
    assert retime(GOOD, "lspb").duration == lspb(GOOD).duration
    assert retime(GOOD).duration == toppra_retime(GOOD).duration
    with pytest.raises(ArmPlanningError, match="unknown retiming method 'rrt'; choose one of: toppra, lspb"):
        retime(GOOD, "rrt")  # type: ignore[arg-type]
    with pytest.raises(ArmPlanningError, match="gridpoints=50 applies to method 'toppra' only"):
        retime(GOOD, "lspb", gridpoints=50)
    with pytest.raises(ArmPlanningError, match="gridpoints must be an int >= 2"):
        toppra_retime(GOOD, gridpoints=1)


def test_a_toppra_failure_is_an_arm_planning_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import toppra.algorithm

    monkeypatch.setattr(toppra.algorithm.TOPPRA, "compute_trajectory", lambda self, *a, **k: None)
    with pytest.raises(ArmPlanningError, match=r"toppra found no feasible parametrisation of piece 1/1 "
                                               r"\(waypoints 0 to 1\)"):
        toppra_retime(GOOD)


def test_all_lists_exactly_the_public_names() -> None:
    import inspect

    from rrtcore.arm import bench_retime, trajectory

    for module in (retime_module, trajectory, bench_retime):
        assert all(hasattr(module, name) for name in module.__all__)
        public = [name for name, obj in vars(module).items() if not name.startswith("_")
                  and (inspect.isclass(obj) or inspect.isfunction(obj)) and obj.__module__ == module.__name__]
        assert sorted(set(public) - set(module.__all__)) == []


def test_the_benchmark_runs() -> None:
    from rrtcore.arm.bench_retime import run

    rows = run(n_paths=2, seed=3, caps=(0.05,))
    assert [r["setting"] for r in rows] == ["natural blends", "max_deviation=0.05", "stop_at_vias"]
    assert all(float(r["toppra_max_velocity_ratio"]) <= 1.01 for r in rows)
    assert float(rows[1]["ratio_median"]) < 0.9


def test_compiled_blend_peaks_equal_the_reference() -> None:
    """rrtcore.arm.blend_kernel runs the numpy search's steps in the same order: the same points and peaks."""
    from rrtcore.arm.retime import _lspb_plans

    rng = np.random.default_rng(0)
    for _ in range(60):
        pts = np.cumsum(rng.normal(0.0, 0.3, (int(rng.integers(3, 15)), 6)), axis=0)
        plan = _lspb_plans(pts, np.full(6, 2.0), np.full(6, 4.0), None)[0]
        i, points, dev = plan.blend_peaks()
        _, ref_points, ref_dev = plan.blend_peaks_reference(i)
        np.testing.assert_allclose(points, ref_points, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dev, ref_dev, rtol=0, atol=1e-12)
