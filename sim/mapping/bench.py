"""Benchmark of :meth:`sim.mapping.OccupancyMapper.integrate`: median time per scan.

Run ``python -m sim.mapping.bench`` (``--help`` for the options). A 30 m x 30 m grid at 0.05 m holds a
synthetic world of random axis-aligned boxes; scans of 360 beams (8 m range) are cast exactly from random
free poses that keep the scan inside the grid (so the timing excludes growth), precomputed, then fed to
``integrate`` one by one. It prints the median, mean and 10th/90th percentiles over the scans, and the
same for an open field (every beam a no-return, the most cells per scan). Figures depend on the machine
and on its load: report the median with the command.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sim.mapping import OccupancyMapper

__all__ = ["cast_scan", "main", "random_boxes", "run"]


def random_boxes(rng: np.random.Generator, n: int, half_extent: float) -> NDArray[np.float64]:
    """(n, 4) random boxes [xmin, ymin, xmax, ymax] [m], sides 0.2..2 m, inside +-half_extent."""
    size = rng.uniform(0.2, 2.0, size=(n, 2))
    lo = rng.uniform(-half_extent, half_extent - size, size=(n, 2))
    return np.concatenate((lo, lo + size), axis=1)


def cast_scan(boxes: NDArray[np.float64], pose: NDArray[np.float64], angles: NDArray[np.float64],
              max_range: float) -> NDArray[np.float64]:
    """(n,) exact ranges [m] from pose (x, y, yaw) along sensor-frame angles (n,) to boxes (m, 4);
    ``inf`` where nothing is hit within max_range (slab method, vectorised over beams x boxes)."""
    d = np.stack((np.cos(angles + pose[2]), np.sin(angles + pose[2])), axis=1)[:, None, :]  # (n, 1, 2)
    p = pose[None, None, :2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (boxes[None, :, :2] - p) / d  # (n, m, 2)
        t2 = (boxes[None, :, 2:] - p) / d
    t_near = np.nanmax(np.minimum(t1, t2), axis=2)
    t_far = np.nanmin(np.maximum(t1, t2), axis=2)
    hit = (t_far >= t_near) & (t_near > 0.0)
    r = np.where(hit, t_near, np.inf).min(axis=1)
    return np.where(r < max_range, r, np.inf)


def _free_poses(rng: np.random.Generator, boxes: NDArray[np.float64], n: int, half: float) -> NDArray[np.float64]:
    out: list[NDArray[np.float64]] = []
    while len(out) < n:
        xy = rng.uniform(-half, half, size=2)
        inside = (xy >= boxes[:, :2] - 0.1) & (xy <= boxes[:, 2:] + 0.1)
        if not inside.all(axis=1).any():
            out.append(np.array([xy[0], xy[1], rng.uniform(-np.pi, np.pi)]))
    return np.array(out)


def _time(mapper: OccupancyMapper, scans: Sequence[NDArray[np.float64]], poses: NDArray[np.float64],
          angles: NDArray[np.float64], max_range: float) -> tuple[NDArray[np.float64], int]:
    times = np.empty(len(scans))
    cells = 0
    for i, (r, pose) in enumerate(zip(scans, poses, strict=True)):
        t = time.perf_counter()
        info = mapper.integrate(r, angles, pose, max_range=max_range)
        times[i] = time.perf_counter() - t
        cells += info.n_free + info.n_occupied
    return times, cells


def _summary(name: str, times: NDArray[np.float64], cells: int, extra: str = "") -> str:
    ms = times * 1e3
    p10, p50, p90 = np.percentile(ms, [10, 50, 90])
    return (f"{name}: median {p50:.3f} ms per scan (mean {ms.mean():.3f}, p10 {p10:.3f}, p90 {p90:.3f}) over "
            f"{ms.size} scans, {cells / ms.size:.0f} cells updated per scan{extra}")


def run(scans: int = 200, beams: int = 360, max_range: float = 8.0, resolution: float = 0.05,
        size: float = 30.0, boxes: int = 80, seed: int = 0, warmup: int = 10) -> list[str]:
    """Run the benchmark; returns the lines it reports."""
    rng = np.random.default_rng(seed)
    world = random_boxes(rng, boxes, 0.5 * size)
    angles = np.linspace(-np.pi, np.pi, beams, endpoint=False)
    half = 0.5 * size - max_range - 0.2  # the whole scan stays inside the initial grid
    if half <= 0.0:
        raise SystemExit(f"size {size} m is too small for max_range {max_range} m (no pose keeps the scan inside)")
    poses = _free_poses(rng, world, scans + warmup, half)
    ranges = [cast_scan(world, p, angles, max_range) for p in poses]
    no_return = float(np.mean([np.isinf(r).mean() for r in ranges]))

    origin = (-0.5 * size, -0.5 * size)
    mapper = OccupancyMapper(resolution=resolution, size_m=(size, size), origin=origin, max_range=max_range)
    _time(mapper, ranges[:warmup], poses[:warmup], angles, max_range)
    t_world, c_world = _time(mapper, ranges[warmup:], poses[warmup:], angles, max_range)
    if mapper.shape != (round(size / resolution), round(size / resolution)):
        raise AssertionError("the grid grew during the benchmark")

    open_field = OccupancyMapper(resolution=resolution, size_m=(size, size), origin=origin, max_range=max_range)
    empty = [np.full(beams, np.inf)] * len(poses)
    _time(open_field, empty[:warmup], poses[:warmup], angles, max_range)
    t_open, c_open = _time(open_field, empty[warmup:], poses[warmup:], angles, max_range)

    h, w = mapper.shape
    return [
        f"grid {h} x {w} cells at {resolution} m, {beams} beams, max range {max_range} m, {boxes} random boxes",
        _summary("boxes world", t_world, c_world, f", {100 * no_return:.0f}% no-return beams"),
        _summary("open field ", t_open, c_open, ", every beam a no-return"),
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim.mapping.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--scans", type=int, default=200, help="timed scans per world (default 200)")
    parser.add_argument("--beams", type=int, default=360, help="beams per scan (default 360)")
    parser.add_argument("--max-range", type=float, default=8.0, help="sensor range [m] (default 8)")
    parser.add_argument("--resolution", type=float, default=0.05, help="cell edge [m] (default 0.05)")
    parser.add_argument("--size", type=float, default=30.0, help="grid edge [m] (default 30)")
    parser.add_argument("--boxes", type=int, default=80, help="random boxes in the world (default 80)")
    parser.add_argument("--seed", type=int, default=0, help="world and pose seed (default 0)")
    args = parser.parse_args(argv)
    for line in run(args.scans, args.beams, args.max_range, args.resolution, args.size, args.boxes, args.seed):
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
