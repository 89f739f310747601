"""The global planner process: answers ``rpc/plan`` requests with a smoothed base path on the current map.

    python -m services.global_planner [--planner rrt_star|rrt_connect|informed_rrt_star] [--inflation 0.45]

It mirrors the mapper's grid (full grids and region updates) and plans with
:func:`rrtcore.grid_planning.plan_on_grid`; every reply is a :class:`PlanReply` or an :class:`ErrorReply`
whose reason says what was wrong (start or goal off the map, occupied, unknown, inflated; no map yet;
no path within the budget).
"""

from __future__ import annotations

import argparse

import numpy as np

from rrtcore.grid_planning import GRID_PLANNERS, GridPlanRequest, plan_on_grid
from sim.worlds.constants import BASE_INFLATION, GOAL_SNAP

from .bus import BusConfig, Node, add_bus_arguments
from .bus import messages as m
from .grid_mirror import LiveMap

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


class GlobalPlanner:
    """Wires :func:`plan_on_grid` to the bus: a grid mirror in, plan replies out."""

    def __init__(self, node: Node, planner: str, inflation: float, time_limit: float, step: float,
                 seed: int = 0, goal_snap: float = 0.0) -> None:
        self.node = node
        self.goal_snap = goal_snap
        self.planner = planner
        self.inflation = inflation
        self.time_limit = time_limit
        self.step = step
        self.map = LiveMap(history=MAP_HISTORY)
        self.rng = np.random.default_rng(seed)
        self.requests = 0
        self.failures = 0

    def on_plan(self, req: m.PlanRequest) -> m.Message:
        self.requests += 1
        late = ""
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
        plan = plan_on_grid(grid, res, origin, request, self.rng)
        if not plan.success:
            self.failures += 1
            self.node.warn(f"plan ({req.start_x:.2f}, {req.start_y:.2f}) -> ({req.goal_x:.2f}, {req.goal_y:.2f}) "
                           f"refused: {plan.error}{late}")
            return m.ErrorReply(reason=plan.error + late)
        self.node.info(f"planned ({req.start_x:.2f}, {req.start_y:.2f}) -> ({req.goal_x:.2f}, {req.goal_y:.2f}) "
                       f"with {plan.planner or planner}: {plan.length:.2f} m (raw {plan.raw_length:.2f} m) "
                       f"in {plan.plan_time_s:.3f} s" + (f"; {plan.note}" if plan.note else ""))
        self.node.timing("plan", plan.plan_time_s)
        self.node.publish("planned", m.Path(points=plan.path))  # shown; the explorer decides what is followed
        return m.PlanReply(planner=plan.planner or planner, length=plan.length, raw_length=plan.raw_length,
                           plan_time_s=plan.plan_time_s, path=plan.path)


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
    add_bus_arguments(p)
    args = p.parse_args(argv)
    with Node("global_planner", BusConfig.from_args(args), impl=args.planner) as node:
        service = GlobalPlanner(node, args.planner, args.inflation, args.time_limit, args.step, args.seed,
                                args.goal_snap)
        service.map.attach(node)
        node.serve("plan", service.on_plan, workers=1)
        node.ready()
        node.spin()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
