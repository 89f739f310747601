"""People walking through a real MuJoCo world (sim.worlds.movers): at walking speed, in free space, apart from one
another, yielding to a robot in their way without touching it, the same walks for the same seed, seen by the
lidar, contacts classified."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

from sim.errors import MovingObstacleError
from sim.robot.lidar import Lidar
from sim.simulation import Simulation, contact_kind
from sim.worlds import MoverOptions, Movers, add_movers, resolve_world, world_spec
from sim.worlds.movers import MOVER_RADIUS, PERSON_SPACING, YIELD_DISTANCE

DT = 0.01  # [s] one step of the people, as the sim service steps them (10 ms chunks)


@pytest.fixture(scope="module")
def world():
    return resolve_world("default")


@pytest.fixture(scope="module")
def clearance(world) -> np.ndarray:
    """(rows, cols) [m] from each cell's centre to the nearest occupied cell's centre."""
    return distance_transform_edt(~world.occupied, sampling=world.resolution)


def walk(world, n: int, seed: int, seconds: float, robots=None) -> np.ndarray:
    """(steps + 1, n, 2) positions of ``n`` people walking for ``seconds``, robots standing at ``robots``."""
    spec = world_spec(world, robot=False)
    add_movers(spec, n)
    model = spec.compile()
    data = mujoco.MjData(model)
    robot_xy = np.array([world.start[:2]] if robots is None else robots, dtype=float)
    movers = Movers(world, n, seed, robot_starts=robot_xy)
    track = [movers.positions]
    for _ in range(round(seconds / DT)):
        movers.step(model, data, DT, robot_xy)
        track.append(movers.positions)
    np.testing.assert_allclose(data.mocap_pos[:, :2], movers.positions)  # the bodies are where the people are
    return np.array(track)


def test_people_walk_at_walking_speed_in_free_space(world, clearance) -> None:
    track = walk(world, 3, seed=1, seconds=60.0)
    speed = np.linalg.norm(np.diff(track, axis=0), axis=2) / DT  # (steps, n) [m/s]
    assert speed.max() <= 1.2 + 1e-9  # never faster than the fastest walker
    for i in range(3):
        moving = speed[:, i][speed[:, i] > 0]
        assert moving.size > 0.5 * speed.shape[0], f"person {i} stood still most of the minute"
        assert 0.8 - 1e-9 <= np.median(moving) <= 1.2 + 1e-9, np.median(moving)
        assert np.ptp(track[:, i], axis=0).max() > 3.0  # it went somewhere
    # never inside a wall: every position's cell is at least the person's radius from every occupied cell
    res = world.resolution
    cols = np.floor((track[..., 0] - world.origin[0]) / res).astype(int)
    rows = np.floor((track[..., 1] - world.origin[1]) / res).astype(int)
    margin = clearance[rows, cols] - res / math.sqrt(2.0)  # a point of a cell is at most res/sqrt2 from its centre
    assert margin.min() > MOVER_RADIUS, margin.min()
    # people keep their distance from one another (they never step closer than PERSON_SPACING)
    pair = np.linalg.norm(track[:, :, None] - track[:, None], axis=3) + np.eye(3) * 1e9
    assert pair.min() >= PERSON_SPACING - 1e-9, pair.min()


def test_people_are_deterministic_per_seed(world) -> None:
    a, b, c = walk(world, 2, 7, 15.0), walk(world, 2, 7, 15.0), walk(world, 2, 8, 15.0)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[-1], c[-1])


def test_people_start_away_from_robots_and_each_other(world) -> None:
    robots = np.array([world.start[:2], [12.0, 6.0]])
    movers = Movers(world, 6, 3, robot_starts=robots)
    p = movers.positions
    spacing = movers.options.start_spacing
    assert np.linalg.norm(p[:, None] - robots[None], axis=2).min() >= spacing
    pair = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(6) * 1e9
    assert pair.min() >= spacing
    with pytest.raises(MovingObstacleError, match=r"has room for only \d+ of 500 people 1.5 m from the robots"):
        Movers(world, 500, 3)


def test_a_person_yields_to_a_robot_in_its_way_without_touching_it(world) -> None:
    """The robot stands on the person's path, 3 m ahead: the person comes no closer than YIELD_DISTANCE, waits,
    gives up after give_up_s and walks elsewhere; no contact ever."""
    spec = world_spec(world)
    add_movers(spec, 1)
    movers = Movers(world, 1, 2, options=MoverOptions(pause_s=(0.0, 0.0)))  # seed 2: a first walk of 13 m
    sim = Simulation(spec, world.start, movers=movers)
    while not movers.walking()[0]:  # the first walk starts
        sim.step(5)
    path = np.vstack([movers.positions, movers.route(0)])
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    assert along[-1] > 4.0
    x, y = path[int(np.searchsorted(along, 3.0))]
    sim.data.qpos[sim.idx.base_qpos] = (x, y, 0.0)  # the robot stands on the path
    mujoco.mj_forward(sim.model, sim.data)
    closest, kinds = math.inf, set()
    for _ in range(round(12.0 / (5 * sim.dt))):
        sim.step(5)
        closest = min(closest, float(np.linalg.norm(movers.positions[0] - (x, y))))
        kinds |= {c.kind for c in sim.contacts()}
    assert YIELD_DISTANCE - 0.02 <= closest <= YIELD_DISTANCE + 0.05, closest  # it came up to the robot, no closer
    assert movers.yields > 0 and movers.give_ups >= 1
    assert float(np.linalg.norm(movers.positions[0] - (x, y))) > 1.5  # it walked away somewhere else
    assert kinds == set(), kinds


def test_the_lidar_sees_a_person_and_touching_one_is_a_mover_contact(world) -> None:
    spec = world_spec(world)
    add_movers(spec, 1)
    movers = Movers(world, 1, 0)
    sim = Simulation(spec, world.start, lambda model, _idx: Lidar(model), movers=movers)
    sx, sy, _ = world.start
    movers.pos[0] = (sx + 2.0, sy)  # 2 m ahead of the base, on the lidar's axis 0
    movers.place(sim.model, sim.data)
    mujoco.mj_forward(sim.model, sim.data)
    lx, _, lyaw = sim.lidar_pose()
    ranges = sim.scan()
    beam = int(np.argmin(np.abs(sim.lidar.angles + lyaw)))
    assert ranges[beam] == pytest.approx(sx + 2.0 - MOVER_RADIUS - lx, abs=0.01)
    assert not [c for c in sim.contacts()]
    movers.pos[0] = (sx + 0.35, sy)  # into the base
    movers.place(sim.model, sim.data)
    mujoco.mj_forward(sim.model, sim.data)
    contacts = sim.contacts()
    assert contacts and {(c.world_geom, c.kind) for c in contacts} == {("mover_0", "mover")}


def test_contact_kind_by_geom_name() -> None:
    assert contact_kind("mover_3") == "mover"
    assert contact_kind("door_12") == "door"
    assert contact_kind("wall_0") == contact_kind("table_31") == contact_kind("task_box_0") == "world"


def test_options_and_models_are_checked(world) -> None:
    with pytest.raises(MovingObstacleError, match=r"MoverOptions: speed must be \(low, high\) with low <= high, "
                                                  r"got \(1.2, 0.8\)"):
        MoverOptions(speed=(1.2, 0.8))
    with pytest.raises(MovingObstacleError, match=r"walk_clearance must be a finite number >= 0\.25"):
        MoverOptions(walk_clearance=0.1)
    with pytest.raises(MovingObstacleError, match=r"Movers: n must be an integer >= 0, got -1"):
        Movers(world, -1)
    model = world_spec(world, robot=False).compile()
    with pytest.raises(MovingObstacleError, match=r"no mocap body 'mover_0' .* add_movers\(spec, 2\)"):
        Movers(world, 2, 0).place(model, mujoco.MjData(model))
