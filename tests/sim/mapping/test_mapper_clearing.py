"""The mapper forgets what moved away: a person (a cylinder) seen for 50 scans, then gone, is free space again after
``ceil((l_max - logit(free_threshold)) / -l_free)`` scans (10 with the defaults), because the log-odds are clamped
at ``l_max``; with the robot's real lidar in MuJoCo as well."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.mapping import OccupancyMapper
from sim.mapping.grid import FREE, OCCUPIED
from sim.robot.lidar import Lidar
from sim.simulation import Simulation
from sim.worlds import Movers, add_movers, resolve_world, world_spec

ANGLES = np.linspace(-np.pi, np.pi, 360, endpoint=False)


def scans_to_forget(mapper: OccupancyMapper) -> int:
    """How many crossings take a cell from the clamp l_max to at most logit(free_threshold)."""
    opt = mapper.options
    return math.ceil((opt.l_max - math.log(opt.free_threshold / (1.0 - opt.free_threshold))) / -opt.l_free)


def ring_with_cylinder(centre: tuple[float, float] | None, radius: float = 0.25, wall: float = 5.0) -> np.ndarray:
    """(360,) ranges [m] from (0, 0): a round wall at ``wall``, and a cylinder at ``centre`` in front of it."""
    ranges = np.full(ANGLES.shape, wall)
    if centre is not None:
        c = np.asarray(centre, dtype=float)
        d = np.stack([np.cos(ANGLES), np.sin(ANGLES)], axis=1)
        b = d @ c
        disc = b**2 - (c @ c - radius**2)
        hit = (disc >= 0) & (b > 0)
        ranges[hit] = np.minimum(ranges[hit], b[hit] - np.sqrt(disc[hit]))
    return ranges


def test_the_defaults_forget_in_ten_scans() -> None:
    assert scans_to_forget(OccupancyMapper()) == 10  # 1 s at the lidar's 10 Hz


def test_a_person_seen_for_50_scans_then_gone_is_free_within_n_scans() -> None:
    mapper = OccupancyMapper(resolution=0.05, size_m=(12.0, 12.0), origin=(-6.0, -6.0))
    for _ in range(50):
        mapper.integrate(ring_with_cylinder((2.0, 0.5)), ANGLES, (0.0, 0.0, 0.0), max_range=8.0)
    seen = mapper.to_ros_grid() == OCCUPIED
    cells = mapper.world_to_grid([(2.0, 0.5)])[0]
    near = np.zeros_like(seen)
    c, r = int(cells[0]), int(cells[1])
    near[r - 7:r + 8, c - 7:c + 8] = True
    person = seen & near
    assert person.sum() >= 5  # its front is in the map, occupied
    assert mapper.log_odds[person].max() == pytest.approx(mapper.options.l_max)  # at the clamp after 50 scans
    n = scans_to_forget(mapper)
    for k in range(1, n + 1):
        mapper.integrate(ring_with_cylinder(None), ANGLES, (0.0, 0.0, 0.0), max_range=8.0)
        grid = mapper.to_ros_grid()
        if k < n:
            assert not (grid[person] == FREE).all(), f"free after {k} scans already: N is not tight"
    assert (grid[person] == FREE).all(), grid[person]


def test_the_real_lidar_sees_a_person_and_the_map_forgets_it() -> None:
    world = resolve_world("default")
    spec = world_spec(world)
    add_movers(spec, 1)
    movers = Movers(world, 1, 0)
    sim = Simulation(spec, world.start, lambda model, _idx: Lidar(model))
    sx, sy, _ = world.start
    movers.pos[0] = (sx + 1.5, sy + 0.3)
    movers.place(sim.model, sim.data)
    mujoco.mj_forward(sim.model, sim.data)
    mapper = OccupancyMapper(resolution=0.05, origin=world.origin)
    pose = sim.lidar_pose()
    for _ in range(50):
        mapper.integrate(sim.scan(), sim.lidar.angles, pose, max_range=sim.lidar.max_range)
    col, row = (int(v) for v in mapper.world_to_grid([(sx + 1.5 - 0.25, sy + 0.3)])[0])
    box = (slice(row - 8, row + 9), slice(col - 8, col + 9))
    person = np.zeros(mapper.shape, dtype=bool)
    person[box] = mapper.to_ros_grid()[box] == OCCUPIED
    assert person.sum() >= 5
    movers.pos[0] = (-50.0, -50.0)  # it walked away
    movers.place(sim.model, sim.data)
    mujoco.mj_forward(sim.model, sim.data)
    for _ in range(scans_to_forget(mapper)):
        mapper.integrate(sim.scan(), sim.lidar.angles, pose, max_range=sim.lidar.max_range)
    assert (mapper.to_ros_grid()[person] == FREE).all()
