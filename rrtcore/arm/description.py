"""The robot, described once: links (geometry, inertia) and joints, from :mod:`rrtcore.arm.constants`.

:func:`robot_description` is the one description of the mobile manipulator. The URDF is generated from it
(:func:`rrtcore.arm.urdf.robot_urdf`), Pinocchio's arm model is parsed from that URDF
(:func:`rrtcore.arm.urdf.build_pinocchio_model`), and ``sim`` builds the MuJoCo model from it with
``mujoco.MjSpec`` (:func:`sim.robot.model.robot_spec`), adding only MuJoCo's own servo gains, geom groups and
sites. The collision model (:mod:`rrtcore.arm.collision`) uses the same link shapes.

Chain: ``odom`` -(prismatic ``base_x``)-> -(prismatic ``base_y``)-> -(continuous ``base_yaw``)-> ``base_link``
-(fixed ``arm_mount``)-> ``link0`` (= MDH frame {0}) -(revolute ``joint1``..``joint6``)-> ``link6`` -(fixed)->
``ee_link`` (the tool frame). Each arm body ``link{i}`` *is* MDH frame {i}: its joint turns about that frame's
z axis, and its pose in the parent is the MDH transform at ``q = 0`` (:func:`rrtcore.arm.mdh.joint_placements`),
so ``q`` adds to the theta offsets exactly as in the table. A link is its joint housing (a cylinder along z at
the origin) plus its segment (a capsule from the origin to the next frame's origin; URDF has no capsule, so
the URDF draws a cylinder there).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .constants import (
    ACTUATOR_ACCEL_FACTOR,
    ARM_ARMATURE,
    ARM_DOF,
    ARM_EFFORT_LIMITS,
    ARM_HOME,
    ARM_LOWER_LIMITS,
    ARM_MOUNT_POS,
    ARM_MOUNT_YAW,
    ARM_UPPER_LIMITS,
    ARM_VELOCITY_LIMITS,
    BASE,
    BASE_ACCEL_LIMITS,
    BASE_VELOCITY_LIMITS,
    HOUSING_HALF_LENGTHS,
    LINK_MASSES,
    LINK_RADII,
    NAMES,
    TOOL_TRANSFORM,
)
from .mdh import fk_mdh_batch, joint_placements

__all__ = [
    "Inertial",
    "Joint",
    "Link",
    "LinkShape",
    "RobotDescription",
    "Shape",
    "base_inertial",
    "base_inertias",
    "cylinder_inertia",
    "link_inertia",
    "link_shapes",
    "mount_transform",
    "robot_description",
]

_SEGMENT_EPS = 1e-9  # [m] segments shorter than this are not drawn


def cylinder_inertia(mass: float, radius: float, length: float, axis: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3, 3) [kg m^2] inertia about the centre of a solid cylinder along the unit ``axis``."""
    uu = np.outer(axis, axis)
    i_perp = mass * (3.0 * radius**2 + length**2) / 12.0
    i_axial = mass * radius**2 / 2.0
    return i_perp * (np.eye(3) - uu) + i_axial * uu


# --------------------------------------------------------------------------------------------- link model
@dataclass(frozen=True)
class LinkShape:
    """The geometry of arm link ``index`` (0..6) in its own frame (= MDH frame {index}).

    housing: a cylinder along the frame's z axis, centred at the origin (the joint motor / flange).
    segment: a solid cylinder (a capsule in MuJoCo) from the origin to ``segment_end`` (3,) [m], the next
    frame's origin; absent (``has_segment`` False) where the next frame coincides (links 1, 4) and for link 6.
    """

    index: int
    name: str
    radius: float  # [m]
    housing_half_length: float  # [m]
    segment_end: NDArray[np.float64]  # (3,) [m]
    mass: float  # [kg]

    @property
    def segment_length(self) -> float:
        """[m] length of the segment (0 when absent)."""
        return float(np.linalg.norm(self.segment_end))

    @property
    def has_segment(self) -> bool:
        """Whether the link has a segment to draw."""
        return self.segment_length > _SEGMENT_EPS


def link_shapes() -> tuple[LinkShape, ...]:
    """The seven arm links 0..6, sized by ``LINK_RADII``, ``HOUSING_HALF_LENGTHS`` and ``LINK_MASSES``."""
    placements = joint_placements()  # (6, 4, 4): T(i, i+1) at q = 0
    shapes = []
    for i in range(ARM_DOF + 1):
        end = placements[i, :3, 3].copy() if i < ARM_DOF else np.zeros(3)
        end.setflags(write=False)
        shapes.append(
            LinkShape(
                index=i,
                name=NAMES.arm_links[i],
                radius=float(LINK_RADII[i]),
                housing_half_length=float(HOUSING_HALF_LENGTHS[i]),
                segment_end=end,
                mass=float(LINK_MASSES[i]),
            )
        )
    return tuple(shapes)


def link_inertia(shape: LinkShape) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """(mass [kg], centre of mass (3,) [m], inertia about the CoM (3, 3) [kg m^2]) in the link frame.

    Housing and segment are solid cylinders of the link radius; the mass is split by volume.
    """
    parts: list[tuple[float, NDArray[np.float64], NDArray[np.float64]]] = []  # (volume-ish, centre, unit inertia)
    z = np.array([0.0, 0.0, 1.0])
    h_len = 2.0 * shape.housing_half_length
    parts.append((h_len, np.zeros(3), cylinder_inertia(1.0, shape.radius, h_len, z)))
    if shape.has_segment:
        length = shape.segment_length
        axis = shape.segment_end / length
        parts.append((length, shape.segment_end / 2.0, cylinder_inertia(1.0, shape.radius, length, axis)))
    total = sum(p[0] for p in parts)
    masses = [shape.mass * p[0] / total for p in parts]
    com = sum(m * p[1] for m, p in zip(masses, parts, strict=True)) / shape.mass
    inertia = np.zeros((3, 3))
    for m, (_, centre, unit_inertia) in zip(masses, parts, strict=True):
        r = centre - com
        inertia += m * unit_inertia + m * (r @ r * np.eye(3) - np.outer(r, r))
    return shape.mass, com, inertia


# ------------------------------------------------------------------------------------------ the base
def base_inertial() -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """(mass [kg], CoM (3,) [m], (3,) principal inertia [kg m^2]) of the base box in the base frame."""
    b = BASE
    com = np.array([0.0, 0.0, b.clearance + b.height / 2.0])
    diag = b.mass / 12.0 * np.array([b.width**2 + b.height**2, b.length**2 + b.height**2, b.length**2 + b.width**2])
    return b.mass, com, diag


def mount_transform() -> NDArray[np.float64]:
    """(4, 4) base frame -> arm MDH frame {0}."""
    c, s = math.cos(ARM_MOUNT_YAW), math.sin(ARM_MOUNT_YAW)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    out[:3, 3] = ARM_MOUNT_POS
    return out


def base_inertias() -> NDArray[np.float64]:
    """(3,) what the base actuators move, in (x, y, yaw) order: the moving mass [kg] (base + arm) twice and the
    yaw inertia [kg m^2] about the base z axis, with the arm at ``ARM_HOME``."""
    mass, _, base_diag = base_inertial()
    moving_mass = mass + float(np.sum(LINK_MASSES))
    yaw_inertia = float(base_diag[2])
    mount = mount_transform()
    link_poses = [mount] + [mount @ f for f in fk_mdh_batch(ARM_HOME)[:-1]]  # base -> link i, i = 0..6
    for shape, pose in zip(link_shapes(), link_poses, strict=True):
        m, com, inertia = link_inertia(shape)
        rot = pose[:3, :3]
        com_b = rot @ com + pose[:3, 3]
        yaw_inertia += float((rot @ inertia @ rot.T)[2, 2] + m * (com_b[0] ** 2 + com_b[1] ** 2))
    return np.array([moving_mass, moving_mass, yaw_inertia])


# ------------------------------------------------------------------------------------ the description
@dataclass(frozen=True)
class Shape:
    """A solid of a link, in the link's frame: a ``box`` (``size`` (3,) full edge lengths [m], centred at
    ``pose``), a ``cylinder`` (``radius``, ``half_length`` [m] along ``pose``'s z) or a ``capsule`` (``radius``
    [m] around the segment ``fromto`` (6,) [m]). ``material``: "base", "arm" or "joint"."""

    name: str
    kind: str
    material: str
    pose: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))  # (4, 4); for a capsule: derived
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    half_length: float = 0.0
    fromto: tuple[float, ...] = ()


@dataclass(frozen=True)
class Inertial:
    """Mass [kg], centre of mass ``com`` (3,) [m] and inertia about it (3, 3) [kg m^2], in the link frame."""

    mass: float
    com: NDArray[np.float64]
    inertia: NDArray[np.float64]


@dataclass(frozen=True)
class Link:
    """A rigid body: its inertial (None: massless) and its shapes (visual and collision alike)."""

    name: str
    inertial: Inertial | None = None
    shapes: tuple[Shape, ...] = ()


@dataclass(frozen=True)
class Joint:
    """A joint from ``parent`` to ``child`` placed at ``origin`` (4, 4) in the parent; ``kind`` is "prismatic",
    "continuous", "revolute" or "fixed"; it moves along/about ``axis`` (3,) of its frame. Position limits
    ``lower``/``upper`` (None: unbounded), ``velocity`` and ``effort`` limits, the rotor ``armature``."""

    name: str
    kind: str
    parent: str
    child: str
    origin: NDArray[np.float64]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float | None = None
    upper: float | None = None
    velocity: float = 0.0
    effort: float = 0.0
    armature: float = 0.0


@dataclass(frozen=True)
class RobotDescription:
    """The robot as a tree: ``links`` and ``joints`` (parents before children), rooted at ``root``."""

    name: str
    root: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]

    def link(self, name: str) -> Link:
        """The link called ``name``; KeyError naming the ones there are."""
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"no link {name!r}; links: {', '.join(k.name for k in self.links)}")

    def child_joints(self, link: str) -> tuple[Joint, ...]:
        """The joints whose parent is ``link``, in order."""
        return tuple(j for j in self.joints if j.parent == link)

    def subtree(self, root: str) -> RobotDescription:
        """The part of the robot from link ``root`` down (e.g. ``link0``: the arm alone)."""
        keep, joints = {root}, []
        for j in self.joints:
            if j.parent in keep:
                keep.add(j.child)
                joints.append(j)
        return RobotDescription(self.name, root, tuple(k for k in self.links if k.name in keep), tuple(joints))


def _translation(xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, 3] = xyz
    return out


def _arm_link(shape: LinkShape) -> Link:
    mass, com, inertia = link_inertia(shape)
    shapes = [Shape(f"{shape.name}_housing", "cylinder", "joint", radius=shape.radius,
                    half_length=shape.housing_half_length)]
    if shape.has_segment:
        shapes.append(Shape(f"{shape.name}_segment", "capsule", "arm", radius=shape.radius,
                            fromto=(0.0, 0.0, 0.0, *(float(v) for v in shape.segment_end))))
    return Link(shape.name, Inertial(mass, com, inertia), tuple(shapes))


@functools.cache
def robot_description() -> RobotDescription:
    """The mobile manipulator (the module docstring), from :mod:`rrtcore.arm.constants`."""
    b, n = BASE, NAMES
    mass, com, diag = base_inertial()
    base = Link(n.base_urdf_link, Inertial(mass, com, np.diag(diag)),
                (Shape(n.base_geom, "box", "base", pose=_translation(com), size=(b.length, b.width, b.height)),))
    force = base_inertias() * ACTUATOR_ACCEL_FACTOR * BASE_ACCEL_LIMITS  # [N, N, N m] the motors' peak
    eye = np.eye(4)
    links = [Link(n.urdf_root_link), Link(f"{n.base_x}_link"), Link(f"{n.base_y}_link"), base]
    joints = [
        Joint(n.base_x, "prismatic", n.urdf_root_link, f"{n.base_x}_link", eye, (1.0, 0.0, 0.0),
              velocity=float(BASE_VELOCITY_LIMITS[0]), effort=float(force[0])),
        Joint(n.base_y, "prismatic", f"{n.base_x}_link", f"{n.base_y}_link", eye, (0.0, 1.0, 0.0),
              velocity=float(BASE_VELOCITY_LIMITS[1]), effort=float(force[1])),
        Joint(n.base_yaw, "continuous", f"{n.base_y}_link", n.base_urdf_link, eye, (0.0, 0.0, 1.0),
              velocity=float(BASE_VELOCITY_LIMITS[2]), effort=float(force[2])),
        Joint("arm_mount", "fixed", n.base_urdf_link, n.arm_links[0], mount_transform()),
    ]
    placements = joint_placements()
    for shape in link_shapes():
        links.append(_arm_link(shape))
        if shape.index > 0:
            j = shape.index - 1
            joints.append(Joint(n.arm_joints[j], "revolute", n.arm_links[j], shape.name, placements[j],
                                lower=float(ARM_LOWER_LIMITS[j]), upper=float(ARM_UPPER_LIMITS[j]),
                                velocity=float(ARM_VELOCITY_LIMITS[j]), effort=float(ARM_EFFORT_LIMITS[j]),
                                armature=float(ARM_ARMATURE[j])))
    links.append(Link(n.ee_link))
    joints.append(Joint(f"{n.ee_link}_joint", "fixed", n.arm_links[-1], n.ee_link, np.asarray(TOOL_TRANSFORM)))
    assert len(joints) == 4 + ARM_DOF + 1
    return RobotDescription("sapling", n.urdf_root_link, tuple(links), tuple(joints))
