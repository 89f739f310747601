"""The arm's joint space as an rrtcore checker (rrtcore.arm.config_space): its answers against the collision
model's own sampling, and rrtcore's RRT-Connect planning through it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rrtcore.arm.collision import ArmCollisionModel
from rrtcore.arm.config_space import JointSpaceChecker
from rrtcore.arm.constants import ARM_LOWER_LIMITS, ARM_UPPER_LIMITS
from rrtcore.arm.errors import ArmError
from rrtcore.arm.scene import resolve_arm_scene
from rrtcore.arm.task_space import TaskSpace


@pytest.fixture(scope="module")
def checker() -> JointSpaceChecker:
    scene = resolve_arm_scene("cluttered")
    model = ArmCollisionModel(scene.obstacles, clearance=scene.clearance)
    return JointSpaceChecker(TaskSpace(model, scene.limits, np.array(scene.goal_rotation)))


def test_first_hit_is_the_last_free_sample(checker: JointSpaceChecker) -> None:
    """segment_first_hit(a, b) = k / n where sample k + 1 of n is the first colliding one; every sample up to
    it is free; inf when all are."""
    space = checker.space
    rng = np.random.default_rng(4)
    seen_free = seen_hit = 0
    for _ in range(200):
        a, b = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (2, 6))
        if not checker.point_free(a):
            continue
        t = checker.segment_first_hit(a, b)
        n = max(1, math.ceil(float(np.abs(b - a) @ space.sweep) / space.resolution))
        samples = a + (np.arange(1, n + 1) / n)[:, None] * (b - a)
        hit = space.model.in_collision_batch(samples)
        if t > 1.0:
            assert t == math.inf and not hit.any()
            seen_free += 1
        else:
            k = round(t * n)
            assert t == k / n and not hit[:k].any() and hit[k]
            seen_hit += 1
        assert checker.segment_free(a, b) == (t > 1.0)
    assert seen_free > 5 and seen_hit > 20


def test_points_free_respects_limits_and_collisions(checker: JointSpaceChecker) -> None:
    rng = np.random.default_rng(9)
    qs = rng.uniform(np.asarray(ARM_LOWER_LIMITS) - 0.3, np.asarray(ARM_UPPER_LIMITS) + 0.3, (300, 6))
    expected = [checker.space.config_free(q) for q in qs]
    assert checker.points_free(qs).tolist() == expected
    assert 0 < sum(expected) < len(expected)
    assert checker.bounds.shape == (6, 2)


def test_needs_a_task_space() -> None:
    with pytest.raises(ArmError, match="JointSpaceChecker needs a TaskSpace; got ArmCollisionModel"):
        JointSpaceChecker(ArmCollisionModel())  # type: ignore[arg-type]
