"""Closed-form (Pieper) inverse kinematics of the RobotAnno v6 arm, whose wrist axes 4, 5, 6 meet in one point.

Derivation from ``MDH_TABLE`` (theta_i = q_i + theta_offset_i; every length is read from the table):

* Frames 4 and 5 share their origin, the **wrist centre** ``w``; frame 6 sits ``d6`` further along z6, so
  ``w = p - d6 * z6`` for a flange pose (p, R) (``z6 = R[:, 2]``). ``w`` depends on q1..q3 only.
* In frame {1} (turned by q1 about z0) the wrist centre lies in the x1-z1 plane, at ``y1 = 0``:
  ``(r, h) = a2 (cos t2, sin t2) + d4 (sin(t2 + t3), -cos(t2 + t3))``, with h measured from the shoulder
  (the origin of frames 1 and 2, ``d1`` above frame {0}). Hence ``q1 = atan2(wy, wx)`` with ``r = +|w_xy|``
  (**shoulder front**) or ``q1 + pi`` with ``r = -|w_xy|`` (**shoulder back**).
* ``|(r, h)|^2 = a2^2 + d4^2 + 2 a2 d4 sin t3``: ``t3 = asin(s)`` (**elbow a**) or ``pi - asin(s)`` (**elbow b**);
  then ``t2 = atan2(h, r) - atan2(-d4 cos t3, a2 + d4 sin t3)``.
* ``R36 = R03^T R = RotX(pi/2) RotZ(t4) RotX(pi/2) RotZ(t5) RotX(pi/2) RotZ(t6)``, whose entries give
  ``cos t5 = R36[1, 2]``, ``sin t5 = ±|(R36[0, 2], R36[2, 2])|``, ``t4 = atan2(R36[2, 2], R36[0, 2])`` and
  ``t6 = atan2(R36[1, 1], -R36[1, 0])`` for ``sin t5 > 0``; the **wrist flip** is ``(t4 + pi, -t5, t6 + pi)``.

Branch order: index = 4 * shoulder_back + 2 * elbow_b + wrist_flip (8 branches before the joint limits). With the
assumed limits elbow b (q3 > pi/2, the forearm bent back past straight) only exists up to q3 = 160 deg, and q5 is
limited to +-120 deg, so typically 2-8 branches remain. Singularities: the wrist is singular at ``sin t5 = 0``
(``q5 = 0``, a straight wrist, e.g. the home pose): only ``t4 + t6`` is defined, ``q4`` is taken from ``q_ref``
(or 0) and the flip is dropped (it is the same family). The shoulder is singular with the wrist centre on z0:
``q1`` is taken from ``q_ref`` (or 0). At full stretch the two elbow branches coincide; duplicates are dropped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import ARM_DOF, ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, MDH_TABLE, TOOL_TRANSFORM, MDHRow
from .errors import ArmError, IKError
from .mdh import fk_mdh_batch

__all__ = [
    "ARM_GEOMETRY",
    "ArmGeometry",
    "as_pose",
    "branch_candidates",
    "ik_all",
    "ik_nearest",
    "unreachable_reason",
    "wrap_into_limits",
]

_TWO_PI = 2.0 * math.pi
_SINGULAR = 1e-10  # |sin t5| or |w_xy| [m] below which the wrist / shoulder is treated as exactly singular
_DUPLICATE = 1e-7  # [rad] branches closer than this (max abs) are one solution
_VERIFY = 1e-9  # [m] and rotation-matrix entries: every returned branch reproduces the target this closely
_ORTHONORMAL = 1e-6  # a target rotation further than this from orthonormal is rejected


@dataclass(frozen=True)
class ArmGeometry:
    """The lengths of the arm that the closed form uses, and the reach they imply (all in [m])."""

    d1: float  # shoulder height: origin of frames 1, 2 above frame {0}
    a2: float  # upper arm (MDH a_3): shoulder -> elbow (frame 3 origin)
    d4: float  # forearm: elbow -> wrist centre (frames 4, 5 origin)
    d6: float  # wrist centre -> flange (frame 6 origin), along z6
    theta_offsets: tuple[float, ...]  # (6,) [rad] from the MDH table
    min_wrist_distance: float  # closest the wrist centre can come to the shoulder within the q3 limits

    @property
    def shoulder(self) -> NDArray[np.float64]:
        """(3,) [m] the shoulder point in frame {0}."""
        return np.array([0.0, 0.0, self.d1])

    @property
    def wrist_reach(self) -> float:
        """[m] the farthest the wrist centre gets from the shoulder (arm stretched)."""
        return self.a2 + self.d4

    @property
    def reach(self) -> float:
        """[m] the farthest the flange gets from the shoulder (arm and wrist stretched)."""
        return self.a2 + self.d4 + self.d6


def _geometry(table: Sequence[MDHRow], lower: NDArray[np.float64], upper: NDArray[np.float64]) -> ArmGeometry:
    """Check that ``table`` has the structure the closed form assumes and read its lengths."""
    half = math.pi / 2
    want_alpha = (0.0, half, 0.0, half, half, half)
    zero_a = (0, 1, 3, 4, 5)
    zero_d = (1, 2, 4)
    if len(table) != 6:
        raise ArmError(f"the closed-form IK needs a 6-row MDH table; got {len(table)} rows")
    for i, row in enumerate(table):
        if abs(row.alpha - want_alpha[i]) > 1e-12:
            raise ArmError(f"the closed-form IK needs alpha_{i + 1} = {want_alpha[i]:.6f}; the table has {row.alpha}")
        if i in zero_a and row.a != 0.0:
            raise ArmError(f"the closed-form IK needs a_{i + 1} = 0 (spherical wrist); the table has {row.a}")
        if i in zero_d and row.d != 0.0:
            raise ArmError(f"the closed-form IK needs d_{i + 1} = 0 (spherical wrist); the table has {row.d}")
    a2, d4 = table[2].a, table[3].d
    off3 = table[2].theta_offset
    # smallest sin(t3) over the q3 range: at an end or at t3 = -pi/2 (mod 2 pi)
    lo, hi = lower[2] + off3, upper[2] + off3
    sins = [math.sin(lo), math.sin(hi)]
    k = math.ceil((lo + half) / _TWO_PI)
    if -half + k * _TWO_PI <= hi:
        sins.append(-1.0)
    min_d2 = a2 * a2 + d4 * d4 + 2.0 * a2 * d4 * min(sins)
    return ArmGeometry(
        d1=table[0].d,
        a2=a2,
        d4=d4,
        d6=table[5].d,
        theta_offsets=tuple(row.theta_offset for row in table),
        min_wrist_distance=math.sqrt(max(min_d2, 0.0)),
    )


ARM_GEOMETRY = _geometry(MDH_TABLE, np.asarray(ARM_LOWER_LIMITS), np.asarray(ARM_UPPER_LIMITS))
"""The RobotAnno v6 lengths: d1 0.284, a2 0.225, d4 0.2289, d6 0.055 m; reach 0.5089 m from the shoulder."""

_OFFSETS = np.array(ARM_GEOMETRY.theta_offsets)  # (6,)
_LOWER = np.asarray(ARM_LOWER_LIMITS, dtype=np.float64)
_UPPER = np.asarray(ARM_UPPER_LIMITS, dtype=np.float64)
_TOOL = np.asarray(TOOL_TRANSFORM, dtype=np.float64)
_TOOL_IS_IDENTITY = bool(np.array_equal(_TOOL, np.eye(4)))
_TOOL_INV = np.linalg.inv(_TOOL)


def as_pose(target: ArrayLike) -> NDArray[np.float64]:
    """``target`` as a (4, 4) float pose with an exactly orthonormal rotation.

    Raises ArmError naming the problem when the shape is not (4, 4), an entry is not finite, the last row is
    not (0, 0, 0, 1) or the rotation is more than 1e-6 from a proper rotation; a rotation closer than that is
    projected onto the nearest rotation (SVD).
    """
    pose = np.asarray(target, dtype=np.float64)
    if pose.shape != (4, 4):
        raise ArmError(f"a target pose must be a (4, 4) homogeneous matrix; got shape {pose.shape}")
    if not np.all(np.isfinite(pose)):
        raise ArmError(f"a target pose must be finite; got {pose.tolist()}")
    if np.abs(pose[3] - (0.0, 0.0, 0.0, 1.0)).max() > 1e-12:
        raise ArmError(f"a target pose's last row must be (0, 0, 0, 1); got {pose[3].tolist()}")
    rot = pose[:3, :3]
    defect = float(np.abs(rot.T @ rot - np.eye(3)).max())
    if defect > _ORTHONORMAL or np.linalg.det(rot) < 0.0:
        raise ArmError(
            f"a target rotation must be orthonormal with det +1; got R^T R - I up to {defect:.2e}, "
            f"det {np.linalg.det(rot):.6f}"
        )
    if defect > 1e-14:
        u, _, vt = np.linalg.svd(rot)
        pose = pose.copy()
        pose[:3, :3] = u @ vt
    return pose


def _fmt(v: NDArray[np.float64]) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in v) + ")"


def unreachable_reason(target: ArrayLike, *, position_only: bool = False) -> str | None:
    """Why ``target`` (4, 4) is certainly out of reach, or None if the reach test passes.

    The test is geometric and cheap (no joint limits other than q3's folding limit): the flange must be within
    ``reach`` of the shoulder and, unless ``position_only``, the wrist centre within ``wrist_reach`` and no
    closer than ``min_wrist_distance``. Passing does not guarantee a solution within the joint limits.
    """
    pose = as_pose(target)
    g = ARM_GEOMETRY
    p = pose[:3, 3]
    dist = float(np.linalg.norm(p - g.shoulder))
    if dist > g.reach + 1e-12:
        return f"target {_fmt(p)} is out of reach: distance {dist:.3f} m from the shoulder, reach {g.reach:.3f} m"
    if position_only:
        return None
    flange = pose @ _TOOL_INV if not _TOOL_IS_IDENTITY else pose
    w = flange[:3, 3] - g.d6 * flange[:3, 2]
    wdist = float(np.linalg.norm(w - g.shoulder))
    if wdist > g.wrist_reach + 1e-12:
        return (
            f"target {_fmt(p)} is out of reach with this orientation: its wrist centre {_fmt(w)} is "
            f"{wdist:.3f} m from the shoulder, wrist reach {g.wrist_reach:.3f} m"
        )
    if wdist < g.min_wrist_distance - 1e-12:
        return (
            f"target {_fmt(p)} is out of reach with this orientation: its wrist centre {_fmt(w)} is "
            f"{wdist:.3f} m from the shoulder, the arm folds no closer than {g.min_wrist_distance:.3f} m"
        )
    return None


def wrap_into_limits(
    q: ArrayLike, q_ref: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Shift each angle of q (..., 6) [rad] by a multiple of 2 pi into the joint limits.

    Among the shifts that land within the limits the one nearest ``q_ref`` (6,) is taken (nearest the range
    centre without it). Returns (q wrapped, (...,) mask of rows whose every joint fits).
    """
    q = np.asarray(q, dtype=np.float64)
    ref = (_LOWER + _UPPER) / 2.0 if q_ref is None else np.asarray(q_ref, dtype=np.float64)
    # nearest shift to ref, then step once towards the range if that shift left it
    out = q + _TWO_PI * np.round((ref - q) / _TWO_PI)
    out = np.where(out > _UPPER, out - _TWO_PI, out)
    out = np.where(out < _LOWER, out + _TWO_PI, out)
    ok = (out >= _LOWER) & (out <= _UPPER)
    return out, np.all(ok, axis=-1)


def _wrist(rot: NDArray[np.float64], t1: float, t23: float, t4_ref: float) -> tuple[tuple[float, ...], ...]:
    """The two wrist solutions (t4, t5, t6) for R = ``rot`` given t1 and t2 + t3 (thetas, not q)."""
    c1, s1, c23, s23 = math.cos(t1), math.sin(t1), math.cos(t23), math.sin(t23)
    # R03 = RotZ(t1) RotX(pi/2) RotZ(t2 + t3) = [[c1 c23, -c1 s23, s1], [s1 c23, -s1 s23, -c1], [s23, c23, 0]]
    x = (c1 * c23, s1 * c23, s23)  # columns of R03; row i of R36 = R03[:, i]^T R
    y = (-c1 * s23, -s1 * s23, c23)
    z = (s1, -c1, 0.0)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rot.tolist()

    def row(v: tuple[float, float, float]) -> tuple[float, float, float]:
        return (v[0] * r00 + v[1] * r10 + v[2] * r20, v[0] * r01 + v[1] * r11 + v[2] * r21,
                v[0] * r02 + v[1] * r12 + v[2] * r22)

    (a00, a01, a02), (a10, a11, a12), (_, _, a22) = row(x), row(y), row(z)
    s5 = math.hypot(a02, a22)
    if s5 < _SINGULAR:  # only t4 + t6 (cos t5 = -1) or t4 - t6 (cos t5 = +1) is defined; the flip is the same set
        if a12 < 0.0:
            return ((t4_ref, math.pi, math.atan2(a01, -a00) - t4_ref),)
        return ((t4_ref, 0.0, t4_ref - math.atan2(a01, a00)),)
    t4 = math.atan2(a22, a02)
    t5 = math.atan2(s5, a12)
    t6 = math.atan2(a11, -a10)
    return ((t4, t5, t6), (t4 + math.pi, -t5, t6 + math.pi))


def branch_candidates(target: ArrayLike, q_ref: ArrayLike | None = None) -> NDArray[np.float64]:
    """(k, 6) [rad] the closed-form branches ignoring joint limits, k <= 8, in branch order
    (4 * shoulder_back + 2 * elbow_b + wrist_flip), angles wrapped into [-pi, pi); (0, 6) when the wrist centre
    is out of the arm's reach. At a wrist singularity the flip is omitted (k <= 4). ``q_ref`` (6,) fixes q1 / q4
    at a shoulder / wrist singularity (0 without it).
    """
    return _branches(as_pose(target), q_ref)


def _branches(pose: NDArray[np.float64], q_ref: ArrayLike | None) -> NDArray[np.float64]:
    flange = pose if _TOOL_IS_IDENTITY else pose @ _TOOL_INV
    g = ARM_GEOMETRY
    off = g.theta_offsets
    rot = flange[:3, :3]
    wx, wy, wz = (flange[:3, 3] - g.d6 * rot[:, 2]).tolist()
    ref = (0.0,) * ARM_DOF if q_ref is None else tuple(np.asarray(q_ref, dtype=np.float64).tolist())
    r0 = math.hypot(wx, wy)
    h = wz - g.d1
    s3 = (r0 * r0 + h * h - g.a2 * g.a2 - g.d4 * g.d4) / (2.0 * g.a2 * g.d4)  # sin t3, law of cosines
    if abs(s3) > 1.0 + 1e-12:
        return np.empty((0, ARM_DOF))
    t3a = math.asin(min(max(s3, -1.0), 1.0))
    t1 = math.atan2(wy, wx) if r0 > _SINGULAR else ref[0] + off[0]
    rows = []
    for t1b, r in ((t1, r0), (t1 + math.pi, -r0)):  # shoulder front / back
        for t3 in (t3a, math.pi - t3a):  # elbow a / b
            t2 = math.atan2(h, r) - math.atan2(-g.d4 * math.cos(t3), g.a2 + g.d4 * math.sin(t3))
            for t4, t5, t6 in _wrist(rot, t1b, t2 + t3, ref[3] + off[3]):
                rows.append((t1b, t2, t3, t4, t5, t6))
    q = np.array(rows) - _OFFSETS
    return np.mod(q + math.pi, _TWO_PI) - math.pi


def _verified(q: NDArray[np.float64], pose: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(k,) mask of rows of q (k, 6) whose FK reproduces ``pose`` to ``_VERIFY``."""
    ee = fk_mdh_batch(q)[:, -1]
    return np.abs(ee[:, :3, :] - pose[:3, :]).reshape(len(q), -1).max(axis=1) <= _VERIFY


def _unique(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rows of q (k, 6) without later near-duplicates."""
    close = np.abs(q[:, None, :] - q[None, :, :]).max(axis=2) <= _DUPLICATE  # (k, k)
    return q[~np.triu(close, 1).any(axis=0)]


def ik_all(target: ArrayLike, q_ref: ArrayLike | None = None) -> NDArray[np.float64]:
    """(k, 6) [rad] every distinct closed-form solution for the tool pose ``target`` (4, 4) in frame {0} that
    lies within the joint limits, k in 0..8, in branch order.

    Angles are shifted by 2 pi into the limits where that helps (towards ``q_ref`` when given); each row is
    verified by FK to 1e-9 (m, and rotation-matrix entries). At a wrist (q5 = 0) or shoulder singularity the
    free angle q4 / q1 is taken from ``q_ref`` (0 without it). An empty (0, 6) array means no solution.
    """
    return _solutions(as_pose(target), q_ref)


def _solutions(pose: NDArray[np.float64], q_ref: ArrayLike | None) -> NDArray[np.float64]:
    q = _branches(pose, q_ref)
    if len(q) == 0:
        return q
    q, ok = wrap_into_limits(q, q_ref)
    q = q[ok]
    if len(q) == 0:
        return q
    return _unique(q[_verified(q, pose)])


def _limit_report(q: NDArray[np.float64]) -> str:
    """Which joints put the branches q (k, 6) outside the limits: 'joint 5 in 4 (limits [-120, 120] deg), ...'."""
    q, _ = wrap_into_limits(q)
    bad = (q < _LOWER) | (q > _UPPER)  # (k, 6)
    parts = []
    for j in range(ARM_DOF):
        n = int(bad[:, j].sum())
        if n:
            lo, hi = np.rad2deg(_LOWER[j]), np.rad2deg(_UPPER[j])
            parts.append(f"joint {j + 1} in {n} (limits [{lo:.0f}, {hi:.0f}] deg)")
    return ", ".join(parts)


def ik_nearest(target: ArrayLike, q_ref: ArrayLike, weights: ArrayLike | None = None) -> NDArray[np.float64]:
    """(6,) [rad] the closed-form solution within the limits nearest ``q_ref`` (6,), so that consecutive
    waypoints stay on one branch; the distance is the (``weights`` (6,), default 1) weighted Euclidean norm.

    Raises IKError naming the reason when the target is out of reach or every branch violates a joint limit.
    """
    ref = np.asarray(q_ref, dtype=np.float64)
    if ref.shape != (ARM_DOF,) or not np.all(np.isfinite(ref)):
        raise ArmError(f"q_ref must be a finite ({ARM_DOF},) joint vector; got {ref.tolist()}")
    pose = as_pose(target)
    sols = _solutions(pose, ref)
    if len(sols) == 0:
        reason = unreachable_reason(pose)
        if reason is not None:
            raise IKError(reason)
        raw = _branches(pose, ref)
        raise IKError(
            f"target {_fmt(pose[:3, 3])} is within reach but no closed-form branch is within the joint limits: "
            f"{_limit_report(raw) if len(raw) else 'the elbow cannot reach the wrist centre'}"
        )
    w = np.ones(ARM_DOF) if weights is None else np.asarray(weights, dtype=np.float64)
    cost = (((sols - ref) ** 2) * w).sum(axis=1)
    return sols[int(np.argmin(cost))]
