"""The explorer process: the assigner of the exploration stack, and the run's scenario.

    python -m services.explorer --world NAME [--assigner revenue|umari|nearest] [--planner rrt_star|...]
        [--until-coverage F] [--max-sim-time S] [--pace-lead S] [--run-dir DIR]

Every cycle (1 s of sim time) the goal lifecycle (:class:`rrtcore.exploration.Explorer`, a plain object tested
without any process) takes the frontier points both detectors found, lets :class:`rrtcore.exploration.Assigner`
choose a goal (and logs why), asks the global planner for a path (``rpc/plan``), hands the path to the base
controller (``nav/path``, kind "plan") and watches the controller's ``nav/status``: a reached goal frees it for
the next decision, a blocked one is re-planned once and then blacklisted; a robot trapped in a pocket of the
inflated map plans its way out at the smaller ``ESCAPE_INFLATION``. This module is the wiring: the
subscriptions, the bus side of the lifecycle's port (:class:`BusPort`), the pace holds and the metrics.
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
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rrtcore.errors import OptionsError
from rrtcore.exploration import Assigner, AssignerOptions
from rrtcore.exploration.coverage import CoverageMeter, first_time_at
from rrtcore.exploration.explorer import Explorer, ExplorerOptions
from rrtcore.exploration.explorer_io import NavStatus, PlanReply, PlanRequest, StampedMap
from rrtcore.exploration.fleet import Fleet
from sim.worlds import resolve_world
from sim.worlds.constants import BASE_INFLATION, ESCAPE_INFLATION, GOAL_SNAP

from .arm_task import ArmTaskPhase
from .bus import BusConfig, Keys, Node, RequestError, add_bus_arguments, robot_names
from .bus import messages as m
from .bus.node import DEFAULT_PACE_LEAD_S, PACE_CYCLE_S, PACE_HEARTBEAT_S
from .grid_mirror import LiveMap
from .runinfo import write_service_metrics

__all__ = ["BusPort", "CoverageMeter", "Crew", "ExplorerNode", "main"]

CYCLE_NS = round(PACE_CYCLE_S * 1e9)
PLAN_TIMEOUT_S = 30.0
"""[s of wall time] a plan request's wait for its reply. The planner answers one request at a time within 2 s of
wall time (its budget, retry included, on a loaded machine); a fleet's robots queue behind each other (three
robots asking at once on a machine loaded 9-fold timed out at 10 s)."""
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


class BusPort:
    """The explorer core's surroundings on the bus (:class:`~rrtcore.exploration.explorer_io.ExplorerPort`): the
    live map, plan requests to the global planner (``rpc/plan``, asked from a thread: the reply is handed to
    ``replied`` and takes effect on the next cycle, so the main loop keeps pacing the sim, reporting progress
    and watching the time limits while the planner works), the controller's path (``nav/path``), the goal and
    clusters for the recording, and the log.

    A plan request names no planner: the global planner plans with the implementation it runs, so that
    ``sapling swap global_planner IMPL`` takes effect (a request naming one overrides the service's). The
    planners that answered are counted in :attr:`planners` (name -> plans), the last in :attr:`planner`."""

    def __init__(self, node: Node, live_map: LiveMap, planner: str, keys: Keys | None = None) -> None:
        self.node, self.map = node, live_map
        self.keys = keys or node.keys  # the robot's keys (a fleet's member: its own path, goal, clusters)
        self.robot = self.keys.member_name
        self.planner = planner  # the one the run started with, until a plan says which answered
        self.planners: dict[str, int] = {}
        self.replied: Callable[[PlanReply], None] | None = None  # set by the owner: where replies go

    def latest_map(self) -> StampedMap | None:
        return self.map.stamped_snapshot()

    def request_plan(self, request: PlanRequest) -> PlanReply | None:
        if self.replied is None:  # nobody to hand a later reply to: ask and wait
            return self._ask(request)
        replied = self.replied
        threading.Thread(target=lambda: replied(self._ask(request)), name=f"plan-{request.id}",
                         daemon=True).start()
        return None

    def _ask(self, request: PlanRequest) -> PlanReply:
        try:
            reply = self.node.request("plan", m.PlanRequest(start_x=request.start[0], start_y=request.start[1],
                                                            goal_x=request.goal[0], goal_y=request.goal[1],
                                                            map_stamp_ns=request.map_stamp_ns,
                                                            inflation=request.inflation, robot=self.robot),
                                     timeout_s=PLAN_TIMEOUT_S)
        except RequestError as exc:
            return PlanReply(request.id, error=str(exc))
        if reply.planner:
            self.planner = reply.planner
            self.planners[reply.planner] = self.planners.get(reply.planner, 0) + 1
        return PlanReply(request.id, np.asarray(reply.path), reply.length)

    def send_path(self, points: np.ndarray) -> int:
        path = m.Path(points=points)
        self.node.publish(self.keys.path, path)
        return path.seq

    def publish_goal(self, goal: tuple[float, float]) -> None:
        self.node.publish(self.keys.goal, m.Pose2D(x=float(goal[0]), y=float(goal[1])))

    def publish_clusters(self, centres: np.ndarray, gains: np.ndarray) -> None:
        self.node.publish(self.keys.clusters, m.Points(points=centres, values=gains))

    def _said(self, text: str) -> str:
        return text if self.keys.member_name == self.keys.robot and not self.fleet else f"{self.robot}: {text}"

    fleet = False  # set for a fleet's members: their log lines name the robot

    def info(self, text: str) -> None:
        self.node.info(self._said(text))

    def warn(self, text: str) -> None:
        self.node.warn(self._said(text))


class ExplorerNode:
    """The explorer process's state: the goal lifecycle (:class:`rrtcore.exploration.Explorer`) on the bus.
    Callbacks only store; :meth:`cycle` decides (main thread). The arm task reads ``pose``, ``nav``, ``goal``
    and ``map`` and plans with :meth:`plan_to` / watches :meth:`nav_state`."""

    def __init__(self, node: Node, assigner: Assigner, planner: str, meter: CoverageMeter,
                 inflation: float = BASE_INFLATION, live_map: LiveMap | None = None, keys: Keys | None = None) -> None:
        self.node = node
        self.map = live_map or LiveMap()
        self.port = BusPort(node, self.map, planner, keys)
        self.name = self.port.robot
        self.core = Explorer(assigner, meter, self.port,
                             ExplorerOptions(inflation=inflation, goal_snap=GOAL_SNAP,
                                             escape_inflation=ESCAPE_INFLATION))
        self.port.replied = self.core.plan_replied

    def on_points(self, msg: m.Points) -> None:
        self.core.add_points(np.asarray(msg.points, dtype=float)[:, :2])

    def on_odom(self, msg: m.Odometry) -> None:
        self.core.set_pose(msg.x, msg.y, msg.yaw)

    def on_nav(self, msg: m.NavStatus) -> None:
        self.core.set_nav(NavStatus(msg.state, msg.path_seq, msg.reason))

    def cycle(self, now_s: float) -> str | None:
        """One decision cycle; returns why exploration is over, or None."""
        return self.core.cycle(now_s)

    def plan_to(self, goal: tuple[float, float], now_s: float, map_stamp_ns: int,
                then: Callable[[bool], None]) -> None:
        """Ask for a plan to ``goal``; once the reply is applied (:meth:`apply_replies`) the path goes to the
        controller and ``then(whether there is a path)`` is called."""
        self.core.plan_to(goal, now_s, map_stamp_ns, then=then)

    def apply_replies(self) -> None:
        """Apply the plan replies that came since the last cycle (outside the cycle: the arm task's drive)."""
        self.core.apply_replies()

    def nav_state(self) -> str:
        """The controller's state for the path sent last."""
        return self.core.nav_state()

    def nav_reason(self) -> str:
        """Why the controller is in its state (e.g. where the obstacle that blocks the path is)."""
        return self.core.nav_reason()

    @property
    def pose(self) -> tuple[float, float, float] | None:
        return self.core.pose

    @property
    def nav(self) -> NavStatus | None:
        return self.core.nav

    @property
    def goal(self) -> tuple[float, float] | None:
        return self.core.goal

    @goal.setter
    def goal(self, value: tuple[float, float] | None) -> None:
        self.core.goal = value

    @property
    def curve(self) -> list[list[float]]:
        return self.core.curve

    @property
    def stats(self) -> dict[str, int]:
        return self.core.stats

    @property
    def distance(self) -> float:
        return self.core.distance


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


def run_failure(reason: str, coverage: float, until_coverage: float, arm_outcome: str | None) -> str:
    """Why the scenario failed ("" when it did not): the sim time ran out before exploration was done (and the
    coverage target was not met), or the arm task failed."""
    why = []
    if reason.startswith("max sim time") and coverage < until_coverage:
        why.append(f"{reason} before exploration was done (coverage {coverage:.3f})")
    if arm_outcome is not None and not arm_outcome.startswith("done"):
        why.append(f"the arm task {arm_outcome}" if arm_outcome.startswith("failed") else f"arm task: {arm_outcome}")
    return "; ".join(why)


def publish_progress(node: Node, crew: Crew, reason: str | None, arm: ArmTaskPhase | None,
                     arm_outcome: str | None) -> None:
    """The scenario's progress (run/progress): phase, coverage, goals, plans, distance, and a line of detail
    (every robot's goal, in a fleet)."""
    if reason is None:
        goals = [(ex.name, ex.goal) for ex in crew.members]
        detail = ", ".join((f"{name} " if len(goals) > 1 else "") + f"goal ({g[0]:.2f}, {g[1]:.2f})"
                           for name, g in goals if g is not None)
        phase = "exploring"
    elif arm is not None and arm_outcome is None:
        phase = "returning" if arm.state in ("start", "driving") else "arm task"
        detail = f"arm task {arm.state}"
    else:
        phase, detail = "done", reason if arm_outcome is None else f"{reason}; arm task {arm_outcome}"
    st = crew.fleet.stats
    curve = crew.fleet.curve
    node.publish("progress", m.Progress(phase=phase, coverage=min(max(curve[-1][1] if curve else 0.0, 0.0), 1.0),
                                        goals_reached=st["goals_reached"], goals_assigned=st["goals_assigned"],
                                        plan_requests=st["plan_requests"], plan_failures=st["plan_failures"],
                                        distance_m=crew.fleet.distance, detail=detail[:4000]))


class Crew:
    """The explorer process's robots: one :class:`ExplorerNode` per robot of the fleet (one for a robot alone)
    on one shared live map, and the :class:`~rrtcore.exploration.fleet.Fleet` that cycles them. Every frontier
    point any detector finds goes to every robot's assigner; each robot's odometry and controller status go to
    its own lifecycle."""

    def __init__(self, node: Node, names: list[str], options: AssignerOptions, planner: str, meter: CoverageMeter,
                 inflation: float, coordinated: bool) -> None:
        self.map = LiveMap()
        self.members = [ExplorerNode(node, Assigner(options), planner, meter, inflation, self.map,
                                     node.keys.member(name)) for name in names]
        for ex in self.members:
            ex.port.fleet = len(names) > 1
        self.fleet = Fleet([ex.core for ex in self.members], names, coordinated)

    def attach(self, node: Node) -> None:
        """The map, every detector's frontiers, each robot's odometry and controller status."""
        self.map.attach(node)
        prefixes = {node.keys.of("frontiers", "**")} | {ex.port.keys.of("frontiers", "**") for ex in self.members}
        for key in sorted(prefixes):
            node.subscribe(key, m.Points, self.on_points)
        for ex in self.members:
            node.subscribe(ex.port.keys.odom, m.Odometry, ex.on_odom)
            node.subscribe(ex.port.keys.nav_status, m.NavStatus, ex.on_nav)

    def on_points(self, msg: m.Points) -> None:
        for ex in self.members:
            ex.on_points(msg)

    @property
    def planning(self) -> bool:
        """Whether a robot waits for a plan's reply."""
        return any(ex.core.planning for ex in self.members)

    def apply_replies(self) -> None:
        """Apply the plan replies that came since the last cycle (between cycles: the sim waits for them)."""
        for ex in self.members:
            ex.apply_replies()

    def robots_report(self) -> list[dict]:
        """Per robot: name, distance, goals reached, plan requests and failures (explore.json's ``robots``)."""
        return [{"name": ex.name, "distance_m": round(ex.distance, 3), "goals_reached": ex.stats["goals_reached"],
                 "goals_assigned": ex.stats["goals_assigned"], "plan_requests": ex.stats["plan_requests"],
                 "plan_failures": ex.stats["plan_failures"]} for ex in self.members]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.explorer", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--world", default="default", help="world name or map_server YAML (for coverage)")
    p.add_argument("--assigner", default="revenue", choices=["revenue", "umari", "nearest"])
    p.add_argument("--planner", default="rrt_star",
                   help="the global planner the run starts with, for the record (plans come from whichever the "
                        "global planner runs: a swap takes effect); explore.json names the one that answered last")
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
    p.add_argument("--robots", default="", metavar="NAME,NAME,...",
                   help="the fleet whose goals this explorer assigns (default: the run's robot alone)")
    p.add_argument("--coordination", default="fleet", choices=["fleet", "none"],
                   help="a fleet's robots are told each other's goals and discount frontiers already claimed "
                        "(fleet, default), or each decides alone (none: the uncoordinated baseline)")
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
    with Node("explorer", BusConfig.from_args(args), impl=args.assigner) as node:
        try:
            names = robot_names(args.robots, node.keys)
        except ValueError as exc:
            p.error(f"--robots: {exc}")
        crew = Crew(node, names, options, args.planner, meter, args.inflation, args.coordination == "fleet")
        crew.attach(node)
        ex = crew.members[0]  # the arm task's robot
        if len(names) > 1:
            node.info(f"a fleet of {len(names)}: {', '.join(names)}; "
                      + ("goals coordinated (claims discounted)" if args.coordination == "fleet" else
                         "no coordination: every robot decides alone"))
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
        held_back: int | None = None  # a cycle's stamp whose hold waits for the replies to its plan requests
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
                publish_progress(node, crew, reason, arm, arm_outcome)
                if reason is None:
                    reason = crew.fleet.cycle(now / 1e9)
                    curve = crew.fleet.curve
                    cov = curve[-1][1] if curve else 0.0
                    if reason is None and cov >= args.until_coverage:
                        reason = f"coverage {cov:.3f} reached the target {args.until_coverage:g}"
                    if reason is not None:
                        explore_end_ns = now
                        node.info(f"exploration ended: {reason}")
                else:
                    arm_outcome = arm.step(now / 1e9)
                if crew.planning:  # lock-step: the world also waits for the plans asked for (a fleet's queue)
                    held_back = now
                else:
                    node.hold_sim(now, args.pace_lead)  # the sim runs on to the next cycle (and lead - 1 s past it)
            elif held_back is not None:  # the plans came: they take effect now, and the sim goes on
                crew.apply_replies()
                if not crew.planning:
                    node.hold_sim(held_back, args.pace_lead)
                    held_back = None
            node.stopping.wait(0.01)
        if reason is None:
            return 0
        for member in crew.members:  # every robot's controller stops its base
            node.publish(member.port.keys.path, m.Path(points=np.zeros((0, 3))))
        if arm is not None:
            node.info(f"arm task: {arm_outcome}")
        publish_progress(node, crew, reason, arm, arm_outcome)
        curve = crew.fleet.curve
        stats = crew.fleet.stats
        failure = run_failure(reason, curve[-1][1] if curve else 0.0, args.until_coverage, arm_outcome)
        planners: dict[str, int] = {}
        for member in crew.members:
            for k, v in member.port.planners.items():
                planners[k] = planners.get(k, 0) + v
        write_service_metrics(args.run_dir, "explore", {
            "world": world.name, "assigner": args.assigner, "planner": ex.port.planner,
            "plans_by_planner": planners, "seed": args.seed,
            "min_gain": args.min_gain, "done_reason": reason, "final_coverage": curve[-1][1] if curve else 0.0,
            "t90_s": first_time_at(curve, 0.90), "t95_s": first_time_at(curve, 0.95),
            "sim_time_s": (explore_end_ns or node.now_ns()) / 1e9,
            "distance_m": crew.fleet.distance, **stats, "outcome": "failed" if failure else "succeeded",
            "failure": failure, "coverage_curve": curve,
            "coordination": args.coordination if len(names) > 1 else "none",
            "robots": crew.robots_report(),
            **({"arm_task": arm.report} if arm is not None else {})})
        node.info(json.dumps(stats))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
