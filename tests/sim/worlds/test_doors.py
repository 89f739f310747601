"""Doors that close and open in a real MuJoCo world (sim.worlds.doors): on their seeded schedule, never onto a
robot, seen by the lidar when closed, a touch is a door contact; people do not walk into a closed door."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.errors import MovingObstacleError
from sim.robot.lidar import Lidar
from sim.simulation import Simulation
from sim.worlds import DoorOptions, Doors, Movers, add_doors, add_movers, generate_building, resolve_world, world_spec
from sim.worlds.doors import DOOR_OPEN_Z, DOOR_THICKNESS

DT = 0.01


@pytest.fixture(scope="module")
def world():
    return resolve_world("default")


def door_sim(world, options: DoorOptions, seed: int = 0, start=None, lidar: bool = False) -> Simulation:
    spec = world_spec(world)
    add_doors(spec, world)
    factory = (lambda model, _idx: Lidar(model)) if lidar else None
    return Simulation(spec, world.start if start is None else start, factory, doors=Doors(world, seed, options))


def test_doors_close_and_open_on_their_schedule(world) -> None:
    options = DoorOptions(closed_s=(2.0, 3.0), open_s=(1.0, 2.0))
    spec = world_spec(world, robot=False)
    add_doors(spec, world)
    model = spec.compile()
    data = mujoco.MjData(model)
    doors = Doors(world, 4, options)
    assert len(doors.active) == max(1, round(len(world.doors) / 3))
    states = []
    for _ in range(round(30.0 / DT)):
        doors.step(model, data, DT)
        states.append(doors.closed.copy())
        # the bodies are where the schedule says: closed in the doorway, open below the floor
        z = data.mocap_pos[:, 2]
        assert np.all(z[doors.closed] > 0.0) and np.all(z[~doors.closed] == DOOR_OPEN_Z)
    states = np.array(states)  # (steps, doorways)
    inactive = [i for i in range(len(world.doors)) if i not in doors.active]
    assert not states[:, inactive].any()
    for i in doors.active:
        edges = np.flatnonzero(np.diff(states[:, i].astype(int))) + 1  # the steps where door i changed
        assert len(edges) >= 10, f"door {i} changed only {len(edges)} times in 30 s"
        assert 1.0 - DT <= edges[0] * DT <= 2.0 + DT  # open first, for open_s
        runs = np.diff(edges) * DT  # closed, open, closed, ...
        closed = runs[0::2] if states[edges[0], i] else runs[1::2]
        opened = runs[1::2] if states[edges[0], i] else runs[0::2]
        assert np.all((closed >= 2.0 - DT) & (closed <= 3.0 + DT)), closed
        assert np.all((opened >= 1.0 - DT) & (opened <= 2.0 + DT)), opened
    before = np.vstack([np.zeros((1, states.shape[1]), dtype=bool), states[:-1]])
    assert doors.version == int(np.any(states != before, axis=1).sum())  # the steps in which a door changed
    segs = doors.closed_segments()
    assert segs.shape == (int(doors.closed.sum()), 2, 2)


def test_doors_are_deterministic_per_seed(world) -> None:
    a, b, c = (Doors(world, s, DoorOptions(fraction=0.5)) for s in (1, 1, 2))
    assert a.active == b.active and a.active != c.active


def test_a_door_never_closes_onto_the_robot(world) -> None:
    """The robot stands in doorway 0: that door waits while it is there, the others close; once it has left,
    the door closes. No door contact."""
    d = world.doors[0]
    sim = door_sim(world, DoorOptions(fraction=1.0, open_s=(0.5, 0.5), closed_s=(100.0, 100.0)),
                   start=(*d.center, 0.0))
    doors = sim.doors
    kinds = set()
    for _ in range(200):  # 2 s
        sim.step(5)
        kinds |= {c.kind for c in sim.contacts()}
    assert not doors.closed[0] and doors.closed[1:].all()
    assert doors.postponed >= 1 and kinds == set()
    sim.data.qpos[sim.idx.base_qpos] = world.start  # the robot leaves the doorway
    mujoco.mj_forward(sim.model, sim.data)
    sim.step(5)
    assert doors.closed[0]


def test_a_door_does_not_close_onto_a_person_and_people_wait_at_closed_doors(world) -> None:
    d = world.doors[0]
    spec = world_spec(world, robot=False)
    add_doors(spec, world)
    add_movers(spec, 1)
    model = spec.compile()
    data = mujoco.MjData(model)
    doors = Doors(world, 0, DoorOptions(fraction=1.0, open_s=(0.5, 0.5), closed_s=(100.0, 100.0)))
    movers = Movers(world, 1, 0)
    movers.pos[0] = d.center  # a person stands in doorway 0
    for _ in range(100):
        doors.step(model, data, DT, np.column_stack([movers.positions, movers.radii]))
    assert not doors.closed[0] and doors.closed[1:].all()
    # people plan around closed doors and do not step into one
    for _ in range(round(30.0 / DT)):
        doors.step(model, data, DT, np.column_stack([movers.positions, movers.radii]))
        movers.step(model, data, DT, (), doors.closed_segments())
        for seg in doors.closed_segments():
            a, b = seg
            t = np.clip((movers.pos[0] - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
            assert np.linalg.norm(movers.pos[0] - (a + t * (b - a))) > movers.radii[0], "a person walked into a door"
    assert doors.closed.all()  # door 0 closed once the person had walked away


def test_the_lidar_sees_a_closed_door_and_touching_it_is_a_door_contact(world) -> None:
    """Doorway 1 is horizontal (y = 5.25, x in [2.75, 3.95]); the robot stands 1.5 m below its middle, facing +y."""
    d = world.doors[1]
    assert d.y0 == d.y1
    cx, cy = d.center
    sim = door_sim(world, DoorOptions(fraction=1.0, open_s=(0.5, 0.5), closed_s=(100.0, 100.0)),
                   start=(cx, cy - 1.5, np.pi / 2), lidar=True)
    _, ly, lyaw = sim.lidar_pose()
    beam = int(np.argmin(np.abs(np.angle(np.exp(1j * (sim.lidar.angles + lyaw - np.pi / 2))))))
    open_range = float(sim.scan()[beam])
    assert open_range > 2.0  # through the open doorway
    sim.step(int(1.0 / sim.dt))
    assert sim.doors.closed[1]
    assert float(sim.scan()[beam]) == pytest.approx(cy - DOOR_THICKNESS / 2 - ly, abs=0.01)
    sim.data.qpos[sim.idx.base_qpos] = (cx, cy - 0.2, np.pi / 2)  # into the closed door
    mujoco.mj_forward(sim.model, sim.data)
    assert {(c.world_geom, c.kind) for c in sim.contacts()} == {("door_1", "door")}


def test_worlds_without_doorways_and_bad_options_are_refused(world) -> None:
    from dataclasses import replace

    bare = replace(generate_building(3, "house", (10.0, 8.0)), doors=())
    with pytest.raises(MovingObstacleError, match=r"world 'house_3' declares no doorways .* no doors to close"):
        Doors(bare)
    with pytest.raises(MovingObstacleError, match=r"declares no doorways"):
        add_doors(world_spec(bare), bare)
    with pytest.raises(MovingObstacleError, match=r"DoorOptions: fraction must be a finite number in \(0, 1\]"):
        DoorOptions(fraction=0.0)
    with pytest.raises(MovingObstacleError, match=r"DoorOptions: open_s must be > 0 \[s\], got \(0.0, 1.0\)"):
        DoorOptions(open_s=(0.0, 1.0))
