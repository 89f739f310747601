"""Benchmark of :class:`sim.robot.lidar.Lidar`: time per scan in a registered world.

Run ``python -m sim.robot.bench_lidar`` (``--help`` for options). The lidar visits the world's tour waypoints in
turn (kinematics are updated between scans, outside the timing); each scan is timed on its own and the
median, 10th and 90th percentiles are reported, for ``Lidar.scan`` (ray cast + post-processing) and for
the bare ``mujoco.mj_multiRay`` call (``Lidar.cast``).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence

import mujoco
import numpy as np

from ..worlds import resolve_world, world_spec
from .constants import LIDAR_MOUNT_POS, NAMES
from .lidar import Lidar

__all__ = ["main", "run"]

_PROBE = "lidar_probe"


def run(world_name: str = "default", n_scans: int = 2000, n_beams: int = 360, robot: bool = True,
        noise_std: float = 0.0) -> dict[str, float | int | str]:
    """Time ``n_scans`` scans; returns a dict of the figures (times in microseconds)."""
    world = resolve_world(world_name)
    spec = world_spec(world, robot=robot)
    if robot:
        frame = NAMES.lidar_site
    else:
        probe = spec.worldbody.add_body(name=_PROBE, mocap=True, pos=[0.0, 0.0, float(LIDAR_MOUNT_POS[2])])
        probe.add_site(name=_PROBE, size=[0.02, 0.0, 0.0])
        frame = _PROBE
    model = spec.compile()
    data = mujoco.MjData(model)
    lidar = Lidar(model, frame, n_beams=n_beams, noise_std=noise_std, rng=0)
    poses = np.array(world.tour or [world.start[:2]], dtype=float)
    if robot:
        qadr = [int(model.joint(j).qposadr[0]) for j in NAMES.base_joints]
    else:
        mocap = int(model.body(_PROBE).mocapid[0])

    def place(i: int) -> None:
        x, y = poses[i % len(poses)]
        yaw = 0.37 * i
        if robot:
            data.qpos[qadr] = (x, y, yaw)
        else:
            data.mocap_pos[mocap, :2] = (x, y)
            data.mocap_quat[mocap] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        mujoco.mj_kinematics(model, data)

    scan_t = np.empty(n_scans)
    cast_t = np.empty(n_scans)
    returns = 0
    for i in range(n_scans):
        place(i)
        t0 = time.perf_counter_ns()
        ranges = lidar.scan(data)
        t1 = time.perf_counter_ns()
        lidar.cast(data)
        t2 = time.perf_counter_ns()
        scan_t[i], cast_t[i] = (t1 - t0) * 1e-3, (t2 - t1) * 1e-3
        returns += int(np.isfinite(ranges).sum())
    return {
        "world": world.name,
        "robot": int(robot),
        "ngeom": int(model.ngeom),
        "n_beams": n_beams,
        "n_scans": n_scans,
        "scan_median_us": float(np.median(scan_t)),
        "scan_p10_us": float(np.percentile(scan_t, 10)),
        "scan_p90_us": float(np.percentile(scan_t, 90)),
        "multiray_median_us": float(np.median(cast_t)),
        "returns_per_scan": returns / n_scans,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: print the figures (text, or JSON with ``--json``)."""
    parser = argparse.ArgumentParser(prog="python -m sim.robot.bench_lidar", description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="default", help="a registered world name or a map_server .yaml")
    parser.add_argument("--scans", type=int, default=2000)
    parser.add_argument("--beams", type=int, default=360)
    parser.add_argument("--noise", type=float, default=0.0, help="noise_std [m]")
    parser.add_argument("--no-robot", action="store_true", help="a bare mocap probe instead of the robot model")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    res = run(args.world, args.scans, args.beams, robot=not args.no_robot, noise_std=args.noise)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"world {res['world']} ({res['ngeom']} geoms, robot {'on' if res['robot'] else 'off'}), "
              f"{res['n_beams']} beams, {res['n_scans']} scans, {res['returns_per_scan']:.1f} returns/scan")
        print(f"  Lidar.scan   median {res['scan_median_us']:.1f} us  (p10 {res['scan_p10_us']:.1f}, "
              f"p90 {res['scan_p90_us']:.1f})")
        print(f"  mj_multiRay  median {res['multiray_median_us']:.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
