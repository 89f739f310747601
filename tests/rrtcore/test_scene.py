"""The scene format: the shipped scenes load and are solvable, and every bad input gives a clear SceneError."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import ndimage

from rrtcore import Problem, SceneError, plan
from rrtcore.scene import Scene, load_scene, parse_scene, resolve_scene, shipped_scenes

SIX = ["boxes_3d", "cluttered_2d", "maze_2d", "seed_2d", "seed_2d_dynamic", "seed_3d"]


def base() -> dict[str, Any]:
    """A small valid 2D scene; tests break one thing at a time."""
    return {
        "name": "t", "description": "test scene", "dim": 2, "bounds": [[0, 10], [0, 10]],
        "start": [1, 1], "goal": [9, 9], "goal_tolerance": 0.5, "clearance": 0.5,
        "rectangles": [[4, 4, 2, 2]], "circles": [[2, 8, 1]],
    }


def base_3d() -> dict[str, Any]:
    return {
        "dim": 3, "bounds": [[0, 10], [0, 10], [0, 5]], "start": [1, 1, 1], "goal": [9, 9, 4],
        "clearance": 0.2, "boxes": [[4, 4, 0, 1, 1, 5]], "spheres": [[7, 2, 2, 1]],
    }


def write(tmp_path: Path, doc: Any, name: str = "scene.json") -> Path:
    """Write a document (dumped as JSON unless it is already text or bytes) and return its path."""
    path = tmp_path / name
    if isinstance(doc, bytes):
        path.write_bytes(doc)
    else:
        path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return path


def load_error(tmp_path: Path, doc: Any, match: str) -> SceneError:
    """Load a bad document from a file: the error must match and name the file."""
    path = write(tmp_path, doc)
    with pytest.raises(SceneError, match=match) as info:
        load_scene(path)
    err = info.value
    assert str(err).startswith(f"{path}: "), str(err)
    assert err.source == str(path)
    return err


def with_(doc: dict[str, Any], **changes: Any) -> dict[str, Any]:
    return {**doc, **changes}


def without(doc: dict[str, Any], key: str) -> dict[str, Any]:
    return {k: v for k, v in doc.items() if k != key}


# -- the shipped scenes ---------------------------------------------------------------------------
def test_shipped_scenes_lists_at_least_the_six() -> None:
    names = shipped_scenes()
    assert set(SIX) <= set(names)
    assert names == sorted(names)


@pytest.mark.parametrize("name", shipped_scenes())
def test_every_shipped_scene_loads_and_is_well_formed(name: str) -> None:
    scene = resolve_scene(name)
    assert isinstance(scene, Scene)
    assert scene.name == name
    assert len(scene.description) >= 40, "every shipped scene says what it is"
    assert scene.dim in (2, 3) and scene.bounds.shape == (scene.dim, 2)
    world = scene.checker(dynamic=True)
    assert world.point_free(scene.start) and world.point_free(scene.goal)
    assert not scene.checker().segment_free(scene.start, scene.goal), "no shipped scene is a straight line"
    # the raw file is plain JSON with only known fields: resolve by path gives the same scene
    again = load_scene(scene.source)
    np.testing.assert_array_equal(again.box_lo, scene.box_lo)
    np.testing.assert_array_equal(again.ball_radii, scene.ball_radii)


def test_seed_2d_has_exactly_the_report_numbers() -> None:
    s = resolve_scene("seed_2d")
    assert s.dim == 2
    np.testing.assert_array_equal(s.bounds, [[0, 50], [0, 30]])
    np.testing.assert_array_equal(s.start, [2, 2])
    np.testing.assert_array_equal(s.goal, [49, 24])
    assert s.clearance == 0.5 and s.goal_tolerance == 0.5
    assert s.box_lo.shape == (8, 2) and s.ball_centers.shape == (5, 2)
    rects = np.hstack([s.box_lo, s.box_hi - s.box_lo])
    np.testing.assert_array_equal(rects, [
        [0, 0, 1, 30], [0, 30, 50, 1], [1, 0, 50, 1], [50, 1, 1, 30],
        [14, 12, 8, 2], [18, 22, 8, 3], [26, 7, 2, 12], [32, 14, 10, 2],
    ])
    circles = np.hstack([s.ball_centers, s.ball_radii[:, None]])
    np.testing.assert_array_equal(circles, [[7, 12, 3], [46, 20, 2], [15, 5, 2], [37, 7, 3], [37, 23, 3]])
    assert not s.has_dynamic


def test_seed_2d_dynamic_is_seed_2d_plus_added_circles() -> None:
    seed, dyn = resolve_scene("seed_2d"), resolve_scene("seed_2d_dynamic")
    for attr in ("bounds", "start", "goal", "box_lo", "box_hi", "ball_centers", "ball_radii"):
        np.testing.assert_array_equal(getattr(dyn, attr), getattr(seed, attr), err_msg=attr)
    assert (dyn.clearance, dyn.goal_tolerance) == (seed.clearance, seed.goal_tolerance)
    assert dyn.has_dynamic and 2 <= dyn.dynamic_ball_centers.shape[0] <= 3
    assert dyn.dynamic_box_lo.shape == (0, 2)


def test_seed_2d_dynamic_invalidates_most_first_paths() -> None:
    scene = resolve_scene("seed_2d_dynamic")
    problem = Problem.from_scene(scene)
    added = scene.dynamic_checker()
    blocked = 0
    for seed in range(20):
        r = plan(problem, "rrt", rng=seed, goal_bias=0.2)
        assert r.success, r.message
        blocked += not added.segments_free(r.path[:-1], r.path[1:]).all()
    assert blocked >= 14, f"only {blocked}/20 first paths cross the added circles"


@pytest.mark.parametrize(("name", "dim", "clearance", "n_boxes", "n_balls"), [
    ("maze_2d", 2, 0.25, (8, 30), (0, 0)),
    ("cluttered_2d", 2, 0.3, (20, 50), (20, 50)),
    ("boxes_3d", 3, 0.2, (12, 20), (2, 6)),
    ("seed_3d", 3, 0.5, (4, 12), (5, 12)),
])
def test_new_scenes_have_the_designed_shape(name: str, dim: int, clearance: float,
                                            n_boxes: tuple[int, int], n_balls: tuple[int, int]) -> None:
    s = resolve_scene(name)
    assert s.dim == dim and s.clearance == clearance
    assert n_boxes[0] <= s.box_lo.shape[0] <= n_boxes[1]
    assert n_balls[0] <= s.ball_centers.shape[0] <= n_balls[1]
    if name == "cluttered_2d":
        assert 60 <= s.box_lo.shape[0] + s.ball_centers.shape[0] <= 80
        np.testing.assert_array_equal(s.start, [1, 1])
        np.testing.assert_array_equal(s.goal, [49, 49])
    if name == "seed_3d":
        np.testing.assert_array_equal(s.bounds, [[0, 50], [0, 30], [0, 20]])
        np.testing.assert_array_equal(s.start, [2, 2, 2])
        np.testing.assert_array_equal(s.goal, [49, 24, 18])


def _connected(scene: Scene, res: float, dynamic: bool = False) -> bool:
    """Start and goal cells in one face-connected component of the free cell centres."""
    axes = [np.arange(lo + res / 2, hi, res) for lo, hi in scene.bounds]
    grids = np.meshgrid(*axes, indexing="ij")
    centres = np.stack([g.ravel() for g in grids], axis=1)
    checker = scene.checker(dynamic=dynamic)
    free = np.concatenate([checker.points_free(c) for c in np.array_split(centres, len(centres) // 50_000 + 1)])
    labels, _ = ndimage.label(free.reshape(grids[0].shape))

    def label_of(p: np.ndarray) -> int:
        idx = np.clip(((p - scene.bounds[:, 0]) / res).astype(int), 0, [len(a) - 1 for a in axes])
        return int(labels[tuple(idx)])

    a, b = label_of(scene.start), label_of(scene.goal)
    return a > 0 and a == b


@pytest.mark.parametrize(("name", "res"), [
    ("seed_2d", 0.1), ("maze_2d", 0.1), ("cluttered_2d", 0.1), ("boxes_3d", 0.2), ("seed_3d", 0.5),
    ("seed_2d_dynamic", 0.1),
])
def test_shipped_scenes_are_solvable_on_a_grid(name: str, res: float) -> None:
    scene = resolve_scene(name)
    assert _connected(scene, res)
    if scene.has_dynamic:
        assert _connected(scene, res, dynamic=True)


def test_resolve_scene_takes_a_path(tmp_path: Path) -> None:
    path = write(tmp_path, base(), "mine.json")
    scene = resolve_scene(path)
    assert scene.name == "t" and scene.source == str(path)
    assert resolve_scene(str(path)).name == "t"
    # no "name": the file stem
    assert resolve_scene(write(tmp_path, without(base(), "name"), "stem.json")).name == "stem"


def test_defaults_and_3d(tmp_path: Path) -> None:
    s = load_scene(write(tmp_path, {"dim": 2, "bounds": [[0, 1], [0, 1]], "start": [0, 0], "goal": [1, 1]}))
    assert s.goal_tolerance == 0.5 and s.clearance == 0.0 and s.description == ""
    assert s.box_lo.shape == (0, 2) and s.ball_centers.shape == (0, 2) and not s.has_dynamic
    s3 = load_scene(write(tmp_path, base_3d()))
    assert s3.dim == 3 and s3.box_hi.tolist() == [[5, 5, 5]] and s3.ball_radii.tolist() == [1]


# -- bad inputs: each names the file, the field and the value -------------------------------------
BAD_2D: list[tuple[str, dict[str, Any], str]] = [
    ("unknown field", with_(base(), colour="red"),
     r"unknown field\(s\) colour; known fields: bounds, boxes, circles, clearance, description, dim, "),
    ("dim 4", with_(base(), dim=4), r": dim: must be 2 or 3, got 4$"),
    ("dim float", with_(base(), dim=2.0), r": dim: must be 2 or 3, got 2\.0$"),
    ("dim string", with_(base(), dim="2"), r': dim: must be 2 or 3, got "2"$'),
    ("dim bool", with_(base(), dim=True), r": dim: must be 2 or 3, got true$"),
    ("bounds count", with_(base(), bounds=[[0, 10]]), re.escape(": bounds: must be 2 pairs [lo, hi], got [[0, 10]]")),
    ("bounds not list", with_(base(), bounds=None), re.escape(": bounds: must be 2 pairs [lo, hi], got null")),
    ("bounds pair length", with_(base(), bounds=[[0, 10], [0, 5, 10]]),
     re.escape(": bounds[1]: must be a list of [lo, hi], got 3 values: [0, 5, 10]")),
    ("bounds pair not list", with_(base(), bounds=[1, 2]), re.escape(": bounds[0]: must be a list of [lo, hi], got 1")),
    ("bounds lo > hi", with_(base(), bounds=[[10, 0], [0, 10]]),
     re.escape(": bounds[0]: lo must be below hi, got [10, 0]")),
    ("bounds lo = hi", with_(base(), bounds=[[0, 10], [5, 5]]),
     re.escape(": bounds[1]: lo must be below hi, got [5, 5]")),
    ("bounds value", with_(base(), bounds=[[0, 10], [0, "ten"]]),
     re.escape(': bounds[1][1]: must be a finite number in [-1e+06, 1e+06] [m], got "ten"')),
    ("start length", with_(base(), start=[1, 1, 1]),
     re.escape(": start: must be a list of 2 numbers, got 3 values: [1, 1, 1]")),
    ("start not list", with_(base(), start="here"),
     re.escape(': start: must be a list of 2 numbers, got "here"') + "$"),
    ("start non-number", with_(base(), start=[1, "x"]),
     re.escape(': start[1]: must be a finite number in [-1e+06, 1e+06] [m], got "x"')),
    ("start bool", with_(base(), start=[True, 1]),
     re.escape(": start[0]: must be a finite number in [-1e+06, 1e+06] [m], got true")),
    ("start null", with_(base(), start=[1, None]),
     re.escape(": start[1]: must be a finite number in [-1e+06, 1e+06] [m], got null")),
    ("start outside", with_(base(), start=[11, 1]),
     re.escape(": start: [11.0, 1.0] is outside the bounds [[0.0, 10.0], [0.0, 10.0]]")),
    ("goal outside", with_(base(), goal=[9, -0.5]),
     re.escape(": goal: [9.0, -0.5] is outside the bounds [[0.0, 10.0], [0.0, 10.0]]")),
    ("start in rectangles[4]", with_(base(), rectangles=[[0, 9, 1, 1]] * 4 + [[4, 4, 2, 2]], start=[5, 5]),
     re.escape(": start: [5.0, 5.0] is inside an obstacle: rectangles[4] [x, y, w, h] = [4.0, 4.0, 2.0, 2.0] "
               "inflated by clearance 0.5")),
    ("start in the inflation only", with_(base(), start=[3.6, 5]),
     re.escape(": start: [3.6, 5.0] is inside an obstacle: rectangles[0] [x, y, w, h] = [4.0, 4.0, 2.0, 2.0] "
               "inflated by clearance 0.5")),
    ("goal in circles[1]", with_(base(), circles=[[2, 8, 1], [9, 8, 1.5]]),
     re.escape(": goal: [9.0, 9.0] is inside an obstacle: circles[1] [x, y, r] = [9.0, 8.0, 1.5] "
               "inflated by clearance 0.5")),
    ("goal in a dynamic circle", with_(base(), dynamic={"add_circles": [[8.5, 9, 0.25]]}),
     re.escape(": goal: [9.0, 9.0] is inside an obstacle: dynamic.add_circles[0] [x, y, r] = [8.5, 9.0, 0.25] "
               "inflated by clearance 0.5")),
    ("start in a dynamic rectangle", with_(base(), dynamic={"add_rectangles": [[0, 0, 3, 3]]}),
     re.escape(": start: [1.0, 1.0] is inside an obstacle: dynamic.add_rectangles[0]")),
    ("negative rectangle size", with_(base(), rectangles=[[4, 4, 2, 2], [4, 4, -2, 2]]),
     re.escape(": rectangles[1]: sizes must be positive, got [x, y, w, h] = [4, 4, -2, 2]")),
    ("zero rectangle size", with_(base(), rectangles=[[4, 4, 2, 0]]),
     re.escape(": rectangles[0]: sizes must be positive, got [x, y, w, h] = [4, 4, 2, 0]")),
    ("rectangle arity", with_(base(), rectangles=[[4, 4, 2]]),
     re.escape(": rectangles[0]: must be a list of [x, y, w, h], got 3 values: [4, 4, 2]")),
    ("rectangle value", with_(base(), rectangles=[[4, 4, 2, "2"]]),
     re.escape(': rectangles[0][3]: must be a finite number in [-1e+06, 1e+06] [m], got "2"')),
    ("rectangles not list", with_(base(), rectangles={"a": 1}),
     re.escape(': rectangles: must be a list of [x, y, w, h], got {"a": 1}')),
    ("zero radius", with_(base(), circles=[[2, 8, 0]]),
     re.escape(": circles[0]: radius must be positive, got [x, y, r] = [2, 8, 0]")),
    ("negative radius", with_(base(), circles=[[2, 8, 1], [5, 8, -1]]),
     re.escape(": circles[1]: radius must be positive, got [x, y, r] = [5, 8, -1]")),
    ("circle arity", with_(base(), circles=[[2, 8]]),
     re.escape(": circles[0]: must be a list of [x, y, r], got 2 values: [2, 8]")),
    ("negative clearance", with_(base(), clearance=-0.1), r": clearance: must be >= 0, got -0\.1$"),
    ("clearance string", with_(base(), clearance="0.5"),
     r': clearance: must be a finite number in \[-1e\+06, 1e\+06\] \[m\], got "0\.5"$'),
    ("negative goal_tolerance", with_(base(), goal_tolerance=-1), r": goal_tolerance: must be >= 0, got -1$"),
    ("boxes in dim 2", with_(base(), boxes=[[1, 1, 1, 1, 1, 1]]),
     r": boxes: is for dim 3 scenes; a dim 2 scene uses 'rectangles'$"),
    ("spheres in dim 2", with_(base(), spheres=[]), r": spheres: is for dim 3 scenes; a dim 2 scene uses 'circles'$"),
    ("unknown dynamic key", with_(base(), dynamic={"add_cubes": [[1, 1, 1]]}),
     r": dynamic: unknown field\(s\) add_cubes; a dim 2 scene knows add_circles, add_rectangles$"),
    ("3D dynamic key in 2D", with_(base(), dynamic={"add_boxes": []}),
     r": dynamic: unknown field\(s\) add_boxes; a dim 2 scene knows add_circles, add_rectangles$"),
    ("dynamic not object", with_(base(), dynamic=[]), r": dynamic: must be an object, got \[\]$"),
    ("dynamic bad radius", with_(base(), dynamic={"add_circles": [[5, 5, 0]]}),
     re.escape(": dynamic.add_circles[0]: radius must be positive, got [x, y, r] = [5, 5, 0]")),
    ("dynamic bad size", with_(base(), dynamic={"add_rectangles": [[5, 5, 1, -1]]}),
     re.escape(": dynamic.add_rectangles[0]: sizes must be positive, got [x, y, w, h] = [5, 5, 1, -1]")),
    ("name empty", with_(base(), name=""), r': name: must be a non-empty string, got ""$'),
    ("name number", with_(base(), name=7), r": name: must be a non-empty string, got 7$"),
    ("description not a string", with_(base(), description=["a", "b"]),
     re.escape(': description: must be a string, got ["a", "b"]')),
]


@pytest.mark.parametrize(("doc", "match"), [(d, m) for _, d, m in BAD_2D], ids=[i for i, _, _ in BAD_2D])
def test_bad_scene_gives_a_clear_scene_error(tmp_path: Path, doc: dict[str, Any], match: str) -> None:
    load_error(tmp_path, doc, match)


@pytest.mark.parametrize("key", ["dim", "bounds", "start", "goal"])
def test_missing_required_field(tmp_path: Path, key: str) -> None:
    err = load_error(tmp_path, without(base(), key),
                     rf": {key}: is missing \(required: dim, bounds, start, goal\)$")
    assert err.field == key


def test_3d_specific_errors(tmp_path: Path) -> None:
    load_error(tmp_path, with_(base_3d(), circles=[[1, 1, 1]]),
               r": circles: is for dim 2 scenes; a dim 3 scene uses 'spheres'$")
    load_error(tmp_path, with_(base_3d(), rectangles=[]),
               r": rectangles: is for dim 2 scenes; a dim 3 scene uses 'boxes'$")
    load_error(tmp_path, with_(base_3d(), start=[1, 1]),
               re.escape(": start: must be a list of 3 numbers, got 2 values: [1, 1]"))
    load_error(tmp_path, with_(base_3d(), boxes=[[4, 4, 0, 1, 1]]),
               re.escape(": boxes[0]: must be a list of [x, y, z, dx, dy, dz], got 5 values"))
    load_error(tmp_path, with_(base_3d(), boxes=[[4, 4, 0, 1, 0, 5]]),
               re.escape(": boxes[0]: sizes must be positive, got [x, y, z, dx, dy, dz] = [4, 4, 0, 1, 0, 5]"))
    load_error(tmp_path, with_(base_3d(), spheres=[[7, 2, 2, -1]]),
               re.escape(": spheres[0]: radius must be positive, got [x, y, z, r] = [7, 2, 2, -1]"))
    load_error(tmp_path, with_(base_3d(), goal=[7, 2, 2.5]),
               re.escape(": goal: [7.0, 2.0, 2.5] is inside an obstacle: spheres[0] [x, y, z, r] = [7.0, 2.0, 2.0, 1.0]"
                         " inflated by clearance 0.2"))
    load_error(tmp_path, with_(base_3d(), dynamic={"add_boxes": [[8, 8, 3, 2, 2, 2]]}),
               re.escape(": goal: [9.0, 9.0, 4.0] is inside an obstacle: dynamic.add_boxes[0]"))
    load_error(tmp_path, with_(base_3d(), dynamic={"add_rectangles": []}),
               r": dynamic: unknown field\(s\) add_rectangles; a dim 3 scene knows add_boxes, add_spheres$")
    load_error(tmp_path, with_(base_3d(), bounds=[[0, 10], [0, 10]]), re.escape(": bounds: must be 3 pairs [lo, hi]"))


def test_bad_json_gives_line_and_column(tmp_path: Path) -> None:
    text = '{"dim": 2,\n  "bounds": [[0, 10] [0, 10]]}'
    load_error(tmp_path, text, r": bad JSON at line 2 column 22: Expecting ',' delimiter$")
    load_error(tmp_path, "", r": bad JSON at line 1 column 1: Expecting value$")


def test_top_level_must_be_an_object(tmp_path: Path) -> None:
    load_error(tmp_path, "[1, 2]", r": the top level must be a JSON object, got list$")
    load_error(tmp_path, '"scene"', r": the top level must be a JSON object, got str$")


def test_non_finite_and_huge_numbers(tmp_path: Path) -> None:
    # Python's json reads NaN, Infinity and integers of any size
    text = json.dumps(base()).replace('"start": [1, 1]', '"start": [NaN, 1]')
    load_error(tmp_path, text, re.escape(": start[0]: must be a finite number in [-1e+06, 1e+06] [m], got NaN"))
    text = json.dumps(base()).replace('"clearance": 0.5', '"clearance": Infinity')
    load_error(tmp_path, text, re.escape(": clearance: must be a finite number in [-1e+06, 1e+06] [m], got Infinity"))
    huge = "1" + "0" * 400
    text = json.dumps(base()).replace('"goal": [9, 9]', f'"goal": [9, {huge}]')
    load_error(tmp_path, text, re.escape(f": goal[1]: must be a finite number in [-1e+06, 1e+06] [m], got {huge}"))


def test_absurd_lengths_are_refused_naming_the_field(tmp_path: Path) -> None:
    """Beyond LARGEST_LENGTH_M (1000 km) a value is a typo: 1e300 once overflowed the planner's arithmetic."""
    text = json.dumps(with_(base(), bounds=[[0, 1e300], [0, 10]]))
    load_error(tmp_path, text, re.escape(": bounds[0][1]: must be a finite number in [-1e+06, 1e+06] [m], got 1e+300"))
    text = json.dumps(with_(base(), circles=[[5, 5, 2e6]]))
    load_error(tmp_path, text, re.escape(": circles[0][2]: must be a finite number in [-1e+06, 1e+06] [m]"))
    at_limit = with_(base(), bounds=[[-1e6, 1e6], [0, 10]])  # at the limit: accepted
    assert load_scene(write(tmp_path, at_limit)).bounds[0, 0] == -1e6


def test_unreadable_files(tmp_path: Path) -> None:
    missing = tmp_path / "nope.json"
    with pytest.raises(SceneError, match=re.escape(f"{missing}: cannot read the file: No such file or directory")):
        load_scene(missing)
    with pytest.raises(SceneError, match=re.escape(f"{tmp_path}: cannot read the file: Is a directory")):
        load_scene(tmp_path)
    load_error(tmp_path, b'\xff{"dim": 2}', r": the file is not UTF-8 text: byte 0xff at offset 0$")


def test_resolve_unknown_name_lists_the_shipped_scenes(tmp_path: Path) -> None:
    listing = ", ".join(shipped_scenes())
    with pytest.raises(SceneError, match=re.escape(f"no scene file 'nope' and no shipped scene of that name; "
                                                   f"shipped scenes: {listing}")) as info:
        resolve_scene("nope")
    for name in SIX:
        assert name in str(info.value)
    with pytest.raises(SceneError, match="no scene file"):
        resolve_scene(tmp_path / "missing.json")
    # a bad file reached through resolve_scene names the file too
    bad = write(tmp_path, with_(base(), clearance=-1), "bad.json")
    with pytest.raises(SceneError, match=re.escape(f"{bad}: clearance: must be >= 0, got -1")):
        resolve_scene(bad)


def test_parse_scene_errors_name_the_source_and_field() -> None:
    with pytest.raises(SceneError, match=r"^<memory>: clearance: must be >= 0, got -2$") as info:
        parse_scene(with_(base(), clearance=-2))
    assert info.value.source == "<memory>" and info.value.field == "clearance"
    with pytest.raises(SceneError, match=r"^given\.json: dim: must be 2 or 3, got 1$") as info:
        parse_scene(with_(base(), dim=1), source="given.json")
    assert info.value.field == "dim"
    assert isinstance(info.value, ValueError)
