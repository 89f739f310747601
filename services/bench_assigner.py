"""What one decision cycle of the explorer costs, replayed offline from a recorded run.

    python -m services.bench_assigner RUN [--assigner revenue|umari|nearest] [--every N] [--profile]
        [--backend auto|compiled|reference]

RUN is a run directory (``sapling explore --record DIR``, a ``bench_explore`` run) or its ``run.mcap``. The
recorded maps (``map/full``, every 2 s of sim time), frontier points, goals and true poses are fed to a fresh
:class:`~rrtcore.exploration.Assigner` in recorded order, and each map is one cycle as the explorer runs it: with
no goal, ``decide``; while a goal is being followed, ``gain_at`` (the seen-on-the-way check) and
``reconsider``. It prints the CPU time per cycle (median, p90, mean) of each kind, so a change to the
assigner can be measured on real maps without running the stack (CPU time, not wall time: the machine is
shared). The assigner is replayed open loop: its choices do not steer the recorded robot. The compiled kernels
are loaded (or compiled) by one decision on a small map before the timing starts.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import pstats
import sys
import time
from pathlib import Path

import numpy as np

from rrtcore.exploration import Assigner, AssignerOptions
from rrtcore.kernels import BACKENDS
from sim.worlds.constants import BASE_INFLATION

from .bus.keys import Keys
from .explorer import assigner_options
from .recording.replay import ReadReport, ReplayError, iter_messages, recording_files

__all__ = ["main", "replay_cycles"]


def replay_cycles(mcap: Path, assigner: Assigner, every: int = 1, robot: str = "robot0") -> dict[str, list[float]]:
    """CPU time [s] of each replayed cycle, by kind (``decide`` / ``reconsider``)."""
    keys = Keys(robot)
    frontiers = keys.frontiers + "/"
    wanted = {keys.map, keys.goal, keys.ground_truth, keys.frontiers + "/global", keys.frontiers + "/local"}
    out: dict[str, list[float]] = {"decide": [], "reconsider": []}
    points: list[np.ndarray] = []
    pose: np.ndarray | None = None
    goal: tuple[float, float] | None = None
    maps = 0
    report = ReadReport()
    for rec in iter_messages(mcap, topics=wanted, report=report):
        msg = rec.decoded()
        if rec.topic.startswith(frontiers):
            points.append(np.asarray(msg.points, dtype=float)[:, :2])
        elif rec.topic == keys.ground_truth:
            pose = np.array([msg.x, msg.y])
        elif rec.topic == keys.goal:
            goal = (msg.x, msg.y)
        elif rec.topic == keys.map and pose is not None:
            maps += 1
            if (maps - 1) % every:
                continue
            grid, res, origin = msg.data, msg.resolution, (msg.origin_x, msg.origin_y)
            new = np.vstack(points) if points else np.zeros((0, 2))
            points = []
            now_s = msg.stamp_ns / 1e9
            t0 = time.process_time()
            if goal is None:
                assigner.decide(grid, res, origin, pose, new, now_s)
                kind = "decide"
            else:
                assigner.gain_at(grid, res, origin, goal)
                assigner.reconsider(grid, res, origin, pose, new, now_s, goal)
                kind = "reconsider"
            out[kind].append(time.process_time() - t0)
    if report.error:
        print(f"note: {report.error}", file=sys.stderr)
    return out


def _run_assigner(run: Path) -> str | None:
    """The assigner the run used, from its ``explore.json`` when there is one."""
    for path in (run / "explore.json", run / "metrics" / "explore.json"):
        if path.is_file():
            try:
                return json.loads(path.read_text()).get("assigner")
            except (OSError, json.JSONDecodeError):
                return None
    return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.bench_assigner", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, help="a run directory (its run-NNN.mcap segments), or an .mcap file")
    p.add_argument("--assigner", choices=["revenue", "umari", "nearest"], default=None,
                   help="assigner to replay (default: the one the run used, from its explore.json; else revenue)")
    p.add_argument("--every", type=int, default=1, help="replay every Nth recorded map (default 1: all)")
    p.add_argument("--profile", action="store_true", help="also print the 25 costliest functions (cProfile)")
    p.add_argument("--backend", choices=list(BACKENDS), default="auto",
                   help="the assigner's backend: compiled kernels or the numpy/scipy reference (default auto)")
    args = p.parse_args(argv)
    mcap = args.run
    try:
        recording_files(mcap)
    except ReplayError as exc:
        p.error(f"no recording at {mcap}: {exc} (give a run directory with run-NNN.mcap segments, or an .mcap file)")
    if args.every < 1:
        p.error(f"--every must be >= 1, got {args.every}")
    strategy = args.assigner or (_run_assigner(args.run) if args.run.is_dir() else None) or "revenue"
    options = dataclasses.replace(assigner_options(strategy, BASE_INFLATION, AssignerOptions.min_gain,
                                                   AssignerOptions.done_cycles), backend=args.backend)
    warm = np.zeros((40, 40), dtype=np.int8)
    warm[:, 30:] = -1
    Assigner(options).decide(warm, 0.1, (0.0, 0.0), (1.0, 2.0), [(3.05, 2.05)], 0.0)  # load the kernels first
    assigner = Assigner(options)
    prof = cProfile.Profile() if args.profile else None
    if prof is not None:
        prof.enable()
    cycles = replay_cycles(mcap, assigner, args.every)
    if prof is not None:
        prof.disable()
    print(f"{mcap}: {strategy}, CPU time per cycle (backend {args.backend})")
    if not any(cycles.values()):
        print("  no cycle replayed: the recording has no map/full message after a ground-truth pose")
        return 1
    for kind, t in cycles.items():
        if t:
            ms = np.array(t) * 1e3
            print(f"  {kind:<10} {len(t):4d} cycles: median {np.median(ms):7.1f} ms, p90 {np.percentile(ms, 90):7.1f} "
                  f"ms, mean {ms.mean():7.1f} ms, total {ms.sum() / 1e3:6.2f} s")
    if prof is not None:
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)
    return 0


if __name__ == "__main__":
    sys.exit(main())
