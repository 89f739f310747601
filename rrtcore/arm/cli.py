"""``sapling arm-plan``: plan a timed arm trajectory on an arm scene and report it.

    sapling arm-plan [--scene PATH|NAME] [--planner {p_rrt,p_rrt_star,rrt_connect_joint}] [--retime {toppra,lspb}]
                     [--seed S] [--json OUT] [--plot PNG]

``--scene`` takes a scene file or the name of a shipped scene (default ``report_task``). Prints a short summary;
``--json`` writes :meth:`rrtcore.arm.pipeline.ArmPlanResult.to_dict` (also on a planning failure), ``--plot`` a PNG of
q, q-dot and q-ddot over time (the report's Fig. 4.13) beside the tool path. Exit status: 0 planned, 1 planning
failed (the error is printed), 2 a bad scene or argument (one line naming the field).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OptionsError
from ..validate import check_integer, check_output_file, check_plot_file
from .errors import ArmError
from .obstacles import wireframe
from .retime import RETIME_METHODS
from .scene import DEFAULT_ARM_SCENE, ArmScene, resolve_arm_scene, shipped_arm_scenes
from .task_planner import PLANNERS

__all__ = ["add_arguments", "run", "summary_lines", "write_plot"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sapling arm-plan``."""
    parser.add_argument("--scene", default=DEFAULT_ARM_SCENE, metavar="PATH",
                        help=f"arm scene JSON file, or a shipped scene ({', '.join(shipped_arm_scenes())}); "
                             f"default {DEFAULT_ARM_SCENE}")
    parser.add_argument("--planner", default="p_rrt_star", choices=PLANNERS,
                        help="p_rrt / p_rrt_star: tool position at the fixed orientation (the report's); "
                             "rrt_connect_joint: joint space, orientation not held (default p_rrt_star)")
    parser.add_argument("--retime", default="toppra", choices=RETIME_METHODS,
                        help="time parametrisation: toppra (time-optimal) or lspb (the report's); default toppra")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the search (default 0)")
    parser.add_argument("--json", metavar="OUT", type=Path, help="write the plan as JSON")
    parser.add_argument("--plot", metavar="PNG", type=Path, help="write q, qd, qdd over time and the tool path")


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.1f}"


def summary_lines(scene: ArmScene, result: Any, seed: int) -> list[str]:
    """The printed summary of a plan (an :class:`~rrtcore.arm.pipeline.ArmPlanResult`)."""
    t = result.timings
    head = f"arm-plan {scene.name}: {result.planner} + {result.retime}, seed {seed}: "
    lines = [head + ("planned" if result.success else f"FAILED: {result.error}")]
    setup = f"; plus {_ms(result.setup_s)} ms one-time setup of the process" if result.setup_s > 0.001 else ""
    lines.append(f"  plan time {_ms(result.plan_time_s)} ms (ik {_ms(t.ik_s)}, search {_ms(t.search_s)}, smooth "
                 f"{_ms(t.smooth_s)}, retime + checks {_ms(t.retime_s)} ms){setup}")
    if len(result.task_waypoints_raw):
        lines.append(f"  task waypoints {len(result.task_waypoints_raw)} raw -> {len(result.task_waypoints)} "
                     f"after shortcutting; {len(result.joint_waypoints)} joint waypoints")
    if result.success:
        traj = result.trajectory
        held = ("orientation held" if result.holds_orientation else "orientation NOT held between waypoints")
        repair = f"; repaired, the first retiming failed: {result.repair_reason}" if result.repaired else ""
        lines.append(f"  trajectory {result.duration_s:.3f} s ({result.retime}, {result.retime_setting}), {len(traj)} "
                     f"samples every <= {traj.max_dt * 1e3:.0f} ms{repair}")
        goal_mm = result.goal_position_error_m * 1e3
        lines.append(f"  min clearance {result.min_clearance_m:.4f} m; goal error {goal_mm:.3f} mm / "
                     f"{result.goal_orientation_error_rad:.2e} rad; max orientation error "
                     f"{result.max_orientation_error_rad:.2e} rad ({held})")
    return lines


def _finite(value: Any) -> Any:
    """JSON-safe: non-finite floats -> None (recursively)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def run(args: argparse.Namespace) -> int:
    """Run ``sapling arm-plan``: 0 planned, 1 planning failed, 2 bad scene or argument."""
    from .pipeline import plan_arm

    try:
        check_integer(args.seed, "--seed", low=0)
        check_output_file(args.json, "--json")  # before planning: a bad path must not waste the plan
        check_plot_file(args.plot)
        scene = resolve_arm_scene(args.scene)
        result = plan_arm(scene, planner=args.planner, retime=args.retime, seed=args.seed)
    except (ArmError, OptionsError) as exc:
        print(f"sapling arm-plan: error: {exc}", file=sys.stderr)
        return 2
    for line in summary_lines(scene, result, args.seed):
        print(line)
    try:
        if args.json is not None:
            args.json.write_text(json.dumps(_finite(result.to_dict())), encoding="utf-8")
            print(f"  wrote {args.json}")
        if args.plot is not None and result.success:
            write_plot(scene, result, args.plot)
            print(f"  wrote {args.plot}")
    except OSError as exc:
        print(f"sapling arm-plan: error: cannot write the output: {exc}", file=sys.stderr)
        return 2
    return 0 if result.success else 1


def write_plot(scene: ArmScene, result: Any, path: Path) -> None:
    """A PNG: joint positions, velocities and accelerations over time (one line per joint, the report's Fig.
    4.13) and a 3D view of the tool path (tree edges, raw and shortcut waypoints, the traced path, obstacles)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traj = result.trajectory
    fig = plt.figure(figsize=(13, 8))
    grid = fig.add_gridspec(3, 2, width_ratios=(1.2, 1.0))
    for row, (values, label) in enumerate(((traj.q, "q [rad]"), (traj.qd, "q-dot [rad/s]"),
                                           (traj.qdd, "q-ddot [rad/s^2]"))):
        ax = fig.add_subplot(grid[row, 0])
        for j in range(values.shape[1]):
            ax.plot(traj.t, values[:, j], label=f"joint {j + 1}", lw=1.2)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if row == 0:
            ax.legend(ncol=3, fontsize=7, loc="best")
            ax.set_title(f"{scene.name}: {result.planner} + {result.retime}, {result.duration_s:.2f} s")
        if row == 2:
            ax.set_xlabel("t [s]")
    ax3 = fig.add_subplot(grid[:, 1], projection="3d")
    for a, b in np.asarray(result.tree_edges):
        ax3.plot(*np.stack([a, b]).T, color="0.75", lw=0.5)
    for ob in scene.obstacles:
        for line in wireframe(ob):
            ax3.plot(*line.T, color="tab:red", lw=0.8)
    raw, short, ee = result.task_waypoints_raw, result.task_waypoints, result.ee_path
    ax3.plot(*raw.T, "o--", color="tab:orange", ms=3, lw=0.8, label=f"raw ({len(raw)})")
    ax3.plot(*short.T, "s-", color="tab:blue", ms=4, lw=1.0, label=f"shortcut ({len(short)})")
    ax3.plot(*ee.T, color="tab:green", lw=1.5, label="tool path (timed)")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(fontsize=8, loc="upper left")
    ax3.set_title("tool position in frame {0}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
