"""sim: the MuJoCo side of Sapling: the mobile manipulator's model (built with MjSpec from the robot's one
description, :mod:`rrtcore.arm.description`), worlds, lidar, mapping, control and the stepping loop. No Zenoh or
Rerun imports here.

Quick start::

    from sim import RobotIndices, robot_spec
    from sim.worlds import resolve_world, world_spec

    model = robot_spec().compile()  # the robot on a floor (mujoco.MjSpec -> MjModel)
    idx = RobotIndices.from_model(model)
    house = world_spec(resolve_world("default")).compile()  # a world with the robot

Importing ``sim`` needs neither a GL context nor Pinocchio (``build_pinocchio_model`` imports it on use).
"""

from rrtcore.arm.mdh import MDHKinematics, fk_mdh, fk_mdh_batch, joint_placements, mdh_transform
from rrtcore.moved import install as _install_moved

from .moved import MOVED as _MOVED
from .robot import constants as robot_constants
from .robot.constants import MDH_TABLE, NAMES, MDHRow, RobotNames
from .robot.model import (
    BaseGains,
    LinkShape,
    RobotIndices,
    base_actuator_gains,
    base_twist_to_ctrl,
    build_pinocchio_model,
    export_urdf,
    link_inertia,
    link_shapes,
    robot_actuators_xml,
    robot_body_xml,
    robot_mjcf,
    robot_spec,
    robot_urdf,
)

__all__ = [
    "MDH_TABLE",
    "NAMES",
    "BaseGains",
    "LinkShape",
    "MDHKinematics",
    "MDHRow",
    "RobotIndices",
    "RobotNames",
    "base_actuator_gains",
    "base_twist_to_ctrl",
    "build_pinocchio_model",
    "export_urdf",
    "fk_mdh",
    "fk_mdh_batch",
    "joint_placements",
    "link_inertia",
    "link_shapes",
    "mdh_transform",
    "robot_actuators_xml",
    "robot_body_xml",
    "robot_constants",
    "robot_mjcf",
    "robot_spec",
    "robot_urdf",
]

_install_moved(_MOVED)
