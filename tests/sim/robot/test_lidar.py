"""sim.robot.lidar: ranges against analytic distances in a box room, no returns, robot geoms, noise, frames, errors."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import sim.robot.lidar as lidar_module
from sim.robot.constants import NAMES, ROBOT_GEOM_GROUP
from sim.robot.lidar import Lidar, LidarError
from sim.worlds import World, rasterize_boxes, world_mjcf

# The room's inner faces [m]: x in [X0, X1], y in [Y0, Y1]; walls 0.2 m thick, 1 m tall.
X0, X1, Y0, Y1 = -2.0, 3.0, -1.5, 2.5
SENSOR = np.array([0.3, -0.2, 0.4])  # [m]
YAW = 0.7  # [rad]


def room_world(open_east: bool = False) -> World:
    t = 0.2
    cx, cy, w, h = 0.5 * (X0 + X1), 0.5 * (Y0 + Y1), X1 - X0, Y1 - Y0
    boxes = [[cx, Y0 - t / 2, 0.5, w + 2 * t, t, 1.0], [cx, Y1 + t / 2, 0.5, w + 2 * t, t, 1.0],
             [X0 - t / 2, cy, 0.5, t, h, 1.0]]
    if not open_east:
        boxes.append([X1 + t / 2, cy, 0.5, t, h, 1.0])
    origin, res = (X0 - 1.0, Y0 - 1.0), 0.05
    shape = (round((h + 2.0) / res), round((w + 2.0) / res))
    occ = rasterize_boxes(np.array(boxes), shape, res, origin)
    return World("room", np.array(boxes), occ, res, origin, (0.0, 0.0, 0.0))


def sensor_body(extra: str = "") -> str:
    return (f'<body name="sensor_body" pos="{SENSOR[0]} {SENSOR[1]} {SENSOR[2]}" euler="0 0 {YAW}">'
            f'<site name="sensor"/>{extra}</body>')


def compiled(open_east: bool = False, extra: str = "") -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(world_mjcf(room_world(open_east), sensor_body(extra)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def analytic(angles: np.ndarray, open_east: bool = False) -> np.ndarray:
    """(n,) distance from SENSOR along world angle YAW + angle to the first inner face; inf where none."""
    phi = YAW + angles
    dx, dy = np.cos(phi), np.sin(phi)
    x, y = SENSOR[0], SENSOR[1]
    with np.errstate(divide="ignore"):
        tx = np.where(dx > 0, (X1 - x) / dx, np.where(dx < 0, (X0 - x) / dx, np.inf))
        ty = np.where(dy > 0, (Y1 - y) / dy, np.where(dy < 0, (Y0 - y) / dy, np.inf))
    if open_east:  # no east wall; the north and south walls end at x = X1 + 0.2
        tx = np.where(dx > 0, np.inf, tx)
        ty = np.where(x + ty * dx > X1 + 0.2, np.inf, ty)
    return np.minimum(tx, ty)


def test_angles_cover_minus_pi_to_pi_exclusive() -> None:
    model, _ = compiled()
    lidar = Lidar(model, "sensor", n_beams=8)
    assert lidar.angles[0] == -math.pi and lidar.angle_min == -math.pi
    assert np.allclose(np.diff(lidar.angles), math.pi / 4) and lidar.angle_increment == math.pi / 4
    assert lidar.angles[-1] < math.pi - 1e-9


def test_ranges_match_analytic_distances() -> None:
    model, data = compiled()
    lidar = Lidar(model, "sensor", n_beams=360, max_range=20.0)
    ranges = lidar.scan(data)
    assert ranges.dtype == np.float32 and ranges.shape == (360,)
    expected = analytic(lidar.angles)
    assert np.isfinite(ranges).all()
    assert np.max(np.abs(ranges - expected)) < 1e-6
    x, y, yaw = lidar.pose2d(data)
    assert np.allclose([x, y, yaw], [SENSOR[0], SENSOR[1], YAW])
    pts = lidar.endpoints(data, ranges)
    on_face = (np.isclose(pts[:, 0], X0, atol=1e-5) | np.isclose(pts[:, 0], X1, atol=1e-5)
               | np.isclose(pts[:, 1], Y0, atol=1e-5) | np.isclose(pts[:, 1], Y1, atol=1e-5))
    assert on_face.all()


def test_fixed_frames_and_body_frames_agree_with_the_site() -> None:
    model, data = compiled()
    reference = Lidar(model, "sensor").scan(data)
    c, s = math.cos(YAW), math.sin(YAW)
    transform = np.eye(4)
    transform[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    transform[:3, 3] = SENSOR
    assert np.allclose(Lidar(model, transform).scan(data), reference, atol=1e-6)
    assert np.allclose(Lidar(model, "sensor_body").scan(data), reference, atol=1e-6)
    # a (3,) position keeps the world's axes: yaw 0
    fixed = Lidar(model, SENSOR, n_beams=4, max_range=20.0).scan(data)  # angles -pi, -pi/2, 0, pi/2
    assert np.allclose(fixed, [SENSOR[0] - X0, SENSOR[1] - Y0, X1 - SENSOR[0], Y1 - SENSOR[1]], atol=1e-6)


def test_no_return_is_inf_and_too_close_is_minus_inf() -> None:
    model, data = compiled(open_east=True)
    lidar = Lidar(model, "sensor", n_beams=720, max_range=20.0)
    ranges = lidar.scan(data)
    expected = analytic(lidar.angles, open_east=True)
    assert np.isinf(expected).any() and np.isfinite(expected).any()
    assert np.array_equal(np.isposinf(ranges), np.isinf(expected))
    finite = np.isfinite(expected)
    assert np.max(np.abs(ranges[finite] - expected[finite])) < 1e-6
    # beyond max_range: inf; the closed room at max_range 2.5 [m]
    model, data = compiled()
    lidar = Lidar(model, "sensor", n_beams=360, max_range=2.5)
    ranges = lidar.scan(data)
    expected = analytic(lidar.angles)
    assert np.array_equal(np.isposinf(ranges), expected > 2.5)
    # closer than min_range: -inf (REP 117)
    lidar = Lidar(model, "sensor", n_beams=360, max_range=20.0, min_range=1.8)
    ranges = lidar.scan(data)
    assert np.array_equal(np.isneginf(ranges), expected < 1.8)
    assert np.max(np.abs(ranges[expected >= 1.8] - expected[expected >= 1.8])) < 1e-6


def test_robot_geoms_are_ignored() -> None:
    # a robot-group box 0.2 m ahead of the sensor (and one enclosing it) in the sensor's own body
    extra = (f'<geom type="box" pos="0.2 0 0" size="0.05 0.3 0.1" group="{ROBOT_GEOM_GROUP}"/>'
             f'<geom type="sphere" size="0.1" group="{ROBOT_GEOM_GROUP}"/>')
    model, data = compiled(extra=extra)
    lidar = Lidar(model, "sensor", n_beams=360, max_range=20.0)
    assert np.max(np.abs(lidar.scan(data) - analytic(lidar.angles))) < 1e-6
    # the same geoms are hit when no group is excluded: the test can fail
    blind = Lidar(model, "sensor", n_beams=360, max_range=20.0, min_range=0.0, exclude_group=None)
    assert np.isclose(blind.scan(data)[180], 0.1, atol=1e-6)  # angle 0: the sphere from inside
    by_body = Lidar(model, "sensor", n_beams=360, max_range=20.0, exclude_group=None, exclude_body="sensor_body")
    assert np.max(np.abs(by_body.scan(data) - analytic(lidar.angles))) < 1e-6


def test_noise_has_the_given_std() -> None:
    model, data = compiled()
    std = 0.02
    lidar = Lidar(model, "sensor", n_beams=360, max_range=20.0, noise_std=std, rng=7)
    expected = analytic(lidar.angles)
    residuals = np.stack([lidar.scan(data) - expected for _ in range(100)]).ravel()  # 36000 samples
    assert abs(residuals.mean()) < 4 * std / math.sqrt(residuals.size)
    assert abs(residuals.std() / std - 1.0) < 0.03
    again = Lidar(model, "sensor", n_beams=360, max_range=20.0, noise_std=std, rng=7)
    assert np.array_equal(again.scan(data), Lidar(model, "sensor", noise_std=std, max_range=20.0, rng=7).scan(data))
    assert not np.array_equal(again.scan(data), again.scan(data))


def test_one_multiray_call_per_scan(monkeypatch: pytest.MonkeyPatch) -> None:
    model, data = compiled()
    lidar = Lidar(model, "sensor")
    calls = []
    real = mujoco.mj_multiRay

    def counting(*args: object) -> None:
        calls.append(args)
        real(*args)

    monkeypatch.setattr(lidar_module.mujoco, "mj_multiRay", counting)
    lidar.scan(data)
    lidar.scan(data)
    assert len(calls) == 2


def test_robot_does_not_see_itself() -> None:
    from sim.robot.model import RobotIndices
    from sim.worlds import resolve_world, world_spec

    world = resolve_world("default")
    model = world_spec(world).compile()
    data = mujoco.MjData(model)
    idx = RobotIndices.from_model(model)
    data.qpos[idx.base_qpos] = world.start
    mujoco.mj_forward(model, data)
    ranges = Lidar(model, NAMES.lidar_site).scan(data)
    # the start is START_CLEARANCE from every obstacle; the lidar is 0.2 m ahead of the base centre
    assert np.nanmin(np.where(np.isfinite(ranges), ranges, np.nan)) > 0.45 - 0.2 - 1e-6
    assert not np.isneginf(ranges).any()
    blind = Lidar(model, NAMES.lidar_site, exclude_group=None, min_range=0.0).scan(data)
    assert blind.min() < 0.25  # the arm column behind the lidar is hit when the robot group is not excluded


@pytest.mark.parametrize(("kwargs", "text"), [
    ({"frame": "nope"}, "no site or body named 'nope'; sites: sensor; bodies: world, sensor_body"),
    ({"n_beams": 0}, "n_beams must be an integer >= 1, got 0"),
    ({"max_range": -1.0}, "max_range must be a finite number > 0 [m], got -1.0"),
    ({"min_range": 9.0}, "min_range must be in [0, max_range=8.0) [m], got 9.0"),
    ({"noise_std": -0.1}, "noise_std must be a finite number >= 0 [m], got -0.1"),
    ({"noise_std": math.nan}, "noise_std must be a finite number"),
    ({"exclude_group": 6}, "exclude_group must be geom groups in 0..5 or None, got 6"),
    ({"exclude_body": "ghost"}, "exclude_body 'ghost' is not a body of the model; bodies: world, sensor_body"),
    ({"frame": np.zeros(2)}, "got an array of shape (2,)"),
    ({"frame": np.diag([1.0, 1.0, -1.0, 1.0])}, "must hold a rotation"),
])
def test_errors(kwargs: dict[str, object], text: str) -> None:
    model, _ = compiled()
    args = {"frame": "sensor", **kwargs}
    with pytest.raises(LidarError) as info:
        Lidar(model, **args)  # type: ignore[arg-type]
    assert text in str(info.value)
    assert isinstance(info.value, ValueError)


def test_all_names_exist() -> None:
    for name in lidar_module.__all__:
        assert hasattr(lidar_module, name), name
