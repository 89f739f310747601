"""plan_arm end to end: the timed trajectory checked sample by sample with independent tools (Pinocchio FK,
ArmCollisionModel.edge_free, the limits), the to_dict contract, and every user error as success=False."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import rrtcore.arm.pipeline as pipeline_module
from rrtcore.arm.collision import ArmCollisionModel
from rrtcore.arm.errors import ArmError
from rrtcore.arm.kinematics import ArmKinematics, pose_error
from rrtcore.arm.obstacles import BoxObstacle, SphereObstacle
from rrtcore.arm.pieper import ik_all
from rrtcore.arm.pipeline import ArmPlanOptions, ArmPlanResult, dense_joint_waypoints, plan_arm, trajectory_violation
from rrtcore.arm.scene import ArmScene, resolve_arm_scene
from rrtcore.arm.task_planner import TaskPlannerOptions
from rrtcore.arm.task_space import FixedOrientationIK, TaskSpace, tool_poses
from rrtcore.arm.trajectory import JointTrajectory

CONTRACT = {"success", "error", "planner", "retime", "plan_time_s", "timings", "task_waypoints_raw",
            "task_waypoints", "joint_waypoints", "trajectory", "duration_s", "min_clearance_m"}


@pytest.fixture(scope="module")
def scene() -> ArmScene:
    return resolve_arm_scene("report_task")


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


@pytest.fixture(scope="module")
def planned(scene: ArmScene) -> ArmPlanResult:
    return plan_arm(scene, planner="p_rrt_star", retime="toppra", seed=0)


def test_every_name_in_all_imports() -> None:
    for name in pipeline_module.__all__:
        assert hasattr(pipeline_module, name), name


def _verify(scene: ArmScene, result: ArmPlanResult, kin: ArmKinematics, *, orientation: bool) -> None:
    """The trajectory sample by sample, with tools the pipeline does not use for its own check."""
    assert result.success, result.error
    traj = result.trajectory
    assert traj is not None and traj.max_dt <= 0.01 + 1e-12 and result.duration_s == traj.duration
    lim = scene.limits
    assert np.all(traj.q >= np.array(lim.lower) - 1e-9) and np.all(traj.q <= np.array(lim.upper) + 1e-9)
    assert traj.max_velocity_ratio(lim.velocity) <= 1.01
    assert traj.max_accel_ratio(lim.acceleration) <= 1.01
    model = ArmCollisionModel(scene.obstacles, clearance=scene.clearance)
    assert all(model.edge_free(a, b) for a, b in zip(traj.q[:-1], traj.q[1:], strict=True))
    goal = scene.goal_pose
    if orientation:
        errors = [pose_error(kin.fk(q), np.block([[goal[:3, :3], kin.fk(q)[:3, 3:]], [np.zeros((1, 3)), 1.0]]))[1]
                  for q in traj.q]
        assert max(errors) <= 0.02
    pos_err, rot_err = pose_error(kin.fk(traj.q[-1]), goal)
    assert pos_err <= 1e-3 and rot_err <= 0.01
    assert result.goal_position_error_m == pytest.approx(pos_err, abs=1e-9)
    np.testing.assert_allclose(traj.qd[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(traj.q[-1], result.joint_waypoints[-1])
    np.testing.assert_allclose(traj.q[0], result.joint_waypoints[0])
    assert result.min_clearance_m is not None and result.min_clearance_m >= scene.clearance - 1e-9


def test_p_rrt_star_toppra_on_report_task(scene: ArmScene, planned: ArmPlanResult, kin: ArmKinematics) -> None:
    _verify(scene, planned, kin, orientation=True)
    start = scene.start_pose
    assert pose_error(kin.fk(planned.trajectory.q[0]), start)[0] < 1e-9  # type: ignore[union-attr]
    assert planned.holds_orientation and planned.max_orientation_error_rad <= 0.02  # type: ignore[operator]
    assert planned.task_waypoints.shape[1] == 3 and len(planned.task_waypoints) <= len(planned.task_waypoints_raw)
    assert planned.tree_edges.shape[1:] == (2, 3) and planned.ee_path.shape == (len(planned.trajectory), 3)
    t = planned.timings
    assert 0 < t.ik_s + t.search_s + t.smooth_s + t.retime_s <= planned.plan_time_s


def test_to_dict_has_exactly_the_contract(planned: ArmPlanResult) -> None:
    d = planned.to_dict()
    assert set(d) == CONTRACT
    assert set(d["timings"]) == {"ik_s", "search_s", "smooth_s", "retime_s"}
    assert set(d["trajectory"]) == {"t", "q", "qd", "qdd"}
    assert d["success"] is True and d["error"] == "" and d["planner"] == "p_rrt_star" and d["retime"] == "toppra"
    assert all(len(q) == 6 for q in d["joint_waypoints"]) and all(len(p) == 3 for p in d["task_waypoints"])
    assert len(d["trajectory"]["t"]) == len(d["trajectory"]["q"]) and max(np.diff(d["trajectory"]["t"])) <= 0.01
    assert isinstance(d["duration_s"], float) and isinstance(d["min_clearance_m"], float)


@pytest.mark.parametrize(("planner", "retime"), [("p_rrt", "lspb"), ("rrt_connect_joint", "toppra")])
def test_other_planners_and_lspb(scene: ArmScene, kin: ArmKinematics, planner: str, retime: str) -> None:
    result = plan_arm(scene, planner=planner, retime=retime, seed=1)
    _verify(scene, result, kin, orientation=planner != "rrt_connect_joint")
    assert result.holds_orientation == (planner != "rrt_connect_joint")


def test_dense_waypoints_keep_the_tool_on_the_task_path(scene: ArmScene, planned: ArmPlanResult) -> None:
    model = ArmCollisionModel(scene.obstacles, clearance=scene.clearance)
    space = TaskSpace(model, scene.limits, np.array(scene.goal_rotation))
    pts = planned.task_waypoints
    qs = np.array([planned.joint_waypoints[0]])
    for p in pts[1:]:  # the configurations at the task waypoints: IK along the path
        qs = np.vstack([qs, space.ik_path(pts[len(qs) - 1], qs[-1], p).q[-1]])
    dense = dense_joint_waypoints(space, pts, qs, position_tolerance=0.002)
    s = np.linspace(0.0, 1.0, 21)[1:-1, None]
    lines = (dense[:-1, None, :] + s[None] * (dense[1:] - dense[:-1])[:, None, :]).reshape(-1, 6)
    tool = tool_poses(lines)[:, :3, 3]
    seg = pts[1:] - pts[:-1]  # distance to the nearest task segment
    lam = np.clip(np.einsum("kij,ij->ki", tool[:, None, :] - pts[None, :-1], seg) / (seg * seg).sum(1), 0, 1)
    dist = np.linalg.norm(tool[:, None, :] - (pts[None, :-1] + lam[..., None] * seg[None]), axis=2).min(axis=1)
    assert dist.max() <= 0.002 + 1e-6


# --------------------------------------------------------------------------------------------------- errors
def test_goal_unreachable(scene: ArmScene) -> None:
    result = plan_arm(dataclasses.replace(scene, goal_position=(0.9, 0.0, 0.5)))
    assert not result.success and result.error.startswith("goal unreachable") and "out of reach" in result.error
    assert result.trajectory is None and result.to_dict()["trajectory"] is None and set(result.to_dict()) == CONTRACT


def test_goal_in_collision_names_the_pair(scene: ArmScene) -> None:
    blocked = dataclasses.replace(scene, obstacles=(*scene.obstacles, SphereObstacle(scene.goal_position, 0.05)))
    result = plan_arm(blocked)
    assert not result.success and result.error.startswith("goal in collision")
    assert "vs obstacle[1] (sphere)" in result.error


def test_start_in_collision_names_the_pair(scene: ArmScene) -> None:
    q = ik_all(scene.start_pose)[0]
    tool = tool_poses(q)[0, :3, 3]
    blocked = dataclasses.replace(scene, start_q=tuple(q), start_position=None,
                                  obstacles=(BoxObstacle(tuple(tool + np.array([0.0, 0.0, 0.04])), (0.05,) * 3),))
    result = plan_arm(blocked)
    assert not result.success and result.error.startswith("start in collision")
    assert "tool vs obstacle[0] (box)" in result.error


def test_budget_exceeded(scene: ArmScene) -> None:
    options = ArmPlanOptions(search=TaskPlannerOptions(max_iterations=3))
    for planner in ("p_rrt", "p_rrt_star", "rrt_connect_joint"):
        result = plan_arm(scene, planner=planner, options=options)
        assert not result.success and "search budget exceeded" in result.error, result.error
        assert result.timings.search_s > 0 and len(result.task_waypoints) == 0


def test_orientation_change_needs_the_joint_planner(scene: ArmScene) -> None:
    turned = dataclasses.replace(scene, goal_rotation=((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0)),
                                 goal_position=(0.3, 0.2, 0.35))
    result = plan_arm(turned, planner="p_rrt")
    assert not result.success and "start orientation differs" in result.error and "rrt_connect_joint" in result.error


def test_bad_arguments_raise(scene: ArmScene) -> None:
    with pytest.raises(ArmError, match="unknown planner 'rrtstar'; choose one of: p_rrt, p_rrt_star"):
        plan_arm(scene, planner="rrtstar")
    with pytest.raises(ArmError, match="unknown retiming method 'spline'"):
        plan_arm(scene, retime="spline")
    with pytest.raises(ArmError, match="max_deviation"):
        ArmPlanOptions(max_deviation=-1.0)
    with pytest.raises(ArmError, match=r"dt must be <= 0\.01"):
        ArmPlanOptions(dt=0.02)


def test_same_seed_same_plan(scene: ArmScene, planned: ArmPlanResult) -> None:
    again = plan_arm(scene, planner="p_rrt_star", seed=0)
    np.testing.assert_array_equal(again.task_waypoints_raw, planned.task_waypoints_raw)
    np.testing.assert_array_equal(again.trajectory.q, planned.trajectory.q)  # type: ignore[union-attr]


def test_cluttered_scene(kin: ArmKinematics) -> None:
    scene = resolve_arm_scene("cluttered")
    _verify(scene, plan_arm(scene, planner="p_rrt_star", seed=0), kin, orientation=True)


def test_a_start_configuration_on_a_branch_the_goal_lacks(scene: ArmScene) -> None:
    ik = FixedOrientationIK(np.array(scene.goal_rotation))
    model = ArmCollisionModel(scene.obstacles, clearance=scene.clearance)

    def free(p: np.ndarray) -> dict[int, np.ndarray]:
        q, ok, _ = ik.branches(p[None])
        return {b: q[0, b] for b in range(8) if ok[0, b] and not model.in_collision(q[0, b])}

    starts = free(np.array(scene.start_position))
    grid = [np.array([x, y, z]) for x in (0.1, 0.2, 0.3, 0.4) for y in (-0.3, 0.0, 0.3) for z in (0.45, 0.6, 0.7)]
    goal, branch = next((p, b) for p in grid for b in starts if free(p) and b not in free(p))
    moved = dataclasses.replace(scene, start_q=tuple(starts[branch]), start_position=None,
                                goal_position=tuple(goal.tolist()))
    result = plan_arm(moved, planner="p_rrt")
    assert not result.success and f"closed-form branch {branch}" in result.error and "rrt_connect_joint" in result.error
    assert result.timings.search_s == 0.0  # refused before searching


def test_trajectory_violation_names_what_is_wrong(scene: ArmScene, planned: ArmPlanResult) -> None:
    model = ArmCollisionModel(scene.obstacles, clearance=scene.clearance)
    space = TaskSpace(model, scene.limits, np.array(scene.goal_rotation))
    rot = np.array(scene.goal_rotation)
    traj = planned.trajectory
    assert traj is not None and trajectory_violation(traj, space, rotation=rot) == ""
    fast = JointTrajectory(traj.t * 0.5, traj.q, traj.qd * 2.0, traj.qdd * 4.0)
    assert "x its velocity limit" in trajectory_violation(fast, space, rotation=rot)
    turned = JointTrajectory(traj.t, traj.q + np.array([0, 0, 0, 0.05, 0, 0]), traj.qd, traj.qdd)
    assert "tool orientation is off by 0.05" in trajectory_violation(turned, space, rotation=rot)
    through = ArmCollisionModel((*scene.obstacles, SphereObstacle(tuple(planned.ee_path[len(traj) // 2]), 0.03)),
                                clearance=scene.clearance)
    blocked = TaskSpace(through, scene.limits, rot)
    assert "the trajectory collides between t = " in trajectory_violation(traj, blocked, rotation=rot)


@pytest.mark.parametrize("planner", ["p_rrt_star", "p_rrt", "rrt_connect_joint"])
def test_compiled_and_reference_kernels_plan_the_same(planner: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled collision filter, IK tracker and blend search against the numpy/FCL reference
    (``RRTCORE_BACKEND=reference``): the same seed gives the same search path, waypoints and trajectory. (Time
    budgets that neither run meets: the slower reference must not stop shortcutting earlier.)"""
    scene = resolve_arm_scene("cluttered")
    options = ArmPlanOptions(smooth_time_s=600.0, search=TaskPlannerOptions(max_time_s=600.0))
    results = {}
    for backend in ("compiled", "reference"):
        monkeypatch.setenv("RRTCORE_BACKEND", backend)
        results[backend] = plan_arm(scene, planner=planner, seed=3, options=options)
    a, b = results["compiled"], results["reference"]
    assert a.success and b.success, (a.error, b.error)
    np.testing.assert_allclose(a.task_waypoints_raw, b.task_waypoints_raw, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.joint_waypoints, b.joint_waypoints, rtol=0, atol=1e-9)
    assert a.duration_s == pytest.approx(b.duration_s, rel=1e-9)
    assert a.min_clearance_m == pytest.approx(b.min_clearance_m, abs=1e-9)
