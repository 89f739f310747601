"""The shared map of a fleet leaves the robots out: a return near another robot is not a wall."""

import math

import numpy as np

from services.bus import messages as m
from services.mapper_service import MapperService


def test_returns_from_another_robot_are_left_out_and_the_rest_kept():
    service = MapperService(None, None, 2.0)  # type: ignore[arg-type]  # without_robots needs neither
    n = 8
    angles = -math.pi + 2 * math.pi / n * np.arange(n)
    ranges = np.full(n, 3.0, dtype=np.float32)
    ranges[4] = 1.0  # angle 0: the other robot, 1 m ahead
    msg = m.LaserScan(angle_min=-math.pi, angle_increment=2 * math.pi / n, sensor_x=0.0, sensor_y=0.0,
                      sensor_yaw=0.0, ranges=ranges)
    service.on_odom("robot0", m.Odometry(x=0.0, y=0.0))
    assert np.array_equal(service.without_robots(msg, angles), ranges)  # a robot alone: nothing to leave out
    service.on_odom("robot1", m.Odometry(x=1.2, y=0.0))
    out = service.without_robots(msg, angles)
    assert out[4] == -np.inf and np.all(out[np.arange(n) != 4] == 3.0)
    assert service.robot_returns == 1
