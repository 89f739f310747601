"""The global planner process: answers ``rpc/plan`` requests with a smoothed base path on the current map.

    python -m services.global_planner [--planner rrt_star|rrt_connect|informed_rrt_star] [--inflation 0.45]
                                      [--run-dir DIR] [--no-compare-fresh]

It mirrors the mapper's grid (full grids and region updates) and plans with
:func:`rrtcore.grid_planning.plan_on_grid`; every reply is a :class:`PlanReply` or an :class:`ErrorReply`
whose reason says what was wrong (start or goal off the map, occupied, unknown, inflated; no map yet;
no path within the budget).

It keeps each robot's latest plan (``PlanRequest.robot``; "" is one shared slot; the :data:`KEPT_ROBOTS` most
recent robots). A request with ``repair`` (the robot's path is blocked) repairs that plan when it went to the same
goal (:func:`rrtcore.grid_repair.repair_on_grid`: Dynamic RRT on the new map, from where the robot is now), and
plans afresh when the repair fails; the reply says which (``PlanReply.repaired``). With ``--compare-fresh`` (the
default) a fresh plan of the same request is timed after each repair, for the comparison
(``PlanReply.fresh_plan_time_s``). With ``--run-dir`` the counts and medians go to
``DIR/metrics/global_planner.json`` at exit.
"""

from __future__ import annotations

import argparse
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from rrtcore.grid_planning import GRID_PLANNERS, GridPlan, GridPlanRequest, plan_on_grid
from rrtcore.grid_repair import KeptPlan, keep_plan, repair_on_grid
from sim.worlds.constants import BASE_INFLATION, GOAL_SNAP

from .bus import BusConfig, Node, add_bus_arguments
from .bus import messages as m
from .bus.keys import valid_robot_name
from .grid_mirror import LiveMap
from .runinfo import write_service_metrics

__all__ = ["GlobalPlanner", "main"]

MAP_WAIT_S = 3.0
"""[s] how long a request waits for the first grid of a planner that has just started (a restart or a swap)."""
MAP_CATCHUP_S = 1.0
"""[s] how long a request waits for the map to catch up with the requester's (``PlanRequest.map_stamp_ns``)."""
WALL_FACTOR = 4.0
"""A search's budget is CPU time of the planning thread (a loaded machine buys the same work with it, instead of
refusing plans it finds when quiet), capped at this many times as much wall time."""
RETRIES = 1
"""Searches that ran out of budget are tried this many times more (a fresh random stream) before a refusal."""
MAP_HISTORY = 64
"""Map versions the planner keeps, to plan on exactly the one the requester judged (``PlanRequest.map_stamp_ns``):
the requester checks reachability on its copy a few scans before the request arrives, and a scan in between
that narrows a door would otherwise make the planner refuse what the requester just found reachable. A newly
seen obstacle on the path is the controller's to find (it stops, and the requester replans)."""
KEPT_ROBOTS = 16
"""The latest plans of this many robots (the most recent requesters) are kept for a repair."""


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


class GlobalPlanner:
    """Wires :func:`plan_on_grid` and :func:`repair_on_grid` to the bus: a grid mirror in, plan replies out."""

    def __init__(self, node: Node, planner: str, inflation: float, time_limit: float, step: float,
                 seed: int = 0, goal_snap: float = 0.0, compare_fresh: bool = True) -> None:
        self.node = node
        self.goal_snap = goal_snap
        self.planner = planner
        self.inflation = inflation
        self.time_limit = time_limit
        self.step = step
        self.compare_fresh = compare_fresh
        self.map = LiveMap(history=MAP_HISTORY)
        self.rng = np.random.default_rng(seed)
        self.kept: OrderedDict[str, KeptPlan] = OrderedDict()  # robot -> its latest plan, least recent first
        self.requests = 0
        self.failures = 0
        self.repair_requests = 0
        self.repairs = 0
        self.repair_failures = 0  # repairs that failed (the request fell back to a fresh plan)
        self.repair_times: list[float] = []  # [s] wall time of each successful repair
        self.fresh_times: list[float] = []  # [s] wall time of the fresh plan timed after each successful repair

    def on_plan(self, req: m.PlanRequest) -> m.Message:
        self.requests += 1
        late = ""
        if req.robot and not valid_robot_name(req.robot):
            self.failures += 1
            return m.ErrorReply(reason=f"robot name {req.robot!r} must be letters, digits, '_' or '-'")
        if req.map_stamp_ns and not self.map.wait_until(req.map_stamp_ns, MAP_CATCHUP_S):
            late = (f" (on a map {(req.map_stamp_ns - self.map.stamp_ns) / 1e9:.2f} s older than the requester's: "
                    f"its newer scans had not arrived within {MAP_CATCHUP_S:g} s)")
        snap = self.map.snapshot(req.map_stamp_ns) if self.map.wait(MAP_WAIT_S) else None
        if snap is None:
            self.failures += 1
            return m.ErrorReply(reason="no map yet: the mapper has not published a grid")
        grid, res, origin = snap
        planner = req.planner or self.planner
        if planner not in GRID_PLANNERS:
            self.failures += 1
            return m.ErrorReply(reason=f"unknown planner {planner!r}; choose one of: {', '.join(GRID_PLANNERS)}")
        request = GridPlanRequest(start=(req.start_x, req.start_y), goal=(req.goal_x, req.goal_y), planner=planner,
                                  inflation=req.inflation or self.inflation,
                                  time_limit=req.time_limit or self.time_limit,
                                  step=self.step, goal_snap=self.goal_snap, fallback=True, cpu_budget=True,
                                  wall_factor=WALL_FACTOR, retries=RETRIES)
        route = (f"({req.start_x:.2f}, {req.start_y:.2f}) -> ({req.goal_x:.2f}, {req.goal_y:.2f})"
                 + (f" for {req.robot}" if req.robot else ""))
        plan, fresh_time, fell_back = None, 0.0, ""
        if req.repair:
            plan, fresh_time, fell_back = self._repair(req.robot, grid, res, origin, request)
        repaired = plan is not None
        if plan is None:
            plan = plan_on_grid(grid, res, origin, request, self.rng)
        if not plan.success:
            self.failures += 1
            self.node.warn(f"plan {route} refused: {plan.error}{late}" + (f"; {fell_back}" if fell_back else ""))
            return m.ErrorReply(reason=plan.error + late)
        if repaired:
            how = f"repaired {plan.planner}'s plan"
        else:
            how = f"planned with {plan.planner or planner}" + (f" ({fell_back}; planned afresh)" if fell_back else "")
        compared = f"; a fresh plan took {fresh_time:.3f} s" if fresh_time else ""
        self.node.info(f"{how} {route}: {plan.length:.2f} m (raw {plan.raw_length:.2f} m) in {plan.plan_time_s:.3f} s"
                       + compared + (f"; {plan.note}" if plan.note else ""))
        self.node.timing("repair" if repaired else "plan", plan.plan_time_s)
        self._keep(req.robot, plan, request, res)
        # shown; the explorer decides what is followed. A fleet's robot sees its own plans on its own key
        key = self.node.keys.member(req.robot).planned if req.robot else "planned"
        self.node.publish(key, m.Path(points=plan.path))
        return m.PlanReply(planner=plan.planner or planner, length=plan.length, raw_length=plan.raw_length,
                           plan_time_s=plan.plan_time_s, path=plan.path, repaired=repaired,
                           fresh_plan_time_s=fresh_time)

    def _repair(self, robot: str, grid: np.ndarray, res: float, origin: tuple[float, float],
                request: GridPlanRequest) -> tuple[GridPlan | None, float, str]:
        """(the repaired plan or None, the fresh comparison's wall time [s] or 0, why it fell back or "")."""
        self.repair_requests += 1
        previous = self.kept.get(robot)
        if previous is None:
            self.repair_failures += 1
            return None, 0.0, f"no earlier plan of {robot or 'the shared slot'} to repair"
        t0 = time.perf_counter()
        plan = repair_on_grid(previous, grid, res, origin, request.start, request, self.rng)
        took = time.perf_counter() - t0
        if not plan.success:
            self.repair_failures += 1
            return None, 0.0, plan.error
        self.repairs += 1
        self.repair_times.append(took)
        fresh_time = 0.0
        if self.compare_fresh:  # the benchmark: what the repair saved (the fresh plan is not used)
            t0 = time.perf_counter()
            fresh = plan_on_grid(grid, res, origin, request, self.rng)
            if fresh.success:
                fresh_time = time.perf_counter() - t0
                self.fresh_times.append(fresh_time)
            else:
                self.node.warn(f"the fresh plan timed beside a repair failed: {fresh.error}")
        return plan, fresh_time, ""

    def _keep(self, robot: str, plan: GridPlan, request: GridPlanRequest, res: float) -> None:
        self.kept[robot] = keep_plan(plan, request, res)
        self.kept.move_to_end(robot)
        while len(self.kept) > KEPT_ROBOTS:
            self.kept.popitem(last=False)

    def metrics(self) -> dict[str, Any]:
        """The counts and medians of ``metrics/global_planner.json``."""
        return {"plan_requests": self.requests, "plan_failures": self.failures,
                "repair_requests": self.repair_requests, "plan_repairs": self.repairs,
                "repair_failures": self.repair_failures, "repair_time_median_s": _median(self.repair_times),
                "fresh_plan_time_median_s": _median(self.fresh_times), "fresh_plans_compared": len(self.fresh_times)}

    def finish(self, run_dir: Path | None) -> None:
        """Write the metrics (called once, at exit)."""
        data = self.metrics()
        write_service_metrics(run_dir, "global_planner", data)
        self.node.info(f"plans and repairs: {data}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.global_planner", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--planner", default="rrt_star", choices=list(GRID_PLANNERS), help="default planner")
    p.add_argument("--inflation", type=float, default=BASE_INFLATION,
                   help=f"robot radius + margin [m] (default {BASE_INFLATION:g}, sim.worlds.constants.BASE_INFLATION)")
    p.add_argument("--time-limit", type=float, default=0.5,
                   help="planning budget per search [s of CPU time, at most 4x that of wall time] (default 0.5)")
    p.add_argument("--step", type=float, default=1.0, help="maximum edge length [m] (default 1.0)")
    p.add_argument("--goal-snap", type=float, default=GOAL_SNAP,
                   help="a goal inside the inflation zone, or one the start cannot reach (the map changed since it was "
                        "chosen), moves to the nearest cell within this distance [m] that sees it and that the start "
                        f"reaches (default {GOAL_SNAP:g}, sim.worlds.constants.GOAL_SNAP; 0 refuses such goals)")
    p.add_argument("--seed", type=int, default=0, help="seed of the planner's random stream")
    p.add_argument("--compare-fresh", action=argparse.BooleanOptionalAction, default=True,
                   help="after each successful repair, also time a fresh plan of the same request (not used; "
                        "PlanReply.fresh_plan_time_s and the metrics' median) (default on)")
    p.add_argument("--run-dir", type=Path, default=None, help="write metrics/global_planner.json here at exit")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    with Node("global_planner", BusConfig.from_args(args), impl=args.planner) as node:
        service = GlobalPlanner(node, args.planner, args.inflation, args.time_limit, args.step, args.seed,
                                args.goal_snap, args.compare_fresh)
        service.map.attach(node)
        node.serve("plan", service.on_plan, workers=1)
        node.ready()
        node.spin()
        service.finish(args.run_dir)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
