"""The arm's links (geometry and inertia, from :mod:`rrtcore.arm.constants`) and its Pinocchio model.

Each arm body ``link{i}`` *is* MDH frame {i}: its joint turns about that frame's z axis, and its pose in the
parent is the MDH transform at ``q = 0`` (:func:`rrtcore.arm.mdh.joint_placements`), so ``q`` adds to the theta
offsets exactly as in the table. A link is its joint housing (a cylinder along z at the origin) plus its
segment (a capsule, in MuJoCo and FCL, from the origin to the next frame's origin). The MuJoCo model in
:mod:`sim.robot.model` and the collision model (:mod:`rrtcore.arm.collision`) use these shapes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .constants import (
    ARM_ARMATURE,
    ARM_DOF,
    ARM_EFFORT_LIMITS,
    ARM_LOWER_LIMITS,
    ARM_UPPER_LIMITS,
    ARM_VELOCITY_LIMITS,
    HOUSING_HALF_LENGTHS,
    LINK_MASSES,
    LINK_RADII,
    NAMES,
    TOOL_TRANSFORM,
)
from .mdh import joint_placements

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = ["LinkShape", "build_pinocchio_model", "cylinder_inertia", "link_inertia", "link_shapes"]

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


# -------------------------------------------------------------------------------------------- Pinocchio
def build_pinocchio_model() -> tuple[pin.Model, int]:
    """The arm alone as a Pinocchio model, frame {0} = the universe (z up, gravity -9.81 m/s^2 along z).

    Six ``JointModelRZ`` joints placed by the MDH transforms at q = 0, so q (6,) is the same joint vector as
    in MuJoCo and :func:`rrtcore.arm.mdh.fk_mdh`. Bodies ``link1..link6`` carry the inertias of :func:`link_inertia`;
    joint limits (position, velocity, effort) come from :mod:`rrtcore.arm.constants`. Returns (model, frame id of
    ``NAMES.ee_link``, the tool frame).
    """
    import pinocchio as pin

    model = pin.Model()
    model.name = "sapling_arm"
    placements = joint_placements()
    shapes = link_shapes()
    prev_frame = model.addBodyFrame(NAMES.arm_links[0], 0, pin.SE3.Identity(), 0)
    parent = 0
    for j in range(ARM_DOF):
        one = np.ones(1)
        joint_id = model.addJoint(
            parent,
            pin.JointModelRZ(),
            pin.SE3(placements[j, :3, :3], placements[j, :3, 3]),
            NAMES.arm_joints[j],
            one * ARM_EFFORT_LIMITS[j],
            one * ARM_VELOCITY_LIMITS[j],
            one * ARM_LOWER_LIMITS[j],
            one * ARM_UPPER_LIMITS[j],
        )
        mass, com, inertia = link_inertia(shapes[j + 1])
        model.appendBodyToJoint(joint_id, pin.Inertia(mass, com, inertia), pin.SE3.Identity())
        joint_frame = model.addJointFrame(joint_id, prev_frame)
        prev_frame = model.addBodyFrame(NAMES.arm_links[j + 1], joint_id, pin.SE3.Identity(), joint_frame)
        model.armature[model.joints[joint_id].idx_v] = ARM_ARMATURE[j]
        parent = joint_id
    # pin 4.1 fills lowerVelocityLimit with +max_velocity from this overload (its URDF parser does the same);
    # store the physical lower bound.
    model.lowerVelocityLimit = -model.upperVelocityLimit
    tool = np.asarray(TOOL_TRANSFORM)
    ee = model.addFrame(
        pin.Frame(NAMES.ee_link, parent, prev_frame, pin.SE3(tool[:3, :3], tool[:3, 3]), pin.FrameType.OP_FRAME)
    )
    return model, ee
