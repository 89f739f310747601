"""The compiled fast filter of the arm's collision checks: capsules against boxes and capsules.

:class:`~rrtcore.arm.collision.ArmCollisionModel` decides a configuration with FCL on every part pair whose
bounding boxes overlap. This module computes, for a batch of configurations in one numba call, the MDH forward
kinematics, every moving part's world centre and axis, and for each checked pair a **lower bound on the
distance** between the two shapes:

* a moving part (capsule or cylinder of radius r, half-length h along its axis) lies within the capsule of
  radius r around its axis segment ``centre +- h axis`` (exact for a capsule, a superset for a cylinder);
* a static shape is a box (``lo``, ``hi``: the environment's boxes, the base, a table, and the bounding box of a
  cylinder obstacle) or a capsule (a sphere: a capsule of length 0; link0's parts as above), already inflated
  by the clearance as the FCL objects are;
* the bound is the exact segment-segment or segment-box distance minus the radii (a box contains its
  cylinder and a capsule its cylinder, so the bound never exceeds the true distance).

A pair is **free** when its bounding boxes do not overlap (the reference's test, kept) or its bound exceeds
:data:`FILTER_SLACK`; **in collision** when shapes contained in the true ones (the same capsules, spheres and
boxes; for a cylinder the capsule inside it) are more than the slack into each other; otherwise FCL decides it.
So the filter changes no answer except within a micrometre of contact, where FCL's own answer is not repeatable,
and FCL sees only the pairs that involve a cylinder (a housing, the tool, a cylinder obstacle) near contact. The
numpy reference of the bounds (:func:`lower_bounds_reference`) is what the tests compare the kernel against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["FILTER_SLACK", "STATIC_BOX", "STATIC_CAPSULE", "filter_batch", "lower_bounds_reference",
           "segment_box_distance", "segment_segment_distance"]

FILTER_SLACK = 1e-6
"""[m] a pair whose distance bound is at most this goes to FCL (a micrometre: FCL's GJK tolerance is far below)."""
STATIC_BOX = 0
"""Static kind code: an axis-aligned box ``lo``..``hi``."""
STATIC_CAPSULE = 1
"""Static kind code: a capsule ``p0``..``p1`` of radius ``r`` (a sphere when p0 == p1)."""


@njit(cache=True, nogil=True)
def _clamp01(x):  # pragma: no cover - compiled
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit(cache=True, nogil=True)
def segment_segment_distance(p0, p1, q0, q1):  # pragma: no cover - compiled
    """[m] the distance between segments p0 -> p1 and q0 -> q1 (3,) (Ericson, Real-Time Collision Detection
    5.1.9, with the degenerate cases)."""
    d1x, d1y, d1z = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    d2x, d2y, d2z = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    rx, ry, rz = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-30
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = _clamp01(f / e)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = _clamp01(-c / a)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            s = _clamp01((b * f - c * e) / denom) if denom > eps * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif t > 1.0:
                t = 1.0
                s = _clamp01((b - c) / a)
    dx = rx + d1x * s - d2x * t
    dy = ry + d1y * s - d2y * t
    dz = rz + d1z * s - d2z * t
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, nogil=True)
def segment_box_distance(p0, p1, lo, hi):  # pragma: no cover - compiled
    """[m] the distance between the segment p0 -> p1 (3,) and the closed box lo..hi (3,), exactly: the squared
    distance is a convex piecewise quadratic in the segment parameter, minimised on each piece between the
    parameters where a coordinate crosses a face plane."""
    breaks = np.empty(8)
    breaks[0] = 0.0
    breaks[1] = 1.0
    nb = 2
    for k in range(3):
        dk = p1[k] - p0[k]
        if dk != 0.0:
            for plane in (lo[k], hi[k]):
                t = (plane - p0[k]) / dk
                if 0.0 < t < 1.0:
                    breaks[nb] = t
                    nb += 1
    for i in range(1, nb):  # insertion sort of at most 8 values
        x = breaks[i]
        j = i - 1
        while j >= 0 and breaks[j] > x:
            breaks[j + 1] = breaks[j]
            j -= 1
        breaks[j + 1] = x
    best = math.inf
    for i in range(nb - 1):
        ta, tb = breaks[i], breaks[i + 1]
        tm = 0.5 * (ta + tb)
        qa = 0.0  # the piece's squared distance: qa t^2 + qb t + qc
        qb = 0.0
        qc = 0.0
        for k in range(3):
            dk = p1[k] - p0[k]
            x = p0[k] + dk * tm
            if x < lo[k]:
                off = p0[k] - lo[k]
            elif x > hi[k]:
                off = p0[k] - hi[k]
            else:
                continue
            qa += dk * dk
            qb += 2.0 * dk * off
            qc += off * off
        t = tm
        if qa > 0.0:
            t = min(max(-qb / (2.0 * qa), ta), tb)
        elif qb > 0.0:
            t = ta
        elif qb < 0.0:
            t = tb
        v = (qa * t + qb) * t + qc
        best = min(best, v)
    # the pieces' quadratics are exact; rounding can make v slightly negative inside the box
    return math.sqrt(max(best, 0.0))


@njit(cache=True, nogil=True)
def _pair_distance(sa0, sa1, ra, m, n, seg0, seg1, rad, st_kind, st_lo, st_hi, st_p0, st_p1,
                   st_r):  # pragma: no cover - compiled
    """Distance of the capsule sa0 -> sa1 (radius ra) to moving part m's capsule (m < n: seg0/seg1/rad) or to
    static m - n (a box, or a capsule)."""
    if m < n:
        return segment_segment_distance(sa0, sa1, seg0[m], seg1[m]) - ra - rad[m]
    s = m - n
    if st_kind[s] == STATIC_BOX:
        return segment_box_distance(sa0, sa1, st_lo[s], st_hi[s]) - ra
    return segment_segment_distance(sa0, sa1, st_p0[s], st_p1[s]) - ra - st_r[s]


@njit(cache=True, nogil=True)
def filter_batch(qs, terms, frame, loc_c, loc_a, half, radius, cyl, half_in, rad_in, st_kind, st_lo, st_hi, st_p0,
                 st_p1, st_r, st_in_kind, st_in_p0, st_in_p1, st_in_r, st_exact, pair_first, pair_second, lk_joint,
                 lk_lo, lk_hi, centre_out, axis_out, cand_out, bound_out):  # pragma: no cover - compiled
    """For each configuration of qs (B, 6): the moving parts' world centres and unit axes into centre_out and
    axis_out (B, 3, n), each pair's outer distance bound into bound_out (B, P) (inf where the AABBs do not overlap)
    and into cand_out (B, P) whether FCL must decide the pair. Returns (B,) int8: 0 free, 1 in collision (some
    pair certainly overlaps), 2 undecided (FCL must check the cand_out pairs).

    A pair is free when its outer bound (the bounding capsule/box) exceeds FILTER_SLACK; in collision when the
    distance of *inner* shapes (contained in the true ones: a cylinder of radius r, half-length h contains the
    capsule of radius min(r, h) along its axis shortened by that) is below -FILTER_SLACK; between the two it goes
    to FCL. For capsules, spheres and boxes inner and outer shapes are the shape itself, so only contacts within
    the slack reach FCL.

    terms (3, 6, 4, 4): ``T(i-1, i)(q_i) = terms[0, i] + cos q_i terms[1, i] + sin q_i terms[2, i]``; per moving
    part: frame (n,) its MDH frame 1..6, loc_c, loc_a (n, 3) centre and axis in that frame, half (n,) half-length,
    radius (n,), cyl (n,) True for a cylinder, half_in, rad_in (n,) its inner capsule; per static s: st_kind (S,)
    and st_lo, st_hi (S, 3) its AABB (the box itself for a box), st_p0, st_p1 (S, 3), st_r (S,) the outer capsule,
    st_in_kind, st_in_p0, st_in_p1, st_in_r the inner shape (a box: st_lo..st_hi), st_exact (S,) inner == outer;
    pairs: pair_first (P,) a moving slot, pair_second (P,) a moving slot or n + a static index; the one-joint self
    pairs' colliding intervals: ``lk_lo[i] <= (q[lk_joint[i]] + pi) mod 2 pi <= lk_hi[i]`` is a collision.
    """
    nb = qs.shape[0]
    n = frame.shape[0]
    npair = pair_first.shape[0]
    status = np.zeros(nb, dtype=np.int8)
    frames = np.empty((7, 4, 4))
    link = np.empty((4, 4))
    seg0 = np.empty((n, 3))
    seg1 = np.empty((n, 3))
    in0 = np.empty((n, 3))
    in1 = np.empty((n, 3))
    ext = np.empty((n, 3))
    for b in range(nb):
        for r in range(4):
            for c in range(4):
                frames[0, r, c] = 1.0 if r == c else 0.0
        for i in range(6):
            co = math.cos(qs[b, i])
            si = math.sin(qs[b, i])
            for r in range(4):
                for c in range(4):
                    link[r, c] = terms[0, i, r, c] + co * terms[1, i, r, c] + si * terms[2, i, r, c]
            for r in range(4):
                for c in range(4):
                    acc = 0.0
                    for k in range(4):
                        acc += frames[i, r, k] * link[k, c]
                    frames[i + 1, r, c] = acc
        for j in range(n):
            f = frame[j]
            for r in range(3):
                cr = frames[f, r, 3]
                ar = 0.0
                for k in range(3):
                    cr += frames[f, r, k] * loc_c[j, k]
                    ar += frames[f, r, k] * loc_a[j, k]
                centre_out[b, r, j] = cr
                axis_out[b, r, j] = ar
                seg0[j, r] = cr - half[j] * ar
                seg1[j, r] = cr + half[j] * ar
                in0[j, r] = cr - half_in[j] * ar
                in1[j, r] = cr + half_in[j] * ar
                if cyl[j]:
                    ext[j, r] = half[j] * abs(ar) + radius[j] * math.sqrt(abs(1.0 - ar * ar))
                else:
                    ext[j, r] = half[j] * abs(ar) + radius[j]
        st = 0
        for i in range(lk_joint.shape[0]):
            theta = np.mod(qs[b, lk_joint[i]] + math.pi, 2.0 * math.pi)
            if lk_lo[i] <= theta <= lk_hi[i]:
                st = 1
                break
        for p in range(npair):
            cand_out[b, p] = False
            k = pair_first[p]
            m = pair_second[p]
            overlap = True
            if m < n:
                for r in range(3):
                    if abs(centre_out[b, r, k] - centre_out[b, r, m]) > ext[k, r] + ext[m, r]:
                        overlap = False
                        break
            else:
                s = m - n
                for r in range(3):
                    if centre_out[b, r, k] + ext[k, r] < st_lo[s, r] or centre_out[b, r, k] - ext[k, r] > st_hi[s, r]:
                        overlap = False
                        break
            if not overlap:
                bound_out[b, p] = math.inf
                continue
            d = _pair_distance(seg0[k], seg1[k], radius[k], m, n, seg0, seg1, radius, st_kind, st_lo, st_hi,
                               st_p0, st_p1, st_r)
            bound_out[b, p] = d
            if d > FILTER_SLACK or st == 1:
                continue
            exact = not cyl[k] and (st_exact[m - n] if m >= n else not cyl[m])
            if exact:
                d_in = d
            else:
                d_in = _pair_distance(in0[k], in1[k], rad_in[k], m, n, in0, in1, rad_in, st_in_kind, st_lo,
                                      st_hi, st_in_p0, st_in_p1, st_in_r)
            if d_in < -FILTER_SLACK:
                st = 1  # certainly overlapping
            else:
                cand_out[b, p] = True
                st = 2
        status[b] = st
    return status


# --------------------------------------------------------------------------------------- numpy reference
def _seg_seg_reference(p0: NDArray[np.float64], p1: NDArray[np.float64], q0: NDArray[np.float64],
                       q1: NDArray[np.float64], samples: int = 2001) -> float:
    """[m] the segment-segment distance by brute force: the closest point of q0 -> q1 to each of ``samples``
    points of p0 -> p1, exact per point (slow; for the tests)."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    x = p0 + s * (p1 - p0)
    d = q1 - q0
    dd = float(d @ d)
    t = np.clip((x - q0) @ d / dd, 0.0, 1.0) if dd > 0 else np.zeros(samples)
    return float(np.linalg.norm(x - (q0 + t[:, None] * d), axis=1).min())


def _seg_box_reference(p0: NDArray[np.float64], p1: NDArray[np.float64], lo: NDArray[np.float64],
                       hi: NDArray[np.float64], samples: int = 2001) -> float:
    s = np.linspace(0.0, 1.0, samples)[:, None]
    x = p0 + s * (p1 - p0)
    return float(np.linalg.norm(x - np.clip(x, lo, hi), axis=1).min())


def lower_bounds_reference(centre: NDArray[np.float64], axis: NDArray[np.float64], half: NDArray[np.float64],
                           radius: NDArray[np.float64], st_kind: NDArray[np.int64], st_lo: NDArray[np.float64],
                           st_hi: NDArray[np.float64], st_p0: NDArray[np.float64], st_p1: NDArray[np.float64],
                           st_r: NDArray[np.float64], pair_first: NDArray[np.int64],
                           pair_second: NDArray[np.int64]) -> NDArray[np.float64]:
    """(P,) the distance bounds of :func:`filter_batch` for one configuration (centre, axis (3, n)), by dense
    sampling of the segments (accurate to ~1e-7 m for 20 cm links; slow): the tests' reference."""
    n = centre.shape[1]
    seg0 = (centre - half * axis).T
    seg1 = (centre + half * axis).T
    out = np.empty(pair_first.shape[0])
    for p, (k, m) in enumerate(zip(pair_first.tolist(), pair_second.tolist(), strict=True)):
        if m < n:
            out[p] = _seg_seg_reference(seg0[k], seg1[k], seg0[m], seg1[m]) - radius[k] - radius[m]
        elif st_kind[m - n] == STATIC_BOX:
            out[p] = _seg_box_reference(seg0[k], seg1[k], st_lo[m - n], st_hi[m - n]) - radius[k]
        else:
            s = m - n
            out[p] = _seg_seg_reference(seg0[k], seg1[k], st_p0[s], st_p1[s]) - radius[k] - st_r[s]
    return out
