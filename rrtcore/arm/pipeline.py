"""The arm planning pipeline: scene -> IK of start and goal -> search -> shortcut -> dense joint waypoints ->
retiming -> a checked, timed joint trajectory (:func:`plan_arm`).

Stages (each timed, :class:`ArmPlanTimings`):

1. **IK** (``ik_s``): the collision model of the scene; the goal's solutions within the scene's limits, by the
   closed form at any orientation and by Pinocchio's numeric IK where the closed form finds none
   (:func:`rrtcore.arm.ik.solve_pose`; none: *goal unreachable*, with
   :func:`rrtcore.arm.pieper.unreachable_reason` or the limit report) and
   the collision-free ones (none: *goal in collision*, naming the link/obstacle pairs); the start likewise (a
   given ``start.q`` is checked for collision). The task-space planners hold the goal's orientation: the start's
   must be the same, and they stay on one closed-form branch, so the start branch is one the goal has too (the
   one nearest ``ARM_HOME``); the joint planner takes the collision-free goal branch nearest the start.
2. **Search** (``search_s``): :mod:`rrtcore.arm.task_planner` (``p_rrt``, ``p_rrt_star`` or ``rrt_connect_joint``),
   seeded by ``seed``; no path within the budget: *search budget exceeded*.
3. **Smoothing** (``smooth_s``): greedy shortcutting (task-space edges, or joint lines), then, for the task-space
   planners, dense joint waypoints: along each task segment, IK points (from the segment's 1 cm IK chain,
   bisected further where needed) are added until the joint-space line between consecutive points keeps the tool
   within ``position_tolerance`` (2 mm) of the task segment and ``orientation_tolerance`` (0.01 rad) of the held
   orientation, and is collision-free.
4. **Retiming** (``retime_s``): :func:`rrtcore.arm.retime.retime` (TOPPRA or LSPB) with the scene's velocity and
   acceleration limits and ``max_deviation`` (blends leave the joint polyline by <= 0.005 rad), sampled every
   ``dt`` <= 10 ms; then every sample is re-checked: position limits, velocity/acceleration within 1 %, the
   tool orientation within ``check_orientation_tolerance`` (0.02 rad, task-space planners only) and collision
   (``edge_free`` sampling between consecutive samples). A failing trajectory is retimed with a tenth of
   ``max_deviation``, then stopping at every via (tracing the checked polyline); failing that too, the plan is
   refused. So that the blends rarely need this, the search and smoothing keep ``blend_margin`` (default
   ``max_deviation`` x |sweep radii| = 4.6 mm, a bound on how far the blends move any point of the arm) more
   clearance than the scene asks for, and the re-check uses the scene's.

Note on the report's orientation R (tool z up): on this arm every IK solution with the tool at R has q4 = 0,
q1 + q6 = -pi/2 and q2 + q3 + q5 = pi/2 (mod 2 pi), a linear set, so a joint-space line between two of them (no
2 pi wrap between) keeps the tool exactly at R: the orientation error along the trajectories is rounding (~1e-15
rad; 3000 random pairs checked), and the dense waypoints are set by the position tolerance alone. Other
orientations get the same checks without this luck.

User-caused problems never raise out of :func:`plan_arm`: the result has ``success=False`` and ``error`` says
what went wrong. Invalid arguments (an unknown planner or retiming name, bad options) raise
:class:`~rrtcore.arm.errors.ArmError`; a bad scene file raises :class:`~rrtcore.arm.errors.ArmSceneError` when loaded.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..validate import check_number
from .collision import ArmCollisionModel
from .constants import ARM_DOF, ARM_HOME
from .errors import ArmCollisionError, ArmError, ArmPlanningError, IKError
from .ik import solve_pose
from .pieper import ik_nearest
from .retime import RETIME_METHODS, retime, warm_up_kernels
from .scene import ArmScene
from .task_planner import (
    PLANNERS,
    PathPlanResult,
    TaskPlannerOptions,
    p_rrt,
    p_rrt_star,
    rrt_connect_joint,
    shortcut_joint_path,
    shortcut_task_path,
)
from .task_space import (
    IK_STEP,
    MAX_JOINT_RATE,
    EdgeStats,
    FixedOrientationIK,
    TaskSpace,
    orientation_errors,
    tool_poses,
)
from .trajectory import JointTrajectory

__all__ = ["ArmPlanOptions", "ArmPlanResult", "ArmPlanTimings", "dense_joint_waypoints", "plan_arm",
           "trajectory_violation"]


@dataclass(frozen=True)
class ArmPlanOptions:
    """Options of :func:`plan_arm` beyond the planner's (``search``, default :class:`TaskPlannerOptions()`).

    ik_step [m], max_joint_rate [rad/m]: the task-edge check (:mod:`rrtcore.arm.task_space`). position_tolerance
    [m], orientation_tolerance [rad]: the dense joint waypoints. max_deviation [rad]: the retiming's bound on the
    blends' distance from the joint polyline. dt [s]: the trajectory's sample spacing (at most). limit_tolerance:
    the fraction a sample may exceed a velocity/acceleration limit by. check_orientation_tolerance [rad]: the
    largest tool orientation error a sample may have (task-space planners). smooth_time_s [s]: a budget for
    shortcutting (it stops shortening then). blend_margin [m]: extra clearance of the search and smoothing beyond
    the scene's, so that the retiming's blends (which leave the checked polyline) keep the scene's clearance;
    None: ``max_deviation`` x |sweep radii| (a bound on how far a joint-space deviation of ``max_deviation`` moves
    any point of the arm; 4.6 mm for 0.005 rad). Not applied when the start or goal lies within it.
    """

    search: TaskPlannerOptions | None = None
    ik_step: float = IK_STEP
    max_joint_rate: float = MAX_JOINT_RATE
    position_tolerance: float = 0.002
    orientation_tolerance: float = 0.01
    max_deviation: float = 0.005
    dt: float = 0.01
    limit_tolerance: float = 0.01
    check_orientation_tolerance: float = 0.02
    smooth_time_s: float = 1.0
    blend_margin: float | None = None

    def __post_init__(self) -> None:
        if self.search is not None and not isinstance(self.search, TaskPlannerOptions):
            raise ArmError(f"ArmPlanOptions: search must be a TaskPlannerOptions or None; got {self.search!r}")
        for name in ("ik_step", "max_joint_rate", "position_tolerance", "orientation_tolerance", "dt",
                     "check_orientation_tolerance", "smooth_time_s", "max_deviation", "limit_tolerance"):
            check_number(getattr(self, name), f"ArmPlanOptions: {name}", low=0.0,
                         strict=name not in ("max_deviation", "limit_tolerance"), got="; got", error=ArmError)
        check_number(self.blend_margin, "ArmPlanOptions: blend_margin", low=0.0, unit=" [m]", none_ok=True,
                     got="; got", error=ArmError)
        if self.ik_step > IK_STEP:
            raise ArmError(f"ArmPlanOptions: ik_step must be <= {IK_STEP} m (1 cm); got {self.ik_step!r}")
        if self.dt > 0.01:
            raise ArmError(f"ArmPlanOptions: dt must be <= 0.01 s (samples every <= 10 ms); got {self.dt!r}")


@dataclass
class ArmPlanTimings:
    """Wall time [s] of the stages: IK (with the collision model), search, smoothing, retiming (with checks)."""

    ik_s: float = 0.0
    search_s: float = 0.0
    smooth_s: float = 0.0
    retime_s: float = 0.0

    def to_dict(self) -> dict[str, float]:
        """``{"ik_s", "search_s", "smooth_s", "retime_s"}``."""
        return {"ik_s": self.ik_s, "search_s": self.search_s, "smooth_s": self.smooth_s, "retime_s": self.retime_s}


@dataclass(eq=False)
class ArmPlanResult:
    """Outcome of :func:`plan_arm`.

    success / error ("" on success); planner, retime: the names used; plan_time_s [s] the whole call; timings;
    task_waypoints_raw (n, 3) [m] the search's tool path, task_waypoints (m, 3) after shortcutting;
    joint_waypoints (k, 6) [rad] the polyline that was retimed; trajectory (None on failure); duration_s [s];
    min_clearance_m [m] the smallest distance of the arm to the obstacles, base and table over the samples
    (nominal sizes). Also, not in :meth:`to_dict`: tree_edges (E, 2, 3) [m] and ee_path (s, 3) [m] the tool
    positions at the trajectory samples (for the recording); holds_orientation (False for the joint planner:
    the tool turns between waypoints); max_orientation_error_rad over the samples (against the goal's
    orientation); goal_position_error_m / goal_orientation_error_rad at the last sample; retime_setting (the
    retiming that passed: "max_deviation 0.005 rad", a tenth of it, or "stopping at every via"); repaired (the
    first retiming failed its checks, ``repair_reason`` says why); search (the planner's result); blend_margin_m
    [m] the extra clearance the search kept (0 when the start or goal lies within it); edge_stats: every
    segment/line check of the search and smoothing (counts, IK and collision time); setup_s [s] the one-time
    warm-up of the process's first plan (collision geometry, toppra import), not part of ``plan_time_s``.
    """

    success: bool
    error: str
    planner: str
    retime: str
    plan_time_s: float = 0.0
    timings: ArmPlanTimings = field(default_factory=ArmPlanTimings)
    task_waypoints_raw: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 3)))
    task_waypoints: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 3)))
    joint_waypoints: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, ARM_DOF)))
    trajectory: JointTrajectory | None = None
    duration_s: float | None = None
    min_clearance_m: float | None = None
    tree_edges: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 2, 3)))
    ee_path: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 3)))
    holds_orientation: bool = True
    max_orientation_error_rad: float | None = None
    goal_position_error_m: float | None = None
    goal_orientation_error_rad: float | None = None
    repaired: bool = False
    repair_reason: str = ""
    retime_setting: str = ""
    setup_s: float = 0.0
    blend_margin_m: float = 0.0
    search: PathPlanResult | None = None
    edge_stats: EdgeStats | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: ``success, error, planner, retime, plan_time_s, timings {ik_s, search_s, smooth_s,
        retime_s}, task_waypoints_raw, task_waypoints, joint_waypoints, trajectory {t, q, qd, qdd} (None on
        failure), duration_s, min_clearance_m`` (plain floats and lists)."""
        return {
            "success": self.success,
            "error": self.error,
            "planner": self.planner,
            "retime": self.retime,
            "plan_time_s": self.plan_time_s,
            "timings": self.timings.to_dict(),
            "task_waypoints_raw": self.task_waypoints_raw.tolist(),
            "task_waypoints": self.task_waypoints.tolist(),
            "joint_waypoints": self.joint_waypoints.tolist(),
            "trajectory": None if self.trajectory is None else self.trajectory.to_dict(),
            "duration_s": self.duration_s,
            "min_clearance_m": self.min_clearance_m,
        }


def _fmt(v: NDArray[np.float64] | tuple[float, ...], digits: int = 3) -> str:
    return "(" + ", ".join(f"{x:.{digits}f}" for x in v) + ")"


class _Failure(Exception):
    """A user-caused planning failure inside plan_arm: becomes ``success=False`` with this message."""


# ---------------------------------------------------------------------------------------------------------- IK
def _solutions(space: TaskSpace, pose: NDArray[np.float64]) -> tuple[NDArray[np.float64], list[int], str]:
    """(k, 6) the solutions of ``pose`` within the scene's limits, their branch indices (pieper's order; -1 when
    unknown: at a singularity, or found by Pinocchio) and "" or why there is none: the batched closed form at
    the held orientation, else :func:`rrtcore.arm.ik.solve_pose` (the closed form for any orientation, Pinocchio's
    numeric IK where it finds nothing within the limits)."""
    if np.abs(pose[:3, :3] - space.rotation).max() <= 1e-9:
        q, ok, singular = space.ik.branches(pose[:3, 3])
        if not singular[0]:
            idx = [b for b in range(8) if ok[0, b]]
            qs = q[0, idx]
            good = [i for i in range(len(idx)) if np.abs(tool_poses(qs[i])[0] - pose).max() <= 1e-9
                    and space.limits.within(qs[i])]
            if good:
                return qs[good], [idx[i] for i in good], ""
    found = solve_pose(pose, space.lower, space.upper)
    return found.q, [-1] * len(found.q), found.message


def _unreachable(pose: NDArray[np.float64], what: str, space: TaskSpace, numeric: str = "") -> str:
    try:
        ik_nearest(pose, ARM_HOME)
    except IKError as exc:
        return f"{what} unreachable: {exc}" + (f" ({numeric})" if numeric and "Pinocchio" in numeric else "")
    return (f"{what} unreachable: position {_fmt(pose[:3, 3])} has closed-form solutions, but none within the "
            f"scene's joint limits {_fmt(space.limits.lower, 2)} .. {_fmt(space.limits.upper, 2)} rad")


def _free(space: TaskSpace, sols: NDArray[np.float64], pose: NDArray[np.float64], what: str,
          branches: list[int]) -> tuple[NDArray[np.float64], list[int]]:
    """The collision-free rows of sols and their branches; none: _Failure naming the colliding pairs."""
    model = space.model
    keep = [i for i in range(len(sols)) if not model.in_collision(sols[i])]
    if not keep:
        reports = "; ".join(f"solution {i + 1} q = {_fmt(s, 2)}: {model.check(s)}" for i, s in enumerate(sols))
        raise _Failure(f"{what} in collision: every IK solution at {_fmt(pose[:3, 3])} collides "
                       f"(clearance {model.clearance:g} m): {reports}")
    return sols[keep], [branches[i] for i in keep]


def _endpoints(scene: ArmScene, space: TaskSpace, joint: bool
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(start position, start q, goal position, goal q) or _Failure with the reason."""
    model = space.model
    goal_pose = scene.goal_pose
    rot = space.rotation
    if scene.start_q is not None:
        q_start = np.array(scene.start_q)
        report = model.check(q_start)
        if report.in_collision:
            raise _Failure(f"start in collision: q = {_fmt(q_start, 3)}: {report} (clearance {model.clearance:g} m)")
        start_pose = tool_poses(q_start)[0]
        starts, start_branches = q_start[None], [-2]
    else:
        start_pose = scene.start_pose
        assert start_pose is not None
        starts, start_branches, why = _solutions(space, start_pose)
        if len(starts) == 0:
            raise _Failure(_unreachable(start_pose, "start", space, why))
        starts, start_branches = _free(space, starts, start_pose, "start", start_branches)
    if not joint:
        err = float(orientation_errors(starts[:1], rot)[0])
        if err > 1e-6:
            raise _Failure(f"start orientation differs from the goal's by {err:.4f} rad: the task-space planners "
                           "hold one tool orientation (give the start as a position with the goal's rotation, or "
                           "use rrt_connect_joint)")
    goals, goal_branches, why = _solutions(space, goal_pose)
    if len(goals) == 0:
        raise _Failure(_unreachable(goal_pose, "goal", space, why))
    goals, goal_branches = _free(space, goals, goal_pose, "goal", goal_branches)
    if joint:
        q_start = starts[int(np.argmin(np.linalg.norm(starts - ARM_HOME, axis=1)))]
        q_goal = goals[int(np.argmin(np.linalg.norm(goals - q_start, axis=1)))]
        return start_pose[:3, 3].copy(), q_start, goal_pose[:3, 3].copy(), q_goal
    if start_branches == [-2]:  # a given start configuration: the goal must have a free solution on its branch
        q_start = starts[0]
        q, ok, singular = space.ik.branches(start_pose[:3, 3], q_start)
        mine = [b for b in range(8) if ok[0, b] and float(np.abs(q[0, b] - q_start).max()) <= 1e-6]
        if mine and not singular[0] and -1 not in goal_branches and mine[0] not in goal_branches:
            raise _Failure(f"the start configuration is on closed-form branch {mine[0]}, where the goal has no "
                           f"collision-free solution (goal branches {goal_branches}; index 4 shoulder_back + "
                           "2 elbow_b + wrist_flip); the task-space planners stay on one branch: use "
                           "rrt_connect_joint")
    else:
        common = [i for i, b in enumerate(start_branches) if b in goal_branches or b < 0 or -1 in goal_branches]
        if not common:
            raise _Failure(f"no closed-form branch reaches both the start and the goal collision-free: start "
                           f"branches {start_branches}, goal branches {goal_branches} (index 4 shoulder_back + 2 "
                           "elbow_b + wrist_flip); the task-space planners stay on one branch: use "
                           "rrt_connect_joint")
        cand = starts[common]
        q_start = cand[int(np.argmin(np.linalg.norm(cand - ARM_HOME, axis=1)))]
    q_goal = goals[int(np.argmin(np.linalg.norm(goals - q_start, axis=1)))]
    return start_pose[:3, 3].copy(), q_start, goal_pose[:3, 3].copy(), q_goal


# ----------------------------------------------------------------------------------------- dense waypoints
def _segment_distance(x: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """(k,) [m] distances of points x (k, 3) from the segment a -> b (3,)."""
    ab = b - a
    lam = np.clip((x - a) @ ab / max(float(ab @ ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(x - (a + lam[:, None] * ab), axis=1)


def dense_joint_waypoints(space: TaskSpace, positions: NDArray[np.float64], qs: NDArray[np.float64], *,
                          position_tolerance: float = 0.002, orientation_tolerance: float = 0.01
                          ) -> NDArray[np.float64]:
    """(k, 6) [rad] joint waypoints along the task path positions (n, 3) [m] / qs (n, 6) [rad] (valid segments)
    such that the joint-space line between consecutive waypoints keeps the tool within ``position_tolerance``
    [m] of the task segment and ``orientation_tolerance`` [rad] of ``space.rotation``, and is collision-free.

    Per segment the waypoints are points of its IK chain (<= ``space.ik_step`` apart), chosen greedily: from each
    waypoint the farthest chain point whose joint line passes (the tolerances for all candidates in one batch of
    FK, then collision for the chosen line); a chain interval that still fails is bisected with fresh IK down to
    1 mm. Raises ArmPlanningError when a segment is invalid or no waypoints satisfy the tolerances.
    """
    out = [qs[0]]
    for i in range(positions.shape[0] - 1):
        pa, pb = positions[i], positions[i + 1]
        res = space.ik_path(pa, qs[i], pb)
        if not res.ok or float(np.abs(res.q[-1] - qs[i + 1]).max()) > 1e-6:
            raise ArmPlanningError(f"task segment {i} {_fmt(pa)} -> {_fmt(pb)} is not IK-continuous any more: "
                                   f"{res.reason or 'it ends on another branch'}")
        chain = res.q  # (m + 1, 6)
        m = chain.shape[0] - 1
        pts = pa + (np.arange(m + 1) / m)[:, None] * (pb - pa)
        a = 0
        while a < m:
            cand = np.arange(m, a, -1)  # farthest first
            ok = _lines_within(space, pa, pb, chain[a], chain[cand], position_tolerance, orientation_tolerance)
            for b in cand[ok].tolist():
                if space.polyline_free(chain[[a, b]]):
                    out.append(chain[b])
                    break
            else:
                b = a + 1
                out.extend(_bisect(space, pa, pb, pts, chain, a, b, position_tolerance, orientation_tolerance,
                                   depth=0))
            a = b
    return np.array(out)


_LINE_SAMPLES = 16  # samples per candidate joint line when choosing dense waypoints


def _lines_within(space: TaskSpace, pa: NDArray[np.float64], pb: NDArray[np.float64], qa: NDArray[np.float64],
                  qb: NDArray[np.float64], ptol: float, otol: float) -> NDArray[np.bool_]:
    """(c,) whether each joint line qa -> qb[c] (qb (c, 6)) keeps the tool within ptol [m] of the segment
    pa -> pb and within otol [rad] of the held orientation, at ``_LINE_SAMPLES`` interior samples each."""
    s = np.arange(1, _LINE_SAMPLES) / _LINE_SAMPLES  # (S,)
    qs = qa + s[None, :, None] * (qb - qa)[:, None, :]  # (c, S, 6)
    flat = qs.reshape(-1, ARM_DOF)
    dev = _segment_distance(tool_poses(flat)[:, :3, 3], pa, pb).reshape(qb.shape[0], -1).max(axis=1)
    ori = orientation_errors(flat, space.rotation).reshape(qb.shape[0], -1).max(axis=1)
    return (dev <= ptol) & (ori <= otol)


def _span_ok(space: TaskSpace, pa: NDArray[np.float64], pb: NDArray[np.float64], qa: NDArray[np.float64],
             qb: NDArray[np.float64], ptol: float, otol: float) -> bool:
    """Whether the joint line qa -> qb passes :func:`_lines_within` and is collision-free."""
    return bool(_lines_within(space, pa, pb, qa, qb[None], ptol, otol)[0]) and space.polyline_free(np.stack([qa, qb]))


def _bisect(space: TaskSpace, pa: NDArray[np.float64], pb: NDArray[np.float64], pts: NDArray[np.float64],
            chain: NDArray[np.float64], a: int, b: int, ptol: float, otol: float, depth: int
            ) -> list[NDArray[np.float64]]:
    """Waypoints after chain[a] up to chain[b] (included) on the task segment pa -> pb."""
    if _span_ok(space, pa, pb, chain[a], chain[b], ptol, otol):
        return [chain[b]]
    if b - a > 1:
        mid = (a + b) // 2
        return (_bisect(space, pa, pb, pts, chain, a, mid, ptol, otol, depth)
                + _bisect(space, pa, pb, pts, chain, mid, b, ptol, otol, depth))
    if float(np.linalg.norm(pts[b] - pts[a])) < 1e-3 or depth > 8:
        raise ArmPlanningError(f"no joint waypoints keep the tool within {ptol * 1e3:g} mm / {otol:g} rad near "
                               f"{_fmt(pts[a])}: the joint line there collides or turns the tool too much")
    pm = 0.5 * (pts[a] + pts[b])
    qm, good = space.ik.track(pm[None], chain[a])
    if good < 1:
        raise ArmPlanningError(f"no IK at {_fmt(pm)} between two valid IK points (internal error)")
    sub_pts = np.stack([pts[a], pm, pts[b]])
    sub = np.stack([chain[a], qm[0], chain[b]])
    return (_bisect(space, pa, pb, sub_pts, sub, 0, 1, ptol, otol, depth + 1)
            + _bisect(space, pa, pb, sub_pts, sub, 1, 2, ptol, otol, depth + 1))


# ------------------------------------------------------------------------------------------- trajectory check
def trajectory_violation(traj: JointTrajectory, space: TaskSpace, *, rotation: NDArray[np.float64] | None,
                         orientation_tolerance: float = 0.02, limit_tolerance: float = 0.01) -> str:
    """Why the timed trajectory is not acceptable, or "": every sample within the scene's position limits,
    |qd| and |qdd| within (1 + ``limit_tolerance``) x the scene's limits, the tool orientation within
    ``orientation_tolerance`` [rad] of ``rotation`` (3, 3) (not checked when None), and the lines between
    consecutive samples collision-free (``edge_free`` sampling)."""
    lim = space.limits
    q = traj.q
    lo, hi = np.asarray(lim.lower), np.asarray(lim.upper)
    out = np.flatnonzero(np.any((q < lo - 1e-9) | (q > hi + 1e-9), axis=1))
    if out.size:
        k = int(out[0])
        return f"the trajectory leaves the joint limits at t = {traj.t[k]:.3f} s: q = {_fmt(q[k])}"
    for name, values, limits in (("velocity", traj.qd, lim.velocity), ("acceleration", traj.qdd, lim.acceleration)):
        ratio = np.abs(values) / np.asarray(limits)
        if ratio.max() > 1.0 + limit_tolerance:
            k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            return (f"joint {j + 1} reaches {ratio[k, j]:.3f} x its {name} limit at t = {traj.t[k]:.3f} s "
                    f"(allowed {1 + limit_tolerance:.2f})")
    if rotation is not None:
        err = orientation_errors(q, rotation)
        if err.max() > orientation_tolerance:
            k = int(np.argmax(err))
            return (f"the tool orientation is off by {err[k]:.4f} rad at t = {traj.t[k]:.3f} s "
                    f"(allowed {orientation_tolerance:g} rad)")
    line = space.polyline_collision(q)
    if line >= 0:
        return (f"the trajectory collides between t = {traj.t[line]:.3f} s and {traj.t[line + 1]:.3f} s: "
                f"{space.model.check(q[line + 1]) if space.model.in_collision(q[line + 1]) else 'between samples'}")
    return ""


def _retime_attempts(max_deviation: float) -> list[dict[str, Any]]:
    """The retiming keywords tried in turn: the blends within ``max_deviation``, then within a tenth of it, then
    stopping at every via (the checked polyline exactly)."""
    out: list[dict[str, Any]] = [{"max_deviation": max_deviation}]
    if max_deviation > 0:
        out.append({"max_deviation": max_deviation / 10.0})
    return [*out, {"stop_at_vias": True}]


def _attempt_name(attempt: dict[str, Any]) -> str:
    return "stopping at every via" if attempt.get("stop_at_vias") else f"max_deviation {attempt['max_deviation']:g} rad"


def _min_clearance(model: ArmCollisionModel, qs: NDArray[np.float64], stride: int = 8) -> float:
    """[m] the smallest ``min_distance`` (environment only, nominal sizes) over the samples qs (k, 6): every
    ``stride``-th sample, then every sample within ``stride`` of the three smallest (consecutive samples move the
    arm by millimetres, so a minimum between coarse samples is found next to a small coarse value)."""
    coarse = np.arange(0, qs.shape[0], stride)
    if coarse[-1] != qs.shape[0] - 1:
        coarse = np.append(coarse, qs.shape[0] - 1)
    d = np.array([model.min_distance(qs[i], include_self=False) for i in coarse])
    best = float(d.min())
    seen = set(coarse.tolist())
    for k in np.argsort(d)[:3].tolist():
        for i in range(max(0, int(coarse[k]) - stride + 1), min(qs.shape[0], int(coarse[k]) + stride)):
            if i not in seen:
                seen.add(i)
                best = min(best, model.min_distance(qs[i], include_self=False))
    return best


# ------------------------------------------------------------------------------------------------ plan_arm
_WARM: set[str | tuple[str, str]] = set()


def _warm_up(method: str) -> float:
    """[s] the one-time cost of a process's first plan, spent here and not counted in ``plan_time_s``: the arm's
    collision geometry (allowed pairs, lookups; cached per process), the compiled kernels' first call (compiling
    them on a machine's first run, loading numba's cache after) and, for TOPPRA, importing toppra."""
    t0 = time.perf_counter()
    if "geometry" not in _WARM:
        model = ArmCollisionModel()
        _WARM.add("geometry")
        # the compiled kernels (numba: compiled on a machine's first run, then loaded from the cache), so that
        # the search's time budget is not spent compiling: the filter, the IK tracker, the blend-peak search
        model.in_collision_batch(np.zeros((2, ARM_DOF)))
        FixedOrientationIK(np.eye(3)).track(tool_poses(ARM_HOME)[:, :3, 3], ARM_HOME)
        warm_up_kernels()
    if method == "toppra" and "toppra" not in _WARM:
        import toppra.algorithm  # noqa: F401  (seconds on a cold start)

        _WARM.add("toppra")
    return time.perf_counter() - t0


def plan_arm(scene: ArmScene, planner: str = "p_rrt_star", retime: str = "toppra", seed: int = 0,
             options: ArmPlanOptions | None = None) -> ArmPlanResult:
    """Plan a collision-free, timed joint trajectory for ``scene`` (module docstring).

    planner: one of :data:`rrtcore.arm.task_planner.PLANNERS`; retime: one of :data:`rrtcore.arm.retime.RETIME_METHODS`;
    seed: the search's random seed (``np.random.default_rng(seed)``). Never raises for an infeasible scene:
    see ``success`` / ``error`` on the result.
    """
    if planner not in PLANNERS:
        raise ArmError(f"unknown planner {planner!r}; choose one of: {', '.join(PLANNERS)}")
    if retime not in RETIME_METHODS:
        raise ArmError(f"unknown retiming method {retime!r}; choose one of: {', '.join(RETIME_METHODS)}")
    if not isinstance(scene, ArmScene):
        raise ArmError(f"scene must be an ArmScene; got {type(scene).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ArmError(f"seed must be an integer >= 0; got {seed!r}")
    opt = ArmPlanOptions() if options is None else options
    if not isinstance(opt, ArmPlanOptions):
        raise ArmError(f"options must be an ArmPlanOptions or None; got {options!r}")
    search_opt = opt.search if opt.search is not None else TaskPlannerOptions()
    result = ArmPlanResult(False, "", planner, retime, holds_orientation=planner != "rrt_connect_joint")
    result.setup_s = _warm_up(retime)
    if ("search", planner) not in _WARM:  # a short search first: the kernels only the search and smoothing call
        t_warm = time.perf_counter()  # (numba compiles them on a machine's first run) compile outside the budget
        _WARM.add(("search", planner))
        with contextlib.suppress(_Failure, ArmPlanningError, IKError, ArmCollisionError):  # found or not: a warm-up
            _run(scene, planner, retime, int(seed), opt, dataclasses.replace(search_opt, max_iterations=50),
                 ArmPlanResult(False, "", planner, retime))
        result.setup_s += time.perf_counter() - t_warm
    t_start = time.perf_counter()
    try:
        _run(scene, planner, retime, int(seed), opt, search_opt, result)
        result.success = True
    except _Failure as exc:
        result.error = str(exc)
    except (ArmPlanningError, IKError, ArmCollisionError) as exc:  # smoothing or retiming refused the path
        result.error = str(exc)
    result.plan_time_s = time.perf_counter() - t_start
    return result


def _run(scene: ArmScene, planner: str, method: str, seed: int, opt: ArmPlanOptions,
         search_opt: TaskPlannerOptions, result: ArmPlanResult) -> None:
    timings = result.timings
    joint = planner == "rrt_connect_joint"
    t0 = time.perf_counter()
    model = ArmCollisionModel(scene.obstacles, clearance=scene.clearance)
    rotation = np.array(scene.goal_rotation)
    space = TaskSpace(model, scene.limits, rotation, ik_step=opt.ik_step, max_joint_rate=opt.max_joint_rate)
    try:
        p_start, q_start, p_goal, q_goal = _endpoints(scene, space, joint)
        if float(np.linalg.norm(p_goal - p_start)) < 1e-6 and float(np.abs(q_goal - q_start).max()) < 1e-4:
            raise _Failure(f"start and goal coincide at {_fmt(p_start)}: nothing to plan")
        margin = (opt.max_deviation * float(np.linalg.norm(model.sweep_radii)) if opt.blend_margin is None
                  else opt.blend_margin)
        plan_space = space
        if margin > 0.0:
            plan_model = ArmCollisionModel(scene.obstacles, clearance=scene.clearance + margin)
            if not plan_model.in_collision(q_start) and not plan_model.in_collision(q_goal):
                plan_space = TaskSpace(plan_model, scene.limits, rotation, ik_step=opt.ik_step,
                                       max_joint_rate=opt.max_joint_rate)
                result.blend_margin_m = margin
    finally:
        timings.ik_s = time.perf_counter() - t0

    t1 = time.perf_counter()
    rng = np.random.default_rng(seed)
    if joint:
        found = rrt_connect_joint(plan_space, q_start, q_goal, rng, search_opt)
    else:
        fn = p_rrt if planner == "p_rrt" else p_rrt_star
        found = fn(plan_space, p_start, q_start, p_goal, rng, search_opt)
    timings.search_s = time.perf_counter() - t1
    result.search = found
    result.edge_stats = plan_space.stats.copy()
    result.tree_edges = found.tree_edges
    if not found.success:
        raise _Failure(found.message)
    result.task_waypoints_raw = found.positions

    t2 = time.perf_counter()
    try:
        deadline = t2 + opt.smooth_time_s
        if joint:
            waypoints = shortcut_joint_path(plan_space, found.q, deadline)
            result.task_waypoints = tool_poses(waypoints)[:, :3, 3]
        else:
            positions, qs = shortcut_task_path(plan_space, found.positions, found.q, deadline)
            result.task_waypoints = positions
            waypoints = dense_joint_waypoints(plan_space, positions, qs, position_tolerance=opt.position_tolerance,
                                              orientation_tolerance=opt.orientation_tolerance)
        result.joint_waypoints = waypoints
    finally:
        timings.smooth_s = time.perf_counter() - t2
        result.edge_stats = plan_space.stats.copy()

    t3 = time.perf_counter()
    try:
        check_rot = None if joint else rotation
        lim = scene.limits
        reasons: list[str] = []
        traj = None
        for attempt in _retime_attempts(opt.max_deviation):
            try:
                candidate = retime(waypoints, method, lim.velocity, lim.acceleration, dt=opt.dt, **attempt)
                why = trajectory_violation(candidate, space, rotation=check_rot,
                                           orientation_tolerance=opt.check_orientation_tolerance,
                                           limit_tolerance=opt.limit_tolerance)
            except ArmPlanningError as exc:
                why = f"retiming failed: {exc}"
            if not why:
                traj = candidate
                break
            reasons.append(f"{_attempt_name(attempt)}: {why}")
        if traj is None:
            raise _Failure("the retimed trajectory fails its checks, refused: " + "; ".join(reasons))
        result.retime_setting = _attempt_name(attempt)
        if reasons:
            result.repaired = True
            result.repair_reason = reasons[0]
        result.trajectory = traj
        result.duration_s = traj.duration
        poses = tool_poses(traj.q)
        result.ee_path = poses[:, :3, 3].copy()
        result.max_orientation_error_rad = float(orientation_errors(traj.q, rotation).max())
        end = poses[-1]
        goal_pose = scene.goal_pose
        result.goal_position_error_m = float(np.linalg.norm(end[:3, 3] - goal_pose[:3, 3]))
        result.goal_orientation_error_rad = float(orientation_errors(traj.q[-1:], goal_pose[:3, :3])[0])
        result.min_clearance_m = _min_clearance(model, traj.q)
    finally:
        timings.retime_s = time.perf_counter() - t3
