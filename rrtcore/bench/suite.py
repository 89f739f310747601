"""Every speed and quality target of rrtcore, measured side by side with OMPL in one run.

    python -m rrtcore.bench.suite [--quick] [--json OUT]

Prints one table: our median, OMPL's median (same scene, same seeds, same range and goal bias, a
Python validity callback for OMPL), the target, and whether it is met. Figures are medians over
the stated number of trials on this machine; timings vary with machine load, so compare the two
columns of one run rather than runs on different days.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..planners import get_planner
from ..planners.base import resolve_step
from ..problem import Problem
from ..scene import resolve_scene
from .optimum import visibility_optimum
from .runner import run_trial, stage_shares, summarize

__all__ = ["main"]


def _ours(scene: str, planner: str, trials: int, **options: Any) -> dict[str, Any]:
    problem = Problem.from_scene(resolve_scene(scene))
    opts = get_planner(planner).make_options(**options)
    runs = [run_trial(problem, planner, opts, seed) for seed in range(trials)]
    return summarize(runs) | {"final_lengths": [r["path_length"] for r in runs if r["success"]]}


def _ompl(scene: str, planner: str, trials: int, *, time_limit: float = 30.0, goal_bias: float = 0.05,
          step: float | None = None) -> dict[str, Any] | None:
    from .ompl_peer import ompl_available, run_ompl

    if not ompl_available():
        return None
    problem = Problem.from_scene(resolve_scene(scene))
    rng_step = resolve_step(step, problem)
    runs = [run_ompl(problem, planner, seed=s, step=rng_step, goal_bias=goal_bias, time_limit=time_limit)
            for s in range(trials)]
    ok = [r for r in runs if r.success]
    times = [r.time_s for r in ok if r.time_s is not None]
    # OMPL checks motions by sampling states (1% of the extent apart): count paths our exact checker rejects
    clipped = sum(not problem.checker.segments_free(r.path[:-1], r.path[1:]).all() for r in ok)
    return {"success_rate": len(ok) / len(runs), "time_median_s": float(np.median(times)) if times else None,
            "clipping_rate": clipped / len(ok) if ok else 0.0,
            "length_median": float(np.median([r.path_length for r in ok])) if ok else None,
            "elapsed_median_s": float(np.median([r.elapsed_s for r in runs]))}


def _ms(v: float | None) -> str:
    return "-" if v is None else f"{v * 1e3:.2f} ms"


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.3f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rrtcore.bench.suite", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer trials (a smoke run, figures are rough)")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    args = ap.parse_args(argv)
    n_fast = 10 if args.quick else 100
    n_slow = 3 if args.quick else 11
    rows: list[dict[str, Any]] = []

    def row(what: str, ours: str, ompl: str, target: str, met: bool | None, raw: dict[str, Any]) -> None:
        rows.append({"what": what, "ours": ours, "ompl": ompl, "target": target, "met": met, "raw": raw})
        mark = {True: "yes", False: "NO", None: "-"}[met]
        print(f"{what:<44}{ours:>16}{ompl:>16}  {target:<28}{mark}", flush=True)

    t0 = time.perf_counter()
    print(f"{'measure':<44}{'rrtcore':>16}{'OMPL':>16}  {'target':<28}met")
    for scene in ("seed_2d", "maze_2d", "cluttered_2d", "boxes_3d"):
        n = n_fast if scene != "maze_2d" else max(n_fast // 3, 5)  # a maze trial takes ~1 s on either side
        a = _ours(scene, "rrt_connect", n)
        b = _ompl(scene, "rrt_connect", n)
        ok = a["success_rate"] == 1.0 and (b is None or (a["time_median_s"] or 1e9) <= (b["time_median_s"] or 0))
        row(f"rrt_connect {scene} (n={n}): median time", f"{_ms(a['time_median_s'])} ({a['success_rate']:.0%})",
            "-" if b is None else f"{_ms(b['time_median_s'])} ({b['success_rate']:.0%})",
            "<= OMPL, 100% success", ok, {"ours": a, "ompl": b})
        if b is not None:
            print(f"{'':<44}{'':>16}{b['clipping_rate']:>9.0%} clip  (OMPL paths that cut an inflated obstacle)")
    a = _ours("seed_2d", "rrt", n_fast, goal_bias=0.05)
    b = _ompl("seed_2d", "rrt", n_fast, goal_bias=0.05)
    row("rrt P=0.05 seed_2d: median time", _ms(a["time_median_s"]), "-" if b is None else _ms(b["time_median_s"]),
        "<= 5 ms", (a["time_median_s"] or 1e9) <= 0.005, {"ours": a, "ompl": b})
    a = _ours("seed_2d", "rrt_star", n_slow, max_nodes=10_000)
    row("rrt_star 10,000 nodes seed_2d: whole trial", _ms(a["elapsed_median_s"]), "-", "<= 1.5 s",
        a["elapsed_median_s"] <= 1.5, {"ours": a})
    b = _ompl("seed_2d", "rrt_star", n_slow, time_limit=0.5)
    row("rrt_star 10,000 nodes seed_2d: final length", _num(a["length_median"]),
        "-" if b is None else f"{_num(b['length_median'])} @0.5s", "<= 54.6", a["length_median"] <= 54.6,
        {"ours": a, "ompl": b})
    a = _ours("seed_2d", "informed_rrt_star", n_slow, time_limit=2.0)
    b = _ompl("seed_2d", "informed_rrt_star", n_slow, time_limit=2.0)
    row("informed_rrt_star 2 s seed_2d: final length", _num(a["length_median"]),
        "-" if b is None else _num(b["length_median"]), "<= 54.3", a["length_median"] <= 54.3,
        {"ours": a, "ompl": b})
    row("  smoothed", _num(a["smoothed_length_median"]), "-", "", None, {})
    optimum = visibility_optimum(resolve_scene("seed_2d"))
    row("seed_2d optimum into the goal ball (visibility graph)", f"{optimum:.3f}", "-", "reference", None,
        {"optimum": optimum})
    # the default step (OMPL's range, 11.7 m here), finer steps, and the report's own Dynamic RRT settings
    # (zhm-real/PathPlanning's dynamic_rrt.py, which the report's experiments ran: step 0.5 m, goal bias 0.1)
    settings: tuple[tuple[str, dict[str, float]], ...] = (
        ("default step", {}), ("step 2", {"step": 2.0}), ("step 1", {"step": 1.0}),
        ("report: step 0.5, P 0.1", {"step": 0.5, "goal_bias": 0.1}))
    for scene, (label, opts) in ((sc, st) for sc in ("seed_2d_dynamic", "seed_2d_detour") for st in settings):
        a = _ours(scene, "dynamic_rrt", n_fast, **opts)
        ratio = a.get("replan_to_scratch_ratio")
        row(f"dynamic_rrt {scene} ({label}): repair/fresh", _num(ratio),
            "-", "<= 0.30", None if ratio is None else ratio <= 0.30,
            {"ours": a, "repair_median_s": a.get("replan_time_median_s"),
             "fresh_median_s": a.get("scratch_time_median_s")})
        print(f"{'':<44}repair {_ms(a.get('replan_time_median_s'))}, fresh {_ms(a.get('scratch_time_median_s'))}, "
              f"replan needed in {a.get('replan_needed_rate', 0):.0%}; by stage: {stage_shares(a)}")
    print(f"({time.perf_counter() - t0:.0f} s; {n_fast} trials for first-solution figures, {n_slow} for RRT*)")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
