"""The arm task's obstacles as MuJoCo bodies (sim.worlds.task_obstacles): parked they touch nothing, placed they
sit where the arm scene puts them for the arm as it stands, and the arm touching one is a reported contact."""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore.arm.obstacles import SphereObstacle, wireframe_segments
from rrtcore.arm.scene import resolve_arm_scene
from sim.simulation import Simulation
from sim.worlds import resolve_world, world_spec
from sim.worlds.task_obstacles import add_task_obstacles, place_task_obstacles, task_frame


def _sim(obstacles: tuple, start: tuple[float, float, float]) -> Simulation:
    spec = world_spec(resolve_world("house_small"))
    add_task_obstacles(spec, obstacles)
    return Simulation(spec, start)


@pytest.mark.parametrize("yaw", [0.0, 1.2])
def test_placed_obstacles_sit_where_the_scene_puts_them_for_the_arm(yaw: float) -> None:
    scene = resolve_arm_scene("cluttered")  # a box, a cylinder, a sphere, another box
    x, y, _ = resolve_world("house_small").start
    sim = _sim(scene.obstacles, (x, y, yaw))
    assert sim.contacts() == []  # parked high above the world: they touch nothing
    edges = place_task_obstacles(sim.model, sim.data, scene.obstacles, sim.base_pose())
    frame = task_frame(sim.base_pose())
    for i, ob in enumerate(scene.obstacles):
        body = sim.model.body(f"task_obstacle_{i}").id
        expected = frame[:3, :3] @ np.asarray(ob.center) + frame[:3, 3]
        assert np.allclose(sim.data.xpos[body], expected, atol=1e-9)
    assert np.allclose(edges, wireframe_segments(scene.obstacles) @ frame[:3, :3].T + frame[:3, 3])
    assert sim.contacts() == []  # the stowed arm is clear of the shipped task's obstacles


def test_the_arm_touching_a_task_obstacle_is_a_contact() -> None:
    """An obstacle where the stowed arm stands: MuJoCo reports the contact, naming the obstacle's geom."""
    ball = (SphereObstacle((0.0, 0.0, 0.3), 0.1),)  # frame {0}: around the arm's upright links
    sim = _sim(ball, resolve_world("house_small").start)
    place_task_obstacles(sim.model, sim.data, ball, sim.base_pose())
    hits = sim.contacts()
    assert hits and {c.world_geom for c in hits} == {"task_sphere_0"}
    assert all(c.robot_geom.startswith("link") for c in hits)
    body = sim.model.body("task_obstacle_0").id
    before = sim.data.xpos[body].copy()
    sim.step(50)  # the contact pushes the robot, not the obstacle: a mocap body neither falls nor yields
    assert np.array_equal(sim.data.xpos[body], before)


def test_placing_without_the_bodies_says_how_to_build_them() -> None:
    sim = _sim((), resolve_world("house_small").start)
    with pytest.raises(ValueError, match="add_task_obstacles"):
        place_task_obstacles(sim.model, sim.data, resolve_arm_scene("report_task").obstacles, sim.base_pose())
