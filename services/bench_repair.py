"""What a Dynamic RRT repair of a blocked plan costs against a fresh plan, on a world's ground-truth map.

    python -m services.bench_repair [--world default] [--trials 30] [--seed 0] [--planner rrt_star] [--json FILE]

Each trial plans afresh between two random tour waypoints at least ``MIN_LENGTH`` m apart, with the global
planner's settings (``services.global_planner``: its inflation, budget of CPU time, step, goal snap, fallback and
retries). A person (a disc of radius ``PERSON`` m) then steps onto the smoothed path at a random 30-80% of its
length, and the robot has driven along it to ``AHEAD`` m before the person. The blockage is kept when it blocks
the path at the inflation, the robot's place is free and the goal is still reachable (one Dijkstra pass); a person
who closes the only way (a doorway) is drawn again elsewhere on the path, and those draws are counted. Then, back to
back on the blocked map, from where the robot is: the repair (:func:`rrtcore.grid_repair.repair_on_grid`), a fresh
plan of the same request (what the planner does without a repair, and what ``--compare-fresh`` times), and, for a
stricter comparison, a fresh RRT-Connect plan (it stops at its first path; RRT* uses its whole budget). Each is
timed as a whole call (checker, wavefront, search, smoothing), in CPU time of the thread (the machine is shared,
and the planner's budgets are CPU time) and in wall time. Prints each trial and the medians, their ratios and the
fraction repaired without falling back (the issue's targets: repair median <= 30% of the fresh median, >= 80%
repaired).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from rrtcore.exploration.travel import travel_cost
from rrtcore.grid import OccupancyGridChecker
from rrtcore.grid_planning import GRID_PLANNERS, GridPlanRequest, plan_on_grid
from rrtcore.grid_repair import keep_plan, repair_on_grid
from rrtcore.polyline import arc_lengths
from sim.worlds import resolve_world
from sim.worlds.constants import BASE_INFLATION, GOAL_SNAP

from .global_planner import RETRIES, WALL_FACTOR

__all__ = ["main", "run_trials"]

PERSON = 0.25
"""[m] radius of the person who steps onto the path."""
AHEAD = 1.5
"""[m] how far before the person the robot stopped (along the path)."""
MIN_LENGTH = 4.0
"""[m] the shortest first path a trial uses (shorter ones leave no room for the robot, the person and a detour)."""
DRAWS = 10
"""Places on one path tried for the person before the trial draws another start and goal."""
TIME_LIMIT = 0.5
"""[s of CPU time] the planner's budget (services.global_planner's default ``--time-limit``)."""
STEP = 1.0
"""[m] the planner's step (services.global_planner's default ``--step``)."""


def _request(start: np.ndarray, goal: np.ndarray, planner: str) -> GridPlanRequest:
    """A request as the global planner makes it."""
    return GridPlanRequest(start=(float(start[0]), float(start[1])), goal=(float(goal[0]), float(goal[1])),
                           planner=planner, inflation=BASE_INFLATION, time_limit=TIME_LIMIT, step=STEP,
                           goal_snap=GOAL_SNAP, fallback=True, cpu_budget=True, wall_factor=WALL_FACTOR,
                           retries=RETRIES)


def _at(path: np.ndarray, cum: np.ndarray, s: float) -> np.ndarray:
    """The point of ``path`` at arc length s [m]."""
    k = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(path) - 2))
    t = (s - cum[k]) / max(cum[k + 1] - cum[k], 1e-12)
    return path[k] + t * (path[k + 1] - path[k])


def _timed(fn: Any, *args: Any) -> tuple[Any, float, float]:
    """(fn(*args), CPU time of the thread [s], wall time [s])."""
    c0, w0 = time.thread_time(), time.perf_counter()
    out = fn(*args)
    return out, time.thread_time() - c0, time.perf_counter() - w0


def run_trials(world: str, trials: int, seed: int, planner: str = "rrt_star",
               out: Any = sys.stdout) -> dict[str, Any]:
    """Run ``trials`` blockages (see the module docstring); the summary, and each trial under ``trials``."""
    w = resolve_world(world)
    grid = np.where(w.occupied, 100, 0).astype(np.int8)
    res, origin = w.resolution, w.origin
    tour = np.asarray(w.tour, dtype=float)
    if tour.shape[0] < 2:
        raise SystemExit(f"world {world!r} has no tour to draw starts and goals from")
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0 : grid.shape[0], 0 : grid.shape[1]]
    cx, cy = origin[0] + (cols + 0.5) * res, origin[1] + (rows + 0.5) * res
    records: list[dict[str, Any]] = []
    closed = 0  # persons who closed the only way (drawn again)
    while len(records) < trials:
        i, j = rng.choice(tour.shape[0], 2, replace=False)
        first_req = _request(tour[i], tour[j], planner)
        first = plan_on_grid(grid, res, origin, first_req, rng)
        if not first.success or first.length < MIN_LENGTH:
            continue
        cum = arc_lengths(first.path)
        for _ in range(DRAWS):
            s = rng.uniform(0.3, 0.8) * cum[-1]
            person, robot = _at(first.path, cum, s), _at(first.path, cum, max(s - AHEAD, 0.0))
            blocked = grid.copy()
            blocked[(cx - person[0]) ** 2 + (cy - person[1]) ** 2 <= PERSON**2] = 100
            checker = OccupancyGridChecker(blocked, res, origin, inflation_radius=BASE_INFLATION)
            if checker.segments_free(first.path[:-1], first.path[1:]).all() or not checker.point_free(robot):
                continue
            r, c = (int(v) for v in checker.cell_of(robot[None])[0])
            if np.isfinite(travel_cost(blocked, res, origin, first.path[-1], BASE_INFLATION)[r, c]):
                break
            closed += 1
        else:
            continue
        kept = keep_plan(first, first_req, res)
        req = _request(robot, tour[j], planner)
        repaired, rep_cpu, rep_wall = _timed(repair_on_grid, kept, blocked, res, origin, robot, req, rng)
        fresh, fresh_cpu, fresh_wall = _timed(plan_on_grid, blocked, res, origin, req, rng)
        connect_req = dataclasses.replace(req, planner="rrt_connect")
        connect, con_cpu, con_wall = _timed(plan_on_grid, blocked, res, origin, connect_req, rng)
        ok = repaired.success and checker.segments_free(repaired.path[:-1], repaired.path[1:]).all()
        rec = {"repaired": bool(ok), "repair_cpu_s": rep_cpu, "repair_wall_s": rep_wall,
               "fresh_ok": fresh.success, "fresh_cpu_s": fresh_cpu, "fresh_wall_s": fresh_wall,
               "connect_ok": connect.success, "connect_cpu_s": con_cpu, "connect_wall_s": con_wall,
               "repair_length": repaired.length if ok else None,
               "fresh_length": fresh.length if fresh.success else None,
               "stage": repaired.result.repair_stage if ok and repaired.result else None,
               "why": repaired.error}
        records.append(rec)
        print(f"{len(records):3d} repair {'ok' if ok else 'FAILED'} {rep_cpu * 1e3:6.1f} ms cpu "
              f"({rep_wall * 1e3:6.1f} wall) {rec['stage'] or rec['why'][:60]:<10} | "
              f"fresh {fresh_cpu * 1e3:6.1f} ms cpu "
              f"({fresh_wall * 1e3:6.1f}) | rrt_connect {con_cpu * 1e3:6.1f} ms cpu | length "
              f"{repaired.length:5.2f} vs {fresh.length:5.2f} m", file=out)

    def med(key: str, where: str | None = None) -> float | None:
        vals = [r[key] for r in records if where is None or r[where]]
        return float(np.median(vals)) if vals else None

    summary = {"world": world, "trials": trials, "seed": seed, "planner": planner, "person_radius_m": PERSON,
               "closed_the_way": closed, "repaired_fraction": sum(r["repaired"] for r in records) / len(records),
               "repair_cpu_median_s": med("repair_cpu_s", "repaired"),
               "repair_wall_median_s": med("repair_wall_s", "repaired"),
               "fresh_cpu_median_s": med("fresh_cpu_s", "fresh_ok"),
               "fresh_wall_median_s": med("fresh_wall_s", "fresh_ok"),
               "connect_cpu_median_s": med("connect_cpu_s", "connect_ok")}
    for kind in ("cpu", "wall"):
        rep, fresh = summary[f"repair_{kind}_median_s"], summary[f"fresh_{kind}_median_s"]
        summary[f"ratio_{kind}"] = rep / fresh if rep is not None and fresh else None
    rep, con = summary["repair_cpu_median_s"], summary["connect_cpu_median_s"]
    summary["ratio_cpu_vs_connect"] = rep / con if rep is not None and con else None
    lengths = [r["repair_length"] / r["fresh_length"] for r in records if r["repaired"] and r["fresh_length"]]
    summary["length_ratio_median"] = float(np.median(lengths)) if lengths else None
    print(json.dumps(summary, indent=1), file=out)
    return {**summary, "trial_records": records}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.bench_repair", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--world", default="default", help="registered world name or map file (default: default)")
    p.add_argument("--trials", type=int, default=30, help="blocked requests to measure (default 30)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws and the planners (default 0)")
    p.add_argument("--planner", default="rrt_star", choices=list(GRID_PLANNERS),
                   help="the global planner's planner (default rrt_star, as the launch files run it)")
    p.add_argument("--json", type=Path, default=None, help="also write the summary and every trial here")
    args = p.parse_args(argv)
    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    result = run_trials(args.world, args.trials, args.seed, args.planner)
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
