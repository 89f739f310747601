"""People and doors stepped together for several robots (sim.worlds.moving.step_moving_obstacles), as a fleet's
sim calls it: a door does not close onto any robot, and people keep their distance from every robot."""

from __future__ import annotations

import mujoco
import numpy as np

from sim.simulation import Simulation
from sim.worlds import DoorOptions, Doors, Movers, add_doors, add_movers, resolve_world, world_spec
from sim.worlds.movers import YIELD_DISTANCE
from sim.worlds.moving import step_moving_obstacles


def test_doors_and_people_respect_every_robot_of_a_fleet() -> None:
    world = resolve_world("default")
    spec = world_spec(world, robot=False)
    add_movers(spec, 3)
    add_doors(spec, world)
    model = spec.compile()
    data = mujoco.MjData(model)
    robots = np.array([world.start[:2], world.doors[2].center, world.doors[4].center])  # two stand in doorways
    movers = Movers(world, 3, 5, robot_starts=robots)
    doors = Doors(world, 5, DoorOptions(fraction=1.0, open_s=(0.5, 1.0), closed_s=(100.0, 100.0)))
    changes = 0
    closest = np.inf
    for _ in range(2000):  # 20 s in 10 ms steps
        changes += step_moving_obstacles(model, data, 0.01, robots, movers, doors)
        closest = min(closest, float(np.linalg.norm(movers.positions[:, None] - robots[None], axis=2).min()))
    assert not doors.closed[2] and not doors.closed[4]  # never onto a robot
    assert doors.closed.sum() >= len(world.doors) - 2 - 3  # the others closed (unless a person stood in one)
    assert changes >= 1 and doors.postponed >= 2
    assert closest >= YIELD_DISTANCE - 0.02, closest


def test_a_fleet_simulation_steps_people_and_doors_with_every_robot() -> None:
    """Simulation(starts=[two robots], movers, doors): the second robot stands in doorway 0, which stays open."""
    world = resolve_world("default")
    starts = [world.start, (*world.doors[0].center, 0.0)]
    spec = world_spec(world, robots=2)
    add_movers(spec, 2)
    add_doors(spec, world)
    movers = Movers(world, 2, 1, robot_starts=[s[:2] for s in starts])
    doors = Doors(world, 1, DoorOptions(fraction=1.0, open_s=(0.5, 0.5), closed_s=(100.0, 100.0)))
    sim = Simulation(spec, starts=starts, movers=movers, doors=doors)
    first = movers.positions
    kinds = set()
    for _ in range(300):  # 3 s
        sim.step(5)
        kinds |= {c.kind for c in sim.contacts()}
    assert not doors.closed[0] and doors.closed[1:].sum() >= len(world.doors) - 1 - 2
    assert np.linalg.norm(movers.positions - first, axis=1).max() > 0.5
    assert "door" not in kinds and "mover" not in kinds
