"""The mobile manipulator as MuJoCo MJCF, a Pinocchio model and a URDF, all generated from ``robot_constants``.

Frames: the base frame sits on the floor at the centre of the base box (x forward, z up). The base joints are
``base_x``/``base_y`` (slides along *world* x/y) then ``base_yaw`` (hinge about z), so the base pose is
``(qpos[x], qpos[y], qpos[yaw])`` in the world frame. The arm's MDH frame {0} is fixed on the deck at
``ARM_MOUNT_POS``; each arm body ``link{i}`` *is* MDH frame {i}, its hinge turns about that frame's z axis, and
its pose in the parent is the MDH transform at ``q = 0`` (``mdh.joint_placements``), so ``q`` adds to the
theta offsets exactly as in the table. ``ee_site`` / ``ee_link`` is the tool frame (= frame {6}).

MuJoCo composition: a world builder puts ``robot_body_xml()`` inside its ``<worldbody>`` and
``robot_actuators_xml()`` inside ``<actuator>``; ``robot_mjcf()`` does that with a floor. Only joint ranges
depend on the ``<compiler angle>``: pass the world's unit as ``angle``. The gains were tuned with
``TUNED_TIMESTEP`` and ``TUNED_INTEGRATOR``.

Control: the base actuators are MuJoCo ``velocity`` actuators (ctrl = world-frame vx, vy [m/s], wz [rad/s];
use :func:`base_twist_to_ctrl` for a base-frame twist); the arm actuators are ``position`` servos
(ctrl = joint target [rad], clamped to the joint range).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrtcore.arm.description import LinkShape, build_pinocchio_model, link_inertia, link_shapes
from rrtcore.arm.mdh import fk_mdh_batch, joint_placements

from .constants import (
    ACTUATOR_ACCEL_FACTOR,
    ARM_ARMATURE,
    ARM_DAMPING,
    ARM_DOF,
    ARM_EFFORT_LIMITS,
    ARM_HOME,
    ARM_KP,
    ARM_KV,
    ARM_LOWER_LIMITS,
    ARM_MOUNT_POS,
    ARM_MOUNT_YAW,
    ARM_UPPER_LIMITS,
    ARM_VELOCITY_LIMITS,
    BASE,
    BASE_ACCEL_LIMITS,
    BASE_TIME_CONSTANT,
    BASE_VELOCITY_LIMITS,
    LIDAR_MOUNT_POS,
    LINK_MASSES,
    NAMES,
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    ROBOT_GEOM_GROUP,
    TOOL_TRANSFORM,
    TUNED_INTEGRATOR,
    TUNED_TIMESTEP,
    WORLD_GEOM_GROUP,
)

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "BaseGains",
    "LinkShape",
    "RobotIndices",
    "base_actuator_gains",
    "base_twist_to_ctrl",
    "build_pinocchio_model",
    "export_urdf",
    "link_inertia",
    "link_shapes",
    "robot_actuators_xml",
    "robot_body_xml",
    "robot_mjcf",
    "robot_urdf",
]

_BASE_RGBA = (0.35, 0.38, 0.42, 1.0)
_ARM_RGBA = (0.93, 0.55, 0.14, 1.0)
_JOINT_RGBA = (0.2, 0.2, 0.22, 1.0)


# ------------------------------------------------------------------------------------------ small helpers
def _f(x: float) -> str:
    """A float in its shortest exact form (``repr`` round-trips), so the generated models agree to ~1e-16."""
    x = float(x)
    return "0" if x == 0.0 else repr(x)


def _v(values: Iterable[float]) -> str:
    return " ".join(_f(x) for x in values)


def _quat_wxyz(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """(4,) unit quaternion (w, x, y, z) of a (3, 3) rotation matrix (Shepperd's method)."""
    m = rot
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    quat = np.array(q)
    quat /= np.linalg.norm(quat)
    return quat if quat[0] >= 0.0 else -quat


def _rpy(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3,) URDF roll, pitch, yaw [rad] with ``rot = Rz(yaw) Ry(pitch) Rx(roll)``; exact at gimbal lock."""
    m = rot
    cp = math.hypot(m[0, 0], m[1, 0])
    if cp > 1e-9:
        return np.array([math.atan2(m[2, 1], m[2, 2]), math.atan2(-m[2, 0], cp), math.atan2(m[1, 0], m[0, 0])])
    if m[2, 0] < 0.0:  # pitch = +pi/2, yaw set to 0
        return np.array([math.atan2(m[0, 1], m[1, 1]), math.pi / 2, 0.0])
    return np.array([math.atan2(-m[0, 1], m[1, 1]), -math.pi / 2, 0.0])


def _rot_z(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _z_to(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3, 3) a rotation whose z axis is the unit vector ``direction``."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


# --------------------------------------------------------------------------------------------- base model
def _base_inertia() -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """(mass [kg], CoM (3,) [m], (3,) principal inertia [kg m^2]) of the base box in the base frame."""
    b = BASE
    com = np.array([0.0, 0.0, b.clearance + b.height / 2.0])
    diag = b.mass / 12.0 * np.array([b.width**2 + b.height**2, b.length**2 + b.height**2, b.length**2 + b.width**2])
    return b.mass, com, diag


def _mount_transform() -> NDArray[np.float64]:
    """(4, 4) base frame -> arm MDH frame {0}."""
    out = np.eye(4)
    out[:3, :3] = _rot_z(ARM_MOUNT_YAW)
    out[:3, 3] = ARM_MOUNT_POS
    return out


class BaseGains(NamedTuple):
    """Gains of the base velocity actuators, in (x, y, yaw) order (3,) each.

    kv: [N s/m, N s/m, N m s/rad] = moving mass (or yaw inertia) / ``BASE_TIME_CONSTANT``.
    force_limit: [N, N, N m] = mass (or inertia) * ``ACTUATOR_ACCEL_FACTOR`` * ``BASE_ACCEL_LIMITS``.
    """

    kv: NDArray[np.float64]
    force_limit: NDArray[np.float64]
    moving_mass: float  # [kg] base + arm
    yaw_inertia: float  # [kg m^2] about the base z axis, arm at ARM_HOME


def base_actuator_gains() -> BaseGains:
    """Velocity-actuator gains that make the base follow a commanded velocity with ``BASE_TIME_CONSTANT``.

    A velocity actuator applies ``kv (ctrl - qvel)``, so with moving mass m the velocity error decays as
    ``exp(-t kv / m)``: kv = m / tau. The yaw inertia counts the box and the arm at ``ARM_HOME``.
    """
    mass, _, base_diag = _base_inertia()
    moving_mass = mass + float(np.sum(LINK_MASSES))
    yaw_inertia = float(base_diag[2])
    frames = fk_mdh_batch(ARM_HOME)[:-1]  # (6, 4, 4) frame {0} -> {i}
    mount = _mount_transform()
    link_poses = [mount] + [mount @ f for f in frames]  # base -> link i, i = 0..6
    for shape, pose in zip(link_shapes(), link_poses, strict=True):
        m, com, inertia = link_inertia(shape)
        rot = pose[:3, :3]
        com_b = pose[:3, :3] @ com + pose[:3, 3]
        yaw_inertia += float((rot @ inertia @ rot.T)[2, 2] + m * (com_b[0] ** 2 + com_b[1] ** 2))
    inertias = np.array([moving_mass, moving_mass, yaw_inertia])
    return BaseGains(
        kv=inertias / BASE_TIME_CONSTANT,
        force_limit=inertias * ACTUATOR_ACCEL_FACTOR * BASE_ACCEL_LIMITS,
        moving_mass=moving_mass,
        yaw_inertia=yaw_inertia,
    )


def base_twist_to_ctrl(twist: ArrayLike, yaw: ArrayLike) -> NDArray[np.float64]:
    """Base-frame twist (..., 3) = (vx [m/s], vy [m/s], wz [rad/s]) at heading ``yaw`` [rad] -> the base
    actuators' ctrl (..., 3) = (world vx, world vy, wz)."""
    twist = np.asarray(twist, dtype=np.float64)
    yaw = np.asarray(yaw, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.empty(np.broadcast_shapes(twist.shape, (*yaw.shape, 3)))
    out[..., 0] = c * twist[..., 0] - s * twist[..., 1]
    out[..., 1] = s * twist[..., 0] + c * twist[..., 1]
    out[..., 2] = twist[..., 2]
    return out


# ------------------------------------------------------------------------------------------------- MJCF
_ANGLE_UNITS = ("radian", "degree")


def _angle_scale(angle: str) -> float:
    if angle not in _ANGLE_UNITS:
        raise ValueError(f"unknown angle unit {angle!r}; choose one of: {', '.join(_ANGLE_UNITS)}")
    return 1.0 if angle == "radian" else 180.0 / math.pi


def _geom_attrs(rgba: Sequence[float]) -> str:
    return (
        f'group="{ROBOT_GEOM_GROUP}" contype="{ROBOT_CONTYPE}" conaffinity="{ROBOT_CONAFFINITY}" rgba="{_v(rgba)}"'
    )


def _inertial_xml(mass: float, com: NDArray[np.float64], inertia: NDArray[np.float64]) -> str:
    full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
    return f'<inertial pos="{_v(com)}" mass="{_f(mass)}" fullinertia="{_v(full)}"/>'


def _link_geoms_xml(shape: LinkShape) -> list[str]:
    name = shape.name
    lines = [
        f'<geom name="{name}_housing" type="cylinder" size="{_f(shape.radius)} {_f(shape.housing_half_length)}" '
        f"{_geom_attrs(_JOINT_RGBA)}/>"
    ]
    if shape.has_segment:
        lines.append(
            f'<geom name="{name}_segment" type="capsule" fromto="0 0 0 {_v(shape.segment_end)}" '
            f'size="{_f(shape.radius)}" {_geom_attrs(_ARM_RGBA)}/>'
        )
    return lines


def robot_body_xml(angle: str = "radian") -> str:
    """The robot's ``<body>`` subtree (base, arm, sites) for a ``<worldbody>``.

    angle: the including model's ``<compiler angle>`` ("radian" or "degree"); only joint ranges use it.
    The base body sits at the world origin; place the robot by setting the base joints' qpos.
    """
    scale = _angle_scale(angle)
    b = BASE
    base_mass, base_com, base_diag = _base_inertia()
    lines = [
        f'<body name="{NAMES.base_body}" pos="0 0 0">',
        f'  <joint name="{NAMES.base_x}" type="slide" axis="1 0 0" limited="false"/>',
        f'  <joint name="{NAMES.base_y}" type="slide" axis="0 1 0" limited="false"/>',
        f'  <joint name="{NAMES.base_yaw}" type="hinge" axis="0 0 1" limited="false"/>',
        f'  <inertial pos="{_v(base_com)}" mass="{_f(base_mass)}" diaginertia="{_v(base_diag)}"/>',
        f'  <geom name="{NAMES.base_geom}" type="box" pos="{_v(base_com)}" '
        f'size="{_v((b.length / 2, b.width / 2, b.height / 2))}" {_geom_attrs(_BASE_RGBA)}/>',
        f'  <site name="{NAMES.base_site}" pos="0 0 0" size="0.02" group="{ROBOT_GEOM_GROUP}"/>',
        f'  <site name="{NAMES.lidar_site}" pos="{_v(LIDAR_MOUNT_POS)}" size="0.02" group="{ROBOT_GEOM_GROUP}"/>',
    ]
    placements = joint_placements()  # (6, 4, 4)
    shapes = link_shapes()
    mount = _mount_transform()
    depth = 1
    for shape in shapes:
        pad = "  " * depth
        i = shape.index
        pose = mount if i == 0 else placements[i - 1]
        lines.append(f'{pad}<body name="{shape.name}" pos="{_v(pose[:3, 3])}" quat="{_v(_quat_wxyz(pose[:3, :3]))}">')
        inner = pad + "  "
        if i > 0:
            j = i - 1
            lo, hi = ARM_LOWER_LIMITS[j] * scale, ARM_UPPER_LIMITS[j] * scale
            lines.append(
                f'{inner}<joint name="{NAMES.arm_joints[j]}" type="hinge" axis="0 0 1" range="{_f(lo)} {_f(hi)}" '
                f'armature="{_f(ARM_ARMATURE[j])}" damping="{_f(ARM_DAMPING[j])}"/>'
            )
        lines.append(inner + _inertial_xml(*link_inertia(shape)))
        lines.extend(inner + g for g in _link_geoms_xml(shape))
        if i == ARM_DOF:
            tool = np.asarray(TOOL_TRANSFORM)
            lines.append(
                f'{inner}<site name="{NAMES.ee_site}" pos="{_v(tool[:3, 3])}" quat="{_v(_quat_wxyz(tool[:3, :3]))}" '
                f'size="0.01" group="{ROBOT_GEOM_GROUP}"/>'
            )
        depth += 1
    lines.extend("  " * d + "</body>" for d in range(depth - 1, 0, -1))
    lines.append("</body>")
    return "\n".join(lines)


def robot_actuators_xml() -> str:
    """The robot's actuators for an ``<actuator>`` element (no angle dependence: arm ctrl ranges are inherited
    from the joint ranges).

    Base: ``velocity`` actuators, kv and force limits from :func:`base_actuator_gains`; ctrl ranges are the
    base velocity limits (x, y widened to the diagonal speed since they act in the world frame).
    Arm: ``position`` servos with ``ARM_KP``, ``ARM_KV`` and torque limits ``ARM_EFFORT_LIMITS``.
    """
    gains = base_actuator_gains()
    v_xy = float(np.hypot(BASE_VELOCITY_LIMITS[0], BASE_VELOCITY_LIMITS[1]))
    ctrl = (v_xy, v_xy, float(BASE_VELOCITY_LIMITS[2]))
    lines = []
    for k, (act, joint) in enumerate(zip(NAMES.base_actuators, NAMES.base_joints, strict=True)):
        lines.append(
            f'<velocity name="{act}" joint="{joint}" kv="{_f(gains.kv[k])}" ctrlrange="{_f(-ctrl[k])} {_f(ctrl[k])}" '
            f'forcerange="{_f(-gains.force_limit[k])} {_f(gains.force_limit[k])}"/>'
        )
    for j, (act, joint) in enumerate(zip(NAMES.arm_actuators, NAMES.arm_joints, strict=True)):
        lines.append(
            f'<position name="{act}" joint="{joint}" kp="{_f(ARM_KP[j])}" kv="{_f(ARM_KV[j])}" inheritrange="1" '
            f'forcerange="{_f(-ARM_EFFORT_LIMITS[j])} {_f(ARM_EFFORT_LIMITS[j])}"/>'
        )
    return "\n".join(lines)


def _indent(text: str, spaces: int) -> str:
    pad = " " * spaces
    return "\n".join(pad + line for line in text.splitlines())


def robot_mjcf(
    *, floor: bool = True, timestep: float = TUNED_TIMESTEP, integrator: str = TUNED_INTEGRATOR, gravity: bool = True
) -> str:
    """A standalone MJCF model of the robot (radians), with a floor plane in ``WORLD_GEOM_GROUP`` by default.

    timestep [s]; integrator: a MuJoCo integrator name; gravity: -9.81 m/s^2 along z, or none.
    Compile with ``mujoco.MjModel.from_xml_string(robot_mjcf())``.
    """
    g = "0 0 -9.81" if gravity else "0 0 0"
    floor_xml = (
        f'    <geom name="floor" type="plane" size="20 20 0.1" group="{WORLD_GEOM_GROUP}" rgba="0.8 0.8 0.8 1"/>\n'
        if floor
        else ""
    )
    return (
        '<mujoco model="sapling_robot">\n'
        '  <compiler angle="radian" autolimits="true"/>\n'
        f'  <option timestep="{_f(timestep)}" integrator="{integrator}" gravity="{g}"/>\n'
        "  <worldbody>\n"
        '    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>\n'
        f"{floor_xml}"
        f"{_indent(robot_body_xml('radian'), 4)}\n"
        "  </worldbody>\n"
        "  <actuator>\n"
        f"{_indent(robot_actuators_xml(), 4)}\n"
        "  </actuator>\n"
        "</mujoco>\n"
    )


@dataclass(frozen=True)
class RobotIndices:
    """Where the robot lives in a compiled ``mujoco.MjModel`` (arrays are int index arrays)."""

    base_qpos: NDArray[np.int64]  # (3,) qpos of x [m], y [m], yaw [rad]
    base_dof: NDArray[np.int64]  # (3,) qvel indices
    base_ctrl: NDArray[np.int64]  # (3,) ctrl of the base velocity actuators
    arm_qpos: NDArray[np.int64]  # (6,)
    arm_dof: NDArray[np.int64]  # (6,)
    arm_ctrl: NDArray[np.int64]  # (6,) ctrl of the arm position servos
    base_body: int
    arm_base_body: int  # body "link0" = MDH frame {0}
    ee_site: int
    lidar_site: int

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> RobotIndices:
        """Look every robot name up in ``model``; a missing name raises KeyError naming it."""

        def arr(values: list[int]) -> NDArray[np.int64]:
            return np.array(values, dtype=np.int64)

        joints = [model.joint(n) for n in (*NAMES.base_joints, *NAMES.arm_joints)]
        qpos = [int(j.qposadr[0]) for j in joints]
        dof = [int(j.dofadr[0]) for j in joints]
        ctrl = [model.actuator(n).id for n in (*NAMES.base_actuators, *NAMES.arm_actuators)]
        return cls(
            base_qpos=arr(qpos[:3]),
            base_dof=arr(dof[:3]),
            base_ctrl=arr(ctrl[:3]),
            arm_qpos=arr(qpos[3:]),
            arm_dof=arr(dof[3:]),
            arm_ctrl=arr(ctrl[3:]),
            base_body=model.body(NAMES.base_body).id,
            arm_base_body=model.body(NAMES.arm_links[0]).id,
            ee_site=model.site(NAMES.ee_site).id,
            lidar_site=model.site(NAMES.lidar_site).id,
        )


# ------------------------------------------------------------------------------------------------- URDF
_URDF_BASE_TRAVEL = 1000.0  # [m] URDF prismatic joints need limits; the base is effectively unbounded


def _origin(transform: NDArray[np.float64]) -> str:
    return f'<origin xyz="{_v(transform[:3, 3])}" rpy="{_v(_rpy(transform[:3, :3]))}"/>'


def _urdf_inertial(mass: float, com: NDArray[np.float64], inertia: NDArray[np.float64]) -> str:
    return (
        f'<inertial><origin xyz="{_v(com)}" rpy="0 0 0"/><mass value="{_f(mass)}"/>'
        f'<inertia ixx="{_f(inertia[0, 0])}" ixy="{_f(inertia[0, 1])}" ixz="{_f(inertia[0, 2])}" '
        f'iyy="{_f(inertia[1, 1])}" iyz="{_f(inertia[1, 2])}" izz="{_f(inertia[2, 2])}"/></inertial>'
    )


def _urdf_shape(transform: NDArray[np.float64], geometry: str, material: str) -> list[str]:
    origin = _origin(transform)
    return [
        f'<visual>{origin}<geometry>{geometry}</geometry><material name="{material}"/></visual>',
        f"<collision>{origin}<geometry>{geometry}</geometry></collision>",
    ]


def _urdf_link_body(shape: LinkShape) -> list[str]:
    out = [_urdf_inertial(*link_inertia(shape))]
    housing = f'<cylinder radius="{_f(shape.radius)}" length="{_f(2 * shape.housing_half_length)}"/>'
    out += _urdf_shape(np.eye(4), housing, "joint")
    if shape.has_segment:
        seg = np.eye(4)
        seg[:3, :3] = _z_to(shape.segment_end)
        seg[:3, 3] = shape.segment_end / 2.0
        cyl = f'<cylinder radius="{_f(shape.radius)}" length="{_f(shape.segment_length)}"/>'
        out += _urdf_shape(seg, cyl, "arm")
    return out


def robot_urdf() -> str:
    """The whole robot as URDF text.

    Chain: ``odom`` -(prismatic ``base_x``)-> -(prismatic ``base_y``)-> -(continuous ``base_yaw``)->
    ``base_link`` -(fixed mount)-> ``link0`` (= MDH frame {0}) -(revolute ``joint1``..``joint6`` about each
    link frame's z)-> ``link6`` -(fixed)-> ``ee_link`` (the tool frame). Visual and collision shapes are
    cylinders and the base box. Note that Pinocchio parses the continuous yaw joint as a 2-coordinate
    (cos, sin) joint, so that model's nq is 10.
    """
    gains = base_actuator_gains()
    b = BASE
    base_mass, base_com, base_diag = _base_inertia()
    lines = [
        '<?xml version="1.0"?>',
        '<robot name="sapling">',
        f'  <material name="base"><color rgba="{_v(_BASE_RGBA)}"/></material>',
        f'  <material name="arm"><color rgba="{_v(_ARM_RGBA)}"/></material>',
        f'  <material name="joint"><color rgba="{_v(_JOINT_RGBA)}"/></material>',
        f'  <link name="{NAMES.urdf_root_link}"/>',
        f'  <link name="{NAMES.base_x}_link"/>',
        f'  <link name="{NAMES.base_y}_link"/>',
        f'  <link name="{NAMES.base_urdf_link}">',
        "    " + _urdf_inertial(base_mass, base_com, np.diag(base_diag)),
    ]
    box_pose = np.eye(4)
    box_pose[:3, 3] = base_com
    lines += [
        "    " + s for s in _urdf_shape(box_pose, f'<box size="{_v((b.length, b.width, b.height))}"/>', "base")
    ]
    lines.append("  </link>")
    chain = (
        (NAMES.base_x, "prismatic", NAMES.urdf_root_link, f"{NAMES.base_x}_link", "1 0 0", 0),
        (NAMES.base_y, "prismatic", f"{NAMES.base_x}_link", f"{NAMES.base_y}_link", "0 1 0", 1),
        (NAMES.base_yaw, "continuous", f"{NAMES.base_y}_link", NAMES.base_urdf_link, "0 0 1", 2),
    )
    for name, kind, parent, child, axis, k in chain:
        limit = (
            f'<limit lower="{_f(-_URDF_BASE_TRAVEL)}" upper="{_f(_URDF_BASE_TRAVEL)}" '
            if kind == "prismatic"
            else "<limit "
        ) + f'effort="{_f(gains.force_limit[k])}" velocity="{_f(BASE_VELOCITY_LIMITS[k])}"/>'
        lines.append(
            f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="{axis}"/>{limit}</joint>'
        )
    placements = joint_placements()
    for shape in link_shapes():
        lines.append(f'  <link name="{shape.name}">')
        lines += ["    " + s for s in _urdf_link_body(shape)]
        lines.append("  </link>")
        if shape.index == 0:
            lines.append(
                f'  <joint name="arm_mount" type="fixed"><parent link="{NAMES.base_urdf_link}"/>'
                f'<child link="{shape.name}"/>{_origin(_mount_transform())}</joint>'
            )
        else:
            j = shape.index - 1
            lines.append(
                f'  <joint name="{NAMES.arm_joints[j]}" type="revolute"><parent link="{NAMES.arm_links[j]}"/>'
                f'<child link="{shape.name}"/>{_origin(placements[j])}<axis xyz="0 0 1"/>'
                f'<limit lower="{_f(ARM_LOWER_LIMITS[j])}" upper="{_f(ARM_UPPER_LIMITS[j])}" '
                f'effort="{_f(ARM_EFFORT_LIMITS[j])}" velocity="{_f(ARM_VELOCITY_LIMITS[j])}"/></joint>'
            )
    lines += [
        f'  <link name="{NAMES.ee_link}"/>',
        f'  <joint name="{NAMES.ee_link}_joint" type="fixed"><parent link="{NAMES.arm_links[-1]}"/>'
        f'<child link="{NAMES.ee_link}"/>{_origin(np.asarray(TOOL_TRANSFORM))}</joint>',
        "</robot>",
    ]
    return "\n".join(lines) + "\n"


def export_urdf(path: str | Path) -> Path:
    """Write :func:`robot_urdf` to ``path`` (parent directories are created); returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(robot_urdf(), encoding="utf-8")
    return out
