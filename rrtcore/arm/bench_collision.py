"""Benchmark of :class:`rrtcore.arm.collision.ArmCollisionModel`: ``python -m rrtcore.arm.bench_collision``.

Prints the median time [us] per call of ``in_collision``, ``min_distance`` and ``edge_free`` on seeded random
in-limit configurations (edges: from each configuration to a random one within ``--edge-rad`` per joint),
against a small scene of a table, two boxes, a sphere and a cylinder in front of the arm, clearance 1 cm.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from .collision import ArmCollisionModel
from .constants import ARM_LOWER_LIMITS, ARM_UPPER_LIMITS
from .obstacles import BoxObstacle, CylinderObstacle, Obstacle, SphereObstacle

__all__ = ["bench_scene", "main", "median_us"]


def bench_scene() -> tuple[tuple[Obstacle, ...], BoxObstacle]:
    """(obstacles, table) of the benchmark: things on a table 0.1 m below the deck, in front of the base."""
    table = BoxObstacle((0.55, 0.0, -0.125), (0.5, 0.8, 0.05))
    obstacles = (
        BoxObstacle((0.45, 0.25, 0.0), (0.1, 0.1, 0.2)),
        BoxObstacle((0.40, -0.05, 0.25), (0.2, 0.005, 0.3)),  # a 5 mm plate
        SphereObstacle((0.35, -0.30, 0.05), 0.06),
        CylinderObstacle((0.60, -0.10, 0.0), 0.04, 0.2),
    )
    return obstacles, table


def median_us(fn: Callable[[int], object], n: int) -> float:
    """Median wall time [us] of ``fn(i)`` over i = 0..n-1 (after one warm-up call)."""
    fn(0)
    times = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def _random_configs(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    return rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (n, len(ARM_LOWER_LIMITS)))


def main(argv: Sequence[str] | None = None) -> None:
    """Run the benchmark and print one line per query."""
    parser = argparse.ArgumentParser(prog="python -m rrtcore.arm.bench_collision", description=__doc__)
    parser.add_argument("--n", type=int, default=2000, help="configurations per query (default 2000)")
    parser.add_argument("--edge-rad", type=float, default=0.3, help="edge length per joint [rad] (default 0.3)")
    parser.add_argument("--clearance", type=float, default=0.01, help="clearance [m] (default 0.01)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    obstacles, table = bench_scene()
    t0 = time.perf_counter()
    model = ArmCollisionModel(obstacles, clearance=args.clearance, table=table)
    build_ms = (time.perf_counter() - t0) * 1e3
    qs = _random_configs(rng, args.n)
    ends = np.clip(qs + rng.uniform(-args.edge_rad, args.edge_rad, qs.shape), ARM_LOWER_LIMITS, ARM_UPPER_LIMITS)
    colliding = model.in_collision_batch(qs)
    edges_free = np.array([model.edge_free(a, b) for a, b in zip(qs, ends, strict=True)])
    steps = np.array([model.edge_steps(a, b) for a, b in zip(qs, ends, strict=True)])
    print(f"scene: {len(obstacles)} obstacles + table + base, clearance {args.clearance} m; "
          f"model built in {build_ms:.1f} ms (first build includes the allowed-pair sampling)")
    print(f"{args.n} random in-limit configurations: {colliding.mean():.0%} in collision; "
          f"edges of up to {args.edge_rad} rad per joint: {edges_free.mean():.0%} free, "
          f"median {np.median(steps):.0f} steps")
    rows = (
        ("in_collision", lambda i: model.in_collision(qs[i])),
        ("min_distance", lambda i: model.min_distance(qs[i])),
        ("min_distance(include_self=False)", lambda i: model.min_distance(qs[i], include_self=False)),
        ("edge_free", lambda i: model.edge_free(qs[i], ends[i])),
    )
    for name, fn in rows:
        print(f"  {name:34s} median {median_us(fn, args.n):8.1f} us")
    free = np.flatnonzero(edges_free)
    if free.size:
        us = median_us(lambda i: model.edge_free(qs[free[i]], ends[free[i]]), min(args.n, free.size))
        print(f"  {'edge_free (free edges only)':34s} median {us:8.1f} us")
    batch = 256
    us = median_us(lambda i: model.in_collision_batch(qs[:batch]), 50) / batch
    print(f"  {'in_collision_batch (per config)':34s} median {us:8.1f} us  (batches of {batch})")


if __name__ == "__main__":
    main()
