"""The explorer process: the assigner of the exploration stack, and the run's scenario.

    python -m services.explorer --world NAME [--assigner revenue|umari|nearest] [--planner rrt_star|...]
        [--until-coverage F] [--max-sim-time S] [--pace-lead S] [--run-dir DIR]

Every cycle (1 s of sim time) it takes the frontier points both detectors found, lets
:class:`rrtcore.exploration.Assigner` choose a goal (and logs why), asks the global planner for a path
(``rpc/plan``), hands the path to the base controller (``nav/path``, kind "plan") and watches the
controller's ``nav/status``: a reached goal frees it for the next decision, a blocked one is re-planned
once and then blacklisted. A robot left with no candidate because it is trapped in a pocket of the
inflated map (it drove in through a gap the map now shows too narrow) plans its way out at the smaller
``ESCAPE_INFLATION`` (:func:`rrtcore.exploration.escape_target`) and explores on from there.
It paces the sim (``--pace-lead``): by default the sim runs to the next cycle and waits there for the
decision, so a slow decision costs no sim time and the figures do not depend on the machine.
It ends the run (exit 0) when the assigner says exploration is done, the
coverage target is reached, or the sim time is up, and writes ``metrics/explore.json``.

Coverage is the fraction of the ground truth's free cells reachable from the start that the map marks
free (the ground truth is read from the world, for metrics only).
"""

from __future__ import annotations

import argparse
import json
import math
import threading
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

from rrtcore import OccupancyGridChecker
from rrtcore.errors import OptionsError
from rrtcore.exploration import DROP_UNREACHABLE, Assigner, AssignerOptions, Decision, escape_target, reachable_within
from rrtcore.rejoin import REJOIN_TOLERANCE, rejoin_path
from sim.world_constants import BASE_INFLATION, ESCAPE_INFLATION, GOAL_SNAP
from sim.worlds import resolve_world

from .arm_task import ArmTaskPhase
from .bus import BusConfig, Node, RequestError, add_bus_arguments
from .bus import messages as m
from .bus.node import DEFAULT_PACE_LEAD_S, PACE_CYCLE_S, PACE_HEARTBEAT_S
from .grid_mirror import LiveMap
from .runinfo import write_service_metrics

__all__ = ["CoverageMeter", "main"]

CYCLE_NS = round(PACE_CYCLE_S * 1e9)
GOAL_BUDGET_MIN_S = 20.0
"""[s] the least sim time a goal gets before it is given up (plus ``GOAL_BUDGET_PER_M`` per metre of path)."""
GOAL_BUDGET_PER_M = 6.0
"""[s/m] goal time budget per metre of planned path (the cruise speed is 0.45 m/s: about 2.7x slack)."""
ESCAPE_ATTEMPTS = 3
"""Escapes from a pocket the explorer tries between two of the assigner's goals (then the run may end)."""
#: Each assigner's information gain (``--gain-mode``, and its radius), lambda (``--gain-weight``) and switch
#: margin (``--switch-margin``): revenue weighs the unknown area a goal sees by ray casting out to 3 m (up to
#: about 28 m^2), 1 m of travel per m^2 (the region gain, a flood fill from what it sees within 1 m, was 30%
#: slower than nearest on the office: it leaked into unknown space there was nothing to see of); umari keeps
#: the original's unknown area in a 1 m disk (at most 3.1 m^2) and its lambda 3; nearest only filters with
#: the gain, by what a frontier shows within 1 m (the counterpart of explore_lite's minimum frontier size).
#: All three re-decide every cycle while they drive, as the originals do (Umari's assigner re-assigns every
#: cycle, explore_lite re-plans at its planner frequency): umari and nearest switch for any clearly better
#: goal (0.5 m), revenue, whose gains jump as rooms open, for 2 m of revenue.
ASSIGNER_GAIN = {"revenue": {"gain_mode": "visible", "info_radius": 3.0, "gain_weight": 1.0, "switch_margin": 2.0},
                 "umari": {"gain_mode": "area", "gain_weight": 3.0, "switch_margin": 0.5},
                 "nearest": {"gain_mode": "visible", "switch_margin": 0.5}}


class CoverageMeter:
    """Fraction of the reachable ground-truth free cells that a map marks free."""

    def __init__(self, world, start_xy: tuple[float, float], robot_radius: float = BASE_INFLATION) -> None:
        """``robot_radius`` [m]: cells the robot's centre can reach are farther than this from every wall (the
        planners' inflation); what counts is every free cell within this radius of them (what it can see)."""
        occ = np.asarray(world.occupied, dtype=bool)
        res = world.resolution
        free = ~occ & ~np.asarray(world.unknown, dtype=bool) if world.unknown.size else ~occ
        fits = ndimage.distance_transform_edt(~occ) * res > robot_radius
        labels, _ = ndimage.label(fits)
        c = int((start_xy[0] - world.origin[0]) / res)
        r = int((start_xy[1] - world.origin[1]) / res)
        reach = labels == labels[r, c] if labels[r, c] else np.zeros_like(fits)
        # every free cell within the robot radius of the reachable region can be seen and counts
        reach = ndimage.binary_dilation(reach, iterations=max(1, round(robot_radius / res) + 2)) & free
        rows, cols = np.nonzero(reach)
        self.points = np.column_stack([world.origin[0] + (cols + 0.5) * res, world.origin[1] + (rows + 0.5) * res])
        self.total = self.points.shape[0]

    def coverage(self, data: np.ndarray, resolution: float, origin: tuple[float, float]) -> float:
        """Coverage of the map ``data`` (rows, cols) int8 with its resolution [m] and origin [m]."""
        if data.size == 0 or self.total == 0:
            return 0.0
        c = np.floor((self.points[:, 0] - origin[0]) / resolution).astype(np.intp)
        r = np.floor((self.points[:, 1] - origin[1]) / resolution).astype(np.intp)
        h, w = data.shape
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        vals = data[r[inside], c[inside]]
        return float(np.count_nonzero((vals >= 0) & (vals < 50))) / self.total


class Explorer:
    """The exploration loop's state; callbacks only store, :meth:`cycle` decides (main thread)."""

    def __init__(self, node: Node, assigner: Assigner, planner: str, meter: CoverageMeter,
                 inflation: float = BASE_INFLATION) -> None:
        self.node = node
        self.assigner = assigner
        self.inflation = inflation
        self.planner = planner
        self.meter = meter
        self.map = LiveMap()
        self.lock = threading.Lock()  # guards the frontier points
        self.new_points: list[np.ndarray] = []
        self.pose: tuple[float, float, float] | None = None
        self.nav: dict = {"state": "idle"}
        self.goal: tuple[float, float] | None = None
        self.goal_deadline_s = math.inf  # sim time when the current goal is given up
        self.path_seq = 0  # seq of the path we sent last: only the controller's status for it counts
        self.followed: np.ndarray | None = None  # the path we sent last (k, 2)
        self.replanned = False
        self.escaping = False  # the current goal is an escape from a pocket, not the assigner's
        self.escapes_in_row = 0  # escapes since the assigner's last goal
        self.stats = {"goals_assigned": 0, "goals_reached": 0, "goals_failed": 0, "plan_requests": 0,
                      "plan_failures": 0, "escapes": 0, "goals_seen_early": 0, "goals_switched": 0, "rejoins": 0}
        self.distance = 0.0
        self.curve: list[list[float]] = []

    def on_points(self, msg: m.Points) -> None:
        with self.lock:
            self.new_points.append(np.asarray(msg.points, dtype=float).reshape(-1, 2))

    def on_odom(self, msg: m.Odometry) -> None:
        if self.pose is not None:
            self.distance += math.hypot(msg.x - self.pose[0], msg.y - self.pose[1])
        self.pose = (msg.x, msg.y, msg.yaw)

    def on_nav(self, msg: m.JsonText) -> None:
        self.nav = msg.data()

    def nav_state(self) -> str:
        """The controller's state for the path we sent last ("following" until it says otherwise)."""
        nav = self.nav
        return nav.get("state", "idle") if nav.get("path_seq") == self.path_seq else "following"

    def _still_reachable(self, goal: tuple[float, float]) -> tuple[bool, int]:
        """Whether the latest map still lets the planner reach ``goal`` or a cell within its goal snap (the
        map may have changed since the decision: a new obstacle between the robot and the goal), and the stamp
        of that map, for the plan request: the planner then judges the same map."""
        got = self.map.stamped_snapshot()
        if got is None or self.pose is None:
            return True, 0
        snap, stamp_ns = got
        return reachable_within(*snap, self.pose[:2], goal, self.inflation, GOAL_SNAP), stamp_ns

    def plan_to(self, goal: tuple[float, float], now_s: float, map_stamp_ns: int, inflation: float = 0.0) -> bool:
        """Ask the global planner for a path to ``goal`` on the map stamped ``map_stamp_ns`` (the one this
        explorer judged the goal on) and send it to the controller; False when the planner refused."""
        x, y, _ = self.pose  # type: ignore[misc]
        self.stats["plan_requests"] += 1
        try:
            reply = self.node.request("plan", m.PlanRequest(start_x=x, start_y=y, goal_x=goal[0], goal_y=goal[1],
                                                            planner=self.planner, map_stamp_ns=map_stamp_ns,
                                                            inflation=inflation),
                                     m.PlanReply, timeout_s=10.0)
        except RequestError as exc:
            self.stats["plan_failures"] += 1
            self.node.warn(f"no plan to ({goal[0]:.2f}, {goal[1]:.2f}): {exc}")
            return False
        path = m.Path(kind="plan", points=self._rejoined(reply.path, inflation or self.inflation))
        self._send_path(path)
        self.goal_deadline_s = now_s + GOAL_BUDGET_MIN_S + GOAL_BUDGET_PER_M * reply.length
        self.node.publish("goal", m.Points(kind="goal", points=np.array([goal])))
        return True

    def _send_path(self, path: m.Path) -> None:
        self.node.publish("path", path)
        self.path_seq = path.seq
        self.followed = np.asarray(path.points, dtype=float)[:, :2]

    def _rejoined(self, planned: np.ndarray, inflation: float) -> np.ndarray:
        """``planned`` starts where the robot stood when it asked; a robot that kept following the previous
        path meanwhile joins it along the way it came (:func:`rrtcore.rejoin.rejoin_path`), instead of the
        controller cutting across from where it is now (which swung the base into a door jamb)."""
        pose, old = self.pose, self.followed
        if pose is None or old is None or planned.shape[0] == 0:
            return planned
        moved = math.dist(pose[:2], planned[0, :2])
        if moved <= REJOIN_TOLERANCE or (got := self.map.snapshot()) is None:
            return planned
        grid, res, origin = got
        checker = OccupancyGridChecker(grid, res, origin, inflation_radius=inflation)
        joined = rejoin_path(pose[:2], old, planned[:, :2], checker)
        self.stats["rejoins"] += 1
        self.node.info(f"the robot moved {moved:.2f} m while the plan was made: joined the new path from "
                       f"({pose[0]:.2f}, {pose[1]:.2f}) with {joined.shape[0]} points")
        return joined

    def _escape(self, decision: Decision, grid: np.ndarray, res: float, origin: tuple[float, float],
                map_stamp_ns: int, now_s: float) -> bool:
        """If no candidate is left because the robot is trapped in a pocket of the inflated map, plan its way
        out at ESCAPE_INFLATION to the nearest cell of the rest of the map; True when it is on its way."""
        if self.escapes_in_row >= ESCAPE_ATTEMPTS or not any(d.reason == DROP_UNREACHABLE for d in decision.dropped):
            return False
        found = escape_target(grid, res, origin, self.pose[:2], self.inflation, ESCAPE_INFLATION)  # type: ignore[index]
        if found is None:
            return False
        target, cost = found
        self.node.warn(f"trapped: the robot at ({self.pose[0]:.2f}, {self.pose[1]:.2f}) reaches only a small "  # type: ignore[index]
                       f"pocket of the map at inflation {self.inflation:g} m; escaping to ({target[0]:.2f}, "
                       f"{target[1]:.2f}) ({cost:.2f} m at inflation {ESCAPE_INFLATION:g} m)")
        self.escapes_in_row += 1
        if not self.plan_to(target, now_s, map_stamp_ns, inflation=ESCAPE_INFLATION):
            return False
        self.goal, self.replanned, self.escaping = target, True, True  # no replan at the smaller inflation
        self.stats["escapes"] += 1
        return True

    def _end_goal(self, reached: bool, now_s: float, why: str) -> None:
        """The current goal is over: the assigner hears about its own goals, an escape only counts."""
        if self.escaping:
            self.node.info(f"escape to ({self.goal[0]:.2f}, {self.goal[1]:.2f}) "  # type: ignore[index]
                           + ("done" if reached else f"failed: {why}"))
        else:
            self.stats["goals_reached" if reached else "goals_failed"] += 1
            self.assigner.report_result(self.goal, False, now_s, why=why)
        self.goal, self.escaping = None, False

    def cycle(self, now_s: float) -> str | None:
        """One decision cycle; returns why exploration is over, or None."""
        got = self.map.stamped_snapshot()
        cov = 0.0 if got is None else self.meter.coverage(*got[0])
        self.curve.append([round(now_s, 3), round(cov, 5)])
        if got is None or self.pose is None:
            return None
        (grid, res, origin), stamp_ns = got
        min_gain = self.assigner.options.min_gain
        state = self.nav_state()
        if self.goal is not None and state == "following" and now_s > self.goal_deadline_s:
            self.node.warn(f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) given up: its time budget ran out "
                           f"at {now_s:.1f} s")
            self._send_path(m.Path(kind="plan", points=np.array([self.pose[:2]])))  # stop here
            self._end_goal(False, now_s, "time budget exceeded")
        if self.goal is not None:
            if state == "reached":
                self.node.info(f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) reached; coverage {cov:.3f}")
                # reached: if its frontier is still there, it cannot be seen from here; keep it out until the
                # map near it changes (the blacklist's rule), instead of driving there again
                self._end_goal(True, now_s, "reached, frontier still unknown")
            elif state == "blocked":
                reason = self.nav.get("reason", "")
                reachable, checked_ns = (True, 0) if self.escaping else self._still_reachable(self.goal)
                if not self.replanned and reachable and self.plan_to(self.goal, now_s, checked_ns):
                    self.replanned = True
                    self.node.info(f"replanned around a new obstacle: {reason}")
                    return None
                why = "blocked" if reachable else "blocked, and no longer reachable on the map"
                self.node.info(f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) given up: {why} ({reason})")
                self._end_goal(False, now_s, why)
            elif not self.escaping and (left := self.assigner.gain_at(grid, res, origin, self.goal)) < min_gain:
                # its frontier was seen on the way: nothing is left to drive there for; choose the next goal now
                # (explore_lite drops a goal whose frontier vanished, Umari's assigner re-assigns every cycle)
                self.node.info(f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) seen on the way: {left:.2f} m^2 of "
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
            self.node.publish("clusters", m.Points(
                kind="clusters", points=np.array([c.centre for c in decision.candidates]),
                values=np.array([c.gain for c in decision.candidates])))
        for note in decision.notes:
            self.node.info(note)
        if decision.goal is None and self._escape(decision, grid, res, origin, stamp_ns, now_s):
            return None
        if decision.done:
            self.node.info(f"last decision: {decision.reason}")
            return decision.done_reason or "exploration done"
        if decision.goal is None:
            self.node.info(f"no goal: {decision.reason}")
            return None
        self._take_goal(decision, now_s, cov)
        return None

    def _take_points(self) -> np.ndarray:
        """The frontier points heard since the assigner last saw them, (n, 2)."""
        with self.lock:
            points = np.vstack(self.new_points) if self.new_points else np.zeros((0, 2))
            self.new_points = []
        return points

    def _take_goal(self, decision: Decision, now_s: float, cov: float,
                   replaces: tuple[float, float] | None = None) -> None:
        """Plan to the decision's goal and make it the current one; a goal the latest map cuts off or the planner
        refuses is reported to the assigner (the robot then keeps to the goal it ``replaces``, if any)."""
        goal = decision.goal
        assert goal is not None
        reachable, checked_ns = self._still_reachable(goal)
        if not reachable:  # the scans since the decision's snapshot cut it off
            self.node.info(f"goal ({goal[0]:.2f}, {goal[1]:.2f}) dropped before planning: the latest map shows no "
                           f"cell within {GOAL_SNAP:g} m of it that the robot can reach")
            self.assigner.report_result(goal, False, now_s, why="cut off by the latest map")
            return
        if not self.plan_to(goal, now_s, checked_ns):
            self.stats["goals_failed"] += 1
            self.assigner.report_result(goal, False, now_s, why="no plan")
            return
        if replaces is not None:
            self.stats["goals_switched"] += 1
        self.goal, self.replanned, self.escapes_in_row = goal, False, 0
        self.stats["goals_assigned"] += 1
        self.node.info(f"goal ({goal[0]:.2f}, {goal[1]:.2f}): {decision.reason}; {len(decision.candidates)} "
                       f"candidates, {len(decision.dropped)} dropped; coverage {cov:.3f}")


def assigner_options(assigner: str, inflation: float, min_gain: float, done_cycles: int,
                     gain_mode: str | None = None, gain_weight: float | None = None,
                     switch_margin: str | None = None, cost_mode: str | None = None) -> AssignerOptions:
    """The assigner's options for ``--assigner``: its gain, lambda, cost and switch margin from
    :data:`ASSIGNER_GAIN` unless given (``switch_margin``: a number of metres, or "none")."""
    gain = dict(ASSIGNER_GAIN[assigner])
    gain.update({k: v for k, v in (("gain_mode", gain_mode), ("gain_weight", gain_weight),
                                   ("cost_mode", cost_mode)) if v is not None})
    if switch_margin is not None:
        try:
            gain["switch_margin"] = None if switch_margin.strip().lower() == "none" else float(switch_margin)
        except ValueError:
            raise OptionsError(f"--switch-margin must be a number of metres or 'none', got {switch_margin!r}") from None
    return AssignerOptions(strategy=assigner, robot_radius=inflation, min_gain=min_gain, done_cycles=done_cycles,
                           **gain)


def first_time_at(curve: list[list[float]], level: float) -> float | None:
    return next((t for t, c in curve if c >= level), None)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.explorer", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--world", default="default", help="world name or map_server YAML (for coverage)")
    p.add_argument("--assigner", default="revenue", choices=["revenue", "umari", "nearest"])
    p.add_argument("--planner", default="rrt_star", help="global planner to ask for (rrt_star, rrt_connect, ...)")
    p.add_argument("--until-coverage", type=float, default=1.0, help="end when coverage reaches this fraction")
    p.add_argument("--max-sim-time", type=float, default=900.0, help="end after this much sim time [s]")
    p.add_argument("--inflation", type=float, default=BASE_INFLATION,
                   help=f"robot radius + margin [m]; must match the global planner's (default {BASE_INFLATION:g})")
    p.add_argument("--gain-mode", default=None, choices=["region", "visible", "area"],
                   help="information gain: the unknown region the point opens (the unknown cells it sees, "
                        "flood-filled through unknown space out to 3 m), the unknown area it sees by ray casting, or "
                        "all unknown area within the radius (default: visible for revenue, out to 3 m; area for "
                        "umari, as the original; visible within 1 m for nearest, whose filter it is: explore_lite's "
                        "frontier size)")
    p.add_argument("--min-gain", type=float, default=AssignerOptions.min_gain,
                   help="a frontier with less gain [m^2] is not worth a trip; none left for --done-cycles cycles ends "
                        f"the run (default {AssignerOptions.min_gain:g})")
    p.add_argument("--gain-weight", type=float, default=None,
                   help="lambda of revenue = lambda * h * gain - cost [m/m^2] (default: 1 for revenue's 3 m visible "
                        "gain, 3 for umari, as the original)")
    p.add_argument("--cost-mode", default=None, choices=["path", "tour"],
                   help="revenue's travel cost: the path cost to the goal, or that plus a nearest-neighbour tour from "
                        "it through the other candidates (what leaving frontiers behind costs; default: from the "
                        "assigner's table)")
    p.add_argument("--switch-margin", default=None, metavar="M|none",
                   help="while driving to a goal, switch to a candidate whose revenue beats the goal's by more than M "
                        "m; none keeps each goal until it ends (default: from the assigner's table)")
    p.add_argument("--done-cycles", type=int, default=AssignerOptions.done_cycles,
                   help="decision cycles (1 s of sim time each) without any useful reachable frontier before "
                        f"exploration is done (default {AssignerOptions.done_cycles}: the detectors' trees need a few "
                        "seconds to find frontiers in a far corner of a large map; 5 ended one office run at 52%%)")
    p.add_argument("--arm-task", default="none", metavar="SCENE|none",
                   help="after exploring, drive back to the start (the workstation) and run this arm scene there")
    p.add_argument("--pace-lead", type=float, default=DEFAULT_PACE_LEAD_S, metavar="S",
                   help=f"how far [s of sim time] the sim may run past the latest decision cycle, >= 1 (one cycle; "
                        f"default {DEFAULT_PACE_LEAD_S:g}). 1 is lock-step: the world waits for each decision, so the "
                        f"figures do not depend on how fast the machine decides; 2 lets the robot drive on while the "
                        f"next decision and its plan are made, as it would in real time")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--run-dir", type=Path, default=None, help="write metrics/explore.json here")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    try:
        options = assigner_options(args.assigner, args.inflation, args.min_gain, args.done_cycles, args.gain_mode,
                                   args.gain_weight, args.switch_margin, args.cost_mode)
    except OptionsError as exc:
        p.error(str(exc))
    if not args.pace_lead >= PACE_CYCLE_S:  # less: the sim would stop short of the next cycle and wait forever
        p.error(f"--pace-lead must be >= {PACE_CYCLE_S:g} s (one decision cycle), got {args.pace_lead:g}")
    world = resolve_world(args.world)
    meter = CoverageMeter(world, world.start[:2], args.inflation)
    t_wall = time.monotonic()
    with Node("explorer", BusConfig.from_args(args), impl=args.assigner) as node:
        ex = Explorer(node, Assigner(options), args.planner, meter, args.inflation)
        ex.map.attach(node)
        node.subscribe(node.keys.of("frontiers", "**"), m.Points, ex.on_points)
        node.subscribe("odom", m.Odometry, ex.on_odom)
        node.subscribe("nav_status", m.JsonText, ex.on_nav)
        # the hold stands before this process says it is ready: the supervisor starts the sim stepping once every
        # service is, and a hold sent after that reached the sim 0.3 s late, 13 s of sim time at --speed max with
        # the robot standing still. It is repeated until the sim's clock (published at t = 0 until the run starts)
        # has been heard, so the route to the sim is up, and a little after.
        node.hold_sim(0, args.pace_lead)
        if node.clock_heard.wait(10.0):
            node.stopping.wait(2 * PACE_HEARTBEAT_S)
        node.ready()
        reason = None
        arm = None if args.arm_task == "none" else ArmTaskPhase(node, ex, world.start[:2], args.arm_task, args.seed)
        arm_outcome = None
        explore_end_ns = 0
        next_cycle = 0
        while not node.stopping.is_set() and (reason is None or (arm is not None and arm_outcome is None)):
            now = node.now_ns()
            if now / 1e9 >= args.max_sim_time:  # the sim holds still there: no next cycle would come
                if reason is None:
                    reason = f"max sim time {args.max_sim_time:g} s reached"
                    explore_end_ns = now
                    node.info(f"exploration ended: {reason}")
                if arm is not None and arm_outcome is None:
                    arm_outcome = f"failed: the sim time ran out in state {arm.state}"
                    arm.report["result"] = arm_outcome
                continue
            if now >= next_cycle and now > 0:
                next_cycle = now + CYCLE_NS
                if reason is None:
                    reason = ex.cycle(now / 1e9)
                    cov = ex.curve[-1][1] if ex.curve else 0.0
                    if reason is None and cov >= args.until_coverage:
                        reason = f"coverage {cov:.3f} reached the target {args.until_coverage:g}"
                    if reason is not None:
                        explore_end_ns = now
                        node.info(f"exploration ended: {reason}")
                else:
                    arm_outcome = arm.step(now / 1e9)
                node.hold_sim(now, args.pace_lead)  # the sim runs on to the next cycle (and lead - 1 s past it)
            node.stopping.wait(0.01)
        if reason is None:
            return 0
        node.publish("cmd_base", m.BaseCommand())
        if arm is not None:
            node.info(f"arm task: {arm_outcome}")
        curve = ex.curve
        write_service_metrics(args.run_dir, "explore", {
            "world": world.name, "assigner": args.assigner, "planner": args.planner, "seed": args.seed,
            "min_gain": args.min_gain, "done_reason": reason, "final_coverage": curve[-1][1] if curve else 0.0,
            "t90_s": first_time_at(curve, 0.90), "t95_s": first_time_at(curve, 0.95),
            "sim_time_s": (explore_end_ns or node.now_ns()) / 1e9, "wall_time_s": time.monotonic() - t_wall,
            "distance_m": ex.distance, **ex.stats, "coverage_curve": curve,
            **({"arm_task": arm.report} if arm is not None else {})})
        node.info(json.dumps({k: v for k, v in ex.stats.items()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
