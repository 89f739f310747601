"""Benchmark of :mod:`rrtcore.arm.retime`: LSPB against TOPPRA on random joint paths, on the same geometric path.

Run ``python -m rrtcore.arm.bench_retime`` (``--help`` for options). Each of ``--paths`` random paths has 6-15
waypoints drawn uniformly within ``ARM_LOWER_LIMITS``/``ARM_UPPER_LIMITS`` (seeded), retimed with the default
limits at dt = 10 ms by both methods, for LSPB's natural blends, for each ``--caps`` value of ``max_deviation``
[rad] and with ``stop_at_vias``. Reported per setting: median wall time per call [ms], median and range of the
duration ratio toppra / lspb, the largest |qd| / vmax and |qdd| / amax over all samples, the largest path
deviation from the polyline [rad] and the median fraction of samples with some joint at >= 99 % of a limit.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence

import numpy as np

from .constants import ARM_ACCEL_LIMITS, ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, ARM_VELOCITY_LIMITS
from .retime import lspb, toppra_retime
from .trajectory import JointTrajectory

__all__ = ["main", "random_paths", "run"]


def random_paths(count: int, rng: np.random.Generator | int = 0, min_points: int = 6,
                 max_points: int = 15) -> list[np.ndarray]:
    """``count`` paths (n, 6) [rad], n uniform in [min_points, max_points], points uniform within the joint limits."""
    gen = np.random.default_rng(rng)
    return [gen.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (int(gen.integers(min_points, max_points + 1)), 6))
            for _ in range(count)]


def _saturation(traj: JointTrajectory) -> float:
    """Fraction of samples where some joint is at >= 99 % of its velocity or acceleration limit."""
    ratio = np.maximum(np.max(np.abs(traj.qd) / ARM_VELOCITY_LIMITS, axis=1),
                       np.max(np.abs(traj.qdd) / ARM_ACCEL_LIMITS, axis=1))
    return float(np.mean(ratio >= 0.99))


def run(n_paths: int = 50, seed: int = 0, caps: Sequence[float] = (0.1, 0.05)) -> list[dict[str, float | str]]:
    """One dict of figures per setting ("natural", "max_deviation=<cap>", "stop_at_vias"); times in ms."""
    paths = random_paths(n_paths, seed)
    toppra_retime(paths[0])  # import toppra outside the timing
    settings: list[tuple[str, dict[str, object]]] = [("natural blends", {})]
    settings += [(f"max_deviation={cap:g}", {"max_deviation": cap}) for cap in caps]
    settings.append(("stop_at_vias", {"stop_at_vias": True}))
    rows: list[dict[str, float | str]] = []
    for name, options in settings:
        times: dict[str, list[float]] = {"lspb": [], "toppra": []}
        trajs: dict[str, list[JointTrajectory]] = {"lspb": [], "toppra": []}
        for path in paths:
            for label, func in (("lspb", lspb), ("toppra", toppra_retime)):
                t0 = time.perf_counter()
                trajs[label].append(func(path, **options))  # type: ignore[operator]
                times[label].append(time.perf_counter() - t0)
        ratio = np.array([t.duration / s.duration for t, s in zip(trajs["toppra"], trajs["lspb"], strict=True)])
        row: dict[str, float | str] = {"setting": name, "paths": n_paths, "ratio_median": float(np.median(ratio)),
                                       "ratio_min": float(ratio.min()), "ratio_max": float(ratio.max())}
        for label in ("lspb", "toppra"):
            row[f"{label}_ms"] = 1e3 * float(np.median(times[label]))
            row[f"{label}_duration_median_s"] = float(np.median([t.duration for t in trajs[label]]))
            row[f"{label}_max_velocity_ratio"] = max(t.max_velocity_ratio() for t in trajs[label])
            row[f"{label}_max_accel_ratio"] = max(t.max_accel_ratio() for t in trajs[label])
            row[f"{label}_saturation_median"] = float(np.median([_saturation(t) for t in trajs[label]]))
        row["max_path_deviation_rad"] = max(t.path_deviation for t in trajs["toppra"])
        rows.append(row)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: print the figures (a table, or JSON lines with ``--json``)."""
    parser = argparse.ArgumentParser(prog="python -m rrtcore.arm.bench_retime", description=__doc__.splitlines()[0])
    parser.add_argument("--paths", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--caps", type=float, nargs="*", default=[0.1, 0.05], help="max_deviation values [rad]")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = run(args.paths, args.seed, args.caps)
    if args.json:
        for row in rows:
            print(json.dumps(row))
        return 0
    print(f"{args.paths} random paths of 6-15 waypoints within the joint limits (seed {args.seed}), default limits, "
          "dt 10 ms; TOPPRA retimes LSPB's geometric path")
    print(f"{'setting':<20} {'lspb ms':>8} {'toppra ms':>9}  {'toppra/lspb median [min, max]':<30} "
          f"{'lspb s':>7} {'toppra s':>8}  {'max |qd|/v':>10} {'max |qdd|/a':>11}  {'max dev rad':>11}  "
          f"{'at limit':>8}")
    for r in rows:
        span = f"{r['ratio_median']:.5f} [{r['ratio_min']:.5f}, {r['ratio_max']:.5f}]"
        print(f"{r['setting']:<20} {r['lspb_ms']:>8.1f} {r['toppra_ms']:>9.1f}  {span:<30} "
              f"{r['lspb_duration_median_s']:>7.2f} {r['toppra_duration_median_s']:>8.2f}  "
              f"{r['toppra_max_velocity_ratio']:>10.4f} {r['toppra_max_accel_ratio']:>11.4f}  "
              f"{r['max_path_deviation_rad']:>11.4f}  {r['toppra_saturation_median']:>8.3f}")
    print("max |qd|/v, |qdd|/a: TOPPRA, over all samples (LSPB: "
          f"{max(float(r['lspb_max_velocity_ratio']) for r in rows):.4f}, "
          f"{max(float(r['lspb_max_accel_ratio']) for r in rows):.4f}); at limit: median fraction of TOPPRA samples "
          "with a joint >= 99 % of a limit (LSPB: "
          + ", ".join(f"{float(r['lspb_saturation_median']):.3f}" for r in rows) + ")")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
