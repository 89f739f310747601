"""The robot model: MuJoCo (MjSpec), Pinocchio and the URDF, all from the one description, and the plain MDH
product agree; the actuators track commands."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from numpy.typing import NDArray

import sim
from rrtcore.arm import mdh
from rrtcore.arm.mdh import fk_mdh, fk_mdh_batch, mdh_transform
from sim.robot import constants as robot_constants
from sim.robot import model as robot_model
from sim.robot.constants import (
    ARM_EFFORT_LIMITS,
    ARM_LOWER_LIMITS,
    ARM_MOUNT_POS,
    ARM_UPPER_LIMITS,
    ARM_VELOCITY_LIMITS,
    MDH_TABLE,
    NAMES,
    ROBOT_GEOM_GROUP,
    WORLD_GEOM_GROUP,
)
from sim.robot.model import (
    RobotIndices,
    base_twist_to_ctrl,
    build_pinocchio_model,
    export_urdf,
    robot_actuators_xml,
    robot_body_xml,
    robot_spec,
)

N_CONFIGS = 200
TOL = 1e-9


@pytest.fixture(scope="module")
def mj_model() -> mujoco.MjModel:
    return robot_spec().compile()


@pytest.fixture(scope="module")
def idx(mj_model: mujoco.MjModel) -> RobotIndices:
    return RobotIndices.from_model(mj_model)


@pytest.fixture(scope="module")
def configs() -> NDArray[np.float64]:
    """(200, 6) joint vectors uniformly inside the limits, plus (200, 3) base poses, stacked to (200, 9)."""
    rng = np.random.default_rng(20240614)
    q = rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, size=(N_CONFIGS, 6))
    base = np.column_stack([rng.uniform(-5, 5, (N_CONFIGS, 2)), rng.uniform(-math.pi, math.pi, N_CONFIGS)])
    return np.hstack([base, q])


@pytest.fixture(scope="module")
def urdf_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return export_urdf(tmp_path_factory.mktemp("urdf") / "sapling.urdf")


def _pose(pos: NDArray[np.float64], mat: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, :3] = np.asarray(mat).reshape(3, 3)
    out[:3, 3] = pos
    return out


def _base_to_world(x: float, y: float, yaw: float) -> NDArray[np.float64]:
    out = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    out[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    out[:2, 3] = x, y
    return out


def _assert_pose_close(a: NDArray[np.float64], b: NDArray[np.float64], what: str) -> None:
    dp = np.abs(a[:3, 3] - b[:3, 3]).max()
    dr = np.abs(a[:3, :3] - b[:3, :3]).max()
    assert dp < TOL and dr < TOL, f"{what}: position error {dp:.3g} m, rotation error {dr:.3g}"


# ------------------------------------------------------------------------------------------------ MDH maths
def test_mdh_transform_is_the_product_of_its_four_factors() -> None:
    rng = np.random.default_rng(1)

    def rot_x(t: float) -> NDArray[np.float64]:
        c, s = math.cos(t), math.sin(t)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])

    def rot_z(t: float) -> NDArray[np.float64]:
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def trans(x: float, z: float) -> NDArray[np.float64]:
        out = np.eye(4)
        out[0, 3], out[2, 3] = x, z
        return out

    params = rng.uniform(-3, 3, size=(20, 4))
    batch = mdh_transform(*params.T)
    assert batch.shape == (20, 4, 4)
    for (alpha, a, theta, d), got in zip(params, batch, strict=True):
        expected = rot_x(alpha) @ trans(a, 0) @ rot_z(theta) @ trans(0, d)
        np.testing.assert_allclose(got, expected, atol=1e-14)
        np.testing.assert_allclose(mdh_transform(alpha, a, theta, d), expected, atol=1e-14)


def test_fk_zero_pose_matches_the_table() -> None:
    """q = 0: upper arm up (d1 + a3 = 0.509 m), forearm + flange along +x (d4 + d6 = 0.2839 m), tool along +x."""
    frames, ee = fk_mdh(np.zeros(6))
    assert len(frames) == 6
    np.testing.assert_allclose(ee[:3, 3], [0.2289 + 0.055, 0.0, 0.284 + 0.225], atol=1e-12)
    np.testing.assert_allclose(ee[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)


def test_fk_batch_matches_single(configs: NDArray[np.float64]) -> None:
    q = configs[:10, 3:]
    batch = fk_mdh_batch(q)
    assert batch.shape == (10, 7, 4, 4)
    for qi, bi in zip(q, batch, strict=True):
        frames, ee = fk_mdh(qi)
        np.testing.assert_allclose(np.stack([*frames, ee]), bi, atol=1e-15)


def test_fk_rejects_a_wrong_joint_vector() -> None:
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\); got shape \(5,\)"):
        fk_mdh(np.zeros(5))


# ------------------------------------------------------------------------------------------- FK agreement
def test_mujoco_fk_matches_mdh(mj_model: mujoco.MjModel, idx: RobotIndices, configs: NDArray[np.float64]) -> None:
    data = mujoco.MjData(mj_model)
    mount = np.eye(4)
    mount[:3, 3] = ARM_MOUNT_POS
    link_ids = [mj_model.body(n).id for n in NAMES.arm_links]
    joint_ids = [mj_model.joint(n).id for n in NAMES.arm_joints]
    for row in configs:
        data.qpos[idx.base_qpos] = row[:3]
        data.qpos[idx.arm_qpos] = row[3:]
        mujoco.mj_kinematics(mj_model, data)
        world_0 = _pose(data.xpos[idx.arm_base_body], data.xmat[idx.arm_base_body])
        _assert_pose_close(world_0, _base_to_world(*row[:3]) @ mount, "frame {0} on the base")
        inv0 = np.linalg.inv(world_0)
        frames, ee = fk_mdh(row[3:])
        ee_mj = inv0 @ _pose(data.site_xpos[idx.ee_site], data.site_xmat[idx.ee_site])
        _assert_pose_close(ee_mj, ee, f"MuJoCo ee_site at q={row[3:]}")
        for i, (body, joint) in enumerate(zip(link_ids[1:], joint_ids, strict=True)):
            body_pose = inv0 @ _pose(data.xpos[body], data.xmat[body])
            _assert_pose_close(body_pose, frames[i], f"MuJoCo body link{i + 1}")
            # the hinge of joint i+1 turns about the z axis of MDH frame i+1, through its origin
            axis_0 = inv0[:3, :3] @ data.xaxis[joint]
            anchor_0 = inv0[:3, :3] @ data.xanchor[joint] + inv0[:3, 3]
            np.testing.assert_allclose(axis_0, frames[i][:3, 2], atol=TOL)
            np.testing.assert_allclose(anchor_0, frames[i][:3, 3], atol=TOL)


def test_pinocchio_fk_matches_mdh(configs: NDArray[np.float64]) -> None:
    model, ee_id = build_pinocchio_model()
    assert model.nq == 6 and model.frames[ee_id].name == NAMES.ee_link
    data = model.createData()
    link_ids = [model.getFrameId(n) for n in NAMES.arm_links[1:]]
    for q in configs[:, 3:]:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        frames, ee = fk_mdh(q)
        _assert_pose_close(data.oMf[ee_id].homogeneous, ee, f"Pinocchio ee at q={q}")
        for i, fid in enumerate(link_ids):
            _assert_pose_close(data.oMf[fid].homogeneous, frames[i], f"Pinocchio link{i + 1}")


def _urdf_q(model: pin.Model, row: NDArray[np.float64]) -> NDArray[np.float64]:
    """A URDF-model configuration from (x, y, yaw, q1..q6); the continuous yaw joint takes (cos, sin)."""
    q = pin.neutral(model)
    for name, value in zip((*NAMES.base_joints, *NAMES.arm_joints), row, strict=True):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q[joint.idx_q : joint.idx_q + 2] = math.cos(value), math.sin(value)
        else:
            q[joint.idx_q] = value
    return q


def test_urdf_fk_matches_mdh_and_mujoco(
    urdf_path: Path, mj_model: mujoco.MjModel, idx: RobotIndices, configs: NDArray[np.float64]
) -> None:
    model = pin.buildModelFromUrdf(str(urdf_path))
    assert model.nv == 9
    data = model.createData()
    mj_data = mujoco.MjData(mj_model)
    link0, ee_id = model.getFrameId(NAMES.arm_links[0]), model.getFrameId(NAMES.ee_link)
    for row in configs:
        pin.framesForwardKinematics(model, data, _urdf_q(model, row))
        world_0, world_ee = data.oMf[link0].homogeneous, data.oMf[ee_id].homogeneous
        _assert_pose_close(np.linalg.inv(world_0) @ world_ee, fk_mdh(row[3:]).ee, "URDF ee relative to link0")
        mj_data.qpos[idx.base_qpos] = row[:3]
        mj_data.qpos[idx.arm_qpos] = row[3:]
        mujoco.mj_kinematics(mj_model, mj_data)
        mj_ee = _pose(mj_data.site_xpos[idx.ee_site], mj_data.site_xmat[idx.ee_site])
        _assert_pose_close(world_ee, mj_ee, "URDF vs MuJoCo ee in the world")
    np.testing.assert_allclose(model.lowerPositionLimit[-6:], ARM_LOWER_LIMITS)
    np.testing.assert_allclose(model.upperPositionLimit[-6:], ARM_UPPER_LIMITS)


def test_pinocchio_limits_and_dynamics_match_mujoco(mj_model: mujoco.MjModel, idx: RobotIndices) -> None:
    """Same limits, and the same arm mass matrix (armature included) and gravity torques as MuJoCo."""
    model, _ = build_pinocchio_model()
    np.testing.assert_allclose(model.lowerPositionLimit, ARM_LOWER_LIMITS)
    np.testing.assert_allclose(model.upperPositionLimit, ARM_UPPER_LIMITS)
    np.testing.assert_allclose(model.upperVelocityLimit, ARM_VELOCITY_LIMITS)
    np.testing.assert_allclose(model.lowerVelocityLimit, -ARM_VELOCITY_LIMITS)
    np.testing.assert_allclose(model.upperEffortLimit, ARM_EFFORT_LIMITS)
    mj_ranges = mj_model.jnt_range[[mj_model.joint(n).id for n in NAMES.arm_joints]]
    np.testing.assert_allclose(mj_ranges.T, [ARM_LOWER_LIMITS, ARM_UPPER_LIMITS])
    data = model.createData()
    mj_data = mujoco.MjData(mj_model)
    rng = np.random.default_rng(7)
    for q in rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, size=(10, 6)):
        mj_data.qpos[:] = 0.0
        mj_data.qpos[idx.arm_qpos] = q
        mujoco.mj_forward(mj_model, mj_data)
        full = np.zeros((mj_model.nv, mj_model.nv))
        mujoco.mj_fullM(mj_model, mj_data, full)
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        np.testing.assert_allclose(mass, full[np.ix_(idx.arm_dof, idx.arm_dof)], atol=1e-10)
        np.testing.assert_allclose(
            pin.computeGeneralizedGravity(model, data, q), mj_data.qfrc_bias[idx.arm_dof], atol=1e-9
        )


# --------------------------------------------------------------------------------------- model structure
def test_the_robot_composes_into_a_degree_world() -> None:
    """A world in MuJoCo's default degrees gets the same joint ranges in radians: attaching the spec exactly, the
    MJCF fragments (MuJoCo's writer keeps 6 significant digits) to 1e-5."""
    world = mujoco.MjSpec()  # MjSpec's compiler default is degrees
    world.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5.0, 5.0, 0.1])
    world.attach(robot_spec(floor=False, integrator="euler"), frame=world.worldbody.add_frame(), prefix="r_")
    attached = world.compile()
    np.testing.assert_allclose(attached.jnt_range[[attached.joint("r_" + n).id for n in NAMES.arm_joints]].T,
                               [ARM_LOWER_LIMITS, ARM_UPPER_LIMITS], atol=1e-15)
    xml = (
        '<mujoco><compiler angle="degree"/><worldbody><geom type="plane" size="5 5 .1"/>'
        f"{robot_body_xml(angle='degree')}</worldbody><actuator>{robot_actuators_xml()}</actuator></mujoco>"
    )
    model = mujoco.MjModel.from_xml_string(xml)
    ranges = model.jnt_range[[model.joint(n).id for n in NAMES.arm_joints]]
    np.testing.assert_allclose(ranges.T, [ARM_LOWER_LIMITS, ARM_UPPER_LIMITS], atol=1e-5)
    ctrl = model.actuator_ctrlrange[[model.actuator(n).id for n in NAMES.arm_actuators]]
    np.testing.assert_allclose(ctrl, ranges)
    with pytest.raises(ValueError, match="unknown angle unit 'grad'; choose one of: radian, degree"):
        robot_body_xml(angle="grad")


_KIND_OF_FIELD = {
    "base_body": "body",
    "arm_links": "body",
    "base_x": "joint",
    "base_y": "joint",
    "base_yaw": "joint",
    "arm_joints": "joint",
    "base_x_actuator": "actuator",
    "base_y_actuator": "actuator",
    "base_yaw_actuator": "actuator",
    "arm_actuators": "actuator",
    "base_geom": "geom",
    "base_site": "site",
    "lidar_site": "site",
    "ee_site": "site",
    "base_urdf_link": "urdf",
    "urdf_root_link": "urdf",
    "ee_link": "urdf",
}


def test_every_name_exists_in_the_models(mj_model: mujoco.MjModel, urdf_path: Path) -> None:
    names = NAMES.all_names()
    assert set(names) == set(_KIND_OF_FIELD), "classify each new RobotNames field in _KIND_OF_FIELD"
    urdf = pin.buildModelFromUrdf(str(urdf_path))
    arm, _ = build_pinocchio_model()
    lookup = {
        "body": mj_model.body,
        "joint": mj_model.joint,
        "actuator": mj_model.actuator,
        "geom": mj_model.geom,
        "site": mj_model.site,
    }
    for field, values in names.items():
        for name in values:
            kind = _KIND_OF_FIELD[field]
            if kind == "urdf":
                assert urdf.existFrame(name), f"URDF has no frame {name!r}"
            else:
                assert lookup[kind](name).name == name
            if kind == "joint" or field == "arm_links":
                assert urdf.existFrame(name), f"URDF has no frame {name!r}"
    for name in (*NAMES.arm_joints, *NAMES.arm_links[1:], NAMES.ee_link):
        assert arm.existFrame(name), f"Pinocchio arm model has no frame {name!r}"


def test_robot_geoms_are_in_the_robot_group(mj_model: mujoco.MjModel) -> None:
    floor = mj_model.geom("floor").id
    robot = [g for g in range(mj_model.ngeom) if g != floor]
    assert len(robot) >= 10
    assert all(mj_model.geom_group[g] == ROBOT_GEOM_GROUP for g in robot)
    assert mj_model.geom_group[floor] == WORLD_GEOM_GROUP
    assert all(mj_model.geom_bodyid[g] != 0 for g in robot)
    # no contacts at home: the box clears the floor and the robot does not collide with itself
    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)
    assert data.ncon == 0


# -------------------------------------------------------------------------------------------- actuators
@pytest.mark.parametrize(("axis", "command"), [(0, 0.3), (1, -0.3), (2, 0.8)])
def test_base_tracks_a_commanded_velocity(
    mj_model: mujoco.MjModel, idx: RobotIndices, axis: int, command: float
) -> None:
    data = mujoco.MjData(mj_model)
    data.ctrl[idx.base_ctrl[axis]] = command
    steps = round(1.0 / mj_model.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(mj_model, data)
    moved = data.qpos[idx.base_qpos]
    assert moved[axis] == pytest.approx(command * 1.0, rel=0.10)
    assert data.qvel[idx.base_dof[axis]] == pytest.approx(command, rel=0.01)
    others = np.delete(moved, axis)
    assert np.abs(others).max() < 0.01, f"commanding axis {axis} moved the others by {others}"


def test_arm_servos_reach_targets_under_gravity(mj_model: mujoco.MjModel, idx: RobotIndices) -> None:
    assert mj_model.opt.gravity[2] == pytest.approx(-9.81)
    rng = np.random.default_rng(3)
    targets = [np.array([0.5, -0.9, 0.3, 0.4, 0.6, -0.5])]  # arm leaning forward: gravity loads joints 2, 3
    targets += list(rng.uniform(0.7 * ARM_LOWER_LIMITS, 0.7 * ARM_UPPER_LIMITS, size=(2, 6)))
    data = mujoco.MjData(mj_model)
    for target in targets:
        mujoco.mj_resetData(mj_model, data)
        data.ctrl[idx.arm_ctrl] = target
        for _ in range(round(2.0 / mj_model.opt.timestep)):
            mujoco.mj_step(mj_model, data)
        error = np.abs(data.qpos[idx.arm_qpos] - target)
        assert error.max() < 0.01, f"target {target}: joint errors {error} rad after 2 s"


def test_base_twist_to_ctrl_rotates_into_the_world() -> None:
    ctrl = base_twist_to_ctrl([0.3, 0.1, 0.5], math.pi / 2)
    np.testing.assert_allclose(ctrl, [-0.1, 0.3, 0.5], atol=1e-15)
    batch = base_twist_to_ctrl(np.ones((4, 3)), np.zeros(4))
    np.testing.assert_allclose(batch, np.ones((4, 3)))


# ------------------------------------------------------------------------------------------------ exports
@pytest.mark.parametrize("module", [sim, mdh, robot_constants, robot_model])
def test_every_public_name_is_importable(module: object) -> None:
    for name in module.__all__:  # type: ignore[attr-defined]
        assert hasattr(module, name), f"{module.__name__}.__all__ names {name!r}, which it does not define"


def test_table_is_the_reports() -> None:
    table = [(r.alpha, r.a, r.theta_offset, r.d) for r in MDH_TABLE]
    half = math.pi / 2
    assert table == [
        (0.0, 0.0, 0.0, 0.284),
        (half, 0.0, half, 0.0),
        (0.0, 0.225, 0.0, 0.0),
        (half, 0.0, math.pi, 0.2289),
        (half, 0.0, math.pi, 0.0),
        (half, 0.0, 0.0, 0.055),
    ]


def test_the_three_models_come_from_the_one_description(mj_model: mujoco.MjModel, urdf_path: Path) -> None:
    """Every moving joint of the description is a MuJoCo joint, a URDF joint and (the arm's) a Pinocchio joint
    with the same limits; every link with mass is a MuJoCo body (``base`` for ``base_link``) with the same inertia."""
    from rrtcore.arm.description import robot_description

    d = robot_description()
    urdf = pin.buildModelFromUrdf(str(urdf_path))
    arm, _ = build_pinocchio_model()
    for j in (j for j in d.joints if j.kind != "fixed"):
        assert mj_model.joint(j.name).name == j.name and urdf.existJointName(j.name)
        if j.kind == "revolute":
            np.testing.assert_allclose(mj_model.jnt_range[mj_model.joint(j.name).id], [j.lower, j.upper])
            k = arm.joints[arm.getJointId(j.name)].idx_v
            assert (arm.armature[k], arm.upperEffortLimit[k], arm.upperVelocityLimit[k]) == (
                j.armature, j.effort, j.velocity)
            assert mj_model.dof_armature[mj_model.joint(j.name).dofadr[0]] == j.armature
    for link in (k for k in d.links if k.inertial is not None):
        body = mj_model.body(NAMES.base_body if link.name == NAMES.base_urdf_link else link.name)
        assert body.mass[0] == pytest.approx(link.inertial.mass, rel=1e-12)
        eig = np.sort(np.linalg.eigvalsh(link.inertial.inertia))
        np.testing.assert_allclose(np.sort(body.inertia), eig, rtol=1e-9, atol=1e-15)
        shapes = {mj_model.geom(i).name for i in range(mj_model.ngeom) if mj_model.geom_bodyid[i] == body.id}
        assert shapes == {s.name for s in link.shapes}
