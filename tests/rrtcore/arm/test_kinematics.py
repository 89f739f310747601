"""The arm's FK and Jacobian against the MDH formula, Pinocchio and finite differences; numeric IK round trips
(warm and cold), agreement with the closed form, unreachable targets and their messages, the options."""

from __future__ import annotations

import inspect

import numpy as np
import pinocchio as pin
import pytest

from rrtcore.arm import kinematics
from rrtcore.arm.constants import ARM_LOWER_LIMITS, ARM_UPPER_LIMITS
from rrtcore.arm.errors import ArmError, IKError
from rrtcore.arm.kinematics import ArmKinematics, IKOptions, IKResult, pose_error
from rrtcore.arm.mdh import fk_mdh
from rrtcore.arm.pieper import ik_all
from rrtcore.arm.urdf import build_pinocchio_model

LO, HI = np.asarray(ARM_LOWER_LIMITS), np.asarray(ARM_UPPER_LIMITS)
R_REPORT = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
N = 200


def pose(rot: np.ndarray, pos: tuple[float, float, float]) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = pos
    return out


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


@pytest.fixture(scope="module")
def samples() -> tuple[np.ndarray, np.ndarray]:
    q = np.random.default_rng(11).uniform(LO, HI, size=(N, 6))
    return q, np.array([fk_mdh(row).ee for row in q])


def test_all_names_are_exported() -> None:
    public = {n for n, o in vars(kinematics).items() if not n.startswith("_")
              and (inspect.isclass(o) or inspect.isfunction(o)) and o.__module__ == kinematics.__name__}
    assert public == set(kinematics.__all__)


def test_fk_matches_the_mdh_formula_and_a_fresh_pinocchio_model(
    kin: ArmKinematics, samples: tuple[np.ndarray, np.ndarray]
) -> None:
    model, ee = build_pinocchio_model()
    data = model.createData()
    for q, target in zip(*samples, strict=True):
        pin.framesForwardKinematics(model, data, q)
        assert np.abs(kin.fk(q) - target).max() < 1e-12
        assert np.abs(data.oMf[ee].homogeneous - target).max() < 1e-12


def test_jacobian_matches_finite_differences(kin: ArmKinematics, samples: tuple[np.ndarray, np.ndarray]) -> None:
    eps = 1e-6
    for q in samples[0][:20]:
        jac = kin.jacobian(q)
        base = kin.fk(q)
        num = np.empty((6, 6))
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = eps
            plus, minus = kin.fk(q + dq), kin.fk(q - dq)
            num[:3, j] = (plus[:3, 3] - minus[:3, 3]) / (2 * eps)
            num[3:, j] = (pin.log3(plus[:3, :3] @ base[:3, :3].T) - pin.log3(minus[:3, :3] @ base[:3, :3].T)) / (
                2 * eps
            )
        assert np.abs(jac - num).max() < 1e-7


def test_warm_ik_round_trips_from_nearby_seeds(kin: ArmKinematics, samples: tuple[np.ndarray, np.ndarray]) -> None:
    rng = np.random.default_rng(2)
    for q, target in zip(*samples, strict=True):
        seed = np.clip(q + rng.uniform(-0.05, 0.05, 6), LO, HI)
        res = kin.ik(target, seed, rng=rng)
        assert res.success, res.message
        assert res.restarts == 0 and res.message == ""
        assert kin.within_limits(res.q)
        pos, rot = pose_error(kin.fk(res.q), target)
        assert pos < 1e-5 and rot < 1e-4
        assert (res.position_error, res.orientation_error) == pytest.approx((pos, rot), abs=1e-12)


def test_cold_ik_with_restarts_round_trips(kin: ArmKinematics, samples: tuple[np.ndarray, np.ndarray]) -> None:
    rng = np.random.default_rng(3)
    results = [kin.ik(target, rng=rng) for target in samples[1]]
    assert sum(r.success for r in results) >= 0.98 * N
    assert any(r.restarts > 0 for r in results)
    for r, target in zip(results, samples[1], strict=True):
        assert kin.within_limits(r.q)
        if r.success:
            pos, rot = pose_error(kin.fk(r.q), target)
            assert pos < 1e-5 and rot < 1e-4


def test_ik_is_repeatable_without_an_rng(kin: ArmKinematics, samples: tuple[np.ndarray, np.ndarray]) -> None:
    a, b = kin.ik(samples[1][0]), kin.ik(samples[1][0])
    assert np.array_equal(a.q, b.q) and a.iterations == b.iterations


def test_numeric_solution_is_one_of_the_closed_form_branches(
    kin: ArmKinematics, samples: tuple[np.ndarray, np.ndarray]
) -> None:
    tight = IKOptions(position_tolerance=1e-10, orientation_tolerance=1e-10)
    rng = np.random.default_rng(4)
    for target in samples[1][:100]:
        res = kin.ik(target, rng=rng, options=tight)
        if not res.success:
            continue
        branches = ik_all(target, q_ref=res.q)
        assert np.abs(branches - res.q).max(axis=1).min() < 1e-6


def test_position_only_mode(kin: ArmKinematics, samples: tuple[np.ndarray, np.ndarray]) -> None:
    opts = IKOptions(position_only=True)
    rng = np.random.default_rng(5)
    for target in samples[1][:50]:
        free = pose(np.eye(3), tuple(target[:3, 3]))  # an orientation the arm may not reach: ignored
        res = kin.ik(free, rng=rng, options=opts)
        assert res.success, res.message
        assert np.linalg.norm(kin.fk(res.q)[:3, 3] - target[:3, 3]) < 1e-5


def test_out_of_reach_fails_fast_with_the_reason(kin: ArmKinematics) -> None:
    target = pose(R_REPORT, (0.6, 0.0, 0.3))
    res = kin.ik(target)
    assert isinstance(res, IKResult)
    assert not res.success and res.iterations == 0
    msg = r"target \(0\.600, 0\.000, 0\.300\) is out of reach: distance 0\.600 m from the shoulder, reach 0\.509 m"
    assert res.message.startswith("target (0.600, 0.000, 0.300) is out of reach")
    with pytest.raises(IKError, match=msg):
        kin.solve_or_raise(target)
    with pytest.raises(IKError, match="out of reach with this orientation: its wrist centre"):
        kin.solve_or_raise(pose(R_REPORT, (0.4, 0.0, 0.1)))
    assert kin.ik(pose(R_REPORT, (0.4, 0.0, 0.1)), options=IKOptions(position_only=True)).success


def test_within_reach_but_outside_the_limits(kin: ArmKinematics) -> None:
    target = pose(R_REPORT, (0.3, 0.0, 0.25))  # the tool z up this low needs |q5| ~ 150 deg > 120 deg
    opts = IKOptions(max_restarts=5)
    res = kin.ik(target, options=opts)
    assert not res.success and res.restarts == 5
    assert kin.within_limits(res.q)
    with pytest.raises(IKError, match=r"did not converge within the joint limits after 5 restarts .*"
                                      r"no configuration within the joint limits reaches this pose"):
        kin.solve_or_raise(target, options=opts)


@pytest.mark.parametrize("pos", [(0.25, 0.0, 0.5), (0.3, 0.0, 0.55), (0.35, 0.05, 0.5), (0.4, 0.0, 0.45),
                                 (0.3, -0.1, 0.5)])
def test_the_report_orientation_solves_in_front_of_the_arm(kin: ArmKinematics, pos: tuple[float, float, float]) -> None:
    target = pose(R_REPORT, pos)
    res = kin.solve_or_raise(target, rng=np.random.default_rng(6))
    pos_err, rot_err = pose_error(kin.fk(res.q), target)
    assert pos_err < 1e-3 and rot_err < 1e-2  # the pipeline's goal tolerance
    assert pos_err < 1e-5 and rot_err < 1e-4  # the IK's own


def test_options_are_validated_with_the_value() -> None:
    with pytest.raises(ArmError, match=r"IKOptions: position_tolerance must be a finite number > 0, got -1\.0"):
        IKOptions(position_tolerance=-1.0)
    with pytest.raises(ArmError, match=r"IKOptions: max_iterations must be an integer >= 1, got 0"):
        IKOptions(max_iterations=0)
    with pytest.raises(ArmError, match=r"IKOptions: damping must be a finite number >= 0, got nan"):
        IKOptions(damping=float("nan"))
    with pytest.raises(ArmError, match=r"IKOptions: max_restarts must be an integer >= 0, got 1\.5"):
        IKOptions(max_restarts=1.5)  # type: ignore[arg-type]
    assert IKOptions(damping=0.0, max_restarts=0).max_restarts == 0


def test_bad_inputs_name_the_value(kin: ArmKinematics) -> None:
    with pytest.raises(ArmError, match=r"q_seed must be a finite \(6,\) joint vector \[rad\]; got \[0\.0, 0\.0\]"):
        kin.ik(np.eye(4), np.zeros(2))
    with pytest.raises(ArmError, match=r"q must be a finite \(6,\) joint vector"):
        kin.fk(np.zeros(7))
    with pytest.raises(ArmError, match=r"got shape \(3, 4\)"):
        kin.ik(np.eye(4)[:3])


def test_seed_outside_the_limits_is_clamped(kin: ArmKinematics, samples: tuple[np.ndarray, np.ndarray]) -> None:
    q, target = samples[0][0], samples[1][0]
    res = kin.ik(target, q + 10.0)
    assert kin.within_limits(res.q)
