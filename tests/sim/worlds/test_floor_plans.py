"""sim.worlds.floor_plans and the worlds made from it (hall, corridors, campus): size, start, connectivity at
the planners' inflation, doorways, determinism.

Connectivity is flood-filled here (scipy) on an inflation computed here, not with the generator's check.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from sim.worlds import (
    START_CLEARANCE,
    WORLDS,
    generate_building,
    rasterize_boxes,
    resolve_world,
    tour_violations,
    unreachable_rooms,
)
from sim.worlds.constants import BASE_INFLATION, BUILDING_KINDS
from sim.worlds.floor_plans import campus_layout, corridors_layout, hall_layout
from sim.worlds.layout import LayoutParams

HELD_OUT = {"hall": (25.0, 20.0), "corridors": (30.0, 20.0), "campus": (40.0, 30.0)}


def parts_at_inflation(world) -> tuple[np.ndarray, int]:
    """Labels and count of the 4-connected parts of the cells farther than BASE_INFLATION from every obstacle."""
    dist = ndimage.distance_transform_edt(~np.pad(world.occupied, 1, constant_values=True))[1:-1, 1:-1]
    return ndimage.label(dist * world.resolution > BASE_INFLATION)


def check_world(world, size: tuple[float, float]) -> None:
    res = world.resolution
    assert world.size == pytest.approx(size)
    assert np.array_equal(rasterize_boxes(world.boxes, world.shape, res, world.origin), world.occupied)
    occ = world.occupied
    assert occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all()
    # the start: at START_CLEARANCE from every obstacle, first point of a tour that keeps its clearance
    assert tour_violations(world, [world.start[:2]], START_CLEARANCE) == []
    assert world.tour[0] == world.start[:2] and tour_violations(world) == []
    # all free space at the planners' inflation is one part, the start's
    labels, n = parts_at_inflation(world)
    sx, sy, _ = world.start
    assert n == 1 and labels[math.floor(sy / res), math.floor(sx / res)] == 1
    assert unreachable_rooms(world, BASE_INFLATION) == []


@pytest.mark.parametrize("name", list(HELD_OUT))
def test_registered_held_out_world_has_its_size_a_valid_start_and_one_free_part(name: str) -> None:
    assert name in WORLDS
    world = resolve_world(name)
    assert world.name == name
    check_world(world, HELD_OUT[name])


def test_held_out_worlds_have_their_character() -> None:
    hall, corridors, campus = (resolve_world(n) for n in HELD_OUT)
    assert [r.name for r in hall.rooms] == ["hall"]
    assert hall.labels.count("pillar") >= 12 and sum(lab not in ("wall", "pillar") for lab in hall.labels) >= 20
    offices = [r for r in corridors.rooms if r.name.startswith("office")]
    assert len(offices) >= 24 and all(r.area <= 16.0 for r in offices)
    assert max(r.xmax - r.xmin for r in corridors.rooms if r.name.startswith("corridor")) >= 25.0
    names = {r.name.split()[0] for r in campus.rooms}
    assert names == {"corridor", "hall", "room", "office"}
    assert campus.labels.count("pillar") >= 4


@pytest.mark.parametrize("kind", list(HELD_OUT))
@pytest.mark.parametrize("seed", [0, 2, 3])
def test_other_seeds_are_valid_too(kind: str, seed: int) -> None:
    check_world(generate_building(seed, kind, HELD_OUT[kind]), HELD_OUT[kind])


@pytest.mark.parametrize(("kind", "size"), [("hall", (9.0, 14.0)), ("corridors", (14.0, 26.0)),
                                            ("campus", (26.0, 34.0))])
def test_built_along_y_when_taller_than_wide(kind: str, size: tuple[float, float]) -> None:
    check_world(generate_building(4, kind, size), size)


def test_generation_is_deterministic() -> None:
    for kind, size in HELD_OUT.items():
        a, b = generate_building(7, kind, size), generate_building(7, kind, size)
        assert np.array_equal(a.occupied, b.occupied) and np.array_equal(a.boxes, b.boxes) and a.tour == b.tour
    assert set(HELD_OUT) <= set(BUILDING_KINDS)


@pytest.mark.parametrize(("plan", "size"), [(hall_layout, (25.0, 20.0)), (corridors_layout, (30.0, 20.0)),
                                            (campus_layout, (40.0, 30.0))])
def test_doorways_are_wide_enough_and_open(plan, size: tuple[float, float]) -> None:
    p = LayoutParams.at(0.05)
    layout = plan(round(size[0] / p.res), round(size[1] / p.res), np.random.default_rng(1), p)
    for door in layout.doors:
        assert door.hi - door.lo in p.door_widths and door.f1 - door.f0 == p.wall
        assert not layout.walls[door.lo:door.hi, door.f0:door.f1].any() if door.vertical else \
            not layout.walls[door.f0:door.f1, door.lo:door.hi].any()
    for opening in layout.openings:
        assert opening.hi - opening.lo >= p.corridor
    # every door is wider than the robot at the inflation, with the raster's slack
    assert min(p.door_widths) * p.res > 2 * (BASE_INFLATION + p.res * math.sqrt(2.0))
    if plan is not hall_layout:
        assert len(layout.doors) >= 20


@pytest.mark.parametrize("name", list(HELD_OUT))
def test_held_out_world_compiles_in_mujoco(name: str) -> None:
    import mujoco

    from sim.worlds import world_mjcf

    world = resolve_world(name)
    model = mujoco.MjModel.from_xml_string(world_mjcf(world))
    assert model.ngeom == len(world.boxes) + 1  # the boxes and the floor
