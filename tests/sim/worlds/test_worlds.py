"""sim.worlds: box merging, map_server loading, the generator, clearance and connectivity, MJCF, registry.

Oracles are independent of sim.worlds where it matters: box coverage is re-rasterised cell by cell, tour
clearance is measured exactly against the occupied cell squares of the raster at 1 cm steps (KD-tree), and
connectivity is flood-filled here with scipy on an inflation computed here.
"""

from __future__ import annotations

import importlib
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.spatial import cKDTree

import sim.worlds as worlds_module
from sim.mapping import MapFileError
from sim.robot.constants import LIDAR_MOUNT_POS, ROBOT_GEOM_GROUP, WORLD_GEOM_GROUP
from sim.robot.model import RobotIndices, robot_actuators_xml, robot_body_xml
from sim.worlds import (
    DEFAULT_WORLD_YAML,
    ROBOT_RADIUS,
    START_CLEARANCE,
    TOUR_CLEARANCE,
    WORLDS,
    Room,
    World,
    WorldError,
    WorldFileError,
    boxes_from_cells,
    generate_building,
    generate_default,
    load_map_server,
    merge_cells,
    rasterize_boxes,
    resolve_world,
    save_map_server,
    tour_violations,
    unreachable_rooms,
    world_mjcf,
    world_spec,
)

SEEDS = range(6)
KINDS = [("house", (16.0, 12.0)), ("office", (24.0, 14.0)), ("house", (9.0, 7.0)), ("office", (10.0, 18.0))]


# -- independent helpers -------------------------------------------------------------------------------------
def cover(rects: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(rows, cols) count of rectangles covering each cell."""
    count = np.zeros(shape, dtype=np.int64)
    for r0, c0, r1, c1 in rects.tolist():
        count[r0:r1, c0:c1] += 1
    return count


def maze(n: int, cell: int, wall: int, seed: int) -> np.ndarray:
    """(n*cell, n*cell) bool raster of a perfect maze (recursive backtracker), walls ``wall`` pixels thick."""
    rng = np.random.default_rng(seed)
    size = n * cell
    occ = np.zeros((size, size), dtype=bool)
    for k in range(n + 1):  # every wall present at first
        p = min(k * cell, size - wall)
        occ[p:p + wall, :] = True
        occ[:, p:p + wall] = True
    seen = np.zeros((n, n), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    while stack:
        r, c = stack[-1]
        nbrs = [(r + dr, c + dc) for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= r + dr < n and 0 <= c + dc < n and not seen[r + dr, c + dc]]
        if not nbrs:
            stack.pop()
            continue
        nr, nc = nbrs[int(rng.integers(len(nbrs)))]
        if nr != r:  # knock down the horizontal wall between (r, c) and (nr, c)
            p = max(r, nr) * cell
            occ[p:p + wall, c * cell + wall:(c + 1) * cell] = False
        else:
            p = max(c, nc) * cell
            occ[r * cell + wall:(r + 1) * cell, p:p + wall] = False
        seen[nr, nc] = True
        stack.append((nr, nc))
    return occ


def exact_clearance(world: World, a: tuple[float, float], b: tuple[float, float], step: float = 0.01) -> float:
    """min over points every ``step`` [m] on a->b of the exact distance to the nearest occupied cell square."""
    rows, cols = np.nonzero(world.occupied)
    res = world.resolution
    lo = np.stack([world.origin[0] + cols * res, world.origin[1] + rows * res], axis=1)
    tree = cKDTree(lo + 0.5 * res)
    n = max(2, math.ceil(math.dist(a, b) / step) + 1)
    pts = np.linspace(a, b, n)
    near = tree.query_ball_point(pts, r=TOUR_CLEARANCE + res)
    best = math.inf
    for p, idx in zip(pts, near, strict=True):
        if not idx:
            continue
        q_lo, q_hi = lo[idx], lo[idx] + res
        d = np.linalg.norm(np.maximum(np.maximum(q_lo - p, p - q_hi), 0.0), axis=1)
        best = min(best, float(d.min()))
    return best


def write_pgm(path: Path, pixels: np.ndarray) -> None:
    h, w = pixels.shape
    path.write_bytes(f"P5\n{w} {h}\n255\n".encode() + pixels.astype(np.uint8).tobytes())


def write_yaml(path: Path, image: str = "map.pgm", **fields: object) -> Path:
    doc: dict[str, object] = {"image": image, "resolution": 0.1, "origin": "[-1.0, 2.0, 0.0]", "negate": 0,
                              "occupied_thresh": 0.65, "free_thresh": 0.196}
    doc.update(fields)
    path.write_text("".join(f"{k}: {v}\n" for k, v in doc.items() if v is not None), encoding="utf-8")
    return path


# -- merge_cells ------------------------------------------------------------------------------------------
def test_merge_cells_small_example() -> None:
    occ = np.array([[1, 1, 0, 1],
                    [1, 1, 0, 1],
                    [0, 1, 1, 1]], dtype=bool)
    rects = merge_cells(occ)
    assert rects.tolist() == [[0, 0, 2, 2], [0, 3, 2, 4], [2, 1, 3, 4]]
    assert merge_cells(np.zeros((3, 3), bool)).shape == (0, 4)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 30), st.integers(1, 30), st.floats(0.05, 0.95), st.integers(0, 2**31))
def test_merge_cells_covers_exactly_once(rows: int, cols: int, density: float, seed: int) -> None:
    occ = np.random.default_rng(seed).random((rows, cols)) < density
    count = cover(merge_cells(occ), occ.shape)
    assert np.array_equal(count, occ.astype(np.int64))  # union is exact and rectangles are disjoint


def test_merge_cells_maze_400_gives_few_hundred_boxes() -> None:
    occ = maze(20, 20, 2, seed=3)
    assert occ.shape == (400, 400)
    rects = merge_cells(occ)
    assert np.array_equal(cover(rects, occ.shape), occ.astype(np.int64))
    runs = int((np.diff(np.pad(occ, ((0, 0), (1, 1))).astype(np.int8), axis=1) == 1).sum())
    assert len(rects) <= 400, f"{len(rects)} boxes for {runs} row runs"
    assert len(rects) < runs / 4


def test_boxes_from_cells_rasterize_round_trip() -> None:
    occ = maze(6, 10, 2, seed=1)
    origin, res = (-1.25, 3.5), 0.05
    boxes = boxes_from_cells(merge_cells(occ), res, origin, 1.0)
    assert np.allclose(boxes[:, 2], 0.5) and np.allclose(boxes[:, 5], 1.0)
    assert np.array_equal(rasterize_boxes(boxes, occ.shape, res, origin), occ)


# -- map_server loading -------------------------------------------------------------------------------------
def test_load_trinary_negate_and_thresholds(tmp_path: Path) -> None:
    # image row 0 is the top (largest y): pixel values 0 (black), 100, 205 (ROS unknown grey), 254 (white)
    write_pgm(tmp_path / "map.pgm", np.array([[0, 100, 205, 254]] * 2 + [[254, 254, 254, 0]]))
    world = load_map_server(write_yaml(tmp_path / "m.yaml"))
    # occ = (255 - v) / 255 = 1.0, 0.61, 0.196..., 0.004: occupied, unknown, unknown (not < 0.196), free
    assert world.occupied[::-1].tolist() == [[True, False, False, False]] * 2 + [[False, False, False, True]]
    assert world.unknown[::-1].tolist() == [[False, True, True, False]] * 2 + [[False] * 4]
    assert world.resolution == 0.1 and world.origin == (-1.0, 2.0)
    assert np.allclose(world.bounds, [[-1.0, -0.6], [2.0, 2.3]])
    # negate: occ = v / 255 = 0, 0.39, 0.80, 0.996 -> free, unknown, occupied, occupied
    world = load_map_server(write_yaml(tmp_path / "n.yaml", negate=1))
    assert world.occupied[-1].tolist() == [False, False, True, True]
    assert world.unknown[-1].tolist() == [False, True, False, False]
    # thresholds: occupied_thresh 0.5 makes the 100 pixel (occ 0.61) occupied, free_thresh 0.2 frees 205
    world = load_map_server(write_yaml(tmp_path / "t.yaml", occupied_thresh=0.5, free_thresh=0.2))
    assert world.occupied[-1].tolist() == [True, True, False, False]
    assert not world.unknown.any()
    # the cells become walls: boxes cover exactly the occupied cells, 1 m tall
    assert np.array_equal(rasterize_boxes(world.boxes, world.shape, 0.1, world.origin), world.occupied)
    assert np.allclose(world.boxes[:, 5], 1.0)


def test_load_png_and_wall_height(tmp_path: Path) -> None:
    from PIL import Image

    rgb = np.full((5, 6, 3), 255, dtype=np.uint8)
    rgb[0, :] = 0  # top row black: the highest-y row is a wall
    Image.fromarray(rgb).save(tmp_path / "map.png")
    world = load_map_server(write_yaml(tmp_path / "m.yaml", image="map.png", sapling_wall_height=2.5))
    assert world.occupied[-1].all() and not world.occupied[:-1].any()
    assert len(world.boxes) == 1
    assert np.allclose(world.boxes[0], [-1.0 + 0.3, 2.0 + 0.45, 1.25, 0.6, 0.1, 2.5])
    assert world.name == "m" and world.tour == () and world.rooms == ()
    # no sapling_start: the freest known-free cell, away from the wall and the map's edge
    assert tour_violations(world, [world.start[:2]], 0.0) == []


@pytest.mark.parametrize(("fields", "field", "text"), [
    ({"resolution": None}, "resolution", "missing field"),
    ({"image": None}, "image", "missing field"),
    ({"origin": None}, "origin", "missing field"),
    ({"resolution": -0.05}, "resolution", "-0.05"),
    ({"resolution": "fine"}, "resolution", "must be a finite number > 0, got 'fine'"),
    ({"origin": "[1.0]"}, "origin", "must be [x, y, yaw]"),
    ({"negate": 2}, "negate", "must be 0 or 1, got 2"),
    ({"occupied_thresh": 1.5}, "occupied_thresh", "1.5"),
    ({"free_thresh": 0.7}, "free_thresh", "must be below occupied_thresh 0.65, got 0.7"),
    ({"mode": "fancy"}, "mode", "choose one of: trinary, scale, raw"),
    ({"image": "nothere.pgm"}, "image", "does not exist"),
    ({"sapling_tour": "[1.0, 2.0, 3.0]"}, "sapling_tour", "2 per item"),
    ({"sapling_start": "[1.0, 2.0]"}, "sapling_start", "3 per item"),
    ({"sapling_wall_height": 0}, "sapling_wall_height", "must be a finite number in (0, 1e+06] [m], got 0"),
    ({"sapling_wall_height": 1e300}, "sapling_wall_height", "must be a finite number in (0, 1e+06] [m], got 1e+300"),
    ({"origin": "[1e300, 0.0, 0.0]"}, "origin", "finite numbers of magnitude <= 1e+06"),
    ({"sapling_start": "[1e7, 2.0, 0.0]"}, "sapling_start", "finite numbers of magnitude <= 1e+06"),
    ({"sapling_rooms": "[0, 0, 1, 1]", "sapling_room_names": "[a, b]"}, "sapling_room_names", "must list 1 names"),
    ({"sapling_doors": "[0.1, 0.1, 0.1]"}, "sapling_doors", "4 per item, got [0.1, 0.1, 0.1]"),
    ({"sapling_doors": "[-0.9, 2.1, -0.9, 2.1]"}, "sapling_doors", "doorway 0 (-0.9, 2.1, -0.9, 2.1)"),
    ({"sapling_doors": "[-0.9, 2.1, -0.7, 2.1, -0.9, 2.1, -0.9, 9.0]"}, "sapling_doors",
     "doorway 1 (-0.9, 2.1, -0.9, 9.0) (x0, y0, x1, y1) must have a width > 0 and lie inside the map [-1, -0.6] x "
     "[2, 2.4]"),
])
def test_load_errors_name_file_field_value(tmp_path: Path, fields: dict[str, object], field: str,
                                           text: str) -> None:
    write_pgm(tmp_path / "map.pgm", np.full((4, 4), 254))
    path = write_yaml(tmp_path / "bad.yaml", **fields)
    with pytest.raises(WorldFileError) as info:
        load_map_server(path)
    msg = str(info.value)
    assert str(path) in msg and f"{field}:" in msg and text in msg, msg
    assert isinstance(info.value, WorldError) and isinstance(info.value, MapFileError)
    assert isinstance(info.value, ValueError) and info.value.field == field


def test_load_errors_unreadable_image_and_missing_yaml(tmp_path: Path) -> None:
    (tmp_path / "map.png").write_bytes(b"\x89PNG\r\n\x1a\nthis is not a png")
    with pytest.raises(WorldFileError, match=r"map\.png: image: cannot read image"):
        load_map_server(write_yaml(tmp_path / "m.yaml", image="map.png"))
    with pytest.raises(WorldFileError, match=r"nothing\.yaml: cannot read map YAML"):
        load_map_server(tmp_path / "nothing.yaml")


def test_load_rejects_start_and_tour_near_walls(tmp_path: Path) -> None:
    pix = np.full((40, 40), 254)
    pix[:, 20] = 0  # a wall at x = -1 + 2.0 .. 2.1 (resolution 0.1)
    write_pgm(tmp_path / "map.pgm", pix)
    ok = load_map_server(write_yaml(tmp_path / "ok.yaml", sapling_start="[0.0, 4.0, 0.0]",
                                    sapling_tour="[0.0, 4.0, 0.0, 3.0]"))
    assert ok.start == (0.0, 4.0, 0.0) and ok.tour == ((0.0, 4.0), (0.0, 3.0))
    with pytest.raises(WorldFileError, match=r"sapling_start: start \(0.8, 4\) is within 0.45 m"):
        load_map_server(write_yaml(tmp_path / "s.yaml", sapling_start="[0.8, 4.0, 0.0]"))
    with pytest.raises(WorldFileError, match=r"sapling_tour: 1 segment\(s\) too close.*segment 0 \(0.000, 4.000\)"):
        load_map_server(write_yaml(tmp_path / "t.yaml", sapling_tour="[0.0, 4.0, 2.0, 4.0]"))


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    world = generate_building(2, "office", (14.0, 9.0))
    yaml_path, pgm_path = save_map_server(world, tmp_path / "office")
    assert yaml_path.name == "office.yaml" and pgm_path.name == "office.pgm"
    back = load_map_server(yaml_path)
    assert np.array_equal(back.occupied, world.occupied)
    assert not back.unknown.any()
    assert back.name == world.name and back.resolution == world.resolution and back.origin == world.origin
    assert np.allclose(back.start, world.start, atol=1e-6)
    assert np.allclose(back.tour, world.tour, atol=1e-6)
    assert [r.name for r in back.rooms] == [r.name for r in world.rooms]
    assert np.allclose([r[1:] for r in back.rooms], [r[1:] for r in world.rooms], atol=1e-6)
    assert len(back.doors) == len(world.doors) > 0
    assert np.allclose(back.doors, world.doors, atol=1e-6)
    assert np.array_equal(rasterize_boxes(back.boxes, back.shape, back.resolution, back.origin), back.occupied)


# -- the generator ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("kind", "size"), KINDS)
def test_generator_is_deterministic_per_seed(kind: str, size: tuple[float, float]) -> None:
    a, b = generate_building(4, kind, size), generate_building(4, kind, size)
    assert np.array_equal(a.occupied, b.occupied) and np.array_equal(a.boxes, b.boxes)
    assert a.tour == b.tour and a.start == b.start and a.rooms == b.rooms and a.labels == b.labels
    c = generate_building(5, kind, size)
    assert not np.array_equal(a.occupied, c.occupied)


@pytest.mark.parametrize(("kind", "size"), KINDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_generated_world_is_consistent_connected_and_toured(kind: str, size: tuple[float, float], seed: int) -> None:
    world = generate_building(seed, kind, size)
    res = world.resolution
    assert world.shape == (round(size[1] / res), round(size[0] / res))
    # boxes cover exactly the raster; outer walls close the building
    assert np.array_equal(rasterize_boxes(world.boxes, world.shape, res, world.origin), world.occupied)
    occ = world.occupied
    assert occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all()
    # every box is taller than the lidar plane, so the raster is what the lidar sees
    assert (world.boxes[:, 5] > LIDAR_MOUNT_POS[2]).all()
    assert len(world.labels) == len(world.boxes) and "wall" in world.labels
    # connectivity, checked here: inflate by the robot radius, flood fill from the start
    free = ndimage.distance_transform_edt(~np.pad(occ, 1, constant_values=True))[1:-1, 1:-1] * res > ROBOT_RADIUS
    labels, _ = ndimage.label(free)
    sx, sy, _ = world.start
    start_label = labels[int(sy / res), int(sx / res)]
    assert start_label > 0
    for room in world.rooms:
        cx, cy = room.center
        assert labels[int(cy / res), int(cx / res)] == start_label, room
    assert unreachable_rooms(world) == []
    # every doorway spans a gap of free cells, jamb to jamb, between two wall cells
    assert len(world.doors) >= len(world.rooms) - 1
    for d in world.doors:
        assert 1.2 - 1e-9 <= d.width <= 1.4 + 1e-9
        cx, cy = d.center
        assert not occ[int(cy / res), int(cx / res)], d
        ux, uy = (d.x1 - d.x0) / d.width, (d.y1 - d.y0) / d.width
        for (x, y), sign in (((d.x0, d.y0), -1), ((d.x1, d.y1), 1)):
            inside, outside = (x - sign * ux * res / 2, y - sign * uy * res / 2), (x + sign * ux * res / 2,
                                                                                 y + sign * uy * res / 2)
            assert not occ[int(inside[1] / res), int(inside[0] / res)]
            assert occ[int(outside[1] / res), int(outside[0] / res)], d
    # the tour starts at the start, visits every room's centre and keeps its clearance
    assert world.tour[0] == world.start[:2]
    for room in world.rooms:
        if room.name != "corridor":
            assert any(math.dist(room.center, q) < 1e-9 for q in world.tour), room
    assert tour_violations(world) == []
    assert tour_violations(world, [world.start[:2]], START_CLEARANCE) == []


@pytest.mark.parametrize(("kind", "size", "seed"), [("house", (16.0, 12.0), 0), ("office", (24.0, 14.0), 1)])
def test_tour_clearance_exact(kind: str, size: tuple[float, float], seed: int) -> None:
    world = generate_building(seed, kind, size)
    worst = min(exact_clearance(world, a, b) for a, b in zip(world.tour[:-1], world.tour[1:], strict=True))
    assert worst >= TOUR_CLEARANCE, worst


def test_checks_can_fail() -> None:
    world = generate_default()
    through_wall = [(1.0, 1.0), (15.0, 1.0)]
    problems = tour_violations(world, [(3.0, 3.0), *through_wall])
    assert problems and problems[-1].startswith("segment 1 (1.000, 1.000) -> (15.000, 1.000)")
    # two rooms with no door between them: the second is unreachable
    occ = np.zeros((60, 100), dtype=bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    occ[:, 50] = True
    sealed = World("sealed", np.zeros((0, 6)), occ, 0.05, (0.0, 0.0), (1.0, 1.5, 0.0),
                   rooms=(Room("a", 0.05, 0.05, 2.5, 2.95), Room("b", 2.55, 0.05, 4.95, 2.95)))
    assert [r.name for r in unreachable_rooms(sealed)] == ["b"]


def test_generator_errors() -> None:
    with pytest.raises(WorldError, match=r"unknown building kind 'castle'; choose one of: house, office"):
        generate_building(1, "castle")
    with pytest.raises(WorldError, match=r"size \(4\.0, 12\.0\) is out of range for kind 'office': each side must"):
        generate_building(1, "office", (4.0, 12.0))
    with pytest.raises(WorldError, match=r"resolution must be in \(0, 0.1\]"):
        generate_building(1, resolution=0.2)


def test_generator_accepts_a_generator() -> None:
    a = generate_building(np.random.default_rng(9), "house", (12.0, 9.0))
    b = generate_building(np.random.default_rng(9), "house", (12.0, 9.0))
    assert np.array_equal(a.occupied, b.occupied)


def test_world_validates_and_is_read_only() -> None:
    world = generate_building(0, "house", (8.0, 6.0))
    with pytest.raises(ValueError, match="read-only"):
        world.occupied[0, 0] = False
    with pytest.raises(WorldError, match="2 labels for 0 boxes"):
        World("w", np.zeros((0, 6)), np.zeros((2, 2), bool), 0.1, (0, 0), (0, 0, 0), labels=("a", "b"))
    with pytest.raises(WorldError, match="resolution must be > 0"):
        World("w", np.zeros((0, 6)), np.zeros((2, 2), bool), -0.1, (0, 0), (0, 0, 0))
    assert world.to_ros_grid().dtype == np.int8
    assert set(np.unique(world.to_ros_grid()).tolist()) == {0, 100}


# -- default world and registry ----------------------------------------------------------------------------
def test_default_world_is_the_shipped_map_file() -> None:
    assert DEFAULT_WORLD_YAML.is_file() and DEFAULT_WORLD_YAML.with_suffix(".pgm").is_file()
    world = resolve_world("default")
    assert world.source == str(DEFAULT_WORLD_YAML)
    gen = generate_default()
    # the shipped file is what generate_default() makes (python -m sim.worlds --write-default)
    assert np.array_equal(world.occupied, gen.occupied)
    assert np.allclose(world.tour, gen.tour, atol=1e-6) and np.allclose(world.start, gen.start, atol=1e-6)
    assert [r.name for r in world.rooms] == [r.name for r in gen.rooms] and len(world.rooms) >= 6
    assert world.size == (16.0, 12.0)
    assert np.array_equal(rasterize_boxes(world.boxes, world.shape, world.resolution, world.origin),
                          world.occupied)
    assert tour_violations(world) == [] and unreachable_rooms(world) == []
    assert resolve_world("default") is world  # cached


def test_every_registered_world_builds() -> None:
    for name in WORLDS:
        world = resolve_world(name)
        assert world.tour and world.rooms, name
        assert "boxes" in world.describe()


def test_resolve_world_errors_and_paths(tmp_path: Path) -> None:
    with pytest.raises(WorldError) as info:
        resolve_world("castle")
    assert str(info.value) == ("unknown world 'castle'; choose one of: " + ", ".join(WORLDS)
                               + "; or give the path of a ROS map_server .yaml file")
    world = generate_building(1, "house", (8.0, 6.0))
    assert resolve_world(world) is world
    yaml_path, _ = save_map_server(world, tmp_path / "mine")
    assert np.array_equal(resolve_world(str(yaml_path)).occupied, world.occupied)
    assert resolve_world(yaml_path).name == world.name
    with pytest.raises(WorldFileError, match="cannot read map YAML"):
        resolve_world(str(tmp_path / "missing.yaml"))


# -- MJCF -----------------------------------------------------------------------------------------------------
def test_world_mjcf_compiles_with_boxes_in_world_group() -> None:
    world = resolve_world("house")
    model = mujoco.MjModel.from_xml_string(world_mjcf(world))
    assert model.ngeom == len(world.boxes) + 1
    floor = model.geom("floor")
    assert floor.type[0] == mujoco.mjtGeom.mjGEOM_PLANE
    assert (model.geom_group == WORLD_GEOM_GROUP).all()
    assert (model.geom_bodyid == 0).all()  # static
    boxes = [i for i in range(model.ngeom) if model.geom_type[i] == mujoco.mjtGeom.mjGEOM_BOX]
    assert np.allclose(model.geom_pos[boxes], world.boxes[:, :3], atol=1e-6)
    assert np.allclose(2 * model.geom_size[boxes], world.boxes[:, 3:], atol=1e-6)
    assert model.geom(f"{world.labels[-1]}_{len(world.boxes) - 1}").id == boxes[-1]


def test_world_mjcf_with_a_robot_fragment() -> None:
    body = '<body name="probe" pos="1 1 0"><joint type="slide" name="px" axis="1 0 0"/>' \
           f'<geom type="sphere" size="0.1" group="{ROBOT_GEOM_GROUP}"/></body>'
    model = mujoco.MjModel.from_xml_string(world_mjcf(generate_default(), body, '<motor joint="px"/>'))
    assert model.nu == 1 and model.body("probe").id > 0
    model = mujoco.MjModel.from_xml_string(
        world_mjcf(generate_default(), body, '<actuator><motor joint="px"/></actuator>'))
    assert model.nu == 1


@pytest.mark.parametrize("as_text", [False, True])
def test_world_with_the_robot_model(as_text: bool) -> None:
    """world_spec (MjSpec, exact) and world_mjcf with the robot's fragments (MJCF text) give the same world."""
    world = resolve_world("default")
    model = (mujoco.MjModel.from_xml_string(world_mjcf(world, robot_body_xml(), robot_actuators_xml())) if as_text
             else world_spec(world).compile())
    exact = world_spec(world).compile()
    assert (model.ngeom, model.nbody, model.nu, model.njnt) == (exact.ngeom, exact.nbody, exact.nu, exact.njnt)
    np.testing.assert_allclose(model.geom_pos, exact.geom_pos, atol=1e-5)
    np.testing.assert_allclose(model.jnt_range, exact.jnt_range, atol=1e-5)
    np.testing.assert_allclose(model.actuator_gainprm, exact.actuator_gainprm, rtol=1e-5)
    data = mujoco.MjData(model)
    idx = RobotIndices.from_model(model)
    data.qpos[idx.base_qpos] = world.start
    mujoco.mj_forward(model, data)
    assert model.nu == 9
    robot_geoms = model.geom_bodyid > 0
    assert robot_geoms.any() and (model.geom_group[robot_geoms] == ROBOT_GEOM_GROUP).all()
    # at the start pose the robot touches nothing but (perhaps) the floor
    floor = model.geom("floor").id
    assert all(floor in (c.geom1, c.geom2) for c in data.contact[:data.ncon])


def test_all_names_exist() -> None:
    module = importlib.import_module("sim.worlds")
    for name in module.__all__:
        assert hasattr(module, name), name
    assert worlds_module.World is World
