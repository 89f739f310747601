"""The mobile manipulator in MuJoCo, built with ``mujoco.MjSpec`` from the robot's one description.

The links, joints, inertias and shapes come from :func:`rrtcore.arm.description.robot_description` (the same
description the URDF and the Pinocchio model are generated from, :mod:`rrtcore.arm.urdf`); this module adds
only what is MuJoCo's: the actuators and their gains, geom groups and colours, the sites, the timestep.

Frames: the base frame sits on the floor at the centre of the base box (x forward, z up). The base joints are
``base_x``/``base_y`` (slides along *world* x/y) then ``base_yaw`` (hinge about z), all on the one body
``base`` (MuJoCo needs no massless bodies between them), so the base pose is ``(qpos[x], qpos[y], qpos[yaw])``
in the world frame. The arm's MDH frame {0} is fixed on the deck at ``ARM_MOUNT_POS``; each arm body
``link{i}`` *is* MDH frame {i} (the description's ``link{i}``). ``ee_site`` is the tool frame (the
description's ``ee_link``, = frame {6}).

Composition: :func:`robot_spec` is the robot alone (with a floor by default); a world attaches
``robot_spec(floor=False)`` (:func:`sim.worlds.world_spec`). :func:`robot_mjcf` is the same model as MJCF text;
:func:`robot_body_xml` and :func:`robot_actuators_xml` are its ``<body>`` and ``<actuator>`` fragments for a
world written by hand (``angle`` in its ``<compiler>`` unit). The gains were tuned with ``TUNED_TIMESTEP`` and
``TUNED_INTEGRATOR``.

Control: the base actuators are MuJoCo ``velocity`` actuators (ctrl = world-frame vx, vy [m/s], wz [rad/s];
use :func:`base_twist_to_ctrl` for a base-frame twist); the arm actuators are ``position`` servos
(ctrl = joint target [rad], clamped to the joint range).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rrtcore.arm.description import (
    Joint,
    LinkShape,
    RobotDescription,
    Shape,
    base_inertias,
    link_inertia,
    link_shapes,
    robot_description,
)
from rrtcore.arm.urdf import MATERIALS, build_pinocchio_model, export_urdf, robot_urdf

from .constants import (
    ACTUATOR_ACCEL_FACTOR,
    ARM_DAMPING,
    ARM_KP,
    ARM_KV,
    BASE_ACCEL_LIMITS,
    BASE_TIME_CONSTANT,
    BASE_VELOCITY_LIMITS,
    LIDAR_MOUNT_POS,
    NAMES,
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    ROBOT_GEOM_GROUP,
    TOOL_TRANSFORM,
    TUNED_INTEGRATOR,
    TUNED_TIMESTEP,
    WORLD_GEOM_GROUP,
)

__all__ = [
    "FLEET_CONTYPE",
    "FLEET_SHELL_GROUP",
    "INTEGRATORS",
    "BaseGains",
    "LinkShape",
    "RobotIndices",
    "add_fleet_robot",
    "base_actuator_gains",
    "base_twist_to_ctrl",
    "build_pinocchio_model",
    "export_urdf",
    "fleet_prefix",
    "fleet_size",
    "link_inertia",
    "link_shapes",
    "mark_fleet_robot",
    "robot_actuators_xml",
    "robot_body_xml",
    "robot_mjcf",
    "robot_spec",
    "robot_urdf",
]

INTEGRATORS: dict[str, mujoco.mjtIntegrator] = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
"""MuJoCo's integrators by their MJCF names."""
_BODY_NAMES = {NAMES.base_urdf_link: NAMES.base_body}  # the description's link -> MuJoCo body, where they differ
_ARM_DAMPING = dict(zip(NAMES.arm_joints, ARM_DAMPING.tolist(), strict=True))


class BaseGains(NamedTuple):
    """Gains of the base velocity actuators, in (x, y, yaw) order (3,) each.

    kv: [N s/m, N s/m, N m s/rad] = moving mass (or yaw inertia) / ``BASE_TIME_CONSTANT``.
    force_limit: [N, N, N m] = mass (or inertia) * ``ACTUATOR_ACCEL_FACTOR`` * ``BASE_ACCEL_LIMITS`` (the
    description's base joint efforts).
    """

    kv: NDArray[np.float64]
    force_limit: NDArray[np.float64]
    moving_mass: float  # [kg] base + arm
    yaw_inertia: float  # [kg m^2] about the base z axis, arm at ARM_HOME


def base_actuator_gains() -> BaseGains:
    """Velocity-actuator gains that make the base follow a commanded velocity with ``BASE_TIME_CONSTANT``.

    A velocity actuator applies ``kv (ctrl - qvel)``, so with moving mass m the velocity error decays as
    ``exp(-t kv / m)``: kv = m / tau. The yaw inertia counts the box and the arm at ``ARM_HOME``
    (:func:`rrtcore.arm.description.base_inertias`).
    """
    inertias = base_inertias()
    return BaseGains(kv=inertias / BASE_TIME_CONSTANT, force_limit=inertias * ACTUATOR_ACCEL_FACTOR * BASE_ACCEL_LIMITS,
                     moving_mass=float(inertias[0]), yaw_inertia=float(inertias[2]))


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


# ----------------------------------------------------------------------------------------------- MjSpec
def _quat(rot: NDArray[np.float64]) -> list[float]:
    """(w, x, y, z) of a rotation matrix, w >= 0."""
    return Rotation.from_matrix(rot).as_quat(canonical=True, scalar_first=True).tolist()


def _add_geom(body: mujoco.MjsBody, shape: Shape) -> None:
    g = body.add_geom(name=shape.name)
    if shape.kind == "box":
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = [v / 2.0 for v in shape.size]
    elif shape.kind == "cylinder":
        g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        g.size = [shape.radius, shape.half_length, 0.0]
    else:
        g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        g.fromto = list(shape.fromto)
        g.size = [shape.radius, 0.0, 0.0]
    if shape.kind != "capsule":
        g.pos = shape.pose[:3, 3].tolist()
        g.quat = _quat(shape.pose[:3, :3])
    g.group, g.contype, g.conaffinity = ROBOT_GEOM_GROUP, ROBOT_CONTYPE, ROBOT_CONAFFINITY
    g.rgba = list(MATERIALS[shape.material])


def _add_joint(body: mujoco.MjsBody, joint: Joint) -> None:
    j = body.add_joint(name=joint.name)
    j.type = mujoco.mjtJoint.mjJNT_SLIDE if joint.kind == "prismatic" else mujoco.mjtJoint.mjJNT_HINGE
    j.axis = list(joint.axis)
    if joint.kind == "revolute":
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.range = [joint.lower, joint.upper]
    else:  # the base: unbounded
        j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    j.armature = joint.armature
    j.damping = [_ARM_DAMPING.get(joint.name, 0.0), 0.0, 0.0]  # MuJoCo 4: (linear, ...) damping terms


def _add_tree(parent: mujoco.MjsBody, d: RobotDescription, link_name: str) -> None:
    """The bodies of the links below ``link_name`` into ``parent``: a fixed joint nests a body at its origin; a
    chain of moving joints through massless, shapeless links becomes one body holding all the joints (their
    origins must be the identity there); empty fixed leaves (``ee_link``) become sites (:func:`robot_spec`)."""
    for joint in d.child_joints(link_name):
        joints, origin, child = [], joint.origin, d.link(joint.child)
        if joint.kind != "fixed":
            joints.append(joint)
            while child.inertial is None and not child.shapes and len(d.child_joints(child.name)) == 1:
                nxt = d.child_joints(child.name)[0]
                if nxt.kind == "fixed" or not np.array_equal(nxt.origin, np.eye(4)):
                    break
                joints.append(nxt)
                child = d.link(nxt.child)
        if child.inertial is None and not child.shapes and not d.child_joints(child.name):
            continue
        body = parent.add_body(name=_BODY_NAMES.get(child.name, child.name), pos=origin[:3, 3].tolist(),
                               quat=_quat(origin[:3, :3]))
        for j in joints:
            _add_joint(body, j)
        if child.inertial is not None:
            i = child.inertial.inertia
            body.explicitinertial = True
            body.mass = child.inertial.mass
            body.ipos = child.inertial.com.tolist()
            body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
        for shape in child.shapes:
            _add_geom(body, shape)
        _add_tree(body, d, child.name)


def robot_spec(*, floor: bool = True, timestep: float = TUNED_TIMESTEP, integrator: str = TUNED_INTEGRATOR,
               gravity: bool = True) -> mujoco.MjSpec:
    """The robot as a ``mujoco.MjSpec`` (radians), with a light and a floor plane in ``WORLD_GEOM_GROUP`` by
    default (``floor=False``: the robot alone, to attach to a world).

    timestep [s]; integrator: a MuJoCo integrator name; gravity: -9.81 m/s^2 along z, or none. The base body
    sits at the world origin; place the robot by setting the base joints' qpos. ``robot_spec().compile()``
    gives the ``MjModel``.
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; choose one of: {', '.join(INTEGRATORS)}")
    spec = mujoco.MjSpec()
    spec.modelname = "sapling_robot"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = timestep
    spec.option.integrator = INTEGRATORS[integrator]
    spec.option.gravity = [0.0, 0.0, -9.81 if gravity else 0.0]
    world = spec.worldbody
    if floor:  # a scene of its own: a light and the floor
        world.add_light(name="sun", pos=[0.0, 0.0, 4.0], dir=[0.0, 0.0, -1.0],
                        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20.0, 20.0, 0.1],
                       group=WORLD_GEOM_GROUP, rgba=[0.8, 0.8, 0.8, 1.0])
    d = robot_description()
    _add_tree(world, d, d.root)
    base = spec.body(NAMES.base_body)
    base.add_site(name=NAMES.base_site, pos=[0.0, 0.0, 0.0], size=[0.02, 0.0, 0.0], group=ROBOT_GEOM_GROUP)
    base.add_site(name=NAMES.lidar_site, pos=LIDAR_MOUNT_POS.tolist(), size=[0.02, 0.0, 0.0], group=ROBOT_GEOM_GROUP)
    tool = np.asarray(TOOL_TRANSFORM)
    spec.body(NAMES.arm_links[-1]).add_site(name=NAMES.ee_site, pos=tool[:3, 3].tolist(), quat=_quat(tool[:3, :3]),
                                            size=[0.01, 0.0, 0.0], group=ROBOT_GEOM_GROUP)
    gains = base_actuator_gains()
    v_xy = float(np.hypot(BASE_VELOCITY_LIMITS[0], BASE_VELOCITY_LIMITS[1]))  # the x, y slides act in the world
    for k, (act, joint, ctrl) in enumerate(zip(NAMES.base_actuators, NAMES.base_joints,
                                               (v_xy, v_xy, float(BASE_VELOCITY_LIMITS[2])), strict=True)):
        a = spec.add_actuator(name=act, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_velocity(kv=float(gains.kv[k]))
        a.ctrlrange, a.forcerange = [-ctrl, ctrl], [-float(gains.force_limit[k]), float(gains.force_limit[k])]
        a.ctrllimited = a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for j, (act, joint) in enumerate(zip(NAMES.arm_actuators, NAMES.arm_joints, strict=True)):
        a = spec.add_actuator(name=act, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=float(ARM_KP[j]), kv=float(ARM_KV[j]), inheritrange=True)
        effort = next(jt.effort for jt in d.joints if jt.name == joint)
        a.forcerange = [-effort, effort]
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


def robot_mjcf(*, floor: bool = True, timestep: float = TUNED_TIMESTEP, integrator: str = TUNED_INTEGRATOR,
               gravity: bool = True) -> str:
    """:func:`robot_spec` as MJCF text (``mujoco.MjModel.from_xml_string(robot_mjcf())`` compiles it)."""
    return robot_spec(floor=floor, timestep=timestep, integrator=integrator, gravity=gravity).to_xml()


_ANGLE_UNITS = ("radian", "degree")


def _angle_scale(angle: str) -> float:
    if angle not in _ANGLE_UNITS:
        raise ValueError(f"unknown angle unit {angle!r}; choose one of: {', '.join(_ANGLE_UNITS)}")
    return 1.0 if angle == "radian" else 180.0 / math.pi


def robot_body_xml(angle: str = "radian") -> str:
    """The robot's ``<body>`` subtree (base, arm, sites) of :func:`robot_mjcf`, for a ``<worldbody>`` written by
    hand. angle: the including model's ``<compiler angle>`` ("radian" or "degree"); only joint ranges use it."""
    scale = _angle_scale(angle)
    root = ET.fromstring(robot_mjcf(floor=False))
    body = root.find(f"./worldbody/body[@name='{NAMES.base_body}']")
    assert body is not None
    if scale != 1.0:
        for joint in body.iter("joint"):
            if "range" in joint.attrib:
                joint.set("range", " ".join(repr(float(v) * scale) for v in joint.get("range", "").split()))
    return ET.tostring(body, encoding="unicode")


def robot_actuators_xml() -> str:
    """The robot's actuators of :func:`robot_mjcf`, for an ``<actuator>`` element written by hand (no angle
    dependence: the arm's ctrl ranges are inherited from the joint ranges)."""
    root = ET.fromstring(robot_mjcf(floor=False))
    actuators = root.find("./actuator")
    assert actuators is not None
    return "\n".join(ET.tostring(a, encoding="unicode").strip() for a in actuators)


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
    def from_model(cls, model: mujoco.MjModel, prefix: str = "") -> RobotIndices:
        """Look every robot name up in ``model`` (with ``prefix``: a fleet's robot, :func:`fleet_prefix`); a
        missing name raises KeyError naming it."""

        def arr(values: list[int]) -> NDArray[np.int64]:
            return np.array(values, dtype=np.int64)

        joints = [model.joint(prefix + n) for n in (*NAMES.base_joints, *NAMES.arm_joints)]
        qpos = [int(j.qposadr[0]) for j in joints]
        dof = [int(j.dofadr[0]) for j in joints]
        ctrl = [model.actuator(prefix + n).id for n in (*NAMES.base_actuators, *NAMES.arm_actuators)]
        return cls(
            base_qpos=arr(qpos[:3]),
            base_dof=arr(dof[:3]),
            base_ctrl=arr(ctrl[:3]),
            arm_qpos=arr(qpos[3:]),
            arm_dof=arr(dof[3:]),
            arm_ctrl=arr(ctrl[3:]),
            base_body=model.body(prefix + NAMES.base_body).id,
            arm_base_body=model.body(prefix + NAMES.arm_links[0]).id,
            ee_site=model.site(prefix + NAMES.ee_site).id,
            lidar_site=model.site(prefix + NAMES.lidar_site).id,
        )


def fleet_prefix(index: int) -> str:
    """The MuJoCo name prefix of a fleet's robot ``index``: "" for the first (the one-robot model's names),
    ``robot<i>/`` for the others."""
    return "" if index == 0 else f"robot{index}/"


def fleet_size(model: mujoco.MjModel) -> int:
    """How many robots ``model`` holds (robot 0 unprefixed, then ``robot1/``, ``robot2/``, ...)."""
    n = 1
    while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, fleet_prefix(n) + NAMES.base_body) >= 0:
        n += 1
    return n


FLEET_CONTYPE = 4
"""The contype/conaffinity bit a fleet's base boxes add: robots' bases touch each other (a robot-robot
collision is a contact), while each robot still never touches itself (its arm has contype 2, conaffinity 1)."""
FLEET_SHELL_GROUP = 3
"""Geom group of a fleet robot's *shell*: a box around its base at the lidar's height that the other robots'
lidars see (every lidar skips the robot group, its own robot included, and its own base body; without the
shell a robot would be invisible to the others). No contacts (contype 0), invisible (alpha 0)."""


def add_fleet_robot(spec: mujoco.MjSpec, index: int) -> None:
    """Give ``spec`` (a world with robot 0, :func:`sim.worlds.world_spec`) its robot ``index`` >= 1, with the
    :func:`fleet_prefix` names; call :func:`mark_fleet_robot` on every robot once all are in."""
    child = robot_spec(floor=False, timestep=spec.option.timestep)
    spec.attach(child, prefix=fleet_prefix(index), frame=spec.worldbody.add_frame())


def mark_fleet_robot(spec: mujoco.MjSpec, index: int) -> None:
    """Make robot ``index`` of a fleet visible to the others' lidars and able to touch their bases
    (:data:`FLEET_CONTYPE`, :data:`FLEET_SHELL_GROUP`)."""
    from .constants import LIDAR_MOUNT_POS

    prefix = fleet_prefix(index)
    box = spec.geom(prefix + NAMES.base_geom)
    box.contype, box.conaffinity = ROBOT_CONTYPE | FLEET_CONTYPE, ROBOT_CONAFFINITY | FLEET_CONTYPE
    base = spec.body(prefix + NAMES.base_body)
    base.add_geom(name=prefix + "lidar_shell", type=mujoco.mjtGeom.mjGEOM_BOX,  # the box's footprint (half sizes)
                  pos=[box.pos[0], box.pos[1], float(LIDAR_MOUNT_POS[2])], size=[box.size[0], box.size[1], 0.05],
                  group=FLEET_SHELL_GROUP, contype=0, conaffinity=0, rgba=[0.2, 0.2, 0.2, 0.05])
