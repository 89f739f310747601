"""rrtcore: the RRT family as a fast, exact planning library (numpy + scipy, a numba-compiled core; no
processes, no I/O but files).

Quick start::

    from rrtcore import Problem, plan, resolve_scene
    problem = Problem.from_scene(resolve_scene("seed_2d"))
    result = plan(problem, "rrt_connect", rng=1)
    print(result.success, result.path_length, result.time_to_first_s)
"""

from .collision import CollisionChecker, ObstacleChecker
from .errors import OptionsError, PlannerError, RRTCoreError, SceneError
from .events import EventRecorder, TreeEvent
from .grid import OccupancyGridChecker
from .moved import MOVED as _MOVED
from .moved import install as _install_moved
from .planners import PLANNERS, get_planner, plan
from .problem import Problem
from .result import PlanResult, path_length
from .scene import Scene, load_scene, parse_scene, resolve_scene, shipped_scenes
from .smoothing import greedy_shortcut, random_shortcut, smooth_path

__all__ = [
    "PLANNERS",
    "CollisionChecker",
    "EventRecorder",
    "ObstacleChecker",
    "OccupancyGridChecker",
    "OptionsError",
    "PlanResult",
    "PlannerError",
    "Problem",
    "RRTCoreError",
    "Scene",
    "SceneError",
    "TreeEvent",
    "get_planner",
    "greedy_shortcut",
    "load_scene",
    "parse_scene",
    "path_length",
    "plan",
    "random_shortcut",
    "resolve_scene",
    "shipped_scenes",
    "smooth_path",
]

_install_moved(_MOVED)
