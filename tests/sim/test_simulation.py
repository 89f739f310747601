"""The stepping loop in a real MuJoCo world: command timeout, arm trajectories, contacts."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.robot.constants import ARM_STOW
from sim.robot.lidar import Lidar
from sim.simulation import CMD_TIMEOUT_S, Simulation
from sim.worlds import resolve_world, world_spec


@pytest.fixture(scope="module")
def world_xml() -> mujoco.MjSpec:
    return world_spec(resolve_world("default"))


def test_base_command_expires_and_the_base_stops(world_xml: mujoco.MjSpec) -> None:
    sim = Simulation(world_xml, resolve_world("default").start)
    x0 = sim.base_pose()[0]
    sim.command_base(0.3, 0.0, 0.0)
    sim.step(int(2.0 / sim.dt))  # 2 s of sim time, one command only
    moved = sim.base_pose()[0] - x0
    assert 0.05 < moved < 0.3 * (CMD_TIMEOUT_S + 0.3)  # it drove about CMD_TIMEOUT_S worth, then braked
    assert abs(sim.base_twist()[0]) < 1e-3


def test_arm_follows_a_timed_trajectory(world_xml: mujoco.MjSpec) -> None:
    sim = Simulation(world_xml, resolve_world("default").start)
    np.testing.assert_allclose(sim.joint_state()[0], ARM_STOW, atol=1e-9)
    target = ARM_STOW + np.array([0.4, -0.2, -0.3, 0.5, 0.3, -0.5])
    t = np.linspace(0.0, 2.0, 21)
    q = ARM_STOW + (target - ARM_STOW) * (t / 2.0)[:, None]
    sim.command_arm(t, q)
    assert sim.arm_busy()
    sim.step(int(3.0 / sim.dt))
    assert not sim.arm_busy()
    np.testing.assert_allclose(sim.joint_state()[0], target, atol=0.01)
    with pytest.raises(ValueError, match="leaves the joint limits"):
        sim.command_arm(np.array([0.0, 1.0]), np.array([ARM_STOW, ARM_STOW + 10.0]))
    with pytest.raises(ValueError, match=r"needs t \(n,\) and q \(n, 6\)"):
        sim.command_arm(np.array([0.0, 1.0]), np.zeros((3, 6)))


def test_driving_into_a_wall_is_reported_as_a_contact(world_xml: mujoco.MjSpec) -> None:
    world = resolve_world("default")
    sim = Simulation(world_xml, world.start, lambda model, _idx: Lidar(model))
    ahead = float(sim.scan()[np.argmin(np.abs(sim.lidar.angles))])  # distance to what is straight ahead
    assert np.isfinite(ahead)
    contacts = []
    for _ in range(int(20.0 / 0.1)):
        sim.command_base(0.5, 0.0, 0.0)
        sim.step(int(0.1 / sim.dt))
        contacts = sim.contacts()
        if contacts:
            break
    assert contacts, f"no contact after driving toward a wall {ahead:.2f} m ahead"
    assert all(c.world_geom != "floor" for c in contacts)
    assert contacts[0].robot_geom  # a named robot geom


def test_velocity_feedforward_removes_the_servo_lag(world_xml: mujoco.MjSpec) -> None:
    from rrtcore.arm.retime import toppra_retime

    goal = np.array([0.8, 0.4, 1.0, 0.6, 0.8, 1.0])
    traj = toppra_retime(np.vstack([ARM_STOW, goal]))  # at the velocity and acceleration limits
    worst = {}
    for name, qd in (("without", None), ("with", traj.qd)):
        sim = Simulation(world_xml, resolve_world("default").start)
        sim.command_arm(traj.t, traj.q, qd)
        errors = []
        while sim.arm_busy():
            sim.step(5)
            errors.append(sim.arm_tracking_error())
        worst[name] = max(errors)
    assert worst["with"] < 0.5 * worst["without"], worst
    assert worst["with"] < 0.02, worst  # [rad]
