"""A tour for a map without one (sim.worlds.tour): every segment keeps the tour clearance, the route starts at
the start and passes near every reachable part of the map. No processes: the generator is a pure function."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.ndimage import label

from sim.control import WaypointFollower
from sim.errors import WorldError
from sim.worlds import TOUR_CLEARANCE, generate_building, load_map_server, resolve_world, save_map_server
from sim.worlds.constants import TOUR_SPACING
from sim.worlds.tour import generate_tour, tour_or_generated
from sim.worlds.world import World, tour_violations


@pytest.fixture(scope="module")
def office_without_tour(tmp_path_factory: pytest.TempPathFactory) -> World:
    """An office as a map_server file with no sapling_tour, read back: what a user brings."""
    built = generate_building(11, "office", (24.0, 14.0), name="office_map")
    yaml_path, _ = save_map_server(dataclasses.replace(built, tour=()), tmp_path_factory.mktemp("map") / "office")
    assert "sapling_tour" not in yaml_path.read_text(encoding="utf-8")
    world = load_map_server(yaml_path)
    assert world.tour == ()
    return world


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(n,) distance [m] from each point (n, 2) to the polyline (k, 2)."""
    a, b = line[:-1], line[1:]  # (k-1, 2)
    ab = b - a
    t = np.clip(np.einsum("nkd,kd->nk", points[:, None] - a, ab) / np.maximum((ab**2).sum(1), 1e-12), 0, 1)
    nearest = a + t[..., None] * ab
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)


def test_a_map_without_a_tour_gets_one_that_keeps_clear_and_covers_the_reachable_space(
        office_without_tour: World) -> None:
    world = office_without_tour
    tour = generate_tour(world)
    line = np.asarray(tour)
    assert len(tour) >= 10
    assert tour_violations(world, tour) == []  # every segment keeps TOUR_CLEARANCE
    assert np.linalg.norm(line[0] - np.asarray(world.start[:2])) < 1.0  # it starts where the robot is
    free = ~world.clearance_checker(TOUR_CLEARANCE).blocked & ~world.unknown
    comp, _ = label(free)
    start_cell = world.clearance_checker(TOUR_CLEARANCE).cell_of(line[:1])[0]
    reach = np.argwhere(comp == comp[tuple(start_cell)])
    cells = world.origin + (reach[::7, ::-1] + 0.5) * world.resolution  # every 7th reachable cell centre
    assert _distance_to_polyline(cells, line).max() <= TOUR_SPACING * np.sqrt(2.0)  # no part is left out
    assert WaypointFollower(tour).waypoints.shape == (len(tour), 2)  # what the tour service drives


def test_the_tour_is_the_same_every_time(office_without_tour: World) -> None:
    assert generate_tour(office_without_tour) == generate_tour(office_without_tour)


def test_a_world_with_its_own_tour_keeps_it() -> None:
    world = resolve_world("default")
    assert world.tour and tour_or_generated(world) == world.tour


def test_a_start_walled_in_gets_a_clear_error(office_without_tour: World) -> None:
    occupied = np.array(office_without_tour.occupied)
    r, c = (int(v) for v in office_without_tour.clearance_checker(0.0).cell_of(
        np.asarray([office_without_tour.start[:2]]))[0])
    occupied[max(r - 30, 0):r + 31, max(c - 30, 0):c + 31] = True  # the start 1.5 m deep in a wall
    walled = dataclasses.replace(office_without_tour, occupied=occupied, unknown=np.zeros_like(occupied))
    with pytest.raises(WorldError, match=r"no cell within reach of the start .* no tour can be made"):
        generate_tour(walled)


def test_spacing_must_be_positive(office_without_tour: World) -> None:
    with pytest.raises(WorldError, match="spacing must be a finite number > 0"):
        generate_tour(office_without_tour, spacing=0.0)


def test_a_finer_spacing_gives_more_waypoints(office_without_tour: World) -> None:
    assert len(generate_tour(office_without_tour, spacing=2.0)) > len(generate_tour(office_without_tour, spacing=5.0))
