"""What one update of the RRT frontier detectors costs, replayed offline from a recorded run.

    python -m services.bench_frontier RUN [--updates N] [--iterations N] [--every N] [--profile]

RUN is a run directory (``sapling explore --record DIR``) or its ``run.mcap``. The recorded maps
(``map/full``, every 2 s of sim time) and true poses are fed, in recorded order, to a fresh global and a fresh
local :class:`~rrtcore.exploration.FrontierDetector` set up as the ``frontier_detector`` service sets them up
(step 3 m global, 1 m local, 200 iterations, seeds 0 and 1); each map gets ``--updates`` updates (default 4:
the service updates every 0.5 s of sim time) from the latest pose. It prints the CPU time per update (median,
p90, mean) of each mode, so a change to the detector can be measured on real maps without running the stack
(CPU time, not wall time: the machine is shared). Open loop: the detectors' points steer nothing here.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

import numpy as np

from rrtcore.exploration import FrontierDetector, FrontierDetectorOptions

from .bus.keys import Keys
from .recording.replay import ReadReport, ReplayError, iter_messages, recording_files

__all__ = ["detectors", "main", "replay_updates"]

#: The service's step per mode [m] (``services.frontier_detector``'s defaults).
STEPS = {"global": 3.0, "local": 1.0}


def detectors(iterations: int = 200) -> dict[str, FrontierDetector]:
    """A fresh global and local detector, with the service's default options and seeds."""
    return {mode: FrontierDetector(FrontierDetectorOptions(mode=mode, step=step, iterations=iterations),
                                   np.random.default_rng(0 if mode == "global" else 1))
            for mode, step in STEPS.items()}


def replay_updates(mcap: Path, dets: dict[str, FrontierDetector], updates: int = 4, every: int = 1,
                   robot: str = "robot0") -> tuple[dict[str, list[float]], dict[str, int]]:
    """CPU time [s] of each update by mode, and the frontier points each mode found."""
    keys = Keys(robot)
    out: dict[str, list[float]] = {mode: [] for mode in dets}
    found = dict.fromkeys(dets, 0)
    pose: tuple[float, float] | None = None
    maps = 0
    report = ReadReport()
    for rec in iter_messages(mcap, topics={keys.map, keys.ground_truth}, report=report):
        msg = rec.decoded()
        if rec.topic == keys.ground_truth:
            pose = (msg.x, msg.y)
            continue
        if pose is None:
            continue
        maps += 1
        if (maps - 1) % every:
            continue
        grid, res, origin = np.asarray(msg.data), msg.resolution, (msg.origin_x, msg.origin_y)
        for mode, det in dets.items():
            for _ in range(updates):
                t0 = time.process_time()
                points = det.update(grid, res, origin, pose)
                out[mode].append(time.process_time() - t0)
                found[mode] += points.shape[0]
    if report.error:
        print(f"note: {report.error}", file=sys.stderr)
    return out, found


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.bench_frontier", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path, help="a run directory (its run-NNN.mcap segments), or an .mcap file")
    p.add_argument("--updates", type=int, default=4, help="updates per recorded map (default 4)")
    p.add_argument("--iterations", type=int, default=200, help="RRT iterations per update (default 200)")
    p.add_argument("--every", type=int, default=1, help="replay every Nth recorded map (default 1: all)")
    p.add_argument("--profile", action="store_true", help="also print the 25 costliest functions (cProfile)")
    args = p.parse_args(argv)
    try:
        recording_files(args.run)
    except ReplayError as exc:
        p.error(f"no recording at {args.run}: {exc} (give a run directory with run-NNN.mcap segments, or an .mcap "
                "file)")
    for name in ("updates", "iterations", "every"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    dets = detectors(args.iterations)
    warm = np.zeros((8, 8), dtype=np.int8)  # compile (or load the cached kernels) before timing
    for det in detectors(args.iterations).values():
        det.update(warm, 0.1, (0.0, 0.0), (0.4, 0.4))
    prof = cProfile.Profile() if args.profile else None
    if prof is not None:
        prof.enable()
    times, found = replay_updates(args.run, dets, args.updates, args.every)
    if prof is not None:
        prof.disable()
    print(f"{args.run}: frontier detector updates ({args.iterations} iterations), CPU time per update")
    if not any(times.values()):
        print("  no update replayed: the recording has no map/full message after a ground-truth pose")
        return 1
    for mode, t in times.items():
        ms = np.array(t) * 1e3
        print(f"  {mode:<7} {len(t):4d} updates: median {np.median(ms):7.2f} ms, p90 {np.percentile(ms, 90):7.2f} ms, "
              f"mean {ms.mean():7.2f} ms, total {ms.sum() / 1e3:6.2f} s; {found[mode]} points, "
              f"{dets[mode].node_count} nodes at the end")
    if prof is not None:
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)
    return 0


if __name__ == "__main__":
    sys.exit(main())
