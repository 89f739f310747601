"""The explorer's goal lifecycle, without any process: decide a goal, have it planned, watch it to its end.

Every :meth:`Explorer.cycle` (the explorer service runs one per second of sim time) takes the frontier points
heard since the last one, lets the :class:`~rrtcore.exploration.assigner.Assigner` choose a goal (and logs why),
asks for a path to it (:class:`~rrtcore.exploration.explorer_io.PlanRequest`), hands the path to the base
controller and watches the controller's status for that path:

* ``reached``: the goal is over; the assigner hears of it (a frontier still there when the robot stands at the
  goal cannot be seen from there, and stays out until the map near it changes) and the next goal is decided;
* ``blocked``: planned once more from where the robot stopped (if the latest map still lets it reach the goal),
  then given up;
* on the way: given up when its time budget runs out (``goal_budget_min_s`` + ``goal_budget_per_m`` per metre
  of path), ended early when the scans on the way leave less than ``min_gain`` to see there, or replaced by a
  clearly better goal (:meth:`~rrtcore.exploration.assigner.Assigner.reconsider`);
* a robot left with no candidate because it is trapped in a pocket of the inflated map plans its way out at
  ``escape_inflation`` (:func:`~rrtcore.exploration.escape.escape_target`), at most ``escape_attempts`` times
  between two of the assigner's goals.

A plan's reply may come at once (the port answers ``request_plan``) or on a later cycle
(:meth:`Explorer.plan_replied`): what follows a plan (the goal taken, the replan counted, the escape begun, or
the failure reported) runs when the reply is there, and the cycles in between only watch coverage. A path
that arrives after the robot moved on is joined from where the robot is, along the path it was following
(:func:`rrtcore.rejoin.rejoin_path`).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..grid import OccupancyGridChecker
from ..polyline import arc_lengths, points_at, project
from ..rejoin import REJOIN_TOLERANCE, rejoin_path
from ..validate import check_integer, check_number
from .assigner import Assigner
from .coverage import CoverageMeter
from .decision import DROP_UNREACHABLE, Decision
from .escape import escape_target
from .explorer_io import ExplorerPort, NavStatus, PlanReply, PlanRequest
from .travel import reachable_within

__all__ = ["Explorer", "ExplorerOptions"]


@dataclass(frozen=True)
class ExplorerOptions:
    """Settings of the goal lifecycle; validated on construction (:class:`~rrtcore.errors.OptionsError`).

    Attributes:
        inflation: [m] > 0, the robot's radius plus margin; must match the global planner's.
        goal_snap: [m] >= 0, how far the global planner may move a goal: no plan is asked for a goal with no
            cell within this that the robot can reach on the latest map.
        escape_inflation: [m] > 0, the inflation of an escape from a pocket of the map.
        goal_budget_min_s: [s] > 0, the least sim time a goal gets before it is given up ...
        goal_budget_per_m: [s/m] >= 0, ... plus this per metre of planned path (the cruise speed is 0.45 m/s:
            about 2.7x slack).
        escape_attempts: >= 0, escapes from a pocket between two of the assigner's goals (then the run may end).
    """

    inflation: float
    goal_snap: float
    escape_inflation: float
    goal_budget_min_s: float = 20.0
    goal_budget_per_m: float = 6.0
    escape_attempts: int = 3

    def __post_init__(self) -> None:
        for name, strict in (("inflation", True), ("goal_snap", False), ("escape_inflation", True),
                             ("goal_budget_min_s", True), ("goal_budget_per_m", False)):
            check_number(getattr(self, name), f"ExplorerOptions: {name}", low=0.0, strict=strict)
        check_integer(self.escape_attempts, "ExplorerOptions: escape_attempts", low=0)


def _xy(p: ArrayLike) -> str:
    x, y = (float(v) for v in np.asarray(p, dtype=float).reshape(-1)[:2])
    return f"({x:.2f}, {y:.2f})"


class Explorer:
    """The goal lifecycle of exploration (the module docstring): inputs are stored as they come (from any
    thread), :meth:`cycle` decides (one thread).

    Args:
        assigner: chooses the goals and hears how they ended.
        meter: measures coverage for the curve (``curve``: [[t [s], coverage], ...]).
        port: the map, plans, the controller and the log.
        options: the lifecycle's settings.
    """

    def __init__(self, assigner: Assigner, meter: CoverageMeter, port: ExplorerPort, options: ExplorerOptions) -> None:
        self.assigner = assigner
        self.meter = meter
        self.port = port
        self.options = options
        self.pose: tuple[float, float, float] | None = None  # (x [m], y [m], yaw [rad])
        self.nav: NavStatus | None = None  # the controller's latest status
        self.goal: tuple[float, float] | None = None
        self.goal_deadline_s = math.inf  # sim time when the current goal is given up
        self.path_seq = 0  # seq of the path sent last: only the controller's status for it counts
        self.followed: NDArray[np.float64] | None = None  # the path sent last (k, 2)
        self.replanned = False
        self.escaping = False  # the current goal is an escape from a pocket, not the assigner's
        self.escapes_in_row = 0  # escapes since the assigner's last goal
        self.stats = {"goals_assigned": 0, "goals_reached": 0, "goals_failed": 0, "plan_requests": 0,
                      "plan_failures": 0, "escapes": 0, "goals_seen_early": 0, "goals_switched": 0, "rejoins": 0}
        self.distance = 0.0  # [m] driven
        self.curve: list[list[float]] = []
        self._lock = threading.Lock()  # guards the frontier points and the replies handed in
        self._new_points: list[NDArray[np.float64]] = []
        self._replies: list[PlanReply] = []
        self._pending: tuple[PlanRequest, float, Callable[[bool], None] | None] | None = None
        self._next_id = 1
        self.paused_until_s = -math.inf  # a fleet's robot yielding to another: no decision until then
        self.pause_why = ""

    # -- inputs (any thread) ----------------------------------------------------------------------------
    def add_points(self, points: ArrayLike) -> None:
        """Frontier points (n, 2) [m] a detector found."""
        with self._lock:
            self._new_points.append(np.asarray(points, dtype=float).reshape(-1, 2))

    def set_pose(self, x: float, y: float, yaw: float) -> None:
        """The robot's pose (x [m], y [m], yaw [rad]); the distance driven adds up."""
        if self.pose is not None:
            self.distance += math.hypot(x - self.pose[0], y - self.pose[1])
        self.pose = (x, y, yaw)

    def set_nav(self, status: NavStatus) -> None:
        """The base controller's latest status (the state of the path it follows, and why)."""
        self.nav = status

    def plan_replied(self, reply: PlanReply) -> None:
        """The reply to a plan request the port did not answer at once; it takes effect on the next cycle."""
        with self._lock:
            self._replies.append(reply)

    # -- plans --------------------------------------------------------------------------------------------
    @property
    def planning(self) -> bool:
        """Whether a plan's reply is still awaited."""
        return self._pending is not None

    @property
    def target(self) -> tuple[float, float] | None:
        """Where the robot is headed: its goal, or the goal of the plan it waits for (what a fleet's other robots
        are told it has claimed)."""
        if self._pending is not None:
            return self._pending[0].goal
        return self.goal

    def nav_state(self) -> str:
        """The controller's state for the path sent last ("following" until it says otherwise)."""
        nav = self.nav
        return nav.state if nav is not None and nav.path_seq == self.path_seq else "following"

    def nav_reason(self) -> str:
        """Why the controller is in its state (e.g. where the obstacle that blocks the path is)."""
        return self.nav.reason if self.nav is not None else ""

    def plan_to(self, goal: tuple[float, float], now_s: float, map_stamp_ns: int, inflation: float = 0.0,
                then: Callable[[bool], None] | None = None, repair: bool = False) -> bool | None:
        """Ask for a path to ``goal`` on the map stamped ``map_stamp_ns`` (the one this explorer judged the goal
        on) at ``inflation`` [m] (0: the planner's own) and, once it comes, send it to the controller; ``then``
        is called with whether there is a path. ``repair``: the current path is blocked (the planner may repair
        its latest plan). Returns that, or None while the reply is awaited."""
        x, y, _ = self.pose  # type: ignore[misc]
        self.stats["plan_requests"] += 1
        request = PlanRequest(self._next_id, (x, y), (float(goal[0]), float(goal[1])), map_stamp_ns, inflation,
                              repair)
        self._next_id += 1
        self._pending = (request, now_s, then)
        reply = self.port.request_plan(request)
        return None if reply is None else self._planned(reply)

    def _planned(self, reply: PlanReply) -> bool | None:
        """Apply the reply to the pending request; whether there is a path (None: a stale reply, ignored)."""
        if self._pending is None or self._pending[0].id != reply.request_id:
            return None
        request, now_s, then = self._pending
        self._pending = None
        goal = request.goal
        if not reply.ok:
            self.stats["plan_failures"] += 1
            self.port.warn(f"no plan to ({goal[0]:.2f}, {goal[1]:.2f}): {reply.error}")
        else:
            self._send_path(self._rejoined(np.asarray(reply.path, dtype=float),
                                           request.inflation or self.options.inflation))
            o = self.options
            self.goal_deadline_s = now_s + o.goal_budget_min_s + o.goal_budget_per_m * reply.length
            self.port.publish_goal(goal)
        if then is not None:
            then(reply.ok)
        return reply.ok

    def _send_path(self, points: NDArray[np.float64]) -> None:
        self.path_seq = self.port.send_path(points)
        self.followed = np.asarray(points, dtype=float)[:, :2]

    def _rejoined(self, planned: NDArray[np.float64], inflation: float) -> NDArray[np.float64]:
        """``planned`` starts where the robot stood when it asked; a robot that kept following the previous
        path meanwhile joins it along the way it came, instead of the controller cutting across from where it
        is now (which swung the base into a door jamb)."""
        pose, old = self.pose, self.followed
        if pose is None or old is None or planned.shape[0] == 0:
            return planned
        moved = math.dist(pose[:2], planned[0, :2])
        if moved <= REJOIN_TOLERANCE or (got := self.port.latest_map()) is None:
            return planned
        grid, res, origin = got[0]
        checker = OccupancyGridChecker(grid, res, origin, inflation_radius=inflation)
        joined = rejoin_path(pose[:2], old, planned[:, :2], checker)
        self.stats["rejoins"] += 1
        self.port.info(f"the robot moved {moved:.2f} m while the plan was made: joined the new path from "
                       f"({pose[0]:.2f}, {pose[1]:.2f}) with {joined.shape[0]} points")
        return joined

    def _still_reachable(self, goal: tuple[float, float]) -> tuple[bool, int]:
        """Whether the latest map still lets the planner reach ``goal`` or a cell within its goal snap (the
        map may have changed since the decision: a new obstacle between the robot and the goal), and the stamp
        of that map, for the plan request: the planner then judges the same map."""
        got = self.port.latest_map()
        if got is None or self.pose is None:
            return True, 0
        snap, stamp_ns = got
        o = self.options
        return reachable_within(*snap, self.pose[:2], goal, o.inflation, o.goal_snap), stamp_ns

    # -- yielding (a fleet's robots, :mod:`~rrtcore.exploration.fleet`) -----------------------------------
    @property
    def paused(self) -> bool:
        """Whether the robot is yielding to another (its lifecycle waits: no replan, no new goal)."""
        return self.paused_until_s > -math.inf

    def pause(self, now_s: float, until_s: float, why: str) -> None:
        """Wait until ``until_s`` [s of sim time] (or :meth:`resume`) instead of handling a blocked path: another
        robot is in the way, and will move on. The goal's time budget is extended by the wait."""
        if not self.paused:
            self.port.info(f"yielding: {why}")
        self.goal_deadline_s += max(0.0, until_s - max(now_s, self.paused_until_s))
        self.paused_until_s, self.pause_why = until_s, why

    def resume(self, why: str) -> None:
        """Stop yielding: follow the rest of the path sent last, from where the robot is."""
        if not self.paused:
            return
        self.paused_until_s, self.pause_why = -math.inf, ""
        rest = self.remaining_path()
        if rest is not None and self.goal is not None:
            self.port.info(f"resuming the path to ({self.goal[0]:.2f}, {self.goal[1]:.2f}): {why}")
            self._send_path(rest)

    def remaining_path(self) -> NDArray[np.float64] | None:
        """The rest of the path sent last, from the robot's position on (None without a path or a pose)."""
        if self.followed is None or self.pose is None or self.followed.shape[0] == 0:
            return None
        pts, here = self.followed, np.asarray(self.pose[:2], dtype=float)
        if pts.shape[0] < 2:
            return np.vstack([here, pts])
        cum = arc_lengths(pts)
        s, _ = project(pts, cum, here)
        return np.vstack([here[None, :], pts[cum > s + 1e-9]])

    def back_off(self, distance: float, now_s: float, until_s: float, why: str) -> bool:
        """Make way: drive ``distance`` [m] back along the path it came (known free), then wait until
        ``until_s`` (or :meth:`resume`); False when there is less than 0.3 m of way back to take."""
        if self.followed is None or self.pose is None or self.followed.shape[0] < 2:
            return False
        pts, here = self.followed, np.asarray(self.pose[:2], dtype=float)
        cum = arc_lengths(pts)
        s, _ = project(pts, cum, here)
        end = max(0.0, s - distance)
        if s - end < 0.3:
            return False
        arcs = np.concatenate([[s], cum[(cum < s) & (cum > end)][::-1], [end]])
        back = np.vstack([here[None, :], points_at(pts, cum, arcs)])
        followed = self.followed
        self.pause(now_s, until_s, why)
        self.port.info(f"backing off {s - end:.2f} m to make way: {why}")
        self.path_seq = self.port.send_path(back)
        self.followed = followed  # resume() goes on along the path to the goal
        return True

    # -- the cycle ---------------------------------------------------------------------------------------
    def apply_replies(self) -> None:
        """Apply the plan replies handed in since the last call (``cycle`` does it first; call it where plans
        are asked for outside the cycle, e.g. the drive back to the workstation)."""
        with self._lock:
            replies, self._replies = self._replies, []
        for reply in replies:
            self._planned(reply)

    def cycle(self, now_s: float, coverage: float | None = None) -> str | None:
        """One decision cycle at sim time ``now_s`` [s]; returns why exploration is over, or None. ``coverage``:
        the latest map's, when the caller measured it already (a fleet's robots share one map)."""
        self.apply_replies()
        got = self.port.latest_map()
        cov = 0.0 if got is None else coverage if coverage is not None else self.meter.coverage(*got[0])
        self.curve.append([round(now_s, 3), round(cov, 5)])
        if got is None or self.pose is None or self.planning:
            return None
        if self.paused:
            if now_s < self.paused_until_s:
                return None
            self.resume(f"waited until {self.paused_until_s:.1f} s")
            return None
        (grid, res, origin), stamp_ns = got
        min_gain = self.assigner.options.min_gain
        state = self.nav_state()
        if self.goal is not None and state == "following" and now_s > self.goal_deadline_s:
            self.port.warn(f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) given up: its time budget ran out "
                           f"at {now_s:.1f} s")
            self._send_path(np.array([self.pose[:2]]))  # stop here
            self._end_goal(False, now_s, "time budget exceeded")
        if self.goal is not None:
            if state == "reached":
                self.port.info(f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) reached; coverage {cov:.3f}")
                # reached: if its frontier is still there, it cannot be seen from here; keep it out until the
                # map near it changes (the blacklist's rule), instead of driving there again
                self._end_goal(True, now_s, "reached, frontier still unknown")
            elif state == "blocked":
                if self._blocked(now_s):
                    return None
            elif not self.escaping and (left := self.assigner.gain_at(grid, res, origin, self.goal)) < min_gain:
                # its frontier was seen on the way: nothing is left to drive there for; choose the next goal now
                # (explore_lite drops a goal whose frontier vanished, Umari's assigner re-assigns every cycle)
                self.port.info(f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) seen on the way: {left:.2f} m^2 of "
                               f"gain left (below {min_gain:g}); coverage {cov:.3f}")
                self.stats["goals_reached"] += 1
                self.stats["goals_seen_early"] += 1
                self.assigner.report_result(self.goal, True, now_s)
                self.goal = None
            elif self.escaping:
                return None
            else:  # on its way: a clearly better goal may take over (Umari's assigner re-assigns every cycle)
                switch = self.assigner.reconsider(grid, res, origin, self.pose[:2], self._take_points(), now_s,
                                                  self.goal)
                if switch is not None:
                    self._take_goal(switch, now_s, cov, replaces=self.goal)
                return None
        decision = self.assigner.decide(grid, res, origin, self.pose[:2], self._take_points(), now_s)
        if decision.candidates:  # the filtered cluster centres, coloured by their gain (for the recording)
            self.port.publish_clusters(np.array([c.centre for c in decision.candidates]),
                                       np.array([c.gain for c in decision.candidates]))
        for note in decision.notes:
            self.port.info(note)
        if decision.goal is None and self._escape(decision, grid, res, origin, stamp_ns, now_s):
            return None
        if decision.done:
            self.port.info(f"last decision: {decision.reason}")
            return decision.done_reason or "exploration done"
        if decision.goal is None:
            self.port.info(f"no goal: {decision.reason}")
            return None
        self._take_goal(decision, now_s, cov)
        return None

    def _blocked(self, now_s: float) -> bool:
        """The controller reports the current goal blocked: plan once more, else give the goal up. True when a
        new plan is on its way (the cycle ends there), False when the goal was given up (the cycle decides)."""
        goal = self.goal
        assert goal is not None
        reason = self.nav_reason()
        reachable, checked_ns = (True, 0) if self.escaping else self._still_reachable(goal)

        def give_up() -> None:
            why = "blocked" if reachable else "blocked, and no longer reachable on the map"
            self.port.info(f"goal ({goal[0]:.2f}, {goal[1]:.2f}) given up: {why} ({reason})")
            self._end_goal(False, now_s, why)

        def replanned(ok: bool) -> None:
            if not ok:
                give_up()
                return
            self.replanned = True
            self.port.info(f"replanned around a new obstacle: {reason}")

        if (not self.replanned and reachable
                and self.plan_to(goal, now_s, checked_ns, then=replanned, repair=True) is not False):
            return True
        if self.replanned or not reachable:
            give_up()
        return False

    def _escape(self, decision: Decision, grid: NDArray[np.integer], res: float, origin: tuple[float, float],
                map_stamp_ns: int, now_s: float) -> bool:
        """If no candidate is left because the robot is trapped in a pocket of the inflated map, plan its way
        out at ``escape_inflation`` to the nearest cell of the rest of the map; True when it is on its way."""
        o = self.options
        if self.escapes_in_row >= o.escape_attempts or not any(d.reason == DROP_UNREACHABLE for d in decision.dropped):
            return False
        pose = self.pose
        assert pose is not None
        found = escape_target(grid, res, origin, pose[:2], o.inflation, o.escape_inflation)
        if found is None:
            return False
        target, cost = found
        self.port.warn(f"trapped: the robot at ({pose[0]:.2f}, {pose[1]:.2f}) reaches only a small pocket of the "
                       f"map at inflation {o.inflation:g} m; escaping to ({target[0]:.2f}, {target[1]:.2f}) "
                       f"({cost:.2f} m at inflation {o.escape_inflation:g} m)")
        self.escapes_in_row += 1

        def escaping(ok: bool) -> None:
            if ok:
                self.goal, self.replanned, self.escaping = target, True, True  # no replan at the smaller inflation
                self.stats["escapes"] += 1

        return self.plan_to(target, now_s, map_stamp_ns, inflation=o.escape_inflation, then=escaping) is not False

    def _end_goal(self, reached: bool, now_s: float, why: str) -> None:
        """The current goal is over: the assigner hears about its own goals, an escape only counts."""
        goal = self.goal
        assert goal is not None
        if self.escaping:
            self.port.info(f"escape to ({goal[0]:.2f}, {goal[1]:.2f}) " + ("done" if reached else f"failed: {why}"))
        else:
            self.stats["goals_reached" if reached else "goals_failed"] += 1
            self.assigner.report_result(goal, False, now_s, why=why)
        self.goal, self.escaping = None, False

    def _take_points(self) -> NDArray[np.float64]:
        """The frontier points heard since the assigner last saw them, (n, 2)."""
        with self._lock:
            points = np.vstack(self._new_points) if self._new_points else np.zeros((0, 2))
            self._new_points = []
        return points

    def _take_goal(self, decision: Decision, now_s: float, cov: float,
                   replaces: tuple[float, float] | None = None) -> None:
        """Plan to the decision's goal and make it the current one; a goal the latest map cuts off or the planner
        refuses is reported to the assigner (the robot then keeps to the goal it ``replaces``, if any)."""
        goal = decision.goal
        assert goal is not None
        reachable, checked_ns = self._still_reachable(goal)
        if not reachable:  # the scans since the decision's snapshot cut it off
            self.port.info(f"goal ({goal[0]:.2f}, {goal[1]:.2f}) dropped before planning: the latest map shows no "
                           f"cell within {self.options.goal_snap:g} m of it that the robot can reach")
            self.assigner.report_result(goal, False, now_s, why="cut off by the latest map")
            return

        def taken(ok: bool) -> None:
            if not ok:
                self.stats["goals_failed"] += 1
                self.assigner.report_result(goal, False, now_s, why="no plan")
                return
            if replaces is not None:
                self.stats["goals_switched"] += 1
            self.goal, self.replanned, self.escapes_in_row = goal, False, 0
            self.stats["goals_assigned"] += 1
            self.port.info(f"goal ({goal[0]:.2f}, {goal[1]:.2f}): {decision.reason}; {len(decision.candidates)} "
                           f"candidates, {len(decision.dropped)} dropped; coverage {cov:.3f}")

        self.plan_to(goal, now_s, checked_ns, then=taken)
