"""The URDF of the robot, generated from its one description, and the Pinocchio arm model parsed from it.

:func:`robot_urdf` writes :func:`rrtcore.arm.description.robot_description` (or the part of it below a link) as
URDF text: joint origins as ``xyz`` + ``rpy`` (scipy's extrinsic x-y-z angles, exact to ~1e-16 also at gimbal
lock), inertials as full tensors, the shapes as visual and collision geometry (a capsule, which URDF lacks, as a
cylinder of its radius and length). Unbounded prismatic joints get a placeholder travel of
``URDF_PRISMATIC_TRAVEL`` (URDF needs limits); continuous joints none. :func:`build_pinocchio_model` parses the
arm's part (from ``link0`` = MDH frame {0}) with Pinocchio and adds the rotor armature, which URDF cannot carry.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from .constants import NAMES
from .description import Joint, Link, RobotDescription, Shape, robot_description

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = ["MATERIALS", "URDF_PRISMATIC_TRAVEL", "build_pinocchio_model", "export_urdf", "robot_urdf"]

URDF_PRISMATIC_TRAVEL = 1000.0
"""[m] the limit written for an unbounded prismatic joint (the base slides are, in effect, unbounded)."""
MATERIALS: dict[str, tuple[float, float, float, float]] = {
    "base": (0.35, 0.38, 0.42, 1.0),
    "arm": (0.93, 0.55, 0.14, 1.0),
    "joint": (0.2, 0.2, 0.22, 1.0),
}
"""RGBA of the shapes' materials (the MuJoCo model uses the same colours)."""


def _f(x: float) -> str:
    """A float in its shortest exact form (``repr`` round-trips), so the models agree to ~1e-16."""
    x = float(x)
    return "0" if x == 0.0 else repr(x)


def _v(values: Iterable[float]) -> str:
    return " ".join(_f(x) for x in values)


def _rpy(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3,) URDF roll, pitch, yaw [rad] with ``rot = Rz(yaw) Ry(pitch) Rx(roll)``."""
    with warnings.catch_warnings():  # at gimbal lock scipy picks yaw = 0 and says so; the angles are still exact
        warnings.simplefilter("ignore", UserWarning)
        return Rotation.from_matrix(rot).as_euler("xyz")


def _origin(transform: NDArray[np.float64]) -> str:
    return f'<origin xyz="{_v(transform[:3, 3])}" rpy="{_v(_rpy(transform[:3, :3]))}"/>'


def _shape_pose(shape: Shape) -> tuple[NDArray[np.float64], float]:
    """(pose (4, 4) of a cylinder along z, its length [m]) of a cylinder or capsule shape."""
    if shape.kind != "capsule":
        return shape.pose, 2.0 * shape.half_length
    a, b = np.array(shape.fromto[:3]), np.array(shape.fromto[3:])
    length = float(np.linalg.norm(b - a))
    pose = np.eye(4)
    pose[:3, :3] = Rotation.align_vectors([(b - a) / length], [[0.0, 0.0, 1.0]])[0].as_matrix()
    pose[:3, 3] = (a + b) / 2.0
    return pose, length


def _shape_xml(shape: Shape) -> list[str]:
    if shape.kind == "box":
        pose, geometry = shape.pose, f'<box size="{_v(shape.size)}"/>'
    else:
        pose, length = _shape_pose(shape)
        geometry = f'<cylinder radius="{_f(shape.radius)}" length="{_f(length)}"/>'
    origin = _origin(pose)
    return [f'<visual>{origin}<geometry>{geometry}</geometry><material name="{shape.material}"/></visual>',
            f"<collision>{origin}<geometry>{geometry}</geometry></collision>"]


def _link_xml(link: Link) -> list[str]:
    if link.inertial is None and not link.shapes:
        return [f'  <link name="{link.name}"/>']
    out = [f'  <link name="{link.name}">']
    if link.inertial is not None:
        i, c = link.inertial.inertia, link.inertial.com
        out.append(f'    <inertial><origin xyz="{_v(c)}" rpy="0 0 0"/><mass value="{_f(link.inertial.mass)}"/>'
                   f'<inertia ixx="{_f(i[0, 0])}" ixy="{_f(i[0, 1])}" ixz="{_f(i[0, 2])}" iyy="{_f(i[1, 1])}" '
                   f'iyz="{_f(i[1, 2])}" izz="{_f(i[2, 2])}"/></inertial>')
    out += ["    " + line for shape in link.shapes for line in _shape_xml(shape)]
    out.append("  </link>")
    return out


def _joint_xml(joint: Joint) -> str:
    head = (f'  <joint name="{joint.name}" type="{joint.kind}"><parent link="{joint.parent}"/>'
            f'<child link="{joint.child}"/>{_origin(joint.origin)}')
    if joint.kind == "fixed":
        return head + "</joint>"
    limit = f'effort="{_f(joint.effort)}" velocity="{_f(joint.velocity)}"/>'
    if joint.kind != "continuous":
        lo = -URDF_PRISMATIC_TRAVEL if joint.lower is None else joint.lower
        hi = URDF_PRISMATIC_TRAVEL if joint.upper is None else joint.upper
        limit = f'lower="{_f(lo)}" upper="{_f(hi)}" ' + limit
    return head + f'<axis xyz="{_v(joint.axis)}"/><limit {limit}</joint>'


def robot_urdf(root: str | None = None, description: RobotDescription | None = None) -> str:
    """The robot (``description``, by default :func:`~rrtcore.arm.description.robot_description`) as URDF text;
    with ``root`` only the part from that link down (``"link0"``: the arm on its mount frame {0})."""
    d = robot_description() if description is None else description
    if root is not None:
        d = d.subtree(root)
    lines = ['<?xml version="1.0"?>', f'<robot name="{d.name}">']
    lines += [f'  <material name="{name}"><color rgba="{_v(rgba)}"/></material>' for name, rgba in MATERIALS.items()]
    for link in d.links:
        lines += _link_xml(link)
    lines += [_joint_xml(j) for j in d.joints]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def export_urdf(path: str | Path) -> Path:
    """Write :func:`robot_urdf` to ``path`` (parent directories are created); returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(robot_urdf(), encoding="utf-8")
    return out


def build_pinocchio_model() -> tuple[pin.Model, int]:
    """The arm alone as a Pinocchio model, parsed from the URDF of the description's arm part: frame {0} (link0)
    is the universe (z up, gravity -9.81 m/s^2 along z), six revolute z joints (``JointModelRZ``) placed by the
    MDH transforms at q = 0, so q (6,) is the same joint vector as in MuJoCo and
    :func:`rrtcore.arm.mdh.fk_mdh`, with the links' inertias and the joint limits (position, velocity, effort)
    of the description, plus its rotor armature. Returns (model, frame id of ``NAMES.ee_link``, the tool frame).
    """
    import pinocchio as pin

    description = robot_description()
    model = pin.buildModelFromXML(robot_urdf(root=NAMES.arm_links[0], description=description))
    model.name = "sapling_arm"
    for joint in description.subtree(NAMES.arm_links[0]).joints:
        if joint.kind != "fixed":
            model.armature[model.joints[model.getJointId(joint.name)].idx_v] = joint.armature
    # pin 4.1's URDF parser fills lowerVelocityLimit with +velocity: store the physical lower bound
    model.lowerVelocityLimit = -model.upperVelocityLimit
    return model, model.getFrameId(NAMES.ee_link)
