"""Benchmark trials: run a planner over seeds S, S+1, ... and summarise, in the `sapling bench` JSON shape."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..planners import get_planner
from ..problem import Problem
from ..result import REPAIR_STAGES, PlanResult, path_length
from ..scene import Scene
from ..smoothing import smooth_path

__all__ = ["exact_valid", "run_seeds", "run_trial", "run_trials", "stage_shares", "summarize", "trial_record",
           "warm_up"]

#: Small budgets for :func:`warm_up` (the rest of a planner's options stay at their defaults).
_WARM_UP = {"rrt_star": {"max_nodes": 100}, "informed_rrt_star": {"max_nodes": 100, "time_limit": None},
            "bit_star": {"max_batches": 1, "time_limit": None}}


def warm_up(problem: Problem, planner: str) -> None:
    """Run ``planner`` once on ``problem`` with a small budget, untimed, so that the first timed trial
    does not pay for loading the compiled kernels (about 0.5 s per process once cached; the first run on
    a machine compiles them, about 30 s)."""
    if problem.added_checker is not None and planner == "dynamic_rrt":
        get_planner(planner).plan(problem, None, np.random.default_rng(0))
        return
    spec = get_planner(planner)
    spec.plan(problem, spec.make_options(**_WARM_UP.get(planner, {})), np.random.default_rng(0))


def exact_valid(problem: Problem, path: np.ndarray) -> bool:
    """True when every segment of ``path`` (k, d) is free by the exact checker."""
    return path.shape[0] >= 1 and bool(problem.checker.segments_free(path[:-1], path[1:]).all())


def _pts(path: np.ndarray | None) -> list[list[float]] | None:
    return None if path is None else np.round(path, 6).tolist()


def trial_record(seed: int, result: PlanResult, smoothed: np.ndarray | None,
                 problem: Problem | None = None) -> dict[str, Any]:
    """One trial in the JSON contract of ``sapling bench --json`` (``exact_valid``: the path passes the
    exact check of ``problem``'s checker; None without a problem)."""
    ok = result.success
    return {
        "seed": seed,
        "success": ok,
        "message": result.message,
        "time_s": result.time_to_first_s,
        "elapsed_s": result.elapsed_s,
        "iterations": result.iterations,
        "nodes": result.nodes,
        "path": _pts(result.path) if ok else [],
        "path_length": result.path_length if ok else None,
        "exact_valid": None if problem is None else bool(ok and exact_valid(problem, result.path)),
        "smoothed_path": _pts(smoothed) if ok and smoothed is not None else [],
        "smoothed_length": path_length(smoothed) if ok and smoothed is not None else None,
        "cost_curve": [[round(t, 6), c] for t, c in result.cost_curve],
        "replan_time_s": result.replan_time_s,
        "scratch_time_s": result.scratch_time_s,
        "replan_needed": result.replan_needed,
        "repair_stage": result.repair_stage,
        "final_path": _pts(result.final_path),
    }


def run_trial(problem: Problem, planner: str, options: Any, seed: int, smooth: bool = True) -> dict[str, Any]:
    """Plan once with ``np.random.default_rng(seed)`` and smooth the path (not timed) when asked."""
    spec = get_planner(planner)
    result = spec.plan(problem, options, np.random.default_rng(seed))
    smoothed = None
    if smooth and result.success:
        smoothed = smooth_path(result.path, problem.checker, np.random.default_rng(seed + 1_000_003))
    return trial_record(seed, result, smoothed, problem)


def run_seeds(problem: Problem, planner: str, options: Any, seeds: range | list[int], smooth: bool = True,
              progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Plan once per seed, back to back (as the OMPL peers run their trials), then smooth and check the
    paths: the untimed work between two plans would otherwise leave the next one to start on cold
    caches (it cost the compiled RRT-Connect about 2x on seed_2d, where a plan takes 40 us)."""
    spec = get_planner(planner)
    results = []
    for k, seed in enumerate(seeds):
        results.append(spec.plan(problem, options, np.random.default_rng(seed)))
        if progress is not None:
            progress(k + 1, len(seeds))
    out = []
    for seed, result in zip(seeds, results, strict=True):
        smoothed = None
        if smooth and result.success:
            smoothed = smooth_path(result.path, problem.checker, np.random.default_rng(seed + 1_000_003))
        out.append(trial_record(seed, result, smoothed, problem))
    return out


def run_trials(scene: Scene, planner: str, options: Any, trials: int, seed: int,
               progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Trials i = 0 .. trials-1 with seed ``seed + i`` (after an untimed warm-up plan)."""
    problem = Problem.from_scene(scene)
    warm_up(problem, planner)
    return run_seeds(problem, planner, options, range(seed, seed + trials), progress=progress)


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def summarize(trials: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate and medians (p90 of time) over the successful trials."""
    ok = [t for t in trials if t["success"]]
    times = [t["time_s"] for t in ok if t["time_s"] is not None]
    out: dict[str, Any] = {
        "success_rate": len(ok) / len(trials) if trials else 0.0,
        "time_median_s": _median(times),
        "time_p90_s": float(np.percentile(times, 90)) if times else None,
        "elapsed_median_s": _median([t["elapsed_s"] for t in trials]),
        "length_median": _median([t["path_length"] for t in ok]),
        "smoothed_length_median": _median([t["smoothed_length"] for t in ok if t["smoothed_length"] is not None]),
        "nodes_median": _median([t["nodes"] for t in trials]),
    }
    checked = [t["exact_valid"] for t in ok if t.get("exact_valid") is not None]
    if checked:
        out["exact_valid_rate"] = sum(checked) / len(checked)
    replans = [t for t in ok if t.get("replan_time_s") is not None]
    if replans:
        needed = [t for t in replans if t["replan_needed"]]
        out["replan_needed_rate"] = len(needed) / len(replans)
        rep = [t["replan_time_s"] for t in needed]
        scr = [t["scratch_time_s"] for t in needed if t["scratch_time_s"] is not None]
        out["replan_time_median_s"] = _median(rep)
        out["scratch_time_median_s"] = _median(scr)
        if rep and scr:
            out["replan_to_scratch_ratio"] = float(np.median(rep) / np.median(scr))
        stages = [t.get("repair_stage") for t in needed]
        out["repair_stages"] = {s: stages.count(s) / len(stages) for s in REPAIR_STAGES if stages.count(s)}
    return out


def stage_shares(summary: dict[str, Any]) -> str:
    """``"edge 41%, waypoint 53%, ..."`` from a dynamic_rrt summary ('' when it has none)."""
    return ", ".join(f"{k} {v:.0%}" for k, v in summary.get("repair_stages", {}).items())
