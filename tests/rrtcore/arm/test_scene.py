"""Arm scenes: the JSON contract, defaults, the shipped scenes and errors that name file, field and value."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rrtcore.arm.scene as scene_module
from rrtcore.arm.constants import ARM_ACCEL_LIMITS, ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, ARM_VELOCITY_LIMITS
from rrtcore.arm.errors import ArmSceneError
from rrtcore.arm.obstacles import BoxObstacle, CylinderObstacle, SphereObstacle
from rrtcore.arm.scene import (
    DEFAULT_CLEARANCE,
    REPORT_ROTATION,
    SCENE_KEYS,
    ArmLimits,
    ArmScene,
    arm_scene_from_dict,
    load_arm_scene,
    resolve_arm_scene,
    shipped_arm_scenes,
)
from rrtcore.errors import SceneError

GOOD: dict[str, Any] = {
    "name": "t",
    "start": {"position": [0.3, -0.2, 0.55]},
    "goal": {"position": [0.3, 0.2, 0.55], "rotation": [[0, -1, 0], [1, 0, 0], [0, 0, 1]]},
    "obstacles": [{"type": "box", "center": [0.3, 0, 0.4], "size": [0.1, 0.1, 0.1]},
                  {"type": "sphere", "center": [0.2, 0, 0.7], "radius": 0.05},
                  {"type": "cylinder", "center": [0.3, 0, 0.45], "radius": 0.04, "height": 0.3}],
    "limits": {"velocity": [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]},
    "clearance": 0.02,
}


def test_every_name_in_all_imports() -> None:
    for name in scene_module.__all__:
        assert hasattr(scene_module, name), name


def test_parse_a_full_scene() -> None:
    scene = arm_scene_from_dict(GOOD, source="s.json")
    assert scene.name == "t" and scene.source == "s.json"
    assert scene.start_q is None and scene.start_position == (0.3, -0.2, 0.55)
    assert scene.goal_rotation == REPORT_ROTATION
    assert [type(ob) for ob in scene.obstacles] == [BoxObstacle, SphereObstacle, CylinderObstacle]
    assert scene.limits.velocity == (1.0,) * 6
    assert scene.limits.acceleration == pytest.approx(tuple(ARM_ACCEL_LIMITS))  # the other keys default
    assert scene.clearance == 0.02
    np.testing.assert_allclose(scene.goal_pose[:3, 3], [0.3, 0.2, 0.55])
    np.testing.assert_allclose(scene.start_pose[:3, :3], REPORT_ROTATION)  # type: ignore[index]


def test_defaults() -> None:
    scene = arm_scene_from_dict({"name": "d", "start": {"q": [0, 0, 0, 0, 0, 0]}, "goal": {"position": [0.3, 0, 0.5]}})
    assert scene.start_q == (0.0,) * 6 and scene.start_pose is None
    assert scene.goal_rotation == REPORT_ROTATION and scene.clearance == DEFAULT_CLEARANCE == 0.01
    assert scene.obstacles == ()
    assert scene.limits == ArmLimits()
    np.testing.assert_allclose(scene.limits.lower, ARM_LOWER_LIMITS)
    np.testing.assert_allclose(scene.limits.upper, ARM_UPPER_LIMITS)
    np.testing.assert_allclose(scene.limits.velocity, ARM_VELOCITY_LIMITS)


def test_round_trip_through_to_dict() -> None:
    scene = arm_scene_from_dict(GOOD)
    again = arm_scene_from_dict(json.loads(json.dumps(scene.to_dict())))
    assert again == scene


def test_a_nearly_orthonormal_rotation_is_projected() -> None:
    d = copy.deepcopy(GOOD)
    d["goal"]["rotation"] = [[0, -1, 0], [1, 0, 1e-8], [0, 0, 1]]
    rot = np.array(arm_scene_from_dict(d).goal_rotation)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-14)


def _with(path: str, value: Any) -> dict[str, Any]:
    """GOOD with the value at a dotted path ('goal.position', 'limits.velocity.2', 'obstacles.1.radius') replaced;
    value ``...`` deletes the key."""
    d = copy.deepcopy(GOOD)
    keys = path.split(".")
    node: Any = d
    for k in keys[:-1]:
        node = node[int(k)] if k.isdigit() else node[k]
    last: Any = int(keys[-1]) if keys[-1].isdigit() else keys[-1]
    if value is ...:
        del node[last]
    else:
        node[last] = value
    return d


BAD = [
    ("goal.position", [0.3, 0.2], "goal.position", "[0.3, 0.2]"),
    ("goal.position", [0.3, 0.2, "x"], "goal.position[2]", "'x'"),
    ("goal.position", ..., "goal.position", "missing"),
    ("limits.velocity.2", -1.0, "limits.velocity[2]", "-1.0"),
    ("limits.velocity.2", 99.0, "limits.velocity[2]", "99.0"),
    ("limits.acceleration", [1, 2, 3], "limits.acceleration", "[1, 2, 3]"),
    ("limits.lower", [-1, -1, -1, -1, -1, -4], "limits.lower[5]", "-4"),
    ("limits", {"lower": [0, 0, 1, 0, 0, 0], "upper": [1, 1, 0.5, 1, 1, 1]}, "limits.lower[2]", "below upper[2]"),
    ("limits.jerk", [1] * 6, "limits.jerk", "known keys: lower, upper, velocity, acceleration"),
    ("obstacles.1.radius", 0.0, "obstacles[1].radius", "0.0"),
    ("obstacles.1.radius", ..., "obstacles[1].radius", "missing"),
    ("obstacles.0.type", "cone", "obstacles[0].type", "'cone'"),
    ("obstacles", {"type": "box"}, "obstacles", "must be a list"),
    ("goal.rotation", [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "goal.rotation", "not a rotation matrix"),
    ("goal.rotation", [[1, 0, 0], [0, 2, 0], [0, 0, 1]], "goal.rotation", "not a rotation matrix"),
    ("start.rotation", [[1, 0], [0, 1]], "start.rotation", "3 x 3 rotation matrix"),
    ("start.rotation", [[1, 0, 0], [0, 1], [0, 0, 1]], "start.rotation[1]", "[0, 1]"),
    ("start.q", [0] * 6, "start", "exactly one of 'q'"),
    ("start.position", ..., "start", "exactly one of 'q'"),
    ("start.speed", 1, "start.speed", "known keys: q, position, rotation"),
    ("clearance", -0.1, "clearance", "-0.1"),
    ("clearance", "big", "clearance", "'big'"),
    ("name", "", "name", "non-empty string"),
    ("name", ..., "name", "missing required key"),
    ("table", {}, "table", "known keys: " + ", ".join(SCENE_KEYS)),
]


@pytest.mark.parametrize(("path", "value", "field", "shown"), BAD, ids=[f"{b[2]}:{b[3][:20]}" for b in BAD])
def test_bad_fields_are_named(path: str, value: Any, field: str, shown: str) -> None:
    with pytest.raises(ArmSceneError) as info:
        arm_scene_from_dict(_with(path, value), source="scene.json")
    assert info.value.field == field
    assert info.value.source == "scene.json"
    assert str(info.value).startswith(f"scene.json: {field}: ")
    assert shown in str(info.value)


def test_start_q_outside_the_limits_is_named() -> None:
    d = {"name": "q", "start": {"q": [0, 0, 0, 0, 2.5, 0]}, "goal": {"position": [0.3, 0, 0.5]}}
    with pytest.raises(ArmSceneError, match=r"start\.q\[4\]: 2\.5 rad is outside joint 5's limits"):
        arm_scene_from_dict(d)
    with pytest.raises(ArmSceneError, match=r"start\.rotation: a start given by joint angles"):
        arm_scene_from_dict({**d, "start": {"q": [0] * 6, "rotation": REPORT_ROTATION}})


def test_scene_limits_narrower_than_the_arm_are_checked_against_start_q() -> None:
    d = {"name": "q", "start": {"q": [0.5, 0, 0, 0, 0, 0]}, "goal": {"position": [0.3, 0, 0.5]},
         "limits": {"upper": [0.2, 1, 1, 1, 1, 1]}}
    with pytest.raises(ArmSceneError, match=r"start\.q\[0\]"):
        arm_scene_from_dict(d)


def test_not_an_object() -> None:
    with pytest.raises(ArmSceneError, match="a scene must be a JSON object"):
        arm_scene_from_dict([1, 2], source="x.json")


def test_files(tmp_path: Path) -> None:
    good = tmp_path / "good.json"
    good.write_text(json.dumps(GOOD))
    assert load_arm_scene(good).source == str(good)
    assert resolve_arm_scene(str(good)).name == "t"
    bad = tmp_path / "bad.json"
    bad.write_text("{\"name\": ")
    with pytest.raises(ArmSceneError, match=r"bad\.json: bad JSON at line 1"):
        load_arm_scene(bad)
    with pytest.raises(ArmSceneError, match="cannot read the file"):
        load_arm_scene(tmp_path / "missing.json")
    latin = tmp_path / "latin.json"
    latin.write_bytes(b'\xff{"name": "t"}')
    with pytest.raises(SceneError, match=r"latin\.json: the file is not UTF-8 text: byte 0xff at offset 0$"):
        load_arm_scene(latin)  # the same reader as the base planners' scenes: an ArmSceneError is a SceneError


def test_shipped_scenes_and_the_registry_error() -> None:
    names = shipped_arm_scenes()
    assert {"report_task", "cluttered"} <= set(names)
    for name in names:
        scene = resolve_arm_scene(name)
        assert isinstance(scene, ArmScene) and scene.name == name and scene.obstacles
    with pytest.raises(ArmSceneError) as info:
        resolve_arm_scene("no_such_scene")
    assert str(info.value) == ("no scene file 'no_such_scene' and no shipped arm scene of that name; shipped scenes: "
                               + ", ".join(names))


def test_report_task_is_the_reports_kind_of_task() -> None:
    scene = resolve_arm_scene("report_task")
    assert scene.start_rotation == scene.goal_rotation == REPORT_ROTATION
    assert len(scene.obstacles) == 1 and scene.obstacles[0].kind in ("box", "cylinder")
    assert len(resolve_arm_scene("cluttered").obstacles) >= 3
