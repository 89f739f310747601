"""Base control: the path follower with its blockage test (the base controller's core,
:mod:`~.path_follower`) and the tour's simple waypoint follower (:mod:`~.waypoint_follower`)."""

from .path_follower import FollowState, PathFollower, PathFollowerOptions, points_near_path
from .waypoint_follower import FollowerOptions, WaypointFollower

__all__ = [
    "FollowState",
    "FollowerOptions",
    "PathFollower",
    "PathFollowerOptions",
    "WaypointFollower",
    "points_near_path",
]
