"""Follow a planned base path and notice when something new blocks it: the base controller's core.

Holonomic pure pursuit on the polyline (speed limited, slowing into the goal), plus a blockage test:
scan returns (world points) closer than ``clearance`` to the part of the path still ahead (from
``ignore_near`` to ``lookahead`` beyond the robot's progress) mean the path is blocked: the controller stops
and the caller asks for a new plan (the report's dynamic replanning). The first ``ignore_near`` metres are
not watched: a wall the robot already stands next to (a start inside the inflation zone) is not news, and
stopping there would block every new path from that spot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrtcore.polyline import arc_lengths, point_at

from ..robot.constants import BASE, BASE_VELOCITY_LIMITS

__all__ = ["FollowState", "PathFollower", "PathFollowerOptions", "points_near_path"]

_COS_60 = 0.5


@dataclass(frozen=True)
class PathFollowerOptions:
    """speed [m/s]; goal_tolerance [m]; carrot: pursuit distance along the path [m]; clearance: a scan point
    closer than this to the path ahead blocks it [m]; lookahead: how much of the path ahead is watched [m];
    k_yaw [1/s]: heading gain (the base turns to face where it drives); ignore_near: the first metres of the
    path ahead, where scan points do not block [m]; turn_first [rad], turn_room [m], turn_ramp [m]: the
    base is holonomic, so it need not face where it drives, and only turning sweeps its corners (0.32 m
    from the centre) outside the path's inflated corridor. With no scan point within ``turn_room +
    turn_ramp`` of the centre, a heading error beyond ``turn_first`` slows it with the error's cosine, to a
    turn on the spot at 90 deg (driving off while turning swung a corner into a door jamb). Its turn rate
    is limited by the room: none with a scan point within ``turn_room``, full with none within ``turn_room + turn_ramp``
    (turning at full rate as it drove back out of a doorway it had overshot swung a corner into the jamb);
    with no room it drives along the path facing as it is and turns once it has room;
    stop_margin [m], brake [m/s^2], react_s [s]: scan points the base's box (``BASE``: 0.5 x 0.4 m, at the
    pose's yaw) is driving toward (within 60 deg of the way it moves) limit its speed to what stops it
    ``stop_margin`` short of each (braking at ``brake`` after ``react_s``; what closes the gap is the speed
    times the cosine of that angle), and one within
    ``stop_margin`` stops it: "reached" within ``near_goal`` [m] of the goal (a wall seen late next to it),
    "blocked" farther out. The box, not a circle: a base that is not facing the way it drives leads with a
    side or a corner (0.32 m from the centre). The speed limit, because at cruise speed the base needs
    0.15 m to stop: a guard that only stopped it 5 cm short hit a corner of furniture seen late."""

    speed: float = 0.45
    goal_tolerance: float = 0.2
    carrot: float = 0.4
    clearance: float = 0.25
    lookahead: float = 2.0
    k_yaw: float = 2.0
    ignore_near: float = 0.3
    stop_margin: float = 0.04
    brake: float = 0.8
    react_s: float = 0.1
    turn_first: float = math.pi / 4
    turn_room: float = 0.42
    turn_ramp: float = 0.1
    near_goal: float = 0.6

    def __post_init__(self) -> None:
        if not self.ignore_near >= 0:
            raise ValueError(f"PathFollowerOptions.ignore_near must be >= 0, got {self.ignore_near!r}")
        if not 0 < self.turn_first < math.pi / 2:
            raise ValueError(f"PathFollowerOptions.turn_first must be in (0, pi/2) [rad], got {self.turn_first!r}")
        for name in ("speed", "goal_tolerance", "carrot", "clearance", "lookahead", "k_yaw", "stop_margin", "brake",
                     "react_s", "near_goal", "turn_room", "turn_ramp"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PathFollowerOptions.{name} must be > 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class FollowState:
    """What the follower says each step: the command and the state ("following", "reached", "blocked")."""

    state: str
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0
    reason: str = ""


def points_near_path(points: NDArray[np.float64], path: NDArray[np.float64], radius: float) -> NDArray[np.bool_]:
    """(n,) True where a point (n, 2) is within ``radius`` of the polyline ``path`` (k, 2), vectorised."""
    if path.shape[0] < 2 or points.shape[0] == 0:
        return np.zeros(points.shape[0], dtype=bool)
    a, b = path[:-1], path[1:]  # (s, 2)
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-18)
    t = np.clip(((points[:, None, :] - a) * d).sum(axis=2) / dd, 0.0, 1.0)  # (n, s)
    closest = a + t[..., None] * d
    dist2 = ((points[:, None, :] - closest) ** 2).sum(axis=2)
    return (dist2 <= radius * radius).any(axis=1)


def _gaps_ahead(rel: NDArray[np.float64], yaw: float,
                direction: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """For each point ``rel`` (n, 2) [m, world axes, from the base centre] that the base's box at ``yaw``,
    moving along the unit vector ``direction``, drives toward (within 60 deg): its distance [m] from the box
    and the cosine of that angle (the share of the speed that closes the gap); (inf, 1) for the others."""
    c, s = math.cos(yaw), math.sin(yaw)
    bx = c * rel[:, 0] + s * rel[:, 1]
    by = -s * rel[:, 0] + c * rel[:, 1]
    gx = bx - np.clip(bx, -BASE.length / 2, BASE.length / 2)  # from the nearest point of the box
    gy = by - np.clip(by, -BASE.width / 2, BASE.width / 2)
    gap = np.hypot(gx, gy)
    ux, uy = c * direction[0] + s * direction[1], -s * direction[0] + c * direction[1]
    closing = gx * ux + gy * uy
    toward = closing > _COS_60 * gap
    return np.where(toward, gap, np.inf), np.where(toward, closing / np.maximum(gap, 1e-12), 1.0)


class PathFollower:
    """Follows one path (k, 2) [m]; :meth:`step` takes the pose and (optionally) the scan's world points."""

    def __init__(self, path: ArrayLike, options: PathFollowerOptions | None = None) -> None:
        self.path = np.asarray(path, dtype=float).reshape(-1, 2)
        if self.path.shape[0] < 1:
            raise ValueError("a path needs at least one point")
        self.options = options or PathFollowerOptions()
        self._cum = arc_lengths(self.path)  # arc length at each vertex
        self.progress = 0.0  # arc length of the closest point reached so far [m]
        self._speed = 0.0  # [m/s] the speed last commanded

    @property
    def length(self) -> float:
        return float(self._cum[-1])

    def _point_at(self, s: float) -> NDArray[np.float64]:
        return point_at(self.path, self._cum, s)[1]

    def _project(self, p: NDArray[np.float64]) -> float:
        """Arc length of the point of the path closest to p, not going back behind ``progress``."""
        if self.path.shape[0] < 2:
            return 0.0
        a, b = self.path[:-1], self.path[1:]
        d = b - a
        dd = np.maximum((d * d).sum(axis=1), 1e-18)
        t = np.clip(((p - a) * d).sum(axis=1) / dd, 0.0, 1.0)
        dist = np.linalg.norm(a + t[:, None] * d - p, axis=1)
        s = self._cum[:-1] + t * np.sqrt(dd)
        dist = np.where(s + 1e-9 >= self.progress - self.options.carrot, dist, np.inf)
        return float(s[int(np.argmin(dist))])

    def ahead(self, skip: float = 0.0) -> NDArray[np.float64]:
        """The part of the path from ``skip`` [m] past the current progress to ``lookahead`` past it, (m, 2)."""
        s1 = min(self.progress + self.options.lookahead, self.length)
        s0 = min(self.progress + skip, s1)
        inner = self.path[(self._cum > s0) & (self._cum < s1)]
        return np.vstack([self._point_at(s0), inner, self._point_at(s1)])

    def step(self, x: float, y: float, yaw: float, scan_points: NDArray[np.float64] | None = None) -> FollowState:
        """The body-frame command for this pose; "blocked" when scan points lie on the path ahead."""
        o = self.options
        p = np.array([x, y])
        self.progress = max(self.progress, self._project(p))
        goal = self.path[-1]
        if np.linalg.norm(goal - p) <= o.goal_tolerance:
            return FollowState("reached", reason=f"within {o.goal_tolerance:g} m of the goal")
        if scan_points is not None and scan_points.shape[0]:
            near = points_near_path(scan_points, self.ahead(o.ignore_near), o.clearance)
            if near.any():
                q = scan_points[int(np.argmax(near))]
                return FollowState("blocked", reason=f"an obstacle at ({q[0]:.2f}, {q[1]:.2f}) is on the path ahead")
        carrot = self._point_at(self.progress + o.carrot)
        delta = carrot - p
        dist = float(np.linalg.norm(delta))
        remaining = float(np.linalg.norm(goal - p))
        seen = scan_points is not None and scan_points.shape[0] > 0
        if seen:  # scan points from the centre, once: the stop guard and the turning rule both use them
            rel = scan_points - p
        gap_ahead = math.inf  # [m] from the box to the nearest scan point it drives toward
        if seen and dist > 1e-9:
            gaps, cos_toward = _gaps_ahead(rel, yaw, delta / dist)
            k = int(np.argmin(gaps))
            gap_ahead = float(gaps[k])
            if gap_ahead < o.stop_margin:  # the path has led it next to something it did not know of when planned
                self._speed = 0.0
                q = scan_points[k]
                where = f"({q[0]:.2f}, {q[1]:.2f})"
                if remaining <= o.near_goal:
                    return FollowState("reached", reason=f"stopped {remaining:.2f} m short of the goal: an obstacle "
                                                         f"at {where} is within {o.stop_margin:g} m of the base ahead")
                return FollowState("blocked",
                                   reason=f"an obstacle at {where} is within {o.stop_margin:g} m of the base ahead")
        speed = min(o.speed, BASE_VELOCITY_LIMITS[0], 0.5 * remaining + 0.05)
        if math.isfinite(gap_ahead):  # able to stop short of everything ahead: its closing speed v cos(angle)
            ahead = np.isfinite(gaps)
            cos_a = cos_toward[ahead]
            to_stop = np.maximum(gaps[ahead] - o.stop_margin - self._speed * cos_a * o.react_s, 0.0)
            speed = min(speed, float(np.min(np.sqrt(2.0 * o.brake * to_stop) / cos_a)))
        heading = math.atan2(delta[1], delta[0]) if dist > 1e-9 else yaw
        err = math.atan2(math.sin(heading - yaw), math.cos(heading - yaw))
        room = math.sqrt(float(np.einsum("ij,ij->i", rel, rel).min())) if seen else math.inf  # [m] to the nearest
        if abs(err) > o.turn_first and room >= o.turn_room + o.turn_ramp:
            # room to turn at the full rate before driving off (with less, it would stall: hardly turning, and
            # slowed because it has not turned)
            speed *= max(math.cos(err), 0.0) / math.cos(o.turn_first)
        vx_w, vy_w = (speed * delta / dist) if dist > 1e-9 else (0.0, 0.0)
        self._speed = speed if dist > 1e-9 else 0.0
        wz_max = BASE_VELOCITY_LIMITS[2] * min(max((room - o.turn_room) / o.turn_ramp, 0.0), 1.0)
        wz = float(np.clip(o.k_yaw * err, -wz_max, wz_max))
        c, s = math.cos(yaw), math.sin(yaw)
        return FollowState("following", float(c * vx_w + s * vy_w), float(-s * vx_w + c * vy_w), wz)
