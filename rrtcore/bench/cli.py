"""`sapling bench`: run a planner over many seeds on a scene, optionally side by side with OMPL."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OptionsError, RRTCoreError
from ..planners import PLANNERS, get_planner
from ..planners.base import resolve_step
from ..problem import Problem
from ..scene import Scene, resolve_scene, shipped_scenes
from ..validate import check_integer, check_output_file, check_plot_file
from .runner import exact_valid, run_seeds, stage_shares, summarize, warm_up

__all__ = ["add_arguments", "build_options", "main", "run"]

_SWEEPABLE = {"goal-bias": "goal_bias", "step": "step"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The `sapling bench` options (a contract: other tools call it exactly like this)."""
    p.add_argument("--scene", required=True,
                   help=f"scene JSON file, or the name of a shipped scene ({', '.join(shipped_scenes())})")
    p.add_argument("--planner", required=True, choices=list(PLANNERS), help="planner to run")
    p.add_argument("--trials", type=int, default=20, help="number of trials (default 20)")
    p.add_argument("--seed", type=int, default=0, help="trial i uses seed SEED+i (default 0)")
    p.add_argument("--goal-bias", type=float, default=None,
                   help="probability P of sampling the goal (rrt_connect: its greedy parameter, the chance of "
                        "sampling the other tree's root); defaults: 0.05, rrt_connect 0.2")
    p.add_argument("--step", type=float, default=None,
                   help="maximum edge length [m] (default 0.2 x the scene's diagonal, as OMPL's range)")
    p.add_argument("--max-iter", type=int, default=None, help="iteration budget per trial")
    p.add_argument("--max-nodes", type=int, default=None,
                   help="node budget (rrt_star default 10000; informed_rrt_star none)")
    p.add_argument("--time-limit", type=float, default=None,
                   help="time budget per trial [s] (informed_rrt_star default 2 s)")
    p.add_argument("--json", type=Path, default=None, metavar="OUT", help="write every trial and the summary here")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="cost vs time (optimising planners) or time vs the swept value (--sweep)")
    p.add_argument("--vs", choices=["ompl", "ompl-native"], default=None,
                   help="also run OMPL's equivalent planner on the same trials and print both side by side: "
                        "'ompl' from Python (a Python validity callback), 'ompl-native' that and OMPL's C++ "
                        "with a compiled validity check (needs Debian's libompl-dev and g++)")
    p.add_argument("--sweep", default=None, metavar="PARAM=V1,V2,...",
                   help="repeat the benchmark for each value, e.g. goal-bias=0,0.05,0.1,0.2,0.3,0.5,0.8")


def build_options(planner: str, args: argparse.Namespace, **override: Any) -> Any:
    """The planner's options object from the command-line flags; errors name the flag."""
    spec = get_planner(planner)
    values: dict[str, Any] = {}
    bias = override.get("goal_bias", args.goal_bias)
    step = override.get("step", args.step)
    if bias is not None:
        values["greedy" if planner == "rrt_connect" else "goal_bias"] = bias
    if step is not None:
        values["step"] = step
    if args.max_iter is not None:
        values["max_iter"] = args.max_iter
    if args.time_limit is not None:
        values["time_limit"] = args.time_limit
    if args.max_nodes is not None:
        if not spec.optimising:
            raise OptionsError(f"--max-nodes applies to rrt_star and informed_rrt_star, not {planner}")
        values["max_nodes"] = args.max_nodes
    elif planner == "rrt_star" and args.time_limit is not None:
        values["max_nodes"] = None  # a time budget alone: no default node budget
    try:
        return spec.make_options(**values)
    except (OptionsError, RRTCoreError) as exc:
        raise OptionsError(f"bad option for {planner}: {exc}") from None


class _Progress:
    """A one-line progress bar on stderr for runs long enough to need one."""

    def __init__(self, label: str, enabled: bool) -> None:
        self.label = label
        self.enabled = enabled

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        width = 30
        fill = round(width * done / total)
        end = "\n" if done == total else ""
        sys.stderr.write(f"\r{self.label} [{'#' * fill}{'.' * (width - fill)}] {done}/{total}{end}")
        sys.stderr.flush()


def _run_ours(scene: Scene, planner: str, options: Any, trials: int, seed: int, label: str) -> list[dict[str, Any]]:
    problem = Problem.from_scene(scene)
    warm_up(problem, planner)
    return run_seeds(problem, planner, options, range(seed, seed + trials),
                     progress=_Progress(label, sys.stderr.isatty() or trials >= 10))


def _run_ompl(scene: Scene, planner: str, options: Any, trials: int, seed: int) -> list[dict[str, Any]]:
    from .ompl_peer import run_ompl

    problem = Problem.from_scene(scene)
    step = resolve_step(getattr(options, "step", None), problem)
    bias = getattr(options, "goal_bias", getattr(options, "greedy", 0.05))
    spec = get_planner(planner)
    time_limit = getattr(options, "time_limit", None) or (30.0 if spec.optimising else 60.0)
    max_nodes = getattr(options, "max_nodes", None)
    bar = _Progress("ompl", sys.stderr.isatty() or trials >= 10)
    out = []
    for i in range(trials):
        t = run_ompl(problem, planner, seed=seed + i, step=step, goal_bias=bias, time_limit=time_limit,
                     max_nodes=max_nodes, record_cost_curve=spec.optimising)
        out.append(_ompl_record(problem, seed + i, t))
        bar(i + 1, trials)
    return out


def _ompl_record(problem: Problem, seed: int, t: Any) -> dict[str, Any]:
    """A trial record of an OMPL run (Python or native), its path exact-checked by our checker."""
    clips = bool(t.success and not exact_valid(problem, t.path))
    return {"seed": seed, "success": t.success, "clips_obstacle": clips, "exact_valid": t.success and not clips,
            "time_s": t.time_s, "elapsed_s": t.elapsed_s, "nodes": t.nodes,
            "path": np.round(t.path, 6).tolist() if t.success else [],
            "path_length": t.path_length if t.success else None, "smoothed_length": None,
            "cost_curve": [[round(a, 6), c] for a, c in t.cost_curve]}


def _run_native(scene: Scene, planner: str, options: Any, trials: int, seed: int) -> list[dict[str, Any]]:
    from .ompl_native import run_native

    problem = Problem.from_scene(scene)
    step = resolve_step(getattr(options, "step", None), problem)
    bias = getattr(options, "goal_bias", getattr(options, "greedy", 0.05))
    spec = get_planner(planner)
    time_limit = getattr(options, "time_limit", None) or (30.0 if spec.optimising else 60.0)
    runs = run_native(problem, planner, seeds=range(seed, seed + trials), step=step, goal_bias=bias,
                      time_limit=time_limit, max_nodes=getattr(options, "max_nodes", None),
                      record_cost_curve=spec.optimising)
    return [_ompl_record(problem, seed + i, t) for i, t in enumerate(runs)]


def _peer(trials: list[dict[str, Any]]) -> dict[str, Any]:
    """:func:`summarize` of peer trials, plus the share of their paths that cut an inflated obstacle."""
    summary = summarize(trials)
    ok = [t for t in trials if t["success"]]
    summary["clipping_rate"] = sum(t["clips_obstacle"] for t in ok) / len(ok) if ok else 0.0
    return summary


def _fmt(v: float | None, unit: str = "", scale: float = 1.0, digits: int = 3) -> str:
    return "-" if v is None else f"{v * scale:.{digits}f}{unit}"


def _print_table(rows: list[tuple[str, dict[str, Any]]], out: Any = None) -> None:
    out = out or sys.stdout
    head = (f"{'':<18}{'success':>8}{'t median':>12}{'t p90':>12}{'whole trial':>13}{'length':>10}"
            f"{'smoothed':>10}{'nodes':>8}")
    print(head, file=out)
    for label, s in rows:
        print(f"{label:<18}{s['success_rate'] * 100:>7.0f}%{_fmt(s['time_median_s'], ' ms', 1e3, 2):>12}"
              f"{_fmt(s['time_p90_s'], ' ms', 1e3, 2):>12}{_fmt(s['elapsed_median_s'], ' ms', 1e3, 1):>13}"
              f"{_fmt(s['length_median'], '', 1, 2):>10}{_fmt(s['smoothed_length_median'], '', 1, 2):>10}"
              f"{_fmt(s['nodes_median'], '', 1, 0):>8}", file=out)
        if "replan_time_median_s" in s:
            print(f"{'':<18}replan needed in {s['replan_needed_rate'] * 100:.0f}% of trials; repair median "
                  f"{_fmt(s['replan_time_median_s'], ' ms', 1e3, 2)}, fresh plan median "
                  f"{_fmt(s.get('scratch_time_median_s'), ' ms', 1e3, 2)}, ratio "
                  f"{_fmt(s.get('replan_to_scratch_ratio'), '', 1, 3)}", file=out)
            if s.get("repair_stages"):
                print(f"{'':<18}repairs by stage: {stage_shares(s)}", file=out)


def _parse_sweep(text: str) -> tuple[str, list[float]]:
    name, sep, values = text.partition("=")
    if not sep or name not in _SWEEPABLE:
        raise OptionsError(f"--sweep must look like PARAM=V1,V2,... with PARAM one of {', '.join(_SWEEPABLE)}; "
                           f"got {text!r}")
    try:
        return name, [float(v) for v in values.split(",") if v.strip()]
    except ValueError:
        raise OptionsError(f"--sweep values must be numbers, got {values!r}") from None


def _with_step(options: Any, problem: Problem) -> dict[str, Any]:
    """The options as a dict, with the step the planner actually uses (its default resolved from the scene)."""
    params = dict(vars(options))
    if "step" in params:
        params["step"] = resolve_step(params["step"], problem)
    return params


def _run_peers(scene: Scene, planner: str, options: Any, args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """OMPL's trials on the same seeds when ``--vs`` asks: {"ompl": ..., "ompl_native": ...} (each with the
    OMPL planner's name, its trials and their summary)."""
    if args.vs is None:
        return {}
    from .ompl_peer import OMPL_PLANNERS

    out = {}
    trials = _run_ompl(scene, planner, options, args.trials, args.seed)
    out["ompl"] = {"planner": OMPL_PLANNERS[planner], "trials": trials, "summary": _peer(trials)}
    if args.vs == "ompl-native":
        trials = _run_native(scene, planner, options, args.trials, args.seed)
        out["ompl_native"] = {"planner": OMPL_PLANNERS[planner], "trials": trials, "summary": _peer(trials)}
    return out


_PEER_LABELS = {"ompl": "OMPL", "ompl_native": "OMPL C++"}


def run(args: argparse.Namespace) -> int:
    """Execute `sapling bench`; returns the exit code."""
    if args.trials < 1:
        raise OptionsError(f"--trials must be at least 1, got {args.trials}")
    check_integer(args.seed, "--seed", low=0)
    check_output_file(args.json, "--json")  # before any trial runs: a bad path must not waste the trials
    check_plot_file(args.plot)
    scene = resolve_scene(args.scene)
    planner = args.planner
    if planner == "dynamic_rrt" and not scene.has_dynamic:
        raise OptionsError(f"dynamic_rrt needs a scene with a 'dynamic' section; {scene.name} has none "
                           "(try --scene seed_2d_dynamic)")
    if args.vs == "ompl-native":
        from .ompl_native import native_unavailable

        reason = native_unavailable()
        if reason is not None:
            raise OptionsError(f"--vs ompl-native: {reason}")
    if args.vs is not None:  # before any trial runs: a missing peer must not waste ours
        from .ompl_peer import ompl_available

        if not ompl_available():
            raise OptionsError(f"--vs {args.vs}: OMPL's Python bindings do not import; install them with "
                               "python -m pip install -e \".[peers]\"")
    problem = Problem.from_scene(scene)
    options = build_options(planner, args)
    params = _with_step(options, problem)
    doc: dict[str, Any] = {"scene": scene.name, "planner": planner, "params": params}
    print(f"{planner} on {scene.name} ({scene.source}): {args.trials} trials, seeds {args.seed}.."
          f"{args.seed + args.trials - 1}, step {params.get('step', resolve_step(None, problem)):.3g}")
    if args.sweep:
        name, values = _parse_sweep(args.sweep)
        sweep = []
        rows = []
        for v in values:
            opts = build_options(planner, args, **{_SWEEPABLE[name]: v})
            trials = _run_ours(scene, planner, opts, args.trials, args.seed, f"{name}={v:g}")
            summary = summarize(trials)
            entry = {"value": v, "params": _with_step(opts, problem), "trials": trials, "summary": summary}
            rows.append((f"{name}={v:g}", summary))
            for key, peer in _run_peers(scene, planner, opts, args).items():
                entry[key] = peer
                rows.append((f"  {_PEER_LABELS[key]} {peer['planner']}", peer["summary"]))
            sweep.append(entry)
        _print_table(rows)
        doc["sweep"] = {"param": name, "results": sweep}
        doc["trials"] = []
        doc["summary"] = {}
        if args.plot:
            from .plot import write_sweep_plot

            write_sweep_plot(args.plot, planner, scene.name, sweep, name)
    else:
        trials = _run_ours(scene, planner, options, args.trials, args.seed, "rrtcore")
        doc["trials"] = trials
        doc["summary"] = summarize(trials)
        rows = [("rrtcore " + planner, doc["summary"])]
        peers = _run_peers(scene, planner, options, args)
        for key, peer in peers.items():
            doc[key] = peer
            rows.append((f"{_PEER_LABELS[key]} {peer['planner']}", peer["summary"]))
        _print_table(rows)
        for key, peer in peers.items():
            label = _PEER_LABELS[key]
            a, b = doc["summary"]["time_median_s"], peer["summary"]["time_median_s"]
            la, lb = doc["summary"]["length_median"], peer["summary"]["length_median"]
            if a and b:
                print(f"median time to first solution: rrtcore / {label} = {a / b:.2f} "
                      f"({'rrtcore' if a < b else label} faster by {max(a, b) / min(a, b):.2f}x)")
            if la and lb:
                print(f"median path length: rrtcore / {label} = {la / lb:.4f}")
            print(f"{label} paths that cut an inflated obstacle (OMPL samples motions, rrtcore checks them "
                  f"exactly): {peer['summary']['clipping_rate']:.0%}")
        if "exact_valid_rate" in doc["summary"]:
            print(f"rrtcore paths that pass the exact check: {doc['summary']['exact_valid_rate']:.0%}")
        if args.plot:
            from .plot import write_plot

            write_plot(args.plot, planner, scene, options, trials, peers.get("ompl", {}).get("trials"),
                       peers.get("ompl_native", {}).get("trials"))
    if args.json:
        args.json.write_text(json.dumps(doc, indent=1, default=float))
        print(f"wrote {args.json}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m rrtcore.bench.cli``); `sapling bench` calls :func:`run`."""
    parser = argparse.ArgumentParser(prog="sapling bench", description=__doc__)
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except RRTCoreError as exc:
        print(f"sapling bench: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
