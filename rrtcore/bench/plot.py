"""The figure of ``sapling bench --plot``: the scene with one trial's tree and path, for every planner, and
beside it (anytime planners) the best cost over time of every trial; with ``--sweep``, time against the swept
value.

The tree is recorded by planning the first trial's seed once more with tree events
(:class:`~rrtcore.events.EventRecorder`), untimed: the reference planners draw the same samples as the compiled
ones, so it is the tree of that trial. Under a time budget (``informed_rrt_star``, ``--time-limit``) the slower
reference loop stops at the same budget with fewer nodes: its tree is that of a shorter search. A node budget
replays exactly (``rrt_star``'s default 10,000 nodes costs about 8 s of reference planning). BIT* runs compiled
only and emits no events: its panel shows the scene and the path, and says so.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import PlannerError
from ..events import EventRecorder
from ..planners import get_planner
from ..problem import Problem
from ..scene import Scene

__all__ = ["record_tree", "write_plot", "write_sweep_plot"]

_PEERS = (("rrtcore", "tab:green"), ("OMPL (Python)", "tab:blue"), ("OMPL (C++)", "tab:red"))


def record_tree(scene: Scene, planner: str, options: Any, seed: int) -> tuple[NDArray[np.float64], str]:
    """((m, 2, d) the tree's edges (parent point, child point), a note) of ``planner`` with ``seed`` on ``scene``;
    no edges and the reason as the note when the planner emits no tree events."""
    recorder = EventRecorder()
    spec = get_planner(planner)
    if hasattr(options, "backend"):
        options = spec.make_options(**{**vars(options), "backend": "reference"})
    try:
        spec.plan(Problem.from_scene(scene), options, np.random.default_rng(seed), recorder)
    except PlannerError:  # bit_star: compiled only
        return np.empty((0, 2, scene.dim)), f"no tree: {planner} emits no tree events"
    edges = [(p, c) for p, c in recorder.edges() if p is not None]
    return np.asarray(edges, dtype=float).reshape(-1, 2, scene.dim), f"tree of seed {seed}: {len(edges)} edges"


def _draw_scene_2d(ax: Any, scene: Scene) -> None:
    from matplotlib.patches import Circle, Rectangle

    (x0, x1), (y0, y1) = scene.bounds
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, color="0.3", lw=1.0))
    for lo, hi, colour in ((scene.box_lo, scene.box_hi, "0.35"), (scene.dynamic_box_lo, scene.dynamic_box_hi,
                                                                    "tab:purple")):
        for a, b in zip(lo, hi, strict=True):
            ax.add_patch(Rectangle(tuple(a), *(b - a), color=colour, alpha=0.8, lw=0))
            if scene.clearance > 0:
                c = scene.clearance
                ax.add_patch(Rectangle(tuple(a - c), *(b - a + 2 * c), fill=False, color=colour, lw=0.5, ls=":"))
    for centres, radii, colour in ((scene.ball_centers, scene.ball_radii, "0.35"),
                                   (scene.dynamic_ball_centers, scene.dynamic_ball_radii, "tab:purple")):
        for p, r in zip(centres, radii, strict=True):
            ax.add_patch(Circle(tuple(p), r, color=colour, alpha=0.8, lw=0))
            if scene.clearance > 0:
                ax.add_patch(Circle(tuple(p), r + scene.clearance, fill=False, color=colour, lw=0.5, ls=":"))
    ax.add_patch(Circle(tuple(scene.goal), scene.goal_tolerance, fill=False, color="tab:red", lw=1.0))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")


def _draw_scene_3d(ax: Any, scene: Scene) -> None:
    for a, b in zip(scene.box_lo, scene.box_hi, strict=True):
        corners = np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])])
        for i, j in ((0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)):
            ax.plot(*corners[[i, j]].T, color="0.35", lw=0.6)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 13), np.linspace(0, np.pi, 7))
    for p, r in zip(scene.ball_centers, scene.ball_radii, strict=True):
        ax.plot_wireframe(p[0] + r * np.cos(u) * np.sin(v), p[1] + r * np.sin(u) * np.sin(v), p[2] + r * np.cos(v),
                          color="0.35", lw=0.4)
    for axis, (lo, hi) in zip("xyz", scene.bounds, strict=True):
        getattr(ax, f"set_{axis}lim")(lo, hi)


def _draw_run(ax: Any, scene: Scene, edges: NDArray[np.float64], trial: dict[str, Any] | None, note: str) -> None:
    """The scene, the tree (grey), the trial's path (red) and smoothed path (green), start and goal."""
    if scene.dim == 2:
        from matplotlib.collections import LineCollection

        _draw_scene_2d(ax, scene)
        if len(edges):
            ax.add_collection(LineCollection(edges, colors="0.6", linewidths=0.4, label="tree"))
    else:
        _draw_scene_3d(ax, scene)
        for a, b in edges:
            ax.plot(*np.stack([a, b]).T, color="0.6", lw=0.3)
    if trial is not None and trial["success"]:
        path = np.asarray(trial["path"])
        ax.plot(*path.T, color="tab:red", lw=1.5, label=f"path {trial['path_length']:.2f}")
        if trial.get("smoothed_path"):
            smooth = np.asarray(trial["smoothed_path"])
            ax.plot(*smooth.T, color="tab:green", lw=1.5, label=f"smoothed {trial['smoothed_length']:.2f}")
    ax.plot(*scene.start, "o", color="tab:blue", label="start")
    ax.plot(*scene.goal, "*", color="tab:red", ms=10, label="goal")
    seed = "" if trial is None else f"seed {trial['seed']}" + ("" if trial["success"] else " (no solution)")
    ax.set_title(f"{scene.name}, {seed}\n{note}", fontsize=9)
    ax.legend(fontsize=7, loc="best")


def write_plot(path: Path, planner: str, scene: Scene, options: Any, ours: list[dict[str, Any]],
               ompl: list[dict[str, Any]] | None = None, native: list[dict[str, Any]] | None = None) -> None:
    """The scene with the first trial's tree and path; for anytime planners also the best cost over time of
    every trial (ours, and OMPL's when it ran)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    optimising = get_planner(planner).optimising
    fig = plt.figure(figsize=(14 if optimising else 8, 6))
    proj = "3d" if scene.dim == 3 else None
    ax = fig.add_subplot(1, 2 if optimising else 1, 1, projection=proj)
    trial = ours[0] if ours else None
    edges, note = record_tree(scene, planner, options, trial["seed"]) if trial else (np.empty((0, 2, 2)), "")
    _draw_run(ax, scene, edges, trial, f"{planner}, {note}")
    if optimising:
        cost = fig.add_subplot(1, 2, 2)
        for (label, colour), trials in zip(_PEERS, (ours, ompl or [], native or []), strict=True):
            for k, t in enumerate(trials):
                curve = np.array(t["cost_curve"]) if t["cost_curve"] else None
                if curve is not None and len(curve):
                    cost.step(curve[:, 0], curve[:, 1], where="post", color=colour, alpha=0.35,
                              label=label if k == 0 else None)
        cost.set_xscale("log")  # anytime planners improve fastest early: a log axis shows both ends
        cost.set_xlabel("time [s] (log)")
        cost.set_ylabel("best path length [m]")
        cost.set_title(f"{planner}: best cost over time (one line per trial)", fontsize=9)
        cost.grid(True, alpha=0.3)
        if cost.get_legend_handles_labels()[0]:
            cost.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_sweep_plot(path: Path, planner: str, scene: str, sweep: list[dict[str, Any]], name: str) -> None:
    """Median and p90 time to the first solution against the swept value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    xs = [s["value"] for s in sweep]
    for key, style, label in (("time_median_s", "o-", "median"), ("time_p90_s", "s--", "p90")):
        ys = [s["summary"][key] for s in sweep]
        ax.plot(xs, [y * 1e3 if y is not None else np.nan for y in ys], style, label=label)
    for key, label, style in (("ompl", "OMPL median", "^-"),):
        ys = [s[key]["summary"]["time_median_s"] for s in sweep if key in s]
        if len(ys) == len(xs):
            ax.plot(xs, [y * 1e3 if y is not None else np.nan for y in ys], style, label=label)
    ax.set_xlabel(name)
    ax.set_ylabel("time to first solution [ms]")
    ax.set_title(f"{planner} on {scene}: time vs {name}")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
