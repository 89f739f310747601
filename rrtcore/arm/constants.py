"""The robot's physical facts in one place: the RobotAnno v6 MDH table, limits, link and base geometry, names.

The arm planner (this package), the Pinocchio model and the URDF are built from these values, and so is the
MuJoCo model in ``sim`` (which adds only its own servo gains, geom groups and timestep,
:mod:`rrtcore.arm.constants`): a change here changes every model together. Arrays are read-only numpy
arrays; units are in the comments.

Kinematics (Craig's modified DH, from the course report, ``shared/docs/seed-summary.md`` section 4.2)::

    T(i-1, i) = RotX(alpha_i) TransX(a_i) RotZ(theta_i) TransZ(d_i),   theta_i = q_i + theta_offset_i

so ``q = 0`` is the MDH zero pose: upper arm vertical, forearm and tool pointing along +x of frame {0}.
Frame {6} is the flange; the tool frame is frame {6} itself (``TOOL_TRANSFORM`` is the identity).

Limits are *assumed* values for a 6R desktop arm of this size: the report gives none and no RobotAnno
datasheet was available. Signs at ``q = 0``: ``q2 > 0`` leans the upper arm back (-x), ``q3 > 0`` raises the
forearm (``q3 = +pi/2`` stretches the arm straight up, ``q3 = -pi/2`` would fold it onto the upper arm, hence
the asymmetric range), ``q5 = 0`` is a straight wrist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ACTUATOR_ACCEL_FACTOR",
    "ARM_ACCEL_LIMITS",
    "ARM_ARMATURE",
    "ARM_DOF",
    "ARM_EFFORT_LIMITS",
    "ARM_HOME",
    "ARM_LOWER_LIMITS",
    "ARM_MOUNT_POS",
    "ARM_MOUNT_YAW",
    "ARM_STOW",
    "ARM_UPPER_LIMITS",
    "ARM_VELOCITY_LIMITS",
    "BASE",
    "BASE_ACCEL_LIMITS",
    "BASE_VELOCITY_LIMITS",
    "HOUSING_HALF_LENGTHS",
    "LINK_MASSES",
    "LINK_RADII",
    "MDH_TABLE",
    "NAMES",
    "TOOL_TRANSFORM",
    "BaseGeometry",
    "MDHRow",
    "RobotNames",
    "read_only",
]


def read_only(values: object) -> NDArray[np.float64]:
    """A read-only float64 copy of ``values`` (how every array constant here is made)."""
    arr = np.array(values, dtype=np.float64)
    arr.setflags(write=False)
    return arr


# ----------------------------------------------------------------------------------------------- kinematics
@dataclass(frozen=True)
class MDHRow:
    """One row of the modified DH table: T(i-1, i) = RotX(alpha) TransX(a) RotZ(q + theta_offset) TransZ(d)."""

    alpha: float  # [rad] twist about x_{i-1}
    a: float  # [m] length along x_{i-1}
    theta_offset: float  # [rad] added to the joint variable q_i
    d: float  # [m] offset along z_i


MDH_TABLE: tuple[MDHRow, ...] = (
    MDHRow(alpha=0.0, a=0.0, theta_offset=0.0, d=0.284),
    MDHRow(alpha=math.pi / 2, a=0.0, theta_offset=math.pi / 2, d=0.0),
    MDHRow(alpha=0.0, a=0.225, theta_offset=0.0, d=0.0),
    MDHRow(alpha=math.pi / 2, a=0.0, theta_offset=math.pi, d=0.2289),
    MDHRow(alpha=math.pi / 2, a=0.0, theta_offset=math.pi, d=0.0),
    MDHRow(alpha=math.pi / 2, a=0.0, theta_offset=0.0, d=0.055),
)
"""The RobotAnno v6 table, rows i = 1..6, exactly as in the report."""

ARM_DOF = len(MDH_TABLE)

TOOL_TRANSFORM = read_only(np.eye(4))
"""(4, 4) flange (MDH frame 6) -> tool frame. Identity: the tool frame is frame 6 (no tool is mounted)."""

ARM_HOME = read_only(np.zeros(ARM_DOF))
"""(6,) [rad] the home configuration: the MDH zero pose (inside every limit)."""

ARM_STOW = read_only([0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0])
"""(6,) [rad] the arm folded upright while the base drives: every link stays over the base footprint
(at the MDH zero pose the forearm reaches 0.13 m past the base's front and hits walls on turns)."""

# ---------------------------------------------------------------------------------------------- arm limits
ARM_LOWER_LIMITS = read_only(np.deg2rad([-170.0, -90.0, -80.0, -170.0, -120.0, -180.0]))
"""(6,) [rad] lower joint position limits."""
ARM_UPPER_LIMITS = read_only(np.deg2rad([170.0, 90.0, 160.0, 170.0, 120.0, 180.0]))
"""(6,) [rad] upper joint position limits."""
ARM_VELOCITY_LIMITS = read_only([2.0, 2.0, 2.5, 3.0, 3.0, 4.0])
"""(6,) [rad/s] joint speed limits (about 115-230 deg/s, typical of desktop servo arms)."""
ARM_ACCEL_LIMITS = read_only([6.0, 6.0, 8.0, 10.0, 10.0, 12.0])
"""(6,) [rad/s^2] joint acceleration limits, for time parametrisation (TOPPRA)."""
ARM_EFFORT_LIMITS = read_only([30.0, 40.0, 20.0, 8.0, 8.0, 4.0])
"""(6,) [N m] actuator torque limits (the MuJoCo ``forcerange``); the worst static gravity load is about
8 N m at joint 2 with the arm stretched horizontally."""

# ----------------------------------------------------------------------------------------- arm dynamics
ARM_ARMATURE = read_only([0.05, 0.05, 0.03, 0.01, 0.01, 0.005])
"""(6,) [kg m^2] reflected rotor inertia of the geared joint motors (keeps the wrist servos stable)."""

# --------------------------------------------------------------------------------------- arm link geometry
LINK_RADII = read_only([0.05, 0.045, 0.04, 0.035, 0.03, 0.03, 0.025])
"""(7,) [m] capsule/cylinder radius of links 0..6 (link 0 is the fixed pedestal and column up to frame 1).
Sized from the MDH lengths: about 1/5 of the 0.225-0.284 m links, tapering to the wrist."""
HOUSING_HALF_LENGTHS = read_only([0.01, 0.045, 0.045, 0.04, 0.03, 0.03, 0.008])
"""(7,) [m] half-length of the joint housing cylinder at each frame origin, along that frame's z axis
(link 0: the mounting flange; link 6: the tool flange disc)."""
LINK_MASSES = read_only([1.5, 1.0, 1.2, 0.8, 0.5, 0.3, 0.1])
"""(7,) [kg] mass of links 0..6 (arm total 5.4 kg). Each link is modelled as its housing cylinder plus a
solid cylinder from its frame origin to the next frame origin, mass split by volume."""

# ------------------------------------------------------------------------------------------------- base
@dataclass(frozen=True)
class BaseGeometry:
    """The holonomic base: a box on the floor. The base frame is at the floor, at the box centre, x forward."""

    length: float = 0.5  # [m] along x
    width: float = 0.4  # [m] along y
    height: float = 0.28  # [m] box height
    clearance: float = 0.02  # [m] box bottom above the floor (wheels are not modelled)
    mass: float = 20.0  # [kg] base with battery

    @property
    def deck_height(self) -> float:
        """[m] height of the top of the box above the floor (where the arm stands)."""
        return self.clearance + self.height


BASE = BaseGeometry()

BASE_VELOCITY_LIMITS = read_only([0.5, 0.5, 1.5])
"""(3,) limits on (vx [m/s], vy [m/s], wz [rad/s]), in the base frame."""
BASE_ACCEL_LIMITS = read_only([1.0, 1.0, 2.0])
"""(3,) limits on (ax [m/s^2], ay [m/s^2], alpha_z [rad/s^2]) for the base controller / planners."""
ACTUATOR_ACCEL_FACTOR = 3.0
"""The base actuators' force/torque limit allows this multiple of ``BASE_ACCEL_LIMITS`` (motor peak)."""

ARM_MOUNT_POS = read_only([0.10, 0.0, BASE.deck_height])
"""(3,) [m] origin of MDH frame {0} in the base frame: on the deck, 0.1 m ahead of the centre."""
ARM_MOUNT_YAW = 0.0
"""[rad] rotation of frame {0} about the base z axis (0: the arm's x0 points forward; z0 is up)."""

# ------------------------------------------------------------------------------------------------ names
@dataclass(frozen=True)
class RobotNames:
    """Every name the models use. MuJoCo names are unique per object type; Pinocchio/URDF use the same link
    and joint names. ``ee_site`` (MuJoCo site) and ``ee_link`` (Pinocchio frame, URDF link) are the tool frame.
    """

    base_body: str = "base"  # MuJoCo body carrying the base joints and the box; frame at the floor
    base_urdf_link: str = "base_link"  # the same body in the URDF
    urdf_root_link: str = "odom"  # the URDF's fixed root (the world/odometry frame)
    base_x: str = "base_x"  # slide along world x [m]
    base_y: str = "base_y"  # slide along world y [m]
    base_yaw: str = "base_yaw"  # hinge about world z [rad]
    base_x_actuator: str = "base_x_vel"  # velocity actuator, ctrl in [m/s] (world frame)
    base_y_actuator: str = "base_y_vel"
    base_yaw_actuator: str = "base_yaw_vel"  # ctrl in [rad/s]
    base_geom: str = "base_box"
    base_site: str = "base_site"  # base frame at the floor
    lidar_site: str = "lidar_site"
    ee_site: str = "ee_site"
    ee_link: str = "ee_link"
    arm_links: tuple[str, ...] = ("link0", "link1", "link2", "link3", "link4", "link5", "link6")
    arm_joints: tuple[str, ...] = ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6")
    arm_actuators: tuple[str, ...] = (
        "joint1_pos",
        "joint2_pos",
        "joint3_pos",
        "joint4_pos",
        "joint5_pos",
        "joint6_pos",
    )

    @property
    def base_joints(self) -> tuple[str, str, str]:
        """The three base joints, in qpos order (x, y, yaw)."""
        return (self.base_x, self.base_y, self.base_yaw)

    @property
    def base_actuators(self) -> tuple[str, str, str]:
        """The three base velocity actuators, in ctrl order (vx, vy, wz)."""
        return (self.base_x_actuator, self.base_y_actuator, self.base_yaw_actuator)

    def all_names(self) -> dict[str, tuple[str, ...]]:
        """Every field as a tuple of names, keyed by field name."""
        out: dict[str, tuple[str, ...]] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = value if isinstance(value, tuple) else (value,)
        return out


NAMES = RobotNames()


def _check() -> None:
    """Fail at import if the tables disagree in length or a limit is inverted."""
    for name, arr, n in (
        ("ARM_LOWER_LIMITS", ARM_LOWER_LIMITS, ARM_DOF),
        ("ARM_UPPER_LIMITS", ARM_UPPER_LIMITS, ARM_DOF),
        ("ARM_VELOCITY_LIMITS", ARM_VELOCITY_LIMITS, ARM_DOF),
        ("ARM_ACCEL_LIMITS", ARM_ACCEL_LIMITS, ARM_DOF),
        ("ARM_EFFORT_LIMITS", ARM_EFFORT_LIMITS, ARM_DOF),
        ("ARM_ARMATURE", ARM_ARMATURE, ARM_DOF),
        ("LINK_RADII", LINK_RADII, ARM_DOF + 1),
        ("HOUSING_HALF_LENGTHS", HOUSING_HALF_LENGTHS, ARM_DOF + 1),
        ("LINK_MASSES", LINK_MASSES, ARM_DOF + 1),
    ):
        if arr.shape != (n,):
            raise ValueError(f"{name} has shape {arr.shape}; expected ({n},)")
    if not np.all(ARM_LOWER_LIMITS < ARM_UPPER_LIMITS):
        raise ValueError("ARM_LOWER_LIMITS must be below ARM_UPPER_LIMITS for every joint")
    if not np.all((ARM_LOWER_LIMITS <= ARM_HOME) & (ARM_HOME <= ARM_UPPER_LIMITS)):
        raise ValueError("ARM_HOME is outside the joint limits")


_check()
