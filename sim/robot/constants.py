"""The robot's constants for MuJoCo: servo gains, geom groups and the timestep they were tuned with.

The physical facts (the MDH table, limits, link and base geometry, names) live in :mod:`rrtcore.arm.constants`,
where the arm planner reads them; they are re-exported here so that ``sim`` code finds every robot constant in
one module.
"""

from __future__ import annotations

from rrtcore.arm.constants import (  # the physical facts, one place (re-exported)
    ACTUATOR_ACCEL_FACTOR,
    ARM_ACCEL_LIMITS,
    ARM_ARMATURE,
    ARM_DOF,
    ARM_EFFORT_LIMITS,
    ARM_HOME,
    ARM_LOWER_LIMITS,
    ARM_MOUNT_POS,
    ARM_MOUNT_YAW,
    ARM_STOW,
    ARM_UPPER_LIMITS,
    ARM_VELOCITY_LIMITS,
    BASE,
    BASE_ACCEL_LIMITS,
    BASE_VELOCITY_LIMITS,
    HOUSING_HALF_LENGTHS,
    LINK_MASSES,
    LINK_RADII,
    MDH_TABLE,
    NAMES,
    TOOL_TRANSFORM,
    BaseGeometry,
    MDHRow,
    RobotNames,
    read_only,
)

__all__ = [
    "ACTUATOR_ACCEL_FACTOR",
    "ARM_ACCEL_LIMITS",
    "ARM_ARMATURE",
    "ARM_DAMPING",
    "ARM_DOF",
    "ARM_EFFORT_LIMITS",
    "ARM_HOME",
    "ARM_KP",
    "ARM_KV",
    "ARM_LOWER_LIMITS",
    "ARM_MOUNT_POS",
    "ARM_MOUNT_YAW",
    "ARM_STOW",
    "ARM_UPPER_LIMITS",
    "ARM_VELOCITY_LIMITS",
    "BASE",
    "BASE_ACCEL_LIMITS",
    "BASE_TIME_CONSTANT",
    "BASE_VELOCITY_LIMITS",
    "HOUSING_HALF_LENGTHS",
    "LIDAR_MAX_RANGE",
    "LIDAR_MIN_RANGE",
    "LIDAR_MOUNT_POS",
    "LINK_MASSES",
    "LINK_RADII",
    "MDH_TABLE",
    "NAMES",
    "ROBOT_CONAFFINITY",
    "ROBOT_CONTYPE",
    "ROBOT_GEOM_GROUP",
    "TOOL_TRANSFORM",
    "TUNED_INTEGRATOR",
    "TUNED_TIMESTEP",
    "WORLD_GEOM_GROUP",
    "BaseGeometry",
    "MDHRow",
    "RobotNames",
]


# ------------------------------------------------------------------------------------- arm servo (MuJoCo)
ARM_DAMPING = read_only([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
"""(6,) [N m s/rad] passive joint damping (the servo's ``ARM_KV`` provides the damping)."""
ARM_KP = read_only([2000.0, 2000.0, 1000.0, 200.0, 200.0, 50.0])
"""(6,) [N m/rad] position-servo stiffness. Chosen so the static gravity sag stays below 4 mrad (measured
worst case over the joint box: joint 2 carries 7.4 N m -> 3.7 mrad) while the natural frequency sqrt(kp / I)
stays within 75-195 rad/s over the workspace (omega * dt < 0.4 at ``TUNED_TIMESTEP``)."""
ARM_KV = read_only([50.0, 50.0, 25.0, 3.0, 3.0, 1.0])
"""(6,) [N m s/rad] position-servo damping: critical (2 sqrt(kp I)) for the stretched arm, damping ratio
1.0-2.4 as the arm folds (no overshoot)."""

# ------------------------------------------------------------------------------------- base (MuJoCo)
BASE_TIME_CONSTANT = 0.02
"""[s] time constant of the base velocity actuators: kv = (moving mass or yaw inertia) / this."""
LIDAR_MOUNT_POS = read_only([0.20, 0.0, BASE.deck_height + 0.03])
"""(3,) [m] the 2D lidar's origin in the base frame (front of the deck, scanning in the base x-y plane)."""
LIDAR_MAX_RANGE = 8.0
"""[m] the lidar's farthest return: a scan reports +inf beyond (REP 117), and the mapper clears a no-return
beam's cells out to this range (the scan on the bus carries no range limits: this is the one place)."""
LIDAR_MIN_RANGE = 0.05
"""[m] the lidar's closest return: nearer hits report -inf."""

# ----------------------------------------------------------------------------------------------- groups
ROBOT_GEOM_GROUP = 1
"""MuJoCo geom group of every robot geom (a lidar excludes this group; the world uses group 0)."""
WORLD_GEOM_GROUP = 0
"""MuJoCo geom group of world geoms (floor, walls, obstacles)."""
ROBOT_CONTYPE = 2
"""Robot geoms' ``contype``: with ``ROBOT_CONAFFINITY`` the robot collides with the world (contype 1,
conaffinity 1, MuJoCo's default) but not with itself (self-collision is the arm planner's job)."""
ROBOT_CONAFFINITY = 1

TUNED_TIMESTEP = 0.002
"""[s] the MuJoCo timestep the gains were tuned with."""
TUNED_INTEGRATOR = "implicitfast"
"""The MuJoCo integrator the gains were tuned with (implicit in the actuators' velocity terms)."""


def _check() -> None:
    """Fail at import if a gain table has the wrong length."""
    for name, arr in (("ARM_KP", ARM_KP), ("ARM_KV", ARM_KV), ("ARM_DAMPING", ARM_DAMPING)):
        if arr.shape != (ARM_DOF,):
            raise ValueError(f"{name} has shape {arr.shape}; expected ({ARM_DOF},)")


_check()
