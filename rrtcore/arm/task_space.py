"""Straight tool-position segments at a fixed tool orientation, checked for an IK that follows them continuously.

The task-space planners (:mod:`rrtcore.arm.task_planner`) move the tool position p (3,) [m] in frame {0} while the
tool orientation stays ``rotation`` (3, 3). A segment p0 -> p1 leaving the configuration q0 (6,) [rad] (the
configuration stored at p0) is **valid** when, cut into ``n = ceil(|p1 - p0| / ik_step)`` equal steps (<= 1 cm):

* every step point has a closed-form IK solution within the arm's limits, taken as the one nearest the previous
  configuration (exactly :func:`rrtcore.arm.pieper.ik_nearest` with ``q_ref`` = the previous q: one branch);
* no joint moves more than ``max_joint_rate * |step|`` between consecutive points (default 20 rad/m = 0.2 rad
  per cm: see :data:`MAX_JOINT_RATE` for why), which rejects branch switches and near-singular stretches;
* every configuration lies within the scene's position limits;
* every configuration is collision-free and consecutive ones are joined by a collision-free joint-space line,
  sampled exactly as :meth:`ArmCollisionModel.edge_free` samples it (``edge_steps`` points per line), the
  points first, then the samples between them, each set in one :meth:`ArmCollisionModel.in_collision_batch`.

The end configuration is the segment's last IK point (exact pose, branch of q0). Speed: the closed form is
evaluated for all step points and all 8 branches at once in numpy (:class:`FixedOrientationIK`, ~43 us per
point against ~117 us for one ``ik_nearest`` call); singular points (wrist straight, wrist centre on z0) and any
point whose FK check fails fall back to ``ik_nearest``. A TaskSpace owns the (non-thread-safe) collision model:
one per thread.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..kernels.backend import BACKENDS, default_backend
from ..validate import check_number
from .collision import MIN_EDGE_STEP, ArmCollisionModel
from .constants import ARM_DOF, ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, TOOL_TRANSFORM
from .errors import ArmError, IKError
from .mdh import fk_mdh_batch, link_terms
from .pieper import ARM_GEOMETRY, ik_nearest, wrap_into_limits
from .scene import ArmLimits
from .track_kernel import TRACK_FALLBACK, track_points

__all__ = [
    "FAILURE_KINDS",
    "IK_STEP",
    "MAX_JOINT_RATE",
    "EdgeStats",
    "FixedOrientationIK",
    "SegmentCheck",
    "TaskSpace",
    "orientation_errors",
    "tool_poses",
]

IK_STEP = 0.01
"""[m] the largest tool displacement between consecutive IK points of a segment."""
MAX_JOINT_RATE = 20.0
"""[rad/m] the largest joint motion per metre of tool travel accepted between IK points (0.2 rad per cm).

Why 0.2 rad/cm: with joint velocity limits of 2-4 rad/s, a joint that turns by more than 20 rad per metre of
tool travel caps the tool at 0.1-0.2 m/s, i.e. the segment runs into a singularity; continuous motion along the
planned paths stays well below it (measured on the shipped scenes' p-RRT* paths: median 4.5, p95 8, max 13
rad/m). A jump to another closed-form branch moves some joint by far more: distinct solutions of one pose in the
reachable region differ by a median 2.3 rad (max-abs over the joints; 1st percentile 0.24 rad). Only next to
the stretched-elbow boundary, where two branches merge, are they closer (down to 0.04 rad); a switch there is a
small continuous motion, and the collision check of the joint line between the points covers it.
"""
FAILURE_KINDS: tuple[str, ...] = ("ik", "jump", "limits", "collision")
"""Why a segment is invalid: no IK point, a joint jump over the bound, outside the scene's limits, collision."""
_SINGULAR = 1e-10  # as in rrtcore.arm.pieper: |sin t5| or |w_xy| [m] below this is exactly singular
_VERIFY = 1e-9  # [m] / rotation entries: a chosen solution must reproduce the target this closely
_TOOL = np.asarray(TOOL_TRANSFORM, dtype=np.float64)
_TOOL_INV = np.linalg.inv(_TOOL)
_OFFSETS = np.array(ARM_GEOMETRY.theta_offsets)  # (6,)
_TWO_PI = 2.0 * math.pi


def tool_poses(qs: ArrayLike) -> NDArray[np.float64]:
    """(k, 4, 4) the tool poses in frame {0} of configurations qs (k, 6) [rad]
    (:func:`rrtcore.arm.mdh.fk_mdh_batch`)."""
    return fk_mdh_batch(np.asarray(qs, dtype=np.float64).reshape(-1, ARM_DOF))[:, -1]


def orientation_errors(qs: ArrayLike, rotation: ArrayLike) -> NDArray[np.float64]:
    """(k,) [rad] the rotation angle between the tool orientation at each of qs (k, 6) and ``rotation`` (3, 3)."""
    rot = tool_poses(qs)[:, :3, :3]
    rel = np.einsum("ij,kjl->kil", np.asarray(rotation, dtype=np.float64).T, rot)  # (k, 3, 3) R*^T R
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    # arccos loses precision near 0: use |axis part| too
    skew = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], axis=1)
    return np.arctan2(0.5 * np.linalg.norm(skew, axis=1), cos)


class FixedOrientationIK:
    """The closed-form (Pieper) IK of :mod:`rrtcore.arm.pieper` for many tool positions at one orientation.

    rotation (3, 3): the tool orientation in frame {0} (orthonormal). :meth:`branches` evaluates every branch for
    (k, 3) positions at once; :meth:`track` follows positions from a configuration, nearest branch first, as
    repeated ``ik_nearest`` calls would. backend: ``"auto"`` (``RRTCORE_BACKEND``, compiled by default),
    ``"compiled"`` (:mod:`rrtcore.arm.track_kernel` for :meth:`track`, the numpy code where it defers) or
    ``"reference"`` (numpy only).
    """

    def __init__(self, rotation: ArrayLike, *, backend: str = "auto") -> None:
        rot = np.asarray(rotation, dtype=np.float64)
        if rot.shape != (3, 3) or np.abs(rot.T @ rot - np.eye(3)).max() > 1e-6:
            raise ArmError(f"rotation must be a (3, 3) rotation matrix; got {rot.tolist()}")
        if backend not in BACKENDS:
            raise ArmError(f"unknown IK backend {backend!r}; choose one of: {', '.join(BACKENDS)}")
        self._compiled = backend == "compiled" or (backend == "auto" and default_backend() == "compiled")
        self.rotation = rot
        pose = np.eye(4)
        pose[:3, :3] = rot
        flange = pose @ _TOOL_INV
        self._flange_rot = flange[:3, :3]
        self._flange_off = flange[:3, 3]  # flange origin = p + this (rotation fixed)
        self._wrist_off = self._flange_off - ARM_GEOMETRY.d6 * self._flange_rot[:, 2]  # wrist centre = p + this
        g = ARM_GEOMETRY
        self._kernel_args = (np.ascontiguousarray(self._wrist_off), np.ascontiguousarray(self._flange_rot),
                             np.array([g.d1, g.a2, g.d4]), np.ascontiguousarray(_OFFSETS),
                             np.asarray(ARM_LOWER_LIMITS, dtype=np.float64),
                             np.asarray(ARM_UPPER_LIMITS, dtype=np.float64), np.ascontiguousarray(link_terms()),
                             np.ascontiguousarray(_TOOL), np.ascontiguousarray(rot))

    def pose(self, p: ArrayLike) -> NDArray[np.float64]:
        """(4, 4) the tool pose at position p (3,) [m] with the fixed orientation."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = p
        return out

    def branches(self, points: ArrayLike, q_ref: ArrayLike | None = None
                 ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """All closed-form branches at positions (k, 3) [m]: q (k, 8, 6) [rad] in pieper's branch order (angles
        shifted by 2 pi into the arm's limits where possible, nearest ``q_ref`` (6,) as in pieper), valid (k, 8)
        (reachable and within the limits) and singular (k,) (points the batch does not decide: the wrist straight
        or the wrist centre on z0; use ``ik_nearest`` there)."""
        g = ARM_GEOMETRY
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        k = pts.shape[0]
        w = pts + self._wrist_off  # (k, 3) wrist centres
        r0 = np.hypot(w[:, 0], w[:, 1])
        h = w[:, 2] - g.d1
        s3 = (r0 * r0 + h * h - g.a2 * g.a2 - g.d4 * g.d4) / (2.0 * g.a2 * g.d4)
        reach = np.abs(s3) <= 1.0 + 1e-12
        t3a = np.arcsin(np.clip(s3, -1.0, 1.0))
        t1 = np.arctan2(w[:, 1], w[:, 0])
        # axes: (k, shoulder front/back, elbow a/b), as in pieper._branches
        t1b = np.stack([t1, t1 + math.pi], axis=1)[:, :, None]  # (k, 2, 1)
        r = np.stack([r0, -r0], axis=1)[:, :, None]
        t3 = np.stack([t3a, math.pi - t3a], axis=1)[:, None, :]  # (k, 1, 2)
        t2 = np.arctan2(h[:, None, None], r) - np.arctan2(-g.d4 * np.cos(t3), g.a2 + g.d4 * np.sin(t3))  # (k, 2, 2)
        t23 = t2 + t3
        c1, s1, c23, s23 = np.cos(t1b), np.sin(t1b), np.cos(t23), np.sin(t23)
        rot = self._flange_rot
        # rows of R36 = R03^T R: R03 columns x = (c1 c23, s1 c23, s23), y = (-c1 s23, -s1 s23, c23), z = (s1, -c1, 0)
        u = c1[..., None] * rot[0] + s1[..., None] * rot[1]  # (k, 2, 1, 3): c1 R[0, j] + s1 R[1, j]
        a02 = c23 * u[..., 2] + s23 * rot[2, 2]
        a1 = -s23[..., None] * u + c23[..., None] * rot[2]  # (k, 2, 2, 3)
        a22 = s1 * rot[0, 2] - c1 * rot[1, 2]  # (k, 2, 1)
        a22 = np.broadcast_to(a22, a02.shape)
        s5 = np.hypot(a02, a22)
        t4 = np.arctan2(a22, a02)
        t5 = np.arctan2(s5, a1[..., 2])
        t6 = np.arctan2(a1[..., 1], -a1[..., 0])
        shape = t2.shape
        t1f = np.broadcast_to(t1b, shape)
        t3f = np.broadcast_to(t3, shape)
        rows = np.stack([np.stack([t1f, t2, t3f, t4, t5, t6], axis=-1),
                         np.stack([t1f, t2, t3f, t4 + math.pi, -t5, t6 + math.pi], axis=-1)], axis=3)  # (k,2,2,2,6)
        rows = rows.reshape(k, 8, ARM_DOF)
        s5_min = s5.reshape(k, 4).min(axis=1)
        q = np.mod(rows - _OFFSETS + math.pi, _TWO_PI) - math.pi
        q, ok = wrap_into_limits(q, q_ref)
        singular = reach & ((s5_min < _SINGULAR) | (r0 < _SINGULAR))
        return q, ok & reach[:, None], singular

    def track(self, points: ArrayLike, q_start: ArrayLike) -> tuple[NDArray[np.float64], int]:
        """Follow positions (k, 3) [m] from q_start (6,): (k, 6) the solutions, each the one nearest the previous,
        and the index of the first point without a solution within the limits (k when all have one; rows from
        there on are undefined). Equal to ``ik_nearest(pose(points[i]), q[i - 1])`` row by row."""
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        prev = np.asarray(q_start, dtype=np.float64)
        k = pts.shape[0]
        if self._compiled and k:
            out = np.empty((k, ARM_DOF))
            good = track_points(pts, np.ascontiguousarray(prev), *self._kernel_args[:8], self._kernel_args[8], out)
            if good != TRACK_FALLBACK:
                return out, int(good)
        q, ok, singular = self.branches(pts, prev)  # 2 pi shifts nearest the start (only joint 6 spans 2 pi)
        out = np.empty((k, ARM_DOF))
        if not singular.any():
            cost = np.where(ok, 0.0, np.inf)
            first = np.argmin(np.where(ok[0], ((q[0] - prev) ** 2).sum(axis=1), np.inf))
            # guess: the branch of the first point all along; check it is the nearest at every point
            guess = q[:, first]  # (k, 6)
            prevs = np.vstack([prev, guess[:-1]])
            d = ((q - prevs[:, None, :]) ** 2).sum(axis=2) + cost  # (k, 8)
            best = np.argmin(d, axis=1)
            if ok[:, first].all() and np.all(d[np.arange(k), best] == d[:, first]):
                out[:] = guess
                return self._verified(pts, out, prev, k)
        for i in range(k):
            if singular[i]:
                try:
                    prev = ik_nearest(self.pose(pts[i]), prev)
                except IKError:
                    return out, i
            else:
                if not ok[i].any():
                    return out, i
                d = np.where(ok[i], ((q[i] - prev) ** 2).sum(axis=1), np.inf)
                prev = q[i, int(np.argmin(d))]
            out[i] = prev
        return self._verified(pts, out, np.asarray(q_start, dtype=np.float64), k)

    def _verified(self, pts: NDArray[np.float64], out: NDArray[np.float64], q_start: NDArray[np.float64],
                  k: int) -> tuple[NDArray[np.float64], int]:
        """FK check of the last row and of the rows near the reach boundary (where the closed form clips
        sin t3) or near a shoulder singularity; a row off by more than 1e-9 is recomputed, and every row after
        it, with ``ik_nearest``. (Elsewhere the closed form is exact to rounding: the tests compare every row.)"""
        g = ARM_GEOMETRY
        w = pts + self._wrist_off
        r0 = np.hypot(w[:, 0], w[:, 1])
        s3 = (r0 * r0 + (w[:, 2] - g.d1) ** 2 - g.a2 * g.a2 - g.d4 * g.d4) / (2.0 * g.a2 * g.d4)
        rows = np.flatnonzero((np.abs(s3) > 1.0 - 1e-9) | (r0 < 1e-6))
        rows = np.append(rows, k - 1) if not rows.size or rows[-1] != k - 1 else rows
        poses = tool_poses(out[rows])
        err = np.maximum(np.abs(poses[:, :3, 3] - pts[rows]).max(axis=1),
                         np.abs(poses[:, :3, :3] - self.rotation).reshape(rows.shape[0], -1).max(axis=1))
        if not (err > _VERIFY).any():
            return out, k
        first = int(rows[int(np.argmax(err > _VERIFY))])
        prev = q_start if first == 0 else out[first - 1]
        for i in range(first, k):  # from the first bad row on, the slow exact way
            try:
                prev = ik_nearest(self.pose(pts[i]), prev)
            except IKError:
                return out, i
            out[i] = prev
        return out, k


class SegmentCheck(NamedTuple):
    """Outcome of :meth:`TaskSpace.check_segment`.

    ok: the segment is valid; q: (n + 1, 6) [rad] the IK points from q0 to the end (only the valid prefix when
    not ok); kind: "" when ok, else one of :data:`FAILURE_KINDS` ("ik", "jump", "limits", "collision");
    reason: "" or why it is invalid, in words; q_end: (6,) the configuration at p1 when ok, else None.
    """

    ok: bool
    q: NDArray[np.float64]
    kind: str
    reason: str
    q_end: NDArray[np.float64] | None


@dataclass
class EdgeStats:
    """Counters of a TaskSpace: segments checked, IK points, collision samples and their times [s]."""

    segments: int = 0
    ik_points: int = 0
    collision_samples: int = 0
    ik_s: float = 0.0
    collision_s: float = 0.0
    failures: dict[str, int] = field(default_factory=dict)  # kind -> count of invalid segments

    def copy(self) -> EdgeStats:
        """A snapshot."""
        return dataclasses.replace(self, failures=dict(self.failures))


class TaskSpace:
    """The fixed-orientation IK and the collision model of one scene: segment and configuration checks.

    model: the collision model (obstacles, clearance); limits: the scene's joint limits; rotation (3, 3): the
    tool orientation held; ik_step [m] (<= 1 cm) and max_joint_rate [rad/m]: see the module docstring.
    """

    def __init__(self, model: ArmCollisionModel, limits: ArmLimits, rotation: ArrayLike, *,
                 ik_step: float = IK_STEP, max_joint_rate: float = MAX_JOINT_RATE) -> None:
        for name, value in (("ik_step", ik_step), ("max_joint_rate", max_joint_rate)):
            check_number(value, name, low=0.0, strict=True, got="; got", error=ArmError)
        self.model = model
        self.limits = limits
        self.ik = FixedOrientationIK(rotation)
        self.ik_step = float(ik_step)
        self.max_joint_rate = float(max_joint_rate)
        self.lower = np.asarray(limits.lower, dtype=np.float64)
        self.upper = np.asarray(limits.upper, dtype=np.float64)
        self.sweep = model.sweep_radii
        self.resolution = max(model.clearance, MIN_EDGE_STEP)
        self.stats = EdgeStats()

    @property
    def rotation(self) -> NDArray[np.float64]:
        """(3, 3) the tool orientation held."""
        return self.ik.rotation

    def config_free(self, q: ArrayLike) -> bool:
        """Whether q (6,) [rad] is within the scene's limits and collision-free."""
        q = np.asarray(q, dtype=np.float64)
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper)) and not self.model.in_collision(q)

    def polyline_collision(self, qs: ArrayLike) -> int:
        """The index i of a line qs[i] -> qs[i + 1] of the joint polyline qs (k, 6) [rad], k >= 2, that collides
        (``edge_free`` sampling, qs[0] itself not checked), or -1 when the polyline is collision-free.

        The samples go to :meth:`ArmCollisionModel.in_collision_batch` in two batches: the vertices qs[1:] first
        (a colliding segment usually fails there, cheaply), then the samples between them; the index returned is
        that of the first colliding line within the batch that found it.
        """
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, ARM_DOF)
        dq = np.diff(qs, axis=0)  # (k-1, 6)
        steps = np.maximum(1, np.ceil(np.abs(dq) @ self.sweep / self.resolution)).astype(np.int64)  # (k-1,)
        seg = np.repeat(np.arange(dq.shape[0]), steps)
        frac = (np.arange(seg.shape[0]) - np.repeat(np.cumsum(steps) - steps, steps) + 1) / steps[seg]
        inner = frac < 1.0
        t0 = time.perf_counter()
        try:
            for batch_seg, samples in ((np.arange(dq.shape[0]), qs[1:]),
                                       (seg[inner], qs[seg[inner]] + frac[inner, None] * dq[seg[inner]])):
                if not samples.shape[0]:
                    continue
                self.stats.collision_samples += samples.shape[0]
                hit = self.model.in_collision_batch(samples)
                if hit.any():
                    return int(batch_seg[np.argmax(hit)])
            return -1
        finally:
            self.stats.collision_s += time.perf_counter() - t0

    def polyline_free(self, qs: ArrayLike) -> bool:
        """Whether the joint polyline qs (k, 6) [rad], k >= 2, is collision-free (:meth:`polyline_collision`)."""
        return self.polyline_collision(qs) < 0

    def ik_path(self, p0: ArrayLike, q0: ArrayLike, p1: ArrayLike) -> SegmentCheck:
        """The IK points of p0 -> p1 from q0 (branch-continuous, limits, joint jumps), without collision."""
        p0 = np.asarray(p0, dtype=np.float64)
        p1 = np.asarray(p1, dtype=np.float64)
        q0 = np.asarray(q0, dtype=np.float64)
        length = float(np.linalg.norm(p1 - p0))
        n = max(1, math.ceil(length / self.ik_step - 1e-9))
        pts = p0 + (np.arange(1, n + 1) / n)[:, None] * (p1 - p0)  # (n, 3)
        t0 = time.perf_counter()
        qs, good = self.ik.track(pts, q0)
        self.stats.ik_s += time.perf_counter() - t0
        self.stats.ik_points += n
        chain = np.vstack([q0, qs])  # (n + 1, 6)
        if good < n:
            p = pts[good]
            return SegmentCheck(False, chain[:good + 1], "ik", f"no IK within the joint limits at ({p[0]:.3f}, "
                                f"{p[1]:.3f}, {p[2]:.3f})", None)
        jump = np.abs(np.diff(chain, axis=0)).max(axis=1)  # (n,)
        bound = self.max_joint_rate * length / n + 1e-9
        over = np.flatnonzero(jump > bound)
        if over.size:
            i = int(over[0])
            j = int(np.argmax(np.abs(chain[i + 1] - chain[i])))
            return SegmentCheck(False, chain[:i + 1], "jump", f"joint jump of joint {j + 1} by {jump[i]:.3f} rad over "
                                f"{length / n * 100:.2f} cm (bound {bound:.3f} rad: branch switch or singularity)",
                                None)
        out = np.flatnonzero(np.any((qs < self.lower) | (qs > self.upper), axis=1))
        if out.size:
            i = int(out[0])
            j = int(np.argmax(np.maximum(self.lower - qs[i], qs[i] - self.upper)))
            why = f"outside the limits: joint {j + 1} at {qs[i, j]:.3f} rad"
            return SegmentCheck(False, chain[:i + 1], "limits", why, None)
        return SegmentCheck(True, chain, "", "", chain[-1])

    def check_segment(self, p0: ArrayLike, q0: ArrayLike, p1: ArrayLike) -> SegmentCheck:
        """Whether the tool can move straight p0 -> p1 (3,) [m] from q0 (6,) [rad] at the fixed orientation
        (module docstring); q0 itself is assumed valid (it is a tree node's)."""
        self.stats.segments += 1
        res = self.ik_path(p0, q0, p1)
        if res.ok and not self.polyline_free(res.q):
            res = SegmentCheck(False, res.q[:1], "collision", "collision along the segment", None)
        if not res.ok:
            self.stats.failures[res.kind] = self.stats.failures.get(res.kind, 0) + 1
        return res
