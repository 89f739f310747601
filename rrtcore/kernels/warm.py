"""Compile every numba kernel of rrtcore now, into numba's cache, instead of in the first process that needs it.

    python -m rrtcore.kernels.warm [--quiet]

A machine's first run compiles the kernels (about a minute of CPU in all: the base planners, the
exploration's cycle and frontier detector, the grid traversal, the arm's collision filter, IK tracker and blend
search); every later process loads them from the cache in a second or two. Run this once after installing (a
container build does), or let the test suite's session start run it beside the tests on the other core.
Each part is driven through its public entry point on a small problem, so exactly the signatures the stack
uses are compiled.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

__all__ = ["PARTS", "main", "warm"]


def _planners() -> None:
    from ..bench.runner import warm_up
    from ..planners import get_planner
    from ..problem import Problem
    from ..scene import resolve_scene

    for scene in ("seed_2d", "boxes_3d"):
        problem = Problem.from_scene(resolve_scene(scene))
        for planner in ("rrt", "rrt_connect", "rrt_star", "informed_rrt_star", "bit_star"):
            warm_up(problem, planner)
        spec = get_planner("bit_star")  # more than one batch: the pruning
        spec.plan(problem, spec.make_options(max_batches=3, time_limit=None), np.random.default_rng(0))
        chk = problem.checker  # the scene checker's compiled calls, one of each
        lo, hi = np.asarray(problem.bounds, dtype=float).T  # (d, 2): low, high per axis
        a, b = np.stack([lo, lo + 0.1 * (hi - lo)]), np.stack([hi, hi - 0.1 * (hi - lo)])
        chk.segments_free(a, b)
        chk.segments_first_hit(a, b)
        chk.segment_free(a[0], b[0])
        chk.clearances(a)


def _exploration() -> None:
    from ..exploration import Assigner, AssignerOptions
    from ..exploration.frontier_detector import FrontierDetector, FrontierDetectorOptions
    from ..exploration.gain import visible_gain

    grid = np.full((80, 100), -1, np.int8)
    grid[10:70, 10:60] = 0
    grid[10:70, 10] = grid[10:70, 59] = grid[10, 10:60] = grid[69, 10:60] = 100
    grid[30:50, 59] = 0  # a door into the unknown
    res, origin = 0.05, (0.0, 0.0)
    for mode in ("global", "local"):
        det = FrontierDetector(FrontierDetectorOptions(mode=mode, backend="compiled"), rng=0)
        det.update(grid, res, origin, (1.5, 2.0))
    assigner = Assigner(AssignerOptions(backend="compiled"))
    points = np.array([[2.95, 2.0], [2.95, 1.8], [2.9, 2.2]])
    assigner.decide(grid, res, origin, (1.5, 2.0), points, now_s=1.0)
    visible_gain(grid, res, origin, points, 3.0, backend="compiled")


def _traversal() -> None:
    from ..grid import OccupancyGridChecker
    from ..traversal import segment_cells_compiled

    segment_cells_compiled((0.5, 0.5), (150.0, 120.0), 200, 200)

    grid = np.zeros((200, 200), np.int8)
    grid[100, :150] = 100
    chk = OccupancyGridChecker(grid, 0.05, (0.0, 0.0))
    chk.segments_first_hit(np.array([[0.2, 0.2], [9.0, 0.5]]), np.array([[9.5, 9.5], [0.3, 9.7]]))


def _arm() -> None:
    from ..arm.pipeline import _warm_up

    _warm_up("toppra")


PARTS: dict[str, Callable[[], None]] = {"planners": _planners, "exploration": _exploration,
                                        "traversal": _traversal, "arm": _arm}
"""What :func:`warm` compiles, by part."""


def warm(parts: list[str] | None = None, say: Callable[[str], None] | None = None) -> dict[str, float]:
    """Compile (or load from the cache) the kernels of ``parts`` (default all); [s] of wall time per part."""
    out = {}
    for name in parts or list(PARTS):
        t0 = time.perf_counter()
        PARTS[name]()
        out[name] = time.perf_counter() - t0
        if say is not None:
            say(f"{name}: {out[name]:.1f} s")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m rrtcore.kernels.warm", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quiet", action="store_true", help="print nothing")
    args = p.parse_args(argv)
    took = warm(say=None if args.quiet else lambda s: print(f"[warm] {s}", flush=True))
    if not args.quiet:
        print(f"[warm] rrtcore's kernels are compiled and cached ({sum(took.values()):.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
