"""Every speed and quality target of rrtcore, measured side by side with OMPL in one run.

    python -m rrtcore.bench.suite [--quick] [--json OUT]

Prints one table: our median, OMPL's median from Python (same scene, same seeds, same range and goal
bias, a Python validity callback), OMPL C++'s (the native peer: a compiled validity check at
motion resolution 0.001; '-' without Debian's libompl-dev and g++), the target, and whether it is
met. RRT* is timed with the compiled core and with the numpy reference side by side (the
reference is what the planner ran before the compiled core). Figures are medians over the stated
number of trials; the runs of rrtcore and of each peer are interleaved in blocks, and the load
average is printed, because timings vary with machine load: compare the columns of one run rather
than runs on different days.
"""

from __future__ import annotations

import argparse
import json
import os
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
from .runner import run_seeds, stage_shares, summarize, warm_up

__all__ = ["main"]


def _ours(scene: str, planner: str, trials: int, seeds: range | None = None, **options: Any) -> dict[str, Any]:
    problem = Problem.from_scene(resolve_scene(scene))
    opts = get_planner(planner).make_options(**options)
    warm_up(problem, planner)
    runs = run_seeds(problem, planner, opts, seeds or range(trials))
    return summarize(runs) | {"final_lengths": [r["path_length"] for r in runs if r["success"]], "runs": runs}


def _merge(parts: list[dict[str, Any]]) -> dict[str, Any]:
    runs = [r for p in parts for r in p["runs"]]
    return summarize(runs) | {"final_lengths": [r["path_length"] for r in runs if r["success"]], "runs": runs}


def _native(scene: str, planner: str, seeds: range, *, time_limit: float = 30.0, goal_bias: float = 0.05,
            step: float | None = None) -> list[Any]:
    from .ompl_native import run_native

    problem = Problem.from_scene(resolve_scene(scene))
    return run_native(problem, planner, seeds=seeds, step=resolve_step(step, problem), goal_bias=goal_bias,
                      time_limit=time_limit, record_cost_curve=False)


def _peer_summary(problem: Problem, runs: list[Any]) -> dict[str, Any]:
    ok = [r for r in runs if r.success]
    times = [r.time_s for r in ok if r.time_s is not None]
    clipped = sum(not problem.checker.segments_free(r.path[:-1], r.path[1:]).all() for r in ok)
    return {"success_rate": len(ok) / len(runs) if runs else 0.0,
            "time_median_s": float(np.median(times)) if times else None,
            "clipping_rate": clipped / len(ok) if ok else 0.0,
            "length_median": float(np.median([r.path_length for r in ok])) if ok else None,
            "elapsed_median_s": float(np.median([r.elapsed_s for r in runs])) if runs else None}


def _interleaved(scene: str, planner: str, trials: int, block: int, native: bool, **options: Any
                 ) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Ours and OMPL C++'s on seeds 0 .. trials-1, alternating in blocks of ``block`` seeds."""
    problem = Problem.from_scene(resolve_scene(scene))
    ours, peer = [], []
    for b0 in range(0, trials, block):
        seeds = range(b0, min(b0 + block, trials))
        ours.append(_ours(scene, planner, 0, seeds=seeds, **options))
        if native:
            peer.extend(_native(scene, planner, seeds))
    return _merge(ours), (_peer_summary(problem, peer) if native else None)


def _ompl(scene: str, planner: str, trials: int, *, time_limit: float = 30.0, goal_bias: float = 0.05,
          step: float | None = None) -> dict[str, Any] | None:
    from .ompl_peer import ompl_available, run_ompl

    if not ompl_available():
        return None
    problem = Problem.from_scene(resolve_scene(scene))
    rng_step = resolve_step(step, problem)
    runs = [run_ompl(problem, planner, seed=s, step=rng_step, goal_bias=goal_bias, time_limit=time_limit)
            for s in range(trials)]
    # OMPL checks motions by sampling states (1% of the extent apart): count paths our exact checker rejects
    return _peer_summary(problem, runs)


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

    def row(what: str, ours: str, ompl: str, target: str, met: bool | None, raw: dict[str, Any],
            native: str = "-") -> None:
        rows.append({"what": what, "ours": ours, "ompl": ompl, "ompl_native": native, "target": target, "met": met,
                     "raw": raw})
        mark = {True: "yes", False: "NO", None: "-"}[met]
        print(f"{what:<44}{ours:>16}{ompl:>16}{native:>12}  {target:<28}{mark}", flush=True)

    from .ompl_native import native_unavailable

    missing = native_unavailable()
    native = missing is None
    if missing:
        print(f"(no OMPL C++ column: {missing})")
    t0 = time.perf_counter()
    print(f"load average at the start: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    print(f"{'measure':<44}{'rrtcore':>16}{'OMPL':>16}{'OMPL C++':>12}  {'target':<28}met")
    for scene in ("seed_2d", "maze_2d", "cluttered_2d", "boxes_3d"):
        n = n_fast if scene != "maze_2d" else max(n_fast // 3, 5)
        a, c = _interleaved(scene, "rrt_connect", n, max(n // 5, 1), native)
        b = _ompl(scene, "rrt_connect", n)
        exact = a.get("exact_valid_rate", 0.0)
        ok = a["success_rate"] == 1.0 and exact == 1.0 and (c is None or (a["time_median_s"] or 1e9) <= (
            c["time_median_s"] or 0))
        row(f"rrt_connect {scene} (n={n}): median time", f"{_ms(a['time_median_s'])} ({exact:.0%})",
            "-" if b is None else f"{_ms(b['time_median_s'])} ({b['success_rate']:.0%})",
            "<= OMPL C++, 100% exact", ok, {"ours": a | {"runs": None}, "ompl": b, "ompl_native": c},
            native="-" if c is None else _ms(c["time_median_s"]))
        clip = [f"{x['clipping_rate']:.0%}" for x in (b, c) if x is not None]
        print(f"{'':<44}OMPL paths that cut an inflated obstacle: {' / '.join(clip)} (Python / C++)")
    a = _ours("seed_2d", "rrt", n_fast, goal_bias=0.05)
    b = _ompl("seed_2d", "rrt", n_fast, goal_bias=0.05)
    row("rrt P=0.05 seed_2d: median time", _ms(a["time_median_s"]), "-" if b is None else _ms(b["time_median_s"]),
        "<= 5 ms", (a["time_median_s"] or 1e9) <= 0.005, {"ours": a | {"runs": None}, "ompl": b})
    # RRT*: the compiled core and the numpy reference, seed by seed in turn
    ref, comp = [], []
    for seed in range(n_slow):
        ref.append(_ours("seed_2d", "rrt_star", 0, seeds=range(seed, seed + 1), max_nodes=10_000,
                         backend="reference"))
        comp.append(_ours("seed_2d", "rrt_star", 0, seeds=range(seed, seed + 1), max_nodes=10_000,
                          backend="compiled"))
    a, r = _merge(comp), _merge(ref)
    ratio = a["elapsed_median_s"] / r["elapsed_median_s"]
    row("rrt_star 10,000 nodes seed_2d: whole trial", _ms(a["elapsed_median_s"]), "-", "<= 0.25 x reference",
        ratio <= 0.25, {"ours": a | {"runs": None}, "reference": r | {"runs": None}})
    print(f"{'':<44}reference (numpy) {_ms(r['elapsed_median_s'])}: ratio {ratio:.3f}")
    same = a["final_lengths"] == r["final_lengths"]
    b = _ompl("seed_2d", "rrt_star", n_slow, time_limit=0.5)
    row("rrt_star 10,000 nodes seed_2d: final length", _num(a["length_median"]),
        "-" if b is None else f"{_num(b['length_median'])} @0.5s", "= reference's, <= 54.6",
        same and a["length_median"] <= 54.6, {"ours": a | {"runs": None}, "ompl": b})
    print(f"{'':<44}reference {_num(r['length_median'])}; every seed's length equal: {same}")
    a = _ours("seed_2d", "informed_rrt_star", n_slow, time_limit=2.0)
    b = _ompl("seed_2d", "informed_rrt_star", n_slow, time_limit=2.0)
    row("informed_rrt_star 2 s seed_2d: final length", _num(a["length_median"]),
        "-" if b is None else _num(b["length_median"]), "<= 54.3", a["length_median"] <= 54.3,
        {"ours": a | {"runs": None}, "ompl": b})
    row("  smoothed", _num(a["smoothed_length_median"]), "-", "", None, {})
    # BIT*: cost after 1 s (to the goal point, as OMPL's BITstar measures it)
    for scene in ("seed_2d", "seed_3d", "boxes_3d"):
        a = _ours(scene, "bit_star", n_slow, time_limit=1.0)
        b = _ompl(scene, "bit_star", n_slow, time_limit=1.0)
        c = None
        if native:
            problem = Problem.from_scene(resolve_scene(scene))
            c = _peer_summary(problem, _native(scene, "bit_star", range(n_slow), time_limit=1.0))
        row(f"bit_star 1 s {scene}: final length", _num(a["length_median"]),
            "-" if b is None else _num(b["length_median"]), "<= OMPL's BITstar",
            b is not None and a["success_rate"] == 1.0 and a["length_median"] <= b["length_median"],
            {"ours": a | {"runs": None}, "ompl": b, "ompl_native": c},
            native="-" if c is None else _num(c["length_median"]))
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
        a.pop("runs")
        ratio = a.get("replan_to_scratch_ratio")
        row(f"dynamic_rrt {scene} ({label}): repair/fresh", _num(ratio),
            "-", "<= 0.30", None if ratio is None else ratio <= 0.30,
            {"ours": a, "repair_median_s": a.get("replan_time_median_s"),
             "fresh_median_s": a.get("scratch_time_median_s")})
        print(f"{'':<44}repair {_ms(a.get('replan_time_median_s'))}, fresh {_ms(a.get('scratch_time_median_s'))}, "
              f"replan needed in {a.get('replan_needed_rate', 0):.0%}; by stage: {stage_shares(a)}")
    print(f"({time.perf_counter() - t0:.0f} s; {n_fast} trials for first-solution figures, {n_slow} for RRT* and "
          f"BIT*; load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
