"""The compiled collision filter: its distances against brute-force references, and the compiled model's answers
against the numpy/FCL reference model on random and near-contact configurations."""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore.arm import collision_filter as cf
from rrtcore.arm.collision import ArmCollisionModel
from rrtcore.arm.constants import ARM_LOWER_LIMITS, ARM_UPPER_LIMITS
from rrtcore.arm.errors import ArmError
from rrtcore.arm.obstacles import BoxObstacle, CylinderObstacle, SphereObstacle
from rrtcore.arm.scene import resolve_arm_scene


def test_segment_distances_match_brute_force() -> None:
    rng = np.random.default_rng(3)
    for _ in range(300):
        p0, p1, q0, q1 = rng.uniform(-1, 1, (4, 3))
        if rng.random() < 0.1:
            p1 = p0.copy()  # degenerate: a point
        lo = rng.uniform(-0.5, 0.2, 3)
        hi = lo + rng.uniform(0.0, 0.6, 3)
        exact = cf.segment_segment_distance(p0, p1, q0, q1)
        assert exact <= cf._seg_seg_reference(p0, p1, q0, q1) + 1e-12
        assert exact >= cf._seg_seg_reference(p0, p1, q0, q1) - 2e-3  # sampled 1 mm apart along 2 m at most
        box = cf.segment_box_distance(p0, p1, lo, hi)
        dense = cf._seg_box_reference(p0, p1, lo, hi, samples=20001)
        assert box <= dense + 1e-12
        assert box >= dense - 2e-4


def test_segment_box_distance_cases() -> None:
    lo, hi = np.zeros(3), np.ones(3)
    assert cf.segment_box_distance(np.array([2.0, 0.5, 0.5]), np.array([3.0, 0.5, 0.5]), lo, hi) == pytest.approx(1.0)
    assert cf.segment_box_distance(np.array([-1.0, 0.5, 0.5]), np.array([2.0, 0.5, 0.5]), lo, hi) == 0.0
    # passing a corner diagonally: closest approach to the edge x = 1, y = 1
    d = cf.segment_box_distance(np.array([2.0, 1.0, 0.5]), np.array([1.0, 2.0, 0.5]), lo, hi)
    assert d == pytest.approx(np.sqrt(0.5))


def test_filter_bounds_never_exceed_the_true_distance() -> None:
    """The kernel's per-pair bounds equal the dense-sampled reference (where the AABBs overlap)."""
    scene = resolve_arm_scene("cluttered")
    model = ArmCollisionModel(scene.obstacles, clearance=scene.clearance, backend="compiled")
    rng = np.random.default_rng(7)
    qs = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (20, 6))
    args = model._filter_args
    centre, axis = np.empty((20, 3, args[1].shape[0])), np.empty((20, 3, args[1].shape[0]))
    pairs = model._collide_pairs.first.shape[0]
    cand, bound = np.empty((20, pairs), dtype=bool), np.empty((20, pairs))
    cf.filter_batch(qs, *args, centre, axis, cand, bound)
    for b in range(qs.shape[0]):
        ref = cf.lower_bounds_reference(centre[b], axis[b], args[4], args[5], *args[9:15], *args[20:22])
        finite = np.isfinite(bound[b])
        assert np.all(bound[b][finite] <= ref[finite] + 1e-12)
        assert np.all(bound[b][finite] >= ref[finite] - 1e-3)


def _near_contact_configs(model: ArmCollisionModel, rng: np.random.Generator, count: int) -> np.ndarray:
    """Configurations next to the boundary between free and colliding: bisected along random joint lines to
    ~1e-4 rad, i.e. within some 10 micrometres of contact. (Closer than a micrometre or so FCL's own answer is
    not repeatable: one reference model answered a configuration differently after other queries; the filter
    passes every pair within FILTER_SLACK = 1 um to FCL, so it does not decide those.)"""
    out = []
    while len(out) < count:
        a, b = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (2, 6))
        fa, fb = model.in_collision(a), model.in_collision(b)
        if fa == fb:
            continue
        for _ in range(16):
            m = 0.5 * (a + b)
            if model.in_collision(m) == fa:
                a = m
            else:
                b = m
        out += [a, b]
    return np.array(out)


@pytest.mark.parametrize("name", ["cluttered", "report_task"])
def test_compiled_model_answers_as_the_reference(name: str) -> None:
    scene = resolve_arm_scene(name)
    extra = (BoxObstacle((0.25, -0.1, 0.3), (0.1, 0.1, 0.1)), SphereObstacle((0.1, 0.2, 0.55), 0.04),
             CylinderObstacle((-0.2, 0.1, 0.5), 0.03, 0.2))
    for obstacles in (scene.obstacles, scene.obstacles + extra):
        ref = ArmCollisionModel(obstacles, clearance=scene.clearance, backend="reference")
        com = ArmCollisionModel(obstacles, clearance=scene.clearance, backend="compiled")
        rng = np.random.default_rng(11)
        qs = np.vstack([rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (1500, 6)),
                        _near_contact_configs(ref, rng, 60)])
        expected = ref.in_collision_batch(qs)
        assert 0.05 < expected.mean() < 0.95
        np.testing.assert_array_equal(com.in_collision_batch(qs), expected)
        assert [com.in_collision(q) for q in qs[-120:]] == expected[-120:].tolist()
        for i in range(0, 200, 10):
            assert com.edge_free(qs[i], qs[i + 1]) == ref.edge_free(qs[i], qs[i + 1])


def test_unknown_backend_is_refused() -> None:
    with pytest.raises(ArmError, match="unknown collision backend 'fast'; choose one of: auto, compiled, reference"):
        ArmCollisionModel(backend="fast")
