"""Benchmark of the arm's inverse kinematics: numeric DLS (warm and cold) and the closed form.

Run ``python -m rrtcore.arm.bench_ik`` (``--help`` for options). Targets are the FK poses of uniform random
configurations within the joint limits, so every target is reachable. Timed per call:

* numeric warm: :meth:`ArmKinematics.ik` seeded with the true configuration perturbed by up to ``--near`` rad
  per joint (as from the previous waypoint of a path);
* numeric cold: no seed (starts at ``ARM_HOME``), random restarts as needed;
* closed form: :func:`rrtcore.arm.pieper.ik_all` (every branch, FK-verified) and :func:`~rrtcore.arm.pieper.ik_nearest`
  to the warm seed (it misses the sampled branch only near full stretch, q3 ~ 90 deg, where the other elbow
  branch is as close to the perturbed seed).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence

import numpy as np

from .kinematics import ArmKinematics
from .mdh import fk_mdh_batch
from .pieper import ik_all, ik_nearest

__all__ = ["main", "run"]


def _stats(prefix: str, times_s: list[float]) -> dict[str, float]:
    t = np.asarray(times_s) * 1e3
    return {f"{prefix}_median_ms": float(np.median(t)), f"{prefix}_p90_ms": float(np.percentile(t, 90)),
            f"{prefix}_max_ms": float(t.max())}


def run(n_targets: int = 1000, seed: int = 0, near: float = 0.05) -> dict[str, float | int]:
    """Time IK on ``n_targets`` reachable targets; returns the figures (times in ms, rates in [0, 1])."""
    kin = ArmKinematics()
    rng = np.random.default_rng(seed)
    q_true = rng.uniform(kin.lower, kin.upper, size=(n_targets, kin.model.nq))  # (n, 6)
    targets = fk_mdh_batch(q_true)[:, -1]  # (n, 4, 4)
    seeds = np.clip(q_true + rng.uniform(-near, near, size=q_true.shape), kin.lower, kin.upper)
    out: dict[str, float | int] = {"n_targets": n_targets, "near_rad": near}
    for name, seeded in (("warm", True), ("cold", False)):
        times, ok, iters, restarts = [], 0, 0, 0
        ik_rng = np.random.default_rng(seed + 1)
        for target, q0 in zip(targets, seeds, strict=True):
            t0 = time.perf_counter()
            res = kin.ik(target, q0 if seeded else None, rng=ik_rng)
            times.append(time.perf_counter() - t0)
            ok += res.success
            iters += res.iterations
            restarts += res.restarts
        out |= _stats(name, times)
        out[f"{name}_success"] = ok / n_targets
        out[f"{name}_mean_iterations"] = iters / n_targets
        out[f"{name}_mean_restarts"] = restarts / n_targets
    times, branches, found = [], 0, 0
    for target, q in zip(targets, q_true, strict=True):
        t0 = time.perf_counter()
        sols = ik_all(target)
        times.append(time.perf_counter() - t0)
        branches += len(sols)
        found += bool(len(sols)) and bool(np.abs(sols - q).max(axis=1).min() < 1e-6)
    out |= _stats("all_branches", times)
    out["all_branches_mean_count"] = branches / n_targets
    out["all_branches_contains_true"] = found / n_targets
    times, found = [], 0
    for target, q, q0 in zip(targets, q_true, seeds, strict=True):
        t0 = time.perf_counter()
        sol = ik_nearest(target, q0)
        times.append(time.perf_counter() - t0)
        found += bool(np.abs(sol - q).max() < 1e-6)
    out |= _stats("nearest", times)
    out["nearest_is_true"] = found / n_targets
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: print the figures (text, or JSON with ``--json``)."""
    parser = argparse.ArgumentParser(prog="python -m rrtcore.arm.bench_ik", description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--near", type=float, default=0.05, help="warm seed perturbation per joint [rad]")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    res = run(args.targets, args.seed, args.near)
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"{res['n_targets']} reachable random targets (FK of uniform in-limit configurations)")
    rows = (
        ("numeric warm", "warm", f"seed within {res['near_rad']} rad/joint"),
        ("numeric cold", "cold", "from ARM_HOME, random restarts"),
        ("closed form all", "all_branches", "ik_all, FK-verified"),
        ("closed form nearest", "nearest", "ik_nearest to the warm seed"),
    )
    for label, key, what in rows:
        print(f"  {label:20s} median {res[key + '_median_ms']:.3f} ms  p90 {res[key + '_p90_ms']:.3f} ms  "
              f"max {res[key + '_max_ms']:.2f} ms  ({what})")
    for key in ("warm", "cold"):
        print(f"  numeric {key}: success {res[key + '_success']:.3f}, mean iterations "
              f"{res[key + '_mean_iterations']:.1f}, mean restarts {res[key + '_mean_restarts']:.2f}")
    print(f"  closed form: {res['all_branches_mean_count']:.2f} branches within limits on average, the sampled "
          f"configuration among them {res['all_branches_contains_true']:.3f}; nearest = sampled "
          f"{res['nearest_is_true']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
