"""The closed-form IK: every branch reproduces the pose, the sampled configuration is always found, branch
continuity along a path, the singular wrist and shoulder, unreachable targets and their messages."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from rrtcore.arm import pieper
from rrtcore.arm.constants import ARM_LOWER_LIMITS, ARM_UPPER_LIMITS
from rrtcore.arm.errors import ArmError, IKError
from rrtcore.arm.mdh import fk_mdh, fk_mdh_batch
from rrtcore.arm.pieper import (
    ARM_GEOMETRY,
    as_pose,
    branch_candidates,
    ik_all,
    ik_nearest,
    unreachable_reason,
    wrap_into_limits,
)

LO, HI = np.asarray(ARM_LOWER_LIMITS), np.asarray(ARM_UPPER_LIMITS)
R_REPORT = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def pose(rot: np.ndarray, pos: tuple[float, float, float]) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = pos
    return out


def fk(q: np.ndarray) -> np.ndarray:
    return fk_mdh_batch(q)[..., -1, :, :]


@pytest.fixture(scope="module")
def samples() -> tuple[np.ndarray, np.ndarray]:
    q = np.random.default_rng(7).uniform(LO, HI, size=(200, 6))
    return q, fk(q)


def test_all_names_are_exported() -> None:
    public = {n for n, o in vars(pieper).items() if not n.startswith("_")
              and (inspect.isclass(o) or inspect.isfunction(o)) and o.__module__ == pieper.__name__}
    assert public <= set(pieper.__all__)
    for name in pieper.__all__:
        assert hasattr(pieper, name)


def test_geometry_is_read_from_the_mdh_table() -> None:
    g = ARM_GEOMETRY
    assert (g.d1, g.a2, g.d4, g.d6) == (0.284, 0.225, 0.2289, 0.055)
    assert g.reach == pytest.approx(0.5089)
    assert np.allclose(g.theta_offsets, [0, np.pi / 2, 0, np.pi, np.pi, 0])
    # the wrist centre is the common origin of frames 4 and 5, d6 behind the flange along z6
    frames, ee = fk_mdh(np.random.default_rng(0).uniform(LO, HI))
    assert np.allclose(frames[3][:3, 3], frames[4][:3, 3])
    assert np.allclose(ee[:3, 3] - g.d6 * ee[:3, 2], frames[3][:3, 3])
    assert np.allclose(frames[1][:3, 3], g.shoulder)


def test_every_raw_branch_reproduces_the_pose(samples: tuple[np.ndarray, np.ndarray]) -> None:
    for target in samples[1]:
        raw = branch_candidates(target)
        assert raw.shape == (8, 6)
        assert np.abs(fk(raw) - target).max() < 1e-9
        assert len({tuple(np.round(row, 6)) for row in raw}) == 8  # 8 distinct branches away from singularities


def test_ik_all_finds_the_sampled_configuration_among_verified_in_limit_branches(
    samples: tuple[np.ndarray, np.ndarray],
) -> None:
    counts = []
    for q, target in zip(*samples, strict=True):
        sols = ik_all(target)
        counts.append(len(sols))
        assert np.all(sols >= LO) and np.all(sols <= HI)
        assert np.abs(fk(sols) - target).max() < 1e-9
        assert np.abs(sols - q).max(axis=1).min() < 1e-8
    assert max(counts) == 8


def test_ik_nearest_returns_the_reference_branch(samples: tuple[np.ndarray, np.ndarray]) -> None:
    rng = np.random.default_rng(1)
    for q, target in zip(*samples, strict=True):
        if abs(q[2] - np.pi / 2) < 0.1:  # near full stretch the other elbow branch is as close
            continue
        got = ik_nearest(target, np.clip(q + rng.uniform(-0.02, 0.02, 6), LO, HI))
        assert np.abs(got - q).max() < 1e-8


def test_consecutive_waypoints_stay_on_one_branch() -> None:
    q_a = np.array([0.3, -0.4, 0.8, 0.5, 1.0, -0.3])
    q_b = np.array([-0.5, 0.2, 0.4, -0.4, 0.7, 0.6])
    path = fk(np.linspace(q_a, q_b, 60))  # a smooth joint path's poses
    q = q_a
    for target in path:
        nxt = ik_nearest(target, q)
        assert np.abs(nxt - q).max() < 0.1
        q = nxt
    assert np.allclose(q, q_b, atol=1e-8)


def test_singular_wrist_keeps_q4_of_the_reference() -> None:
    q = np.array([0.2, -0.3, 0.9, 0.0, 0.0, 0.4])  # q5 = 0: straight wrist, only q4 + q6 is defined
    target = fk(q)
    ref = np.array([0.2, -0.3, 0.9, 0.7, 0.0, 0.0])
    sol = ik_nearest(target, ref)
    assert sol[3] == pytest.approx(0.7)
    assert sol[3] + sol[5] == pytest.approx(0.4)
    assert np.abs(fk(sol) - target).max() < 1e-9
    assert np.abs(fk(ik_all(target)) - target).max() < 1e-9  # q4 = 0 without a reference
    home = ik_all(fk(np.zeros(6)))
    assert np.allclose(home, np.zeros((1, 6)), atol=1e-12)


def test_singular_shoulder_keeps_q1_of_the_reference() -> None:
    from scipy.optimize import brentq

    q3 = 0.6

    def wrist_x(q2: float) -> float:  # the wrist centre's x in frame {0} at q1 = 0
        return float(fk_mdh(np.array([0.0, q2, q3, 0.0, 0.5, 0.0])).frames[3][0, 3])

    q2 = brentq(wrist_x, 0.0, 1.5, xtol=1e-14)  # upper arm leant back, forearm forward: wrist centre on z0
    q = np.array([0.0, q2, q3, 0.3, 0.5, 0.2])
    target = fk(q)
    assert np.hypot(*fk_mdh(q).frames[3][:2, 3]) < 1e-10
    sol = ik_nearest(target, np.array([0.9, q2, q3, 0.3, 0.5, 0.2]))
    assert np.abs(fk(sol) - target).max() < 1e-9
    assert sol[0] == pytest.approx(0.9)


def test_wrap_into_limits() -> None:
    out, ok = wrap_into_limits(np.array([0.1, 0.0, 0.5, 0.0, 0.0, 3.0 - 2 * np.pi]))
    assert ok and out[5] == pytest.approx(3.0)
    _, ok = wrap_into_limits(np.array([0.1, 0.0, -np.pi + 0.2, 0.0, 0.0, 0.0]))
    assert not ok  # q3 = -169 deg is outside [-80, 160] deg, and so is +191 deg
    _, ok = wrap_into_limits(np.array([0.1, 0.0, 0.5, 3.0, 0.0, 0.0]))
    assert not ok  # q4 = 172 deg is outside +-170 deg
    out, ok = wrap_into_limits(np.array([[0.0, 0.0, 0.0, 0.0, 0.0, -np.pi]]), q_ref=np.full(6, 3.0))
    assert ok.tolist() == [True] and out[0, 5] == pytest.approx(np.pi)  # both ends of +-180 deg: nearest q_ref


def test_out_of_reach_gives_no_branch_and_a_message() -> None:
    target = pose(R_REPORT, (0.6, 0.0, 0.3))
    assert len(ik_all(target)) == 0
    with pytest.raises(IKError, match=r"target \(0\.600, 0\.000, 0\.300\) is out of reach: distance 0\.600 m "
                                      r"from the shoulder, reach 0\.509 m"):
        ik_nearest(target, np.zeros(6))
    close = pose(R_REPORT, (0.4, 0.0, 0.1))  # the tool point is within 0.509 m, its wrist centre is not
    assert "wrist centre" in unreachable_reason(close)
    assert unreachable_reason(close, position_only=True) is None


def test_within_reach_but_outside_the_limits_names_the_joints() -> None:
    # the report's orientation (tool z up) low in front needs |q5| ~ 150 deg > 120 deg
    target = pose(R_REPORT, (0.3, 0.0, 0.25))
    assert unreachable_reason(target) is None
    assert len(ik_all(target)) == 0
    with pytest.raises(IKError, match=r"no closed-form branch is within the joint limits: .*joint 5 in 4 "
                                      r"\(limits \[-120, 120\] deg\)"):
        ik_nearest(target, np.zeros(6))


@pytest.mark.parametrize("pos", [(0.25, 0.0, 0.5), (0.3, 0.0, 0.55), (0.35, 0.05, 0.5), (0.4, 0.0, 0.45),
                                 (0.3, -0.1, 0.5)])
def test_the_report_orientation_solves_in_front_of_the_arm(pos: tuple[float, float, float]) -> None:
    target = pose(R_REPORT, pos)
    sols = ik_all(target)
    assert len(sols) >= 1
    assert np.abs(fk(sols) - target).max() < 1e-9


def test_bad_targets_are_rejected_with_the_value() -> None:
    with pytest.raises(ArmError, match=r"\(4, 4\) homogeneous matrix; got shape \(3, 3\)"):
        ik_all(np.eye(3))
    bad = np.eye(4)
    bad[0, 0] = 1.1
    with pytest.raises(ArmError, match="orthonormal"):
        ik_all(bad)
    mirrored = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ArmError, match="det"):
        ik_all(mirrored)
    with pytest.raises(ArmError, match="q_ref must be a finite"):
        ik_nearest(np.eye(4), np.zeros(5))
    nearly = fk(np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]))
    nearly[:3, :3] *= 1.0 + 1e-8  # within 1e-6 of a rotation: projected, not rejected
    assert np.abs(np.linalg.det(as_pose(nearly)[:3, :3]) - 1.0) < 1e-12
    assert len(ik_all(nearly)) >= 1
