"""The arm task's obstacles as real MuJoCo bodies: :func:`add_task_obstacles` puts one mocap body per obstacle of
an arm scene into a world's spec, parked out of the way; :func:`place_task_obstacles` moves them to where the
scene puts them for the arm's current pose (an arm scene is in the arm's frame {0}, so they go where the
robot stands when the task starts).

Their geoms are world geoms (group ``WORLD_GEOM_GROUP``, default contype/conaffinity): an arm link touching one
is a contact :meth:`sim.simulation.Simulation.contacts` reports and the sim counts, and the lidar sees them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from rrtcore.arm.description import mount_transform
from rrtcore.arm.obstacles import BoxObstacle, Obstacle, SphereObstacle, wireframe_segments

from ..robot.constants import WORLD_GEOM_GROUP

__all__ = ["PARKED_POS", "TASK_OBSTACLE_BODY", "add_task_obstacles", "place_task_obstacles", "task_frame"]

TASK_OBSTACLE_BODY = "task_obstacle_{}"
"""Name of the mocap body of obstacle i (its geom is ``task_<kind>_<i>``)."""
PARKED_POS = (0.0, 0.0, 50.0)
"""[m] where the obstacles wait until the task starts: high above the world, touching nothing."""
_RGBA = (0.95, 0.45, 0.1, 0.9)


def add_task_obstacles(spec: mujoco.MjSpec, obstacles: Sequence[Obstacle]) -> None:
    """Add one parked mocap body per obstacle (box, sphere or upright cylinder) to ``spec``'s world body."""
    for i, ob in enumerate(obstacles):
        body = spec.worldbody.add_body(name=TASK_OBSTACLE_BODY.format(i), mocap=True, pos=list(PARKED_POS))
        if isinstance(ob, BoxObstacle):
            kind, size = mujoco.mjtGeom.mjGEOM_BOX, [s / 2.0 for s in ob.size]
        elif isinstance(ob, SphereObstacle):
            kind, size = mujoco.mjtGeom.mjGEOM_SPHERE, [ob.radius, 0.0, 0.0]
        else:
            kind, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [ob.radius, ob.height / 2.0, 0.0]
        body.add_geom(name=f"task_{ob.kind}_{i}", type=kind, size=size, group=WORLD_GEOM_GROUP, rgba=list(_RGBA))


def task_frame(base_pose: tuple[float, float, float]) -> NDArray[np.float64]:
    """(4, 4) the arm's frame {0} in the world for a base at (x [m], y [m], yaw [rad])."""
    x, y, yaw = base_pose
    c, s = math.cos(yaw), math.sin(yaw)
    world_base = np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    return world_base @ mount_transform()


def place_task_obstacles(model: mujoco.MjModel, data: mujoco.MjData, obstacles: Sequence[Obstacle],
                         base_pose: tuple[float, float, float]) -> NDArray[np.float64]:
    """Move the bodies of :func:`add_task_obstacles` to the scene's poses for a base at ``base_pose`` and update
    the derived quantities (``mj_forward``). Returns (n, 2, 3) [m] their wireframe edges in the world frame,
    for drawing. Raises ValueError when the model has no such bodies."""
    frame = task_frame(base_pose)
    yaw = math.atan2(frame[1, 0], frame[0, 0])
    quat = [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]
    for i, ob in enumerate(obstacles):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TASK_OBSTACLE_BODY.format(i))
        if body < 0 or model.body_mocapid[body] < 0:
            raise ValueError(f"the model has no mocap body {TASK_OBSTACLE_BODY.format(i)!r}: build it with "
                             "add_task_obstacles")
        mocap = int(model.body_mocapid[body])
        data.mocap_pos[mocap] = frame[:3, :3] @ np.asarray(ob.center, dtype=float) + frame[:3, 3]
        data.mocap_quat[mocap] = quat
    mujoco.mj_forward(model, data)
    segments = wireframe_segments(obstacles)  # (n, 2, 3) in frame {0}
    return segments @ frame[:3, :3].T + frame[:3, 3]
