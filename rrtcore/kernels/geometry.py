"""Compiled exact checks of points and segments against closed axis-aligned boxes and balls.

The same formulas as :class:`~rrtcore.collision.ObstacleChecker`'s float loop (the slab method with the
zero-direction rule for boxes, the entry root of the ray-sphere quadratic for balls), in the same order
of floating-point operations, so in 2D and 3D the compiled answers equal the reference's bit for bit.
Any dimension works (the loops run over the axes); the segment test is unrolled for 2D and 3D (25-30%
cheaper than the loop over axes: 118 against 159 ns on seed_2d's 13 obstacles, in a compiled loop).

A world is four arrays, already inflated: ``lo``, ``hi`` (m, d) box corners, ``centres`` (k, d) and
``r2`` (k,) squared ball radii; plus ``b_lo``, ``b_hi`` (d,) for the bounds of the space.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "clearance",
    "clearances",
    "first_hit",
    "point_free",
    "points_free",
    "segment_free",
    "segments_first_hit",
    "segments_free",
]

#: A ball entry root up to this is a touch at the segment's end (same as ``rrtcore.collision._T_END``).
T_END = 1.0 + 1e-12


@njit(cache=True, nogil=True)
def _first_hit_2d(a, b, lo, hi, centres, r2):  # pragma: no cover - compiled
    """:func:`first_hit` unrolled for d = 2 (the same operations in the same order)."""
    ax, ay = a[0], a[1]
    dx, dy = b[0] - ax, b[1] - ay
    zx, zy = dx == 0.0, dy == 0.0
    ix = 1.0 / dx if not zx else 0.0
    iy = 1.0 / dy if not zy else 0.0
    best = math.inf
    for i in range(lo.shape[0]):
        e = 0.0
        leave = 1.0
        if zx:
            if ax < lo[i, 0] or ax > hi[i, 0]:
                continue
        else:
            t1 = (lo[i, 0] - ax) * ix
            t2 = (hi[i, 0] - ax) * ix
            if t1 > t2:
                t1, t2 = t2, t1
            e = max(e, t1)
            leave = min(leave, t2)
        if zy:
            if ay < lo[i, 1] or ay > hi[i, 1]:
                continue
        else:
            t1 = (lo[i, 1] - ay) * iy
            t2 = (hi[i, 1] - ay) * iy
            if t1 > t2:
                t1, t2 = t2, t1
            e = max(e, t1)
            leave = min(leave, t2)
        if e <= leave and e < best:
            best = e
    dd = dx * dx + dy * dy
    for i in range(centres.shape[0]):
        fx, fy = ax - centres[i, 0], ay - centres[i, 1]
        c = fx * fx + fy * fy - r2[i]
        if c <= 0.0:
            return 0.0
        bq = fx * dx + fy * dy
        if bq >= 0.0 or dd == 0.0:
            continue
        disc = bq * bq - dd * c
        if disc >= 0.0:
            t = (-bq - math.sqrt(disc)) / dd
            if t <= T_END and t < best:
                best = min(t, 1.0)
    return best


@njit(cache=True, nogil=True)
def _first_hit_3d(a, b, lo, hi, centres, r2):  # pragma: no cover - compiled
    """:func:`first_hit` unrolled for d = 3 (the same operations in the same order)."""
    ax, ay, az = a[0], a[1], a[2]
    dx, dy, dz = b[0] - ax, b[1] - ay, b[2] - az
    zx, zy, zz = dx == 0.0, dy == 0.0, dz == 0.0
    ix = 1.0 / dx if not zx else 0.0
    iy = 1.0 / dy if not zy else 0.0
    iz = 1.0 / dz if not zz else 0.0
    best = math.inf
    for i in range(lo.shape[0]):
        e = 0.0
        leave = 1.0
        if zx:
            if ax < lo[i, 0] or ax > hi[i, 0]:
                continue
        else:
            t1 = (lo[i, 0] - ax) * ix
            t2 = (hi[i, 0] - ax) * ix
            if t1 > t2:
                t1, t2 = t2, t1
            e = max(e, t1)
            leave = min(leave, t2)
        if zy:
            if ay < lo[i, 1] or ay > hi[i, 1]:
                continue
        else:
            t1 = (lo[i, 1] - ay) * iy
            t2 = (hi[i, 1] - ay) * iy
            if t1 > t2:
                t1, t2 = t2, t1
            e = max(e, t1)
            leave = min(leave, t2)
        if zz:
            if az < lo[i, 2] or az > hi[i, 2]:
                continue
        else:
            t1 = (lo[i, 2] - az) * iz
            t2 = (hi[i, 2] - az) * iz
            if t1 > t2:
                t1, t2 = t2, t1
            e = max(e, t1)
            leave = min(leave, t2)
        if e <= leave and e < best:
            best = e
    dd = dx * dx + dy * dy + dz * dz
    for i in range(centres.shape[0]):
        fx, fy, fz = ax - centres[i, 0], ay - centres[i, 1], az - centres[i, 2]
        c = fx * fx + fy * fy + fz * fz - r2[i]
        if c <= 0.0:
            return 0.0
        bq = fx * dx + fy * dy + fz * dz
        if bq >= 0.0 or dd == 0.0:
            continue
        disc = bq * bq - dd * c
        if disc >= 0.0:
            t = (-bq - math.sqrt(disc)) / dd
            if t <= T_END and t < best:
                best = min(t, 1.0)
    return best


@njit(cache=True, nogil=True)
def first_hit(a, b, lo, hi, centres, r2):  # pragma: no cover - compiled
    """Fraction t in [0, 1] along a->b where it first touches an obstacle; ``inf`` when free."""
    d = a.shape[0]
    if d == 2:
        return _first_hit_2d(a, b, lo, hi, centres, r2)
    if d == 3:
        return _first_hit_3d(a, b, lo, hi, centres, r2)
    return _first_hit_nd(a, b, lo, hi, centres, r2)


@njit(cache=True, nogil=True)
def _first_hit_nd(a, b, lo, hi, centres, r2):  # pragma: no cover - compiled
    """:func:`first_hit` in any dimension (the loops run over the axes)."""
    d = a.shape[0]
    inf = math.inf
    best = inf
    for i in range(lo.shape[0]):
        e = 0.0
        leave = 1.0
        skip = False
        for k in range(d):
            ak = a[k]
            dk = b[k] - ak
            if dk == 0.0:  # parallel to the slab: inside it for every t, or never
                if ak < lo[i, k] or ak > hi[i, k]:
                    skip = True
                    break
                continue
            ik = 1.0 / dk
            t1 = (lo[i, k] - ak) * ik
            t2 = (hi[i, k] - ak) * ik
            if t1 > t2:
                t1, t2 = t2, t1
            e = max(e, t1)
            leave = min(leave, t2)
        if not skip and e <= leave and e < best:
            best = e
    dd = 0.0
    for k in range(d):
        dk = b[k] - a[k]
        dd += dk * dk
    for i in range(centres.shape[0]):
        c = 0.0
        bq = 0.0
        for k in range(d):
            fk = a[k] - centres[i, k]
            c += fk * fk
            bq += fk * (b[k] - a[k])
        c -= r2[i]
        if c <= 0.0:
            return 0.0
        if bq >= 0.0 or dd == 0.0:
            continue
        disc = bq * bq - dd * c
        if disc >= 0.0:
            t = (-bq - math.sqrt(disc)) / dd
            if t <= T_END and t < best:
                best = min(t, 1.0)
    return best


@njit(cache=True, nogil=True)
def segment_free(a, b, lo, hi, centres, r2):  # pragma: no cover - compiled
    """True when the closed segment a->b touches no obstacle."""
    return first_hit(a, b, lo, hi, centres, r2) > 1.0


@njit(cache=True, nogil=True)
def point_free(p, b_lo, b_hi, lo, hi, centres, r2):  # pragma: no cover - compiled
    """True when p is inside the bounds and outside every obstacle."""
    d = p.shape[0]
    for k in range(d):
        if p[k] < b_lo[k] or p[k] > b_hi[k]:
            return False
    for i in range(lo.shape[0]):
        inside = True
        for k in range(d):
            if p[k] < lo[i, k] or p[k] > hi[i, k]:
                inside = False
                break
        if inside:
            return False
    for i in range(centres.shape[0]):
        s = 0.0
        for k in range(d):
            f = p[k] - centres[i, k]
            s += f * f
        if s <= r2[i]:
            return False
    return True


@njit(cache=True, nogil=True)
def clearance(p, lo, hi, centres, r2):  # pragma: no cover - compiled
    """Exact distance from p to the nearest obstacle (0 inside, ``inf`` without obstacles)."""
    d = p.shape[0]
    best2 = math.inf
    for i in range(lo.shape[0]):
        g2 = 0.0
        for k in range(d):
            v = p[k]
            if v < lo[i, k]:
                g2 += (lo[i, k] - v) ** 2
            elif v > hi[i, k]:
                g2 += (v - hi[i, k]) ** 2
        best2 = min(best2, g2)
    best = math.sqrt(best2)
    for i in range(centres.shape[0]):
        s = 0.0
        for k in range(d):
            f = p[k] - centres[i, k]
            s += f * f
        dc = math.sqrt(s) - math.sqrt(r2[i])
        if dc < best:
            best = max(dc, 0.0)
    return best


@njit(cache=True, nogil=True)
def segments_first_hit(a, b, lo, hi, centres, r2):  # pragma: no cover - compiled
    """(n,) first-hit fraction of each segment a[i]->b[i]; ``inf`` where free."""
    n = a.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = first_hit(a[i], b[i], lo, hi, centres, r2)
    return out


@njit(cache=True, nogil=True)
def segments_free(a, b, lo, hi, centres, r2):  # pragma: no cover - compiled
    """(n,) True where segment a[i]->b[i] touches no obstacle."""
    n = a.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for i in range(n):
        out[i] = first_hit(a[i], b[i], lo, hi, centres, r2) > 1.0
    return out


@njit(cache=True, nogil=True)
def points_free(p, b_lo, b_hi, lo, hi, centres, r2):  # pragma: no cover - compiled
    """(n,) True where a point of (n, d) is inside the bounds and outside every obstacle."""
    n = p.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for i in range(n):
        out[i] = point_free(p[i], b_lo, b_hi, lo, hi, centres, r2)
    return out


@njit(cache=True, nogil=True)
def clearances(p, lo, hi, centres, r2):  # pragma: no cover - compiled
    """(n,) exact distance of each point of (n, d) to the nearest obstacle."""
    n = p.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = clearance(p[i], lo, hi, centres, r2)
    return out
