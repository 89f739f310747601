"""The whole arm plan timed side by side against another checkout, in one run:
``python -m rrtcore.arm.bench_versus --other PATH [--scenes report_task,cluttered] [--seeds 30]``.

Two worker processes, one importing ``rrtcore`` from this tree and one from ``PATH`` (another checkout's root,
e.g. a clean clone at an older commit), plan the same (scene, planner, seed) jobs in turn, the order swapped every
job, so that both see the same machine load. Each job is one :func:`~rrtcore.arm.pipeline.plan_arm` call with
TOPPRA (IK + search + collision + smoothing + TOPPRA + the checks); the figures are its ``plan_time_s`` (wall
clock, without the process's one-time warm-up) and the process CPU time of the call, as medians over the
seeds, with the success count and the stages' medians. Every worker plans each (scene, planner) once first,
untimed (imports, collision geometry, numba's cache).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["main", "run_versus"]

_WORKER = r"""
import json, sys, time
from rrtcore.arm.pipeline import plan_arm
from rrtcore.arm.scene import resolve_arm_scene
scenes = {}
for line in sys.stdin:
    name, planner, seed = line.split()
    if name not in scenes:
        scenes[name] = resolve_arm_scene(name)
    c0 = time.process_time()
    r = plan_arm(scenes[name], planner=planner, seed=int(seed))
    cpu = time.process_time() - c0
    print(json.dumps({"ok": bool(r.success), "plan": r.plan_time_s, "cpu": cpu, "stages": r.timings.to_dict(),
                      "error": r.error[:100], "goal_m": r.goal_position_error_m,
                      "ori_rad": r.max_orientation_error_rad if r.holds_orientation else None}), flush=True)
"""
_STAGES = ("ik_s", "search_s", "smooth_s", "retime_s")


class _Worker:
    """One planning process importing rrtcore from ``root``."""

    def __init__(self, root: Path) -> None:
        env = dict(os.environ, PYTHONPATH=str(root))
        self.root = root
        self.proc = subprocess.Popen([sys.executable, "-c", _WORKER], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, env=env, cwd=str(root))

    def plan(self, scene: str, planner: str, seed: int) -> dict:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(f"{scene} {planner} {seed}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the worker importing rrtcore from {self.root} died (exit {self.proc.wait()})")
        return json.loads(line)

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=30)


def run_versus(other: Path, scenes: Sequence[str], planners: Sequence[str], seeds: Sequence[int]
               ) -> dict[tuple[str, str], dict[str, list[dict]]]:
    """{(scene, planner): {"this": [job results], "other": [...]}}, the jobs interleaved (module docstring)."""
    here = Path(__file__).resolve().parents[2]
    workers = {"this": _Worker(here), "other": _Worker(other)}
    try:
        for scene in scenes:
            for planner in planners:
                for w in workers.values():
                    w.plan(scene, planner, 0)  # warm-up, untimed
        out: dict[tuple[str, str], dict[str, list[dict]]] = {
            (s, p): {"this": [], "other": []} for s in scenes for p in planners}
        turn = 0
        for seed in seeds:
            for scene in scenes:
                for planner in planners:
                    order = ("this", "other") if turn % 2 == 0 else ("other", "this")
                    turn += 1
                    for name in order:
                        out[(scene, planner)][name].append(workers[name].plan(scene, planner, seed))
        return out
    finally:
        for w in workers.values():
            w.close()


def _summary(jobs: list[dict]) -> str:
    ok = [j for j in jobs if j["ok"]]
    if not ok:
        return f"{0:>3d}/{len(jobs):<3d} {'-':>8s} {'-':>8s}  {'-':>30s}"
    plan = np.median([j["plan"] for j in ok]) * 1e3
    cpu = np.median([j["cpu"] for j in ok]) * 1e3
    st = " ".join(f"{np.median([j['stages'][k] for j in ok]) * 1e3:6.1f}" for k in _STAGES)
    return f"{len(ok):>3d}/{len(jobs):<3d} {plan:8.1f} {cpu:8.1f}  {st}"


def main(argv: Sequence[str] | None = None) -> None:
    """Run the comparison and print its table."""
    parser = argparse.ArgumentParser(prog="python -m rrtcore.arm.bench_versus", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--other", required=True, type=Path, help="the other checkout's root (its rrtcore is timed)")
    parser.add_argument("--scenes", default="report_task,cluttered", help="comma-separated arm scenes")
    parser.add_argument("--planners", default="p_rrt_star,p_rrt,rrt_connect_joint", help="comma-separated planners")
    parser.add_argument("--seeds", type=int, default=30, help="seeds 0..N-1 per scene and planner (default 30)")
    args = parser.parse_args(argv)
    if not (args.other / "rrtcore" / "arm" / "pipeline.py").is_file():
        parser.error(f"--other {args.other}: no rrtcore/arm/pipeline.py there (give a checkout's root)")
    scenes = [s for s in args.scenes.split(",") if s]
    planners = [p for p in args.planners.split(",") if p]
    res = run_versus(args.other, scenes, planners, range(args.seeds))
    print(f"whole arm plan (IK + search + collision + smoothing + TOPPRA + checks), seeds 0..{args.seeds - 1}, "
          f"medians over the successful runs; this tree vs {args.other}")
    head = (f"{'scene':12s} {'planner':18s} {'tree':5s} {'success':>7s} {'plan ms':>8s} {'cpu ms':>8s}  "
            f"{'ik':>6s} {'search':>6s} {'smooth':>6s} {'retime':>6s}")
    print(head)
    print("-" * len(head))
    for (scene, planner), by in res.items():
        for name in ("other", "this"):
            print(f"{scene:12s} {planner:18s} {name:5s} {_summary(by[name])}")
        ratio = [np.median([j["plan"] for j in by[n] if j["ok"]] or [np.nan]) for n in ("this", "other")]
        print(f"{'':12s} {'':18s} this / other plan time: {ratio[0] / ratio[1]:.2f}")


if __name__ == "__main__":
    main()
