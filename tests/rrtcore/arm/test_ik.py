"""The planner's pose IK (rrtcore.arm.ik): closed form first, Pinocchio's numeric IK where the closed form does not
apply; random reachable poses at any orientation, unreachable ones, and a plan that needs Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore.arm.constants import ARM_LOWER_LIMITS, ARM_UPPER_LIMITS
from rrtcore.arm.errors import ArmError
from rrtcore.arm.ik import IK_METHODS, solve_pose
from rrtcore.arm.kinematics import pose_error
from rrtcore.arm.mdh import fk_mdh_batch
from rrtcore.arm.pipeline import plan_arm
from rrtcore.arm.scene import arm_scene_from_dict

POS_TOL, ORI_TOL = 1e-4, 1e-3  # [m], [rad] what a solution must reproduce the pose to


def _pose(q: np.ndarray) -> np.ndarray:
    return fk_mdh_batch(q)[-1]


@pytest.mark.parametrize("method", ["auto", "pinocchio"])
def test_random_reachable_poses_are_solved(method: str) -> None:
    """Poses from FK of random in-limit configurations (so any orientation): every returned solution reproduces
    the pose to 1e-4 m / 1e-3 rad and lies within the limits; with ``pinocchio`` the closed form is skipped."""
    rng = np.random.default_rng(21)
    for _ in range(40 if method == "pinocchio" else 150):
        q = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS)
        pose = _pose(q)
        found = solve_pose(pose, method=method, rng=1)
        assert found.message == "" and len(found.q) >= 1, found.message
        assert found.method == ("closed_form" if method == "auto" else "pinocchio")
        for sol in found.q:
            e_p, e_o = pose_error(_pose(sol), pose)
            assert e_p <= POS_TOL and e_o <= ORI_TOL
            assert np.all(sol >= ARM_LOWER_LIMITS) and np.all(sol <= ARM_UPPER_LIMITS)


def test_pinocchio_takes_over_where_the_closed_form_finds_nothing() -> None:
    """A straight wrist (q5 = 0) with q4 limited to [0.9, 1.1]: the closed form takes q4 from q_ref (0 here) and
    leaves the limits; Pinocchio finds a configuration inside them."""
    q = np.array([0.2, 0.3, 0.4, 1.0, 0.0, 0.5])
    lower, upper = np.array(ARM_LOWER_LIMITS, dtype=float), np.array(ARM_UPPER_LIMITS, dtype=float)
    lower[3], upper[3] = 0.9, 1.1
    pose = _pose(q)
    assert len(solve_pose(pose, lower, upper, method="closed_form").q) == 0
    found = solve_pose(pose, lower, upper)
    assert found.method == "pinocchio" and len(found.q) >= 1, found.message
    for sol in found.q:
        e_p, e_o = pose_error(_pose(sol), pose)
        assert e_p <= 1e-6 and e_o <= 1e-5
        assert 0.9 <= sol[3] <= 1.1


def test_unreachable_poses_fail_clearly() -> None:
    far = np.eye(4)
    far[:3, 3] = (0.9, 0.0, 0.3)
    found = solve_pose(far)
    assert len(found.q) == 0 and "out of reach" in found.message
    # within reach, but the limits exclude every configuration that reaches it
    q = np.array([0.2, 0.3, 0.4, 1.0, 0.7, 0.5])
    lower, upper = np.array(ARM_LOWER_LIMITS, dtype=float), np.array(ARM_UPPER_LIMITS, dtype=float)
    lower[0], upper[0] = 1.5, 1.6
    found = solve_pose(_pose(q), lower, upper)
    assert len(found.q) == 0
    assert "within reach, but neither the closed form nor Pinocchio's numeric IK" in found.message


def test_bad_input_is_refused() -> None:
    with pytest.raises(ArmError, match="unknown IK method 'dls'; choose one of: auto, closed_form, pinocchio"):
        solve_pose(np.eye(4), method="dls")
    with pytest.raises(ArmError, match="a target pose must be a"):
        solve_pose(np.eye(3))
    with pytest.raises(ArmError, match="joint limits must be finite"):
        solve_pose(np.eye(4), np.zeros(6), -np.ones(6))
    assert IK_METHODS == ("auto", "closed_form", "pinocchio")


def test_a_plan_whose_goal_needs_pinocchio() -> None:
    """plan_arm on a scene whose goal has no closed-form solution within its limits (the straight-wrist case
    above): the joint planner reaches it through Pinocchio's solution, to 1e-4 m / 1e-3 rad."""
    q_goal = np.array([0.2, 0.3, 0.4, 1.0, 0.0, 0.5])
    pose = _pose(q_goal)
    lower, upper = np.array(ARM_LOWER_LIMITS, dtype=float), np.array(ARM_UPPER_LIMITS, dtype=float)
    lower[3], upper[3] = 0.5, 1.1
    scene = arm_scene_from_dict({
        "name": "straight_wrist", "start": {"q": [0.0, 0.1, 0.2, 0.6, 0.4, 0.0]},
        "goal": {"position": pose[:3, 3].tolist(), "rotation": pose[:3, :3].tolist()},
        "limits": {"lower": lower.tolist(), "upper": upper.tolist()}})
    result = plan_arm(scene, planner="rrt_connect_joint", seed=0)
    assert result.success, result.error
    assert result.goal_position_error_m <= POS_TOL and result.goal_orientation_error_rad <= ORI_TOL
    assert 0.5 <= result.trajectory.q[-1, 3] <= 1.1
