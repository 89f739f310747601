"""The compiled branch-following closed-form IK of :meth:`rrtcore.arm.task_space.FixedOrientationIK.track`.

For tool positions (k, 3) at one orientation it evaluates the eight closed-form branches of each point exactly as
:meth:`~rrtcore.arm.task_space.FixedOrientationIK.branches` does (same formulas, angles shifted by 2 pi into the
limits nearest the start configuration) and follows them from ``q_start``, taking at each point the valid branch
nearest the previous configuration. Cases the numpy reference treats specially are not decided here: a singular
point (wrist straight, wrist centre on z0), a point next to the reach boundary or the z0 axis, or a last point
whose forward kinematics misses the target by more than 1e-9: the kernel then returns :data:`TRACK_FALLBACK` and
the caller runs the reference. The tests compare the two on random segments.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["TRACK_FALLBACK", "track_points"]

TRACK_FALLBACK = -1
"""Returned by :func:`track_points` when the numpy reference must decide the points."""
_SINGULAR = 1e-10
_VERIFY = 1e-9
_TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True)
def _mod_2pi(x):  # pragma: no cover - compiled
    """``np.mod(x, 2 pi)``."""
    return np.mod(x, _TWO_PI)


@njit(cache=True, nogil=True)
def track_points(pts, q_start, wrist_off, rot, geometry, offsets, lower, upper, terms, tool, target_rot,
                 out):  # pragma: no cover - compiled
    """Follow the tool positions pts (k, 3) [m] from q_start (6,); the solutions go to out (k, 6).

    wrist_off (3,): wrist centre = p + wrist_off; rot (3, 3): the flange rotation; geometry: (d1, a2, d4);
    offsets (6,) the MDH theta offsets; lower, upper (6,) the joint limits; terms (3, 6, 4, 4) the MDH link terms
    and tool (4, 4) the tool transform (for the FK check of the last point against target_rot (3, 3)). Returns
    k when every point has a solution, the index of the first point without one within the limits, or
    TRACK_FALLBACK (the caller must run the reference).
    """
    d1, a2, d4 = geometry[0], geometry[1], geometry[2]
    k = pts.shape[0]
    rows = np.empty((8, 6))
    ok = np.empty(8, dtype=np.bool_)
    th = np.empty(6)
    prev = q_start.copy()
    for i in range(k):
        wx = pts[i, 0] + wrist_off[0]
        wy = pts[i, 1] + wrist_off[1]
        wz = pts[i, 2] + wrist_off[2]
        r0 = math.hypot(wx, wy)
        h = wz - d1
        s3 = (r0 * r0 + h * h - a2 * a2 - d4 * d4) / (2.0 * a2 * d4)
        reach = abs(s3) <= 1.0 + 1e-12
        if reach and (abs(s3) > 1.0 - 1e-9 or r0 < 1e-6):
            return TRACK_FALLBACK  # the reference verifies these rows by FK
        t3a = math.asin(min(max(s3, -1.0), 1.0))
        t1 = math.atan2(wy, wx)
        s5_min = math.inf
        for sb in range(2):
            t1b = t1 + math.pi * sb
            r = r0 if sb == 0 else -r0
            c1 = math.cos(t1b)
            s1 = math.sin(t1b)
            u0 = c1 * rot[0, 0] + s1 * rot[1, 0]
            u1 = c1 * rot[0, 1] + s1 * rot[1, 1]
            u2 = c1 * rot[0, 2] + s1 * rot[1, 2]
            a22 = s1 * rot[0, 2] - c1 * rot[1, 2]
            for eb in range(2):
                t3 = t3a if eb == 0 else math.pi - t3a
                t2 = math.atan2(h, r) - math.atan2(-d4 * math.cos(t3), a2 + d4 * math.sin(t3))
                t23 = t2 + t3
                c23 = math.cos(t23)
                s23 = math.sin(t23)
                a02 = c23 * u2 + s23 * rot[2, 2]
                a10 = -s23 * u0 + c23 * rot[2, 0]
                a11 = -s23 * u1 + c23 * rot[2, 1]
                a12 = -s23 * u2 + c23 * rot[2, 2]
                s5 = math.hypot(a02, a22)
                s5_min = min(s5_min, s5)
                t4 = math.atan2(a22, a02)
                t5 = math.atan2(s5, a12)
                t6 = math.atan2(a11, -a10)
                base = 4 * sb + 2 * eb
                for flip in range(2):
                    th[0] = t1b
                    th[1] = t2
                    th[2] = t3
                    th[3] = t4 + math.pi * flip
                    th[4] = -t5 if flip else t5
                    th[5] = t6 + math.pi * flip
                    row = base + flip
                    good = reach
                    for j in range(6):
                        q = _mod_2pi(th[j] - offsets[j] + math.pi) - math.pi
                        q = q + _TWO_PI * round((q_start[j] - q) / _TWO_PI)  # wrap_into_limits, nearest q_start
                        if q > upper[j]:
                            q -= _TWO_PI
                        if q < lower[j]:
                            q += _TWO_PI
                        if q < lower[j] or q > upper[j]:
                            good = False
                        rows[row, j] = q
                    ok[row] = good
        if reach and (s5_min < _SINGULAR or r0 < _SINGULAR):
            return TRACK_FALLBACK
        best = -1
        best_d = math.inf
        for row in range(8):
            if ok[row]:
                d = 0.0
                for j in range(6):
                    e = rows[row, j] - prev[j]
                    d += e * e
                if d < best_d:
                    best_d = d
                    best = row
        if best < 0:
            return i
        for j in range(6):
            prev[j] = rows[best, j]
            out[i, j] = prev[j]
    # the FK check of the last row, as the reference's
    acc = np.eye(4)
    nxt = np.empty((4, 4))
    link = np.empty((4, 4))
    for j in range(7):  # the six links, then the tool (explicit products: no BLAS to compile)
        if j < 6:
            co = math.cos(prev[j])
            si = math.sin(prev[j])
            for r in range(4):
                for c in range(4):
                    link[r, c] = terms[0, j, r, c] + co * terms[1, j, r, c] + si * terms[2, j, r, c]
        else:
            link[:, :] = tool
        for r in range(4):
            for c in range(4):
                v = 0.0
                for m in range(4):
                    v += acc[r, m] * link[m, c]
                nxt[r, c] = v
        acc[:, :] = nxt
    err = 0.0
    for r in range(3):
        err = max(err, abs(acc[r, 3] - pts[k - 1, r]))
        for c in range(3):
            err = max(err, abs(acc[r, c] - target_rot[r, c]))
    if err > _VERIFY:
        return TRACK_FALLBACK
    return k
