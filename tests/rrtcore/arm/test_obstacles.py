"""Arm-scene obstacles: construction, inflation, AABBs and scene-dict parsing with errors that name the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rrtcore.arm.obstacles as obstacles_module
from rrtcore.arm.errors import ArmSceneError
from rrtcore.arm.obstacles import (
    BoxObstacle,
    CylinderObstacle,
    SphereObstacle,
    obstacle_from_dict,
    obstacles_from_list,
)


def test_every_name_in_all_imports() -> None:
    for name in obstacles_module.__all__:
        assert hasattr(obstacles_module, name), name


def test_parse_each_kind_and_round_trip() -> None:
    items = [
        {"type": "box", "center": [0.4, 0.0, 0.1], "size": [0.2, 0.1, 0.05]},
        {"type": "sphere", "center": [0.3, -0.2, 0.2], "radius": 0.05},
        {"type": "cylinder", "center": [0.5, 0.1, 0.0], "radius": 0.03, "height": 0.2},
    ]
    parsed = obstacles_from_list(items, source="scene.json")
    assert parsed == (
        BoxObstacle((0.4, 0.0, 0.1), (0.2, 0.1, 0.05)),
        SphereObstacle((0.3, -0.2, 0.2), 0.05),
        CylinderObstacle((0.5, 0.1, 0.0), 0.03, 0.2),
    )
    assert [ob.to_dict() for ob in parsed] == items
    assert [ob.kind for ob in parsed] == ["box", "sphere", "cylinder"]


def test_numpy_and_int_inputs_become_float_tuples() -> None:
    box = BoxObstacle(np.array([1, 2, 3]), np.array([1.0, 1.0, 1.0]))
    assert box.center == (1.0, 2.0, 3.0)
    assert all(isinstance(v, float) for v in box.center)
    assert hash(box) == hash(BoxObstacle((1.0, 2.0, 3.0), (1.0, 1.0, 1.0)))


def test_aabb_and_inflation() -> None:
    box = BoxObstacle((0.0, 0.0, 0.0), (0.2, 0.4, 0.6))
    lo, hi = box.inflated(0.01).aabb()
    np.testing.assert_allclose(lo, [-0.11, -0.21, -0.31])
    np.testing.assert_allclose(hi, [0.11, 0.21, 0.31])
    sphere = SphereObstacle((1.0, 0.0, 0.0), 0.1).inflated(0.02)
    assert sphere.radius == pytest.approx(0.12)
    np.testing.assert_allclose(sphere.aabb()[0], [0.88, -0.12, -0.12])
    cyl = CylinderObstacle((0.0, 0.0, 1.0), 0.1, 0.4).inflated(0.05)
    assert (cyl.radius, cyl.height) == pytest.approx((0.15, 0.5))
    np.testing.assert_allclose(cyl.aabb()[1], [0.15, 0.15, 1.25])


@pytest.mark.parametrize(
    ("item", "field", "fragment"),
    [
        ({"type": "cone", "center": [0, 0, 0]}, "obstacles[2].type", "choose one of: box, sphere, cylinder"),
        ({"center": [0, 0, 0], "size": [1, 1, 1]}, "obstacles[2].type", "unknown obstacle type None"),
        ({"type": "box", "center": [0, 0, 0], "size": [0.1, 0.2]}, "obstacles[2].size", "[0.1, 0.2]"),
        ({"type": "box", "center": [0, 0, 0], "size": [0.1, 0.0, 0.2]}, "obstacles[2].size", "positive"),
        ({"type": "box", "center": [0, 0, 0], "size": [0.1, -1, 0.2]}, "obstacles[2].size", "-1"),
        ({"type": "box", "center": [0, math.nan, 0], "size": [1, 1, 1]}, "obstacles[2].center", "nan"),
        ({"type": "box", "center": [0, 0, math.inf], "size": [1, 1, 1]}, "obstacles[2].center", "inf"),
        ({"type": "box", "center": "0 0 0", "size": [1, 1, 1]}, "obstacles[2].center", "'0 0 0'"),
        ({"type": "box", "center": [0, 0, True], "size": [1, 1, 1]}, "obstacles[2].center", "True"),
        ({"type": "box", "center": [0, 0, 0]}, "obstacles[2].size", "missing 'size'"),
        ({"type": "box", "center": [0, 0, 0], "size": [1, 1, 1], "sise": 1}, "obstacles[2].sise",
         "valid keys: type, center, size"),
        ({"type": "sphere", "center": [0, 0, 0], "radius": -0.1}, "obstacles[2].radius", "-0.1"),
        ({"type": "sphere", "center": [0, 0, 0], "radius": "big"}, "obstacles[2].radius", "'big'"),
        ({"type": "cylinder", "center": [0, 0, 0], "radius": 0.1, "height": 0}, "obstacles[2].height", "got 0"),
        ({"type": "cylinder", "center": [0, 0, 0], "radius": 0.1}, "obstacles[2].height", "missing 'height'"),
    ],
)
def test_parse_errors_name_the_field_and_value(item: dict, field: str, fragment: str) -> None:
    good = {"type": "sphere", "center": [0, 0, 0], "radius": 0.1}
    with pytest.raises(ArmSceneError) as info:
        obstacles_from_list([good, good, item], source="scenes/demo.json")
    assert info.value.field == field
    assert info.value.source == "scenes/demo.json"
    assert str(info.value).startswith(f"scenes/demo.json: {field}: ")
    assert fragment in str(info.value)


def test_not_a_dict_or_list() -> None:
    with pytest.raises(ArmSceneError, match=r"obstacles\[0\]: must be an object with a 'type'; got \[1, 2\]"):
        obstacles_from_list([[1, 2]])
    with pytest.raises(ArmSceneError, match=r"obstacles: must be a list of obstacles; got 'box'"):
        obstacles_from_list("box")
    with pytest.raises(ArmSceneError, match=r"table\.size"):
        obstacle_from_dict({"type": "box", "center": [0, 0, 0], "size": [1, 1]}, field="table")


def test_direct_construction_is_validated() -> None:
    with pytest.raises(ArmSceneError, match=r"center: must be 3 finite numbers \[m\]; got \(0.0, 1.0\)"):
        BoxObstacle((0.0, 1.0), (1.0, 1.0, 1.0))
    with pytest.raises(ArmSceneError, match=r"radius: must be a finite number > 0 \[m\]; got 0"):
        SphereObstacle((0.0, 0.0, 0.0), 0)
    with pytest.raises(ArmSceneError, match="height"):
        CylinderObstacle((0.0, 0.0, 0.0), 0.1, math.nan)


@pytest.mark.parametrize("height", [1e308, 1e20, 1e6 + 1])
def test_an_absurd_cylinder_is_refused_naming_the_field(height: float) -> None:
    """A 1e20 m cylinder was once "planned" straight through (the collision check lost it to rounding)."""
    d = {"type": "cylinder", "center": [0.3, 0.0, 0.4], "radius": 0.04, "height": height}
    with pytest.raises(ArmSceneError, match=r"obstacles\[0\]\.height: must be a finite number in \(0, 1e\+06\] \[m\]"):
        obstacles_from_list([d], source="s.json")


def test_an_obstacle_at_the_length_limit_can_still_be_inflated() -> None:
    d = {"type": "cylinder", "center": [0.3, 0.0, 0.4], "radius": 0.04, "height": 1e6}
    (ob,) = obstacles_from_list([d])
    assert ob.inflated(0.01).height == pytest.approx(1e6 + 0.02)
