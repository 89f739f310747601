"""The robot in MuJoCo: its model (:mod:`~.model`, built from the physical description in
:mod:`rrtcore.arm.constants`), MuJoCo's own constants (:mod:`~.constants`: servo gains, geom groups, timestep)
and the 2D lidar (:mod:`~.lidar`, ``python -m sim.robot.bench_lidar``)."""

from . import constants
from .lidar import Lidar, LidarError
from .model import (
    BaseGains,
    RobotIndices,
    base_actuator_gains,
    base_twist_to_ctrl,
    export_urdf,
    robot_actuators_xml,
    robot_body_xml,
    robot_mjcf,
    robot_spec,
    robot_urdf,
)

__all__ = [
    "BaseGains",
    "Lidar",
    "LidarError",
    "RobotIndices",
    "base_actuator_gains",
    "base_twist_to_ctrl",
    "constants",
    "export_urdf",
    "robot_actuators_xml",
    "robot_body_xml",
    "robot_mjcf",
    "robot_spec",
    "robot_urdf",
]
