"""A path planned from where the robot was is joined to where it is now without cutting corners."""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore import OccupancyGridChecker, path_length
from rrtcore.rejoin import rejoin_path

RES = 0.05


def _door_world(inflation: float = 0.0) -> OccupancyGridChecker:
    """10 x 10 m, free, with a wall at x = 5 (0.2 m thick) and a door at y in [4.5, 5.5]."""
    grid = np.zeros((200, 200), dtype=np.int8)
    xs = (np.arange(200) + 0.5) * RES
    wall_cols = (xs > 4.9) & (xs < 5.1)
    door_rows = (xs > 4.5) & (xs < 5.5)
    grid[np.ix_(~door_rows, wall_cols)] = 100
    return OccupancyGridChecker(grid, RES, (0.0, 0.0), inflation_radius=inflation)


def _free(path: np.ndarray, checker: OccupancyGridChecker) -> bool:
    return bool(checker.segments_free(path[:-1], path[1:]).all())


def test_a_robot_past_the_door_goes_back_through_it_not_through_the_wall() -> None:
    checker = _door_world()
    followed = np.array([[2.0, 5.0], [8.0, 5.0]])  # through the door
    asked_at = np.array([4.0, 5.0])  # before the door, when it asked
    new = np.array([asked_at, [4.0, 1.0], [2.0, 1.0]])  # back on the near side, down
    robot = np.array([6.0, 5.0])  # it drove on through the door meanwhile
    assert not checker.segment_free(robot, new[1])  # the corner a pursuit from here would cut
    out = rejoin_path(robot, followed, new, checker)
    np.testing.assert_allclose(out[0], robot)
    np.testing.assert_allclose(out[-1], new[-1])
    assert _free(out, checker)
    assert out.shape[0] >= 3  # it turned back at the door
    assert path_length(out) <= 2.0 + path_length(new) + 1e-9  # never longer than the way back plus the path


def test_in_the_open_it_heads_for_the_new_path_at_once() -> None:
    checker = _door_world()
    followed = np.array([[1.0, 1.0], [1.0, 9.0]])
    new = np.array([[1.0, 2.0], [3.0, 2.0], [4.0, 2.0]])
    robot = np.array([1.0, 3.0])
    out = rejoin_path(robot, followed, new, checker)
    np.testing.assert_allclose(out, [robot, new[-1]])
    assert _free(out, checker)


def test_a_robot_at_the_start_gets_the_path_unchanged() -> None:
    new = np.array([[1.0, 2.0], [3.0, 2.0], [3.0, 4.0]])
    out = rejoin_path(new[0] + 0.01, np.array([[1.0, 1.0], [1.0, 9.0]]), new, _door_world())
    np.testing.assert_array_equal(out, new)


def test_a_robot_inside_the_inflation_zone_first_backs_out_the_way_it_came() -> None:
    checker = _door_world(inflation=0.4)
    followed = np.array([[2.0, 5.0], [4.6, 5.0], [4.6, 6.0]])  # it has swung into the inflated wall face
    new = np.array([[3.0, 5.0], [3.0, 2.0]])
    robot = np.array([4.55, 5.8])
    assert not checker.point_free(robot)
    out = rejoin_path(robot, followed, new, checker)
    np.testing.assert_allclose(out[0], robot)
    # back along the followed path while every way out of the zone is blocked, then the new path
    np.testing.assert_allclose(out[1:3], [[4.6, 5.8], [4.6, 5.0]], atol=1e-9)  # (4.6, 5) faces the door: free
    np.testing.assert_allclose(out[-1], new[-1])
    assert checker.point_free(out[2]) and _free(out[2:], checker)


def test_the_way_back_never_goes_past_the_robots_own_place() -> None:
    # the followed path doubles back: where it asked projects onto the stretch before the robot
    checker = _door_world()
    followed = np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]])
    robot = np.array([3.0, 2.0])
    new = np.array([[2.0, 1.05], [2.0, 0.5]])
    out = rejoin_path(robot, followed, new, checker)
    np.testing.assert_allclose(out[0], robot)
    np.testing.assert_allclose(out[-1], new[-1])
    assert _free(out, checker)


def test_an_empty_new_path_is_refused() -> None:
    with pytest.raises(ValueError, match="empty"):
        rejoin_path([0.0, 0.0], np.zeros((0, 2)), np.zeros((0, 2)), _door_world())
