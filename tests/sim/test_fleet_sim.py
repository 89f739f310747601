"""Several robots in one MuJoCo world: each driven on its own, seen by the others' lidars, touching counted."""

import math

import numpy as np
import pytest

from sim.errors import WorldError
from sim.robot.lidar import Lidar
from sim.simulation import Simulation
from sim.worlds import resolve_world, world_spec
from sim.worlds.fleet import check_starts, fleet_starts, parse_starts


def _fleet(starts, world=None):
    world = world or resolve_world("default")
    return Simulation(world_spec(world, robots=len(starts)), starts=starts,
                      lidar_factory=lambda model, idx: Lidar(model, model.site(idx.lidar_site).name,
                                                             exclude_body=idx.base_body))


def test_fleet_starts_are_free_distinct_and_begin_at_the_world_s_start():
    world = resolve_world("default")
    starts = fleet_starts(world, 3)
    assert starts[0] == tuple(float(v) for v in world.start)
    assert check_starts(world, starts) == []
    with pytest.raises(WorldError, match="no room for 100000 robots"):
        fleet_starts(world, 100_000)


def test_starts_text_is_parsed_and_bad_items_are_named():
    assert parse_starts("1,2,0; 3,4,1.5") == [(1.0, 2.0, 0.0), (3.0, 4.0, 1.5)]
    with pytest.raises(ValueError, match="start 2 '3,4' must be X,Y,YAW"):
        parse_starts("1,2,0;3,4")
    problems = check_starts(resolve_world("default"), [(3.2, 2.7, 0.0), (3.2, 2.2, 0.0), (-50.0, 0.0, 0.0)])
    assert any("starts 1 and 2 are 0.50 m apart" in p for p in problems)
    assert any("start 3 (-50, 0) is off the map" in p for p in problems)


def test_each_robot_of_a_fleet_follows_its_own_command():
    world = resolve_world("default")
    sim = _fleet(fleet_starts(world, 3), world)
    before = [sim.base_pose(i) for i in range(3)]
    sim.command_base(0.3, 0.0, 0.0, robot=1)
    for _ in range(100):  # 1 s, the command renewed as a controller would
        sim.command_base(0.3, 0.0, 0.0, robot=1)
        sim.step(5)
    after = [sim.base_pose(i) for i in range(3)]
    assert math.dist(before[1][:2], after[1][:2]) > 0.2
    for i in (0, 2):
        assert math.dist(before[i][:2], after[i][:2]) < 0.01


def test_a_robot_s_lidar_sees_another_robot_but_never_itself():
    world = resolve_world("default")
    a, b = (3.2, 2.7, 0.0), (4.4, 2.7, 0.0)  # b 1.2 m straight ahead of a
    alone = _fleet([a, (2.2, 2.0, 0.0)], world)  # the second robot elsewhere
    pair = _fleet([a, b], world)
    ahead = np.argmin(np.abs(alone.robots[0].lidar.angles))
    r_alone, r_pair = alone.scan(0)[ahead], pair.scan(0)[ahead]
    # the lidar sits 0.2 m ahead of the base centre, b's shell begins 0.25 m before b's centre
    assert r_pair == pytest.approx(1.2 - 0.2 - 0.25, abs=0.03)
    assert not r_alone < 1.0
    behind = np.argmin(np.abs(np.abs(pair.robots[1].lidar.angles) - math.pi))  # b looks back at a
    assert pair.scan(1)[behind] == pytest.approx(1.2 + 0.2 - 0.25, abs=0.03)  # its lidar is 0.2 m further away
    assert np.all(np.isinf(pair.scan(0)) | (pair.scan(0) > 0.3))  # no return from its own shell or arm


def test_two_robots_driving_into_each_other_touch_and_the_contact_names_both():
    world = resolve_world("default")
    sim = _fleet([(3.2, 2.7, 0.0), (4.4, 2.7, math.pi)], world)
    touched = []
    for _ in range(300):
        sim.command_base(0.3, 0.0, 0.0, robot=0)
        sim.command_base(0.3, 0.0, 0.0, robot=1)
        sim.step(5)
        touched += [c for c in sim.contacts() if c.other >= 0]
        if touched:
            break
    assert touched, "the bases passed through each other"
    c = touched[0]
    assert {c.robot, c.other} == {0, 1}
    assert "base_box" in c.robot_geom and "base_box" in c.world_geom
