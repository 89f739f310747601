"""Benchmark of the arm planning pipeline: ``python -m rrtcore.arm.bench_arm [--seeds 50] [--tasks 50]``.

On ``report_task`` with seeds 0..seeds-1, for each planner (p_rrt, p_rrt_star, rrt_connect_joint) with TOPPRA:

* the report's Table 4.3: path points of p-RRT vs p-RRT*, raw (the search's tree path) and after shortcutting
  (our step is ``TaskPlannerOptions.step_size`` = 8 cm, the report's was much smaller: it had 117 vs 15 points);
* the whole plan time (IK + search + collision + smoothing + TOPPRA + the sample-by-sample re-check), wall
  clock and process CPU time, median and p90, and the edge-check profile (IK points, collision samples and
  their cost per call);
* success rate, the trajectory's largest velocity / acceleration ratios, the tool's error at the goal, the
  largest orientation error along the trajectory, the minimum clearance;
* TOPPRA vs LSPB: both retime the same joint waypoints (the same ``max_deviation``), duration ratio.

Then ``--tasks`` random reachable tasks (start and goal in the reachable region of the held orientation, with a
common collision-free IK branch, >= 15 cm apart; one random box, sphere or cylinder near the segment between
them that does not cover either end), planned once each (seed = task index) by the task-space planners.
The first plan of a process (collision geometry, toppra import) is a warm-up and is not counted.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .collision import ArmCollisionModel
from .obstacles import BoxObstacle, CylinderObstacle, Obstacle, SphereObstacle
from .pipeline import ArmPlanResult, plan_arm
from .retime import retime
from .scene import REPORT_ROTATION, ArmScene, resolve_arm_scene
from .task_planner import PLANNERS
from .task_space import FixedOrientationIK

__all__ = ["Row", "main", "random_tasks", "run_planner"]

_BAND_LO = np.array([0.05, -0.30, 0.42])  # [m] where random task ends are drawn (then kept if reachable)
_BAND_HI = np.array([0.42, 0.30, 0.68])


@dataclass
class Row:
    """Figures of one planner over several runs (lists, one entry per run)."""

    planner: str
    success: list[bool] = field(default_factory=list)
    wall_ms: list[float] = field(default_factory=list)
    cpu_ms: list[float] = field(default_factory=list)
    raw: list[int] = field(default_factory=list)
    short: list[int] = field(default_factory=list)
    joint_wp: list[int] = field(default_factory=list)
    vel: list[float] = field(default_factory=list)
    acc: list[float] = field(default_factory=list)
    goal_mm: list[float] = field(default_factory=list)
    goal_rad: list[float] = field(default_factory=list)
    ori: list[float] = field(default_factory=list)
    clearance: list[float] = field(default_factory=list)
    toppra_s: list[float] = field(default_factory=list)
    lspb_s: list[float] = field(default_factory=list)
    repaired: int = 0
    stages_ms: list[tuple[float, float, float, float]] = field(default_factory=list)
    ik_us: list[float] = field(default_factory=list)  # per IK point
    col_us: list[float] = field(default_factory=list)  # per collision sample
    checks: list[int] = field(default_factory=list)
    errors: dict[str, int] = field(default_factory=dict)

    def add(self, scene: ArmScene, result: ArmPlanResult, wall: float, cpu: float, compare_lspb: bool) -> None:
        self.success.append(result.success)
        if not result.success:
            kind = result.error.split(":")[0][:60]
            self.errors[kind] = self.errors.get(kind, 0) + 1
            return
        traj = result.trajectory
        assert traj is not None
        lim = scene.limits
        t = result.timings
        self.wall_ms.append(wall * 1e3)
        self.cpu_ms.append(cpu * 1e3)
        self.stages_ms.append((t.ik_s * 1e3, t.search_s * 1e3, t.smooth_s * 1e3, t.retime_s * 1e3))
        self.raw.append(len(result.task_waypoints_raw))
        self.short.append(len(result.task_waypoints))
        self.joint_wp.append(len(result.joint_waypoints))
        self.vel.append(traj.max_velocity_ratio(lim.velocity))
        self.acc.append(traj.max_accel_ratio(lim.acceleration))
        self.goal_mm.append(float(result.goal_position_error_m) * 1e3)
        self.goal_rad.append(float(result.goal_orientation_error_rad))
        if result.holds_orientation:
            self.ori.append(float(result.max_orientation_error_rad))
        self.clearance.append(float(result.min_clearance_m))
        self.repaired += int(result.repaired)
        stats = result.edge_stats
        if stats is not None and stats.ik_points:
            self.ik_us.append(stats.ik_s / stats.ik_points * 1e6)
            self.col_us.append(stats.collision_s / max(stats.collision_samples, 1) * 1e6)
            self.checks.append(stats.segments)
        if compare_lspb:
            stop = result.repaired
            kwargs = {"stop_at_vias": True} if stop else {"max_deviation": 0.005}
            w = result.joint_waypoints
            self.toppra_s.append(retime(w, "toppra", lim.velocity, lim.acceleration, **kwargs).duration)
            self.lspb_s.append(retime(w, "lspb", lim.velocity, lim.acceleration, **kwargs).duration)


def run_planner(scene: ArmScene, planner: str, seeds: Sequence[int], *, compare_lspb: bool = True,
                row: Row | None = None) -> Row:
    """Plan ``scene`` with ``planner`` (TOPPRA) for each seed and collect the figures."""
    out = row if row is not None else Row(planner)
    for seed in seeds:
        w0, c0 = time.perf_counter(), time.process_time()
        result = plan_arm(scene, planner=planner, retime="toppra", seed=int(seed))
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        out.add(scene, result, wall, cpu, compare_lspb)
    return out


def _free_branches(ik: FixedOrientationIK, model: ArmCollisionModel, p: NDArray[np.float64]) -> set[int]:
    q, ok, singular = ik.branches(p[None])
    if singular[0]:
        return set()
    return {b for b in range(8) if ok[0, b] and not model.in_collision(q[0, b])}


def _random_obstacle(rng: np.random.Generator, centre: NDArray[np.float64]) -> Obstacle:
    kind = rng.choice(["box", "sphere", "cylinder"])
    c = tuple((centre + rng.normal(0.0, 0.03, 3)).tolist())
    if kind == "box":
        return BoxObstacle(c, tuple(rng.uniform(0.03, 0.10, 3).tolist()))
    if kind == "sphere":
        return SphereObstacle(c, float(rng.uniform(0.025, 0.05)))
    return CylinderObstacle(c, float(rng.uniform(0.02, 0.045)), float(rng.uniform(0.08, 0.25)))


def random_tasks(count: int, rng: np.random.Generator | int = 0, clearance: float = 0.01) -> list[ArmScene]:
    """``count`` random reachable tasks at the report's orientation (module docstring)."""
    gen = np.random.default_rng(rng)
    ik = FixedOrientationIK(REPORT_ROTATION)
    free_model = ArmCollisionModel(clearance=clearance)
    base = resolve_arm_scene("report_task")
    tasks: list[ArmScene] = []
    while len(tasks) < count:
        a, b = gen.uniform(_BAND_LO, _BAND_HI), gen.uniform(_BAND_LO, _BAND_HI)
        if np.linalg.norm(a - b) < 0.15:
            continue
        common = _free_branches(ik, free_model, a) & _free_branches(ik, free_model, b)
        if not common:
            continue
        for _ in range(20):
            ob = _random_obstacle(gen, 0.5 * (a + b))
            model = ArmCollisionModel([ob], clearance=clearance)
            if _free_branches(ik, model, a) & _free_branches(ik, model, b):
                tasks.append(replace(base, name=f"random_{len(tasks)}", start_position=tuple(a.tolist()),
                                     goal_position=tuple(b.tolist()), obstacles=(ob,), source=None))
                break
    return tasks


def _med(values: Sequence[float]) -> float:
    return float(np.median(values)) if len(values) else math.nan


def _p90(values: Sequence[float]) -> float:
    return float(np.percentile(values, 90)) if len(values) else math.nan


def _mx(values: Sequence[float]) -> float:
    return float(np.max(values)) if len(values) else math.nan


def _print_rows(title: str, rows: Sequence[Row]) -> None:
    print(f"\n{title}")
    head = (f"{'planner':18s} {'success':>8s} {'wall med':>9s} {'wall p90':>9s} {'cpu med':>8s} {'cpu p90':>8s}"
            f" {'raw pts':>8s} {'shortcut':>8s} {'joint wp':>8s} {'vel max':>8s} {'acc max':>8s} {'goal mm':>8s}"
            f" {'goal rad':>9s} {'ori max':>8s} {'clear min':>9s} {'repair':>6s}")
    print(head)
    print("-" * len(head))
    for r in rows:
        n = len(r.success)
        print(f"{r.planner:18s} {sum(r.success):>4d}/{n:<3d} {_med(r.wall_ms):>9.1f} {_p90(r.wall_ms):>9.1f}"
              f" {_med(r.cpu_ms):>8.1f} {_p90(r.cpu_ms):>8.1f} {np.mean(r.raw) if r.raw else math.nan:>8.1f}"
              f" {np.mean(r.short) if r.short else math.nan:>8.1f} {np.mean(r.joint_wp) if r.joint_wp else 0:>8.1f}"
              f" {_mx(r.vel):>8.4f} {_mx(r.acc):>8.4f} {_mx(r.goal_mm):>8.1e} {_mx(r.goal_rad):>9.1e}"
              f" {_mx(r.ori) if r.ori else math.nan:>8.1e} {min(r.clearance) if r.clearance else math.nan:>9.4f}"
              f" {r.repaired:>6d}")
        for kind, k in sorted(r.errors.items()):
            print(f"{'':18s}   failures: {k} x {kind}")


def main(argv: Sequence[str] | None = None) -> None:
    """Run the benchmark and print its tables."""
    parser = argparse.ArgumentParser(prog="python -m rrtcore.arm.bench_arm", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=50, help="seeds on report_task per planner (default 50)")
    parser.add_argument("--tasks", type=int, default=50, help="random reachable tasks (default 50)")
    parser.add_argument("--scene", default="report_task", help="the scene of the seeded runs (default report_task)")
    args = parser.parse_args(argv)
    scene = resolve_arm_scene(args.scene)
    plan_arm(scene, planner="p_rrt", seed=0)  # warm-up: collision geometry, toppra import
    seeds = range(args.seeds)
    rows = [run_planner(scene, planner, seeds) for planner in PLANNERS]
    _print_rows(f"{scene.name}, seeds 0..{args.seeds - 1}, TOPPRA, times in ms (wall clock and process CPU)", rows)

    print("\nTable 4.3 (report: p-RRT 117, p-RRT* 15 path points; our p-RRT(*) step is 8 cm)")
    print(f"{'planner':18s} {'raw mean':>9s} {'raw median':>11s} {'shortcut mean':>14s} {'shortcut median':>16s}")
    for r in rows[:2]:
        print(f"{r.planner:18s} {np.mean(r.raw):>9.2f} {np.median(r.raw):>11.1f} {np.mean(r.short):>14.2f}"
              f" {np.median(r.short):>16.1f}")

    print("\nstages, medians [ms] (wall): ik, search, smooth, retime + checks; edge-check profile")
    for r in rows:
        st = np.median(np.array(r.stages_ms), axis=0) if r.stages_ms else [math.nan] * 4
        prof = (f"{_med(r.checks):.0f} segment checks, {_med(r.ik_us):.1f} us per IK point, "
                f"{_med(r.col_us):.1f} us per collision sample" if r.ik_us else
                f"{_med(r.col_us):.1f} us per collision sample" if r.col_us else "")
        print(f"{r.planner:18s} {st[0]:7.1f} {st[1]:7.1f} {st[2]:7.1f} {st[3]:7.1f}   {prof}")

    print("\nTOPPRA vs LSPB on the same joint waypoints (median durations [s], ratio toppra / lspb)")
    for r in rows:
        ratio = np.array(r.toppra_s) / np.array(r.lspb_s)
        print(f"{r.planner:18s} toppra {_med(r.toppra_s):.3f}  lspb {_med(r.lspb_s):.3f}  ratio median "
              f"{_med(ratio):.3f} (range {ratio.min():.3f} .. {ratio.max():.3f})")

    if args.tasks > 0:
        tasks = random_tasks(args.tasks, 0, scene.clearance)
        trows = [Row(planner) for planner in PLANNERS]
        for i, task in enumerate(tasks):
            for row in trows:
                run_planner(task, row.planner, [i], compare_lspb=False, row=row)
        _print_rows(f"{len(tasks)} random reachable tasks (one random obstacle each), one seed per task", trows)


if __name__ == "__main__":
    main()
