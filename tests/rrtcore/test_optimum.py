"""The visibility-graph optimum: the reference the optimising planners are measured against."""

from __future__ import annotations

import numpy as np
import pytest

from rrtcore import Problem, plan, resolve_scene
from rrtcore.bench.optimum import visibility_optimum


def test_goal_region_optimum_is_the_point_optimum_less_the_tolerance_on_an_open_approach() -> None:
    scene = resolve_scene("seed_2d")  # the last leg into the goal is a straight line in open space
    to_point = visibility_optimum(scene, region=False, samples=90)
    to_region = visibility_optimum(scene, samples=90)
    assert to_region == pytest.approx(to_point - scene.goal_tolerance, abs=1e-6)
    assert 53.8 < to_region < 53.95  # the "optimum about 53.9"


@pytest.mark.parametrize("planner", ["rrt_star", "informed_rrt_star"])
def test_optimising_planners_end_on_the_goal_ball_and_never_beat_the_optimum(planner: str) -> None:
    scene = resolve_scene("seed_2d")
    r = plan(Problem.from_scene(scene), planner, rng=11, max_nodes=3000, time_limit=None)
    assert r.success, r.message
    end_gap = float(np.linalg.norm(r.path[-1] - scene.goal))
    assert end_gap <= scene.goal_tolerance + 1e-9
    # no length is wasted inside the ball: the path enters it once, at its last point
    assert all(np.linalg.norm(p - scene.goal) > scene.goal_tolerance for p in r.path[:-1])
    assert r.path_length >= visibility_optimum(scene, samples=90) - 1e-6
