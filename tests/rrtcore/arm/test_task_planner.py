"""Task-space planning at a fixed orientation: the batched closed-form IK against pieper.ik_nearest, the
IK-continuous edge check against edge_free and hand-made cases, and the three planners on report_task."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

import rrtcore.arm.task_planner as planner_module
import rrtcore.arm.task_space as space_module
from rrtcore.arm.collision import ArmCollisionModel
from rrtcore.arm.constants import ARM_HOME, ARM_LOWER_LIMITS, ARM_UPPER_LIMITS
from rrtcore.arm.errors import ArmError, IKError
from rrtcore.arm.kinematics import ArmKinematics, pose_error
from rrtcore.arm.mdh import fk_mdh_batch
from rrtcore.arm.obstacles import BoxObstacle
from rrtcore.arm.pieper import ik_all, ik_nearest
from rrtcore.arm.scene import REPORT_ROTATION, ArmLimits, ArmScene, resolve_arm_scene
from rrtcore.arm.task_planner import (
    SAME_BRANCH_TOL,
    PathPlanResult,
    TaskPlannerOptions,
    p_rrt,
    p_rrt_star,
    rrt_connect_joint,
    sampling_box,
    shortcut_joint_path,
    shortcut_task_path,
)
from rrtcore.arm.task_space import FixedOrientationIK, TaskSpace, orientation_errors, tool_poses

R = np.array(REPORT_ROTATION)


@pytest.fixture(scope="module")
def scene() -> ArmScene:
    return resolve_arm_scene("report_task")


@pytest.fixture(scope="module")
def space(scene: ArmScene) -> TaskSpace:
    return TaskSpace(ArmCollisionModel(scene.obstacles, clearance=scene.clearance), scene.limits, R)


@pytest.fixture(scope="module")
def ends(scene: ArmScene, space: TaskSpace) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(start position, start q: the free solution nearest ARM_HOME, goal position) of report_task."""
    free = [q for q in ik_all(scene.start_pose) if not space.model.in_collision(q)]
    q0 = min(free, key=lambda q: float(np.linalg.norm(q - ARM_HOME)))
    return np.array(scene.start_position), q0, np.array(scene.goal_position)


def test_every_name_in_all_imports() -> None:
    for module in (planner_module, space_module):
        for name in module.__all__:
            assert hasattr(module, name), name


# ------------------------------------------------------------------------------------------------ batched IK
def test_tool_poses_and_orientation_errors_match_the_references() -> None:
    rng = np.random.default_rng(0)
    qs = rng.uniform(-3, 3, (20, 6))
    np.testing.assert_allclose(tool_poses(qs), fk_mdh_batch(qs)[:, -1], atol=1e-14)
    kin = ArmKinematics()
    target = np.eye(4)
    target[:3, :3] = R
    want = [pose_error(kin.fk(q), target)[1] for q in qs]
    np.testing.assert_allclose(orientation_errors(qs, R), want, atol=1e-9)


def test_track_equals_repeated_ik_nearest() -> None:
    ik = FixedOrientationIK(R)
    rng = np.random.default_rng(1)
    compared = 0
    for _ in range(120):
        p0 = rng.uniform([-0.1, -0.35, 0.35], [0.45, 0.35, 0.75])
        sols = ik_all(ik.pose(p0))
        if len(sols) == 0:
            continue
        prev = sols[rng.integers(len(sols))]
        pts = p0 + np.linspace(0.0, 1.0, 9)[1:, None] * rng.normal(scale=0.04, size=3)
        got, good = ik.track(pts, prev)
        for i, p in enumerate(pts):
            try:
                prev = ik_nearest(ik.pose(p), prev)
            except IKError:
                assert good == i
                break
            np.testing.assert_allclose(got[i], prev, atol=1e-9)
            compared += 1
    assert compared > 400


@pytest.mark.parametrize("random_rotation", [False, True])
def test_compiled_track_equals_the_reference(random_rotation: bool) -> None:
    """The compiled tracker (rrtcore.arm.track_kernel) against the numpy one, on the report's orientation and on
    random ones, segments from random configurations (some leave the reach or the limits)."""
    rng = np.random.default_rng(5)
    compared = failures = 0
    for _ in range(150):
        q0 = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS)
        pose = tool_poses(q0)[0]
        rot = pose[:3, :3] if random_rotation else np.array(R)
        if not random_rotation:
            sols = ik_all(FixedOrientationIK(R).pose(pose[:3, 3]))
            if len(sols) == 0:
                continue
            q0 = sols[rng.integers(len(sols))]
        compiled, reference = FixedOrientationIK(rot, backend="compiled"), FixedOrientationIK(rot, backend="reference")
        p0 = tool_poses(q0)[0, :3, 3]
        pts = p0 + np.linspace(0.0, 1.0, 11)[1:, None] * rng.normal(scale=0.08, size=3)
        got, good = compiled.track(pts, q0)
        want, good_ref = reference.track(pts, q0)
        assert good == good_ref
        np.testing.assert_allclose(got[:good], want[:good], atol=1e-12, rtol=0)
        compared += good
        failures += good < pts.shape[0]
    assert compared > 500 and failures > 5


def test_unknown_ik_backend_is_refused() -> None:
    with pytest.raises(ArmError, match="unknown IK backend 'gpu'; choose one of: auto, compiled, reference"):
        FixedOrientationIK(R, backend="gpu")


def test_branches_at_a_wrist_singularity_fall_back_to_ik_nearest() -> None:
    ik = FixedOrientationIK(tool_poses(np.zeros(6))[0, :3, :3])  # q = 0: the wrist is straight (q5 = 0)
    p = tool_poses(np.zeros(6))[0, :3, 3]
    _, _, singular = ik.branches(p[None])
    assert singular[0]
    got, good = ik.track(p[None] + [[0.0, 0.0, -0.01]], np.zeros(6))
    assert good == 1
    np.testing.assert_allclose(got[0], ik_nearest(ik.pose(p + np.array([0, 0, -0.01])), np.zeros(6)), atol=1e-9)


# -------------------------------------------------------------------------------------------- edge checks
def test_polyline_check_samples_like_edge_free(space: TaskSpace) -> None:
    rng = np.random.default_rng(2)
    model = space.model
    outcomes = set()
    for _ in range(60):
        q0 = rng.uniform(space.lower, space.upper)
        q1 = q0 + rng.uniform(-0.3, 0.3, 6)
        n = model.edge_steps(q0, q1)
        want = not any(model.in_collision(q0 + (k / n) * (q1 - q0)) for k in range(1, n + 1))  # q0 not checked
        got = space.polyline_free(np.stack([q0, q1]))
        assert got == want
        if not model.in_collision(q0):
            assert got == model.edge_free(q0, q1)
        outcomes.add(got)
    assert outcomes == {True, False}


def test_check_segment_cases(space: TaskSpace, ends: tuple) -> None:
    p0, q0, pg = ends
    free = space.check_segment(p0, q0, p0 + np.array([0.0, 0.03, 0.02]))
    assert free.ok and free.kind == "" and free.q.shape == (5, 6)  # 3.6 cm in 1 cm steps
    prev = q0
    for q, p in zip(free.q[1:], p0 + np.linspace(0, 1, 5)[1:, None] * [0.0, 0.03, 0.02], strict=True):
        prev = ik_nearest(space.ik.pose(p), prev)
        np.testing.assert_allclose(q, prev, atol=1e-9)
    blocked = space.check_segment(p0, q0, pg)  # through the post
    assert not blocked.ok and blocked.kind == "collision" and blocked.q_end is None
    out = space.check_segment(p0, q0, p0 + np.array([0.5, 0.0, 0.0]))
    assert not out.ok and out.kind == "ik" and "no IK" in out.reason
    assert space.stats.failures["collision"] >= 1 and space.stats.failures["ik"] >= 1


def test_joint_jumps_over_the_bound_are_rejected(space: TaskSpace) -> None:
    p = np.array([0.3, -0.2, 0.55])
    q = ik_all(space.ik.pose(p))[0]
    assert space.ik_path(p, q, p + np.array([0.0, 0.02, 0.0])).ok
    tight = TaskSpace(space.model, ArmLimits(), R, max_joint_rate=1e-3)  # 0.01 mrad per cm
    res = tight.ik_path(p, q, p + np.array([0.0, 0.02, 0.0]))
    assert not res.ok and res.kind == "jump" and "joint jump" in res.reason and "bound" in res.reason


def test_scene_limits_are_enforced(space: TaskSpace, ends: tuple) -> None:
    p0, q0, _ = ends
    lower = np.array(ArmLimits().lower)
    upper = np.array(ArmLimits().upper)
    upper[0] = q0[0] + 0.01  # joint 1 may barely move up
    narrow = TaskSpace(space.model, ArmLimits(lower=tuple(lower), upper=tuple(upper)), R)  # type: ignore[arg-type]
    res = narrow.check_segment(p0, q0, p0 + np.array([0.0, 0.05, 0.0]))  # +y turns joint 1 up
    assert not res.ok and res.kind == "limits" and "joint 1" in res.reason


# ------------------------------------------------------------------------------------------------ planners
def _assert_valid_task_path(space: TaskSpace, res: PathPlanResult, p0: NDArray, q0: NDArray, pg: NDArray) -> None:
    assert res.success, res.message
    np.testing.assert_allclose(res.positions[0], p0)
    np.testing.assert_allclose(res.positions[-1], pg, atol=1e-12)  # the goal point exactly
    np.testing.assert_allclose(res.q[0], q0)
    for i in range(len(res.positions) - 1):  # every stored configuration is the IK continuation of the edge
        seg = space.check_segment(res.positions[i], res.q[i], res.positions[i + 1])
        assert seg.ok, seg.reason
        assert float(np.abs(seg.q_end - res.q[i + 1]).max()) <= SAME_BRANCH_TOL
    end = tool_poses(res.q[-1])[0]
    assert np.linalg.norm(end[:3, 3] - pg) < 1e-9 and orientation_errors(res.q[-1:], R)[0] < 1e-9
    assert res.tree_edges.ndim == 3 and res.tree_edges.shape[1:] == (2, 3) and res.nodes == len(res.tree_edges) + 1
    assert res.holds_orientation


@pytest.mark.parametrize("planner", [p_rrt, p_rrt_star])
def test_task_planners_solve_report_task(space: TaskSpace, ends: tuple, planner) -> None:
    p0, q0, pg = ends
    res = planner(space, p0, q0, pg, np.random.default_rng(3))
    _assert_valid_task_path(space, res, p0, q0, pg)
    assert res.cost == pytest.approx(float(np.linalg.norm(np.diff(res.positions, axis=0), axis=1).sum()))
    positions, qs = shortcut_task_path(space, res.positions, res.q)
    assert 2 < len(positions) <= len(res.positions)  # the post blocks the straight line
    short = PathPlanResult(res.planner, True, "", positions, qs, res.tree_edges, True, 0.0, None, 0.0, 0, res.nodes)
    _assert_valid_task_path(space, short, p0, q0, pg)


def test_rrt_star_improves_on_rrt(space: TaskSpace, ends: tuple) -> None:
    p0, q0, pg = ends
    costs = {fn.__name__: np.median([fn(space, p0, q0, pg, np.random.default_rng(s)).cost for s in range(6)])
             for fn in (p_rrt, p_rrt_star)}
    assert costs["p_rrt_star"] < costs["p_rrt"]


def test_rrt_connect_joint_solves_report_task(space: TaskSpace, scene: ArmScene, ends: tuple) -> None:
    _, q0, _ = ends
    goals = [q for q in ik_all(scene.goal_pose) if not space.model.in_collision(q)]
    q1 = min(goals, key=lambda q: float(np.linalg.norm(q - q0)))
    res = rrt_connect_joint(space, q0, q1, np.random.default_rng(4))
    assert res.success and not res.holds_orientation
    np.testing.assert_allclose(res.q[0], q0)
    np.testing.assert_allclose(res.q[-1], q1)
    assert space.polyline_free(res.q)
    np.testing.assert_allclose(res.positions, tool_poses(res.q)[:, :3, 3])
    short = shortcut_joint_path(space, res.q)
    assert len(short) <= len(res.q) and space.polyline_free(short)
    assert res.tree_edges.shape[1:] == (2, 3)


def test_budget_exceeded(space: TaskSpace, ends: tuple) -> None:
    p0, q0, pg = ends
    res = p_rrt(space, p0, q0, pg, np.random.default_rng(0), TaskPlannerOptions(max_iterations=2))
    assert not res.success and "search budget exceeded" in res.message and "max_iterations=2" in res.message
    assert res.positions.shape == (0, 3)
    res = p_rrt_star(space, p0, q0, pg, np.random.default_rng(0), TaskPlannerOptions(max_time_s=1e-6))
    assert not res.success and "budget exceeded" in res.message


def test_sampling_box_is_clipped_to_the_reach() -> None:
    lo, hi = sampling_box([0.3, -0.2, 0.55], [0.3, 0.2, 0.55], 10.0, R)
    assert np.all(hi - lo < 1.0) and np.all(lo < hi)
    lo, hi = sampling_box([0.3, -0.2, 0.55], [0.3, 0.2, 0.55], 0.1, R)
    np.testing.assert_allclose(lo, [0.2, -0.3, 0.45])
    np.testing.assert_allclose(hi, [0.4, 0.3, 0.65])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"step_size": 0.0}, "step_size must be a finite number > 0"),
    ({"goal_bias": 1.0}, r"goal_bias must be a finite number in \[0, 1\); got 1.0"),
    ({"max_iterations": 0}, "max_iterations must be an integer >= 1"),
    ({"refine_iterations": -1}, "refine_iterations"),
    ({"bounds": ((0, 0, 0), (1, 1))}, "bounds"),
    ({"sample_margin": float("nan")}, "sample_margin"),
])
def test_options_are_validated(kwargs: dict, match: str) -> None:
    with pytest.raises(ArmError, match=match):
        TaskPlannerOptions(**kwargs)


def test_an_obstacle_on_the_start_blocks_every_edge(ends: tuple) -> None:
    p0, q0, _ = ends
    model = ArmCollisionModel([BoxObstacle(tuple(p0 + np.array([0.0, 0.04, 0.0])), (0.03, 0.03, 0.03))], clearance=0.01)
    space = TaskSpace(model, ArmLimits(), R)
    assert not space.check_segment(p0, q0, p0 + np.array([0.0, 0.08, 0.0])).ok
