"""Exact collision checking of points and straight segments against axis-aligned boxes and balls.

Works in any dimension: a 2D rectangle is a box, a circle is a ball. Segment tests are exact, not
point-sampled: the slab method for boxes and the entry root of the ray-sphere quadratic for balls,
vectorised over all obstacles (and over many segments at once) with numpy. Obstacles are closed sets:
touching counts.

One-segment queries are the planners' hot path. A numpy call costs about a microsecond whatever the
array size, and the vectorised one-segment test needs ~20 of them (about 25 us), while a plain float
loop costs about 0.3 us per obstacle: so for 2D and 3D worlds of at most ``SCALAR_MAX_OBSTACLES``
obstacles the one-segment and one-point queries run the same formulas as an unrolled float loop
(about 4 us on the report's scene). Larger 2D/3D worlds first keep, in one vectorised comparison,
the obstacles whose bounding box overlaps the segment's, then run the loop on those (about 14 us on
the 75 obstacles of cluttered_2d, against 31 us vectorised). Batches and other dimensions take the
numpy path; tests check that every path agrees. A batch that only asks yes or no (``segments_free``)
skips the first-hit fraction in 2D and 3D: separating axes for the boxes and the closest point for the
balls, on (obstacles, segments) arrays (numpy runs the long axis inside and reduces over the short one
cheaply), about 7x cheaper per segment (0.16 us against 1.1 us for each further segment on seed_2d's 13
obstacles; 54 us against 153 us for 100 segments).
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CollisionChecker", "ObstacleChecker"]

# Replaces zero direction components in the slab test: keeps (lo - a) / d finite and sign-safe.
_TINY = 1e-200
# Inverse of a zero direction component in the fused single-segment slab test (patched after).
_HUGE = 1e200
# A ball entry root up to this is a touch at the segment's end (the root's rounding can exceed 1).
_T_END = 1.0 + 1e-12
#: Up to this many obstacles, one-segment/one-point queries in 2D/3D use the float-loop path.
SCALAR_MAX_OBSTACLES = 48
#: ... and batches of at most this many segments run that loop once per segment (cheaper than numpy).
SMALL_BATCH = 8


@runtime_checkable
class CollisionChecker(Protocol):
    """What a planner needs from a world: validity of points and of straight segments.

    ``first_hit`` returns, per segment a->b, the fraction t in [0, 1] of the way to b at which the
    segment first touches an obstacle, or ``inf`` when the whole segment is free.
    """

    dim: int

    def points_free(self, points: NDArray[np.float64]) -> NDArray[np.bool_]: ...

    def segments_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]: ...

    def point_free(self, p: NDArray[np.float64]) -> bool: ...

    def segment_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> float: ...

    def segment_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool: ...

    def segments_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]: ...


class ObstacleChecker:
    """Closed axis-aligned boxes and balls inside an axis-aligned bounding region.

    Args:
        bounds: (d, 2) lower and upper limit per axis; points outside are not free.
        box_lo, box_hi: (m, d) min and max corners of the boxes (already inflated).
        ball_centers: (k, d) centres; ball_radii: (k,) radii (already inflated).
    """

    def __init__(
        self,
        bounds: ArrayLike,
        box_lo: ArrayLike | None = None,
        box_hi: ArrayLike | None = None,
        ball_centers: ArrayLike | None = None,
        ball_radii: ArrayLike | None = None,
    ) -> None:
        self.bounds = np.asarray(bounds, dtype=float).reshape(-1, 2)  # (d, 2)
        self.dim = int(self.bounds.shape[0])
        d = self.dim
        self.box_lo = np.asarray(box_lo if box_lo is not None else np.empty((0, d)), float).reshape(-1, d)
        self.box_hi = np.asarray(box_hi if box_hi is not None else np.empty((0, d)), float).reshape(-1, d)
        self.ball_centers = np.asarray(
            ball_centers if ball_centers is not None else np.empty((0, d)), float
        ).reshape(-1, d)
        self.ball_radii = np.asarray(ball_radii if ball_radii is not None else np.empty(0), float).reshape(-1)
        if self.box_lo.shape != self.box_hi.shape:
            raise ValueError(f"box_lo {self.box_lo.shape} and box_hi {self.box_hi.shape} differ in shape")
        if self.ball_centers.shape[0] != self.ball_radii.shape[0]:
            raise ValueError("ball_centers and ball_radii differ in length")
        self._r2 = self.ball_radii**2
        self._has_boxes = self.box_lo.shape[0] > 0
        self._has_balls = self.ball_centers.shape[0] > 0
        self._m = self.box_lo.shape[0]
        m = self._m
        # (2m, d+1) box planes for the fused slab test: rows lo then hi, last column the [0, 1] slab
        self._planes = np.zeros((2 * m, d + 1))
        self._planes[:m, :d] = self.box_lo
        self._planes[m:, :d] = self.box_hi
        self._planes[m:, d] = 1.0
        self._box_rows = [tuple(r) for r in np.hstack([self.box_lo, self.box_hi]).tolist()]
        self._ball_rows = [tuple(r) for r in np.hstack([self.ball_centers, self._r2[:, None]]).tolist()]
        # per-axis (m, 1) columns for the batched point and yes/no segment tests
        self._box_lo_t = [self.box_lo[:, k:k + 1] for k in range(d)]
        self._box_hi_t = [self.box_hi[:, k:k + 1] for k in range(d)]
        self._ball_c_t = [self.ball_centers[:, k:k + 1] for k in range(d)]
        self._ball_r2_t = self._r2[:, None]
        self._cross_pairs = [(0, 1)] if d == 2 else [(0, 1), (0, 2), (1, 2)]
        self._loop_free = None  # the float-loop first hit, when this world uses it
        self._lo_b = self.bounds[:, 0].tolist()
        self._hi_b = self.bounds[:, 1].tolist()
        if d in (2, 3) and m + self.ball_centers.shape[0] <= SCALAR_MAX_OBSTACLES:
            # instance attributes shadow the numpy methods (see the module docstring)
            self.segment_first_hit = self._first_hit_2d if d == 2 else self._first_hit_3d  # type: ignore[method-assign]
            self._loop_free = self.segment_first_hit
            self.point_free = self._point_free_scalar  # type: ignore[method-assign]
            self.clearance = self._clearance_scalar  # type: ignore[method-assign]
        elif d in (2, 3):
            # many obstacles: a vectorised bounding-box filter, then the float loop on the candidates
            lo = np.vstack([self.box_lo, self.ball_centers - self.ball_radii[:, None]])  # (m + k, d)
            hi = np.vstack([self.box_hi, self.ball_centers + self.ball_radii[:, None]])
            self._aabb = np.vstack([lo.T, -hi.T])  # (2d, m + k): overlap iff aabb <= [seg_hi; -seg_lo]
            self._loop = self._first_hit_2d if d == 2 else self._first_hit_3d
            self.segment_first_hit = self._first_hit_filtered  # type: ignore[method-assign]
            self.point_free = self._point_free_filtered  # type: ignore[method-assign]

    # -- points -------------------------------------------------------------------------------
    def points_free(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) True where a point of (n, d) is inside the bounds and outside every obstacle."""
        p = np.asarray(points, dtype=float).reshape(-1, self.dim)
        pt = p.T  # (d, n): obstacles on rows, points on columns (see segments_free)
        free = (pt[0] >= self._lo_b[0]) & (pt[0] <= self._hi_b[0])
        for k in range(1, self.dim):
            free &= (pt[k] >= self._lo_b[k]) & (pt[k] <= self._hi_b[k])
        if self._has_boxes:
            inside = (pt[0] >= self._box_lo_t[0]) & (pt[0] <= self._box_hi_t[0])  # (m, n)
            for k in range(1, self.dim):
                inside &= (pt[k] >= self._box_lo_t[k]) & (pt[k] <= self._box_hi_t[k])
            free &= ~inside.any(axis=0)
        if self._has_balls:
            d2 = sum((self._ball_c_t[k] - pt[k]) ** 2 for k in range(self.dim))  # (k, n)
            free &= ~(d2 <= self._ball_r2_t).any(axis=0)
        return free

    def point_free(self, p: NDArray[np.float64]) -> bool:
        """True when one point (d,) is inside the bounds and outside every obstacle."""
        p = np.asarray(p, dtype=float)
        if np.any(p < self.bounds[:, 0]) or np.any(p > self.bounds[:, 1]):
            return False
        if self._has_boxes and np.any(np.all((p >= self.box_lo) & (p <= self.box_hi), axis=1)):
            return False
        return not (self._has_balls and np.any(((p - self.ball_centers) ** 2).sum(axis=1) <= self._r2))

    def clearances(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n,) exact Euclidean distance from each point of (n, d) to the nearest obstacle.

        0 for a point inside an obstacle; ``inf`` when there are no obstacles. Bounds are not
        obstacles here (planners never leave them). A segment from p shorter than clearance(p) is free.
        """
        p = np.asarray(points, dtype=float).reshape(-1, self.dim)
        out = np.full(p.shape[0], np.inf)
        if self._has_boxes:
            gap = np.maximum(np.maximum(self.box_lo - p[:, None, :], p[:, None, :] - self.box_hi), 0.0)
            out = np.minimum(out, np.sqrt((gap * gap).sum(axis=2)).min(axis=1))
        if self._has_balls:
            dc = np.sqrt(((p[:, None, :] - self.ball_centers) ** 2).sum(axis=2)) - self.ball_radii
            out = np.minimum(out, np.maximum(dc, 0.0).min(axis=1))
        return out

    def clearance(self, p: NDArray[np.float64]) -> float:
        """Exact distance from one point (d,) to the nearest obstacle (0 inside; ``inf`` if none)."""
        return float(self.clearances(p[None])[0])

    def _clearance_scalar(self, p: NDArray[np.float64]) -> float:
        """Float-loop twin of :meth:`clearance`."""
        q = p.tolist()
        d = len(q)
        best2 = math.inf
        for row in self._box_rows:
            g2 = 0.0
            for i in range(d):
                v = q[i]
                lo, hi = row[i], row[d + i]
                if v < lo:
                    g2 += (lo - v) * (lo - v)
                elif v > hi:
                    g2 += (v - hi) * (v - hi)
            best2 = min(best2, g2)
        best = math.sqrt(best2)
        for row in self._ball_rows:  # squares as products: Python's x ** 2 (C pow) can differ from x * x by an ulp
            s = 0.0
            for i in range(d):
                f = q[i] - row[i]
                s += f * f
            dc = math.sqrt(s) - math.sqrt(row[d])
            if dc < best:
                best = max(dc, 0.0)
        return best

    # -- segments -----------------------------------------------------------------------------
    def segment_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        """Fraction t in [0, 1] along a->b where it first touches an obstacle; ``inf`` if free.

        The hot path of every planner, so it is written for few numpy calls: the slab test runs on a
        (2m, d+1) array of box planes whose extra column is a fake slab [0, 1], which folds the clamp of
        the segment parameter to [0, 1] into the same min/max reductions.
        """
        av = a.tolist()
        dv = [bi - ai for ai, bi in zip(av, b.tolist(), strict=True)]
        best = math.inf
        if self._has_boxes:
            inv = [1.0 / x if x != 0.0 else _HUGE for x in dv]
            inv.append(1.0)
            off = [ai * ii for ai, ii in zip(av, inv, strict=False)]
            off.append(0.0)
            t = self._planes * inv - off  # (2m, d+1): plane crossings, plus the [0, 1] column
            m = self._m
            for i, x in enumerate(dv):
                if x == 0.0:  # parallel to axis i: inside the slab for all t, or never
                    inside = (self.box_lo[:, i] <= av[i]) & (av[i] <= self.box_hi[:, i])
                    t[:m, i] = np.where(inside, -np.inf, np.inf)
                    t[m:, i] = np.inf
            entry = np.minimum(t[:m], t[m:]).max(axis=1)  # (m,) >= 0
            leave = np.maximum(t[:m], t[m:]).min(axis=1)  # (m,) <= 1
            hit = entry <= leave
            if hit.any():
                best = float(entry[hit].min())
                if best == 0.0:
                    return 0.0
        if self._has_balls:
            f = a - self.ball_centers  # (k, d)
            bq = f @ np.array(dv)  # (k,)
            c = (f * f).sum(axis=1) - self._r2  # (k,) > 0 outside
            dd2 = sum(x * x for x in dv)
            disc = bq * bq - dd2 * c
            if disc.max() >= 0.0:
                if c.min() <= 0.0:
                    return 0.0
                ok = (disc >= 0.0) & (bq < 0.0)
                if dd2 > 0.0 and ok.any():
                    t_ball = (-bq[ok] - np.sqrt(disc[ok])) / dd2
                    t_min = float(t_ball.min())
                    if t_min <= _T_END:
                        best = min(best, t_min, 1.0)
        return best

    def _first_hit_2d(self, a: NDArray[np.float64], b: NDArray[np.float64],
                      boxes: list[tuple[float, ...]] | None = None,
                      balls: list[tuple[float, ...]] | None = None) -> float:
        """Float-loop twin of :meth:`segment_first_hit` for d = 2 (same formulas), over all obstacles or
        the given rows."""
        ax, ay = a.tolist()
        bx, by = b.tolist()
        dx, dy = bx - ax, by - ay
        zx, zy = dx == 0.0, dy == 0.0
        ix = 1.0 / dx if not zx else 0.0
        iy = 1.0 / dy if not zy else 0.0
        inf = math.inf
        best = inf
        for lx, ly, hx, hy in self._box_rows if boxes is None else boxes:
            if zx:  # parallel to x = const: inside that slab for every t, or never
                if ax < lx or ax > hx:
                    continue
                t1, t2 = -inf, inf
            else:
                t1, t2 = (lx - ax) * ix, (hx - ax) * ix
                if t1 > t2:
                    t1, t2 = t2, t1
            if zy:
                if ay < ly or ay > hy:
                    continue
                s1, s2 = -inf, inf
            else:
                s1, s2 = (ly - ay) * iy, (hy - ay) * iy
                if s1 > s2:
                    s1, s2 = s2, s1
            e = max(t1, s1, 0.0)
            if e <= min(t2, s2, 1.0) and e < best:
                best = e
        dd = dx * dx + dy * dy
        for cx, cy, r2 in self._ball_rows if balls is None else balls:
            fx, fy = ax - cx, ay - cy
            c = fx * fx + fy * fy - r2
            if c <= 0.0:
                return 0.0
            bq = fx * dx + fy * dy
            if bq >= 0.0 or dd == 0.0:
                continue
            disc = bq * bq - dd * c
            if disc >= 0.0:
                t = (-bq - math.sqrt(disc)) / dd
                if t <= _T_END and t < best:
                    best = min(t, 1.0)
        return best

    def _first_hit_3d(self, a: NDArray[np.float64], b: NDArray[np.float64],
                      boxes: list[tuple[float, ...]] | None = None,
                      balls: list[tuple[float, ...]] | None = None) -> float:
        """Float-loop twin of :meth:`segment_first_hit` for d = 3 (same formulas), over all obstacles or
        the given rows."""
        ax, ay, az = a.tolist()
        bx, by, bz = b.tolist()
        dx, dy, dz = bx - ax, by - ay, bz - az
        zx, zy, zz = dx == 0.0, dy == 0.0, dz == 0.0
        ix = 1.0 / dx if not zx else 0.0
        iy = 1.0 / dy if not zy else 0.0
        iz = 1.0 / dz if not zz else 0.0
        inf = math.inf
        best = inf
        for lx, ly, lz, hx, hy, hz in self._box_rows if boxes is None else boxes:
            if zx:
                if ax < lx or ax > hx:
                    continue
                t1, t2 = -inf, inf
            else:
                t1, t2 = (lx - ax) * ix, (hx - ax) * ix
                if t1 > t2:
                    t1, t2 = t2, t1
            if zy:
                if ay < ly or ay > hy:
                    continue
                s1, s2 = -inf, inf
            else:
                s1, s2 = (ly - ay) * iy, (hy - ay) * iy
                if s1 > s2:
                    s1, s2 = s2, s1
            if zz:
                if az < lz or az > hz:
                    continue
                u1, u2 = -inf, inf
            else:
                u1, u2 = (lz - az) * iz, (hz - az) * iz
                if u1 > u2:
                    u1, u2 = u2, u1
            e = max(t1, s1, u1, 0.0)
            if e <= min(t2, s2, u2, 1.0) and e < best:
                best = e
        dd = dx * dx + dy * dy + dz * dz
        for cx, cy, cz, r2 in self._ball_rows if balls is None else balls:
            fx, fy, fz = ax - cx, ay - cy, az - cz
            c = fx * fx + fy * fy + fz * fz - r2
            if c <= 0.0:
                return 0.0
            bq = fx * dx + fy * dy + fz * dz
            if bq >= 0.0 or dd == 0.0:
                continue
            disc = bq * bq - dd * c
            if disc >= 0.0:
                t = (-bq - math.sqrt(disc)) / dd
                if t <= _T_END and t < best:
                    best = min(t, 1.0)
        return best

    def _first_hit_filtered(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        """:meth:`segment_first_hit` for large 2D/3D worlds: only obstacles whose bounding box overlaps
        the segment's are tested, by the float loop."""
        av, bv = a.tolist(), b.tolist()
        bound = [max(u, v) for u, v in zip(av, bv, strict=True)] + [-min(u, v) for u, v in zip(av, bv, strict=True)]
        idx = np.flatnonzero((self._aabb <= np.array(bound)[:, None]).all(axis=0)).tolist()
        if not idx:
            return math.inf
        m = self._m
        return self._loop(a, b, [self._box_rows[i] for i in idx if i < m],
                          [self._ball_rows[i - m] for i in idx if i >= m])

    def _point_free_filtered(self, p: NDArray[np.float64]) -> bool:
        """:meth:`point_free` for large 2D/3D worlds: the bounding-box filter, then the float loop."""
        q = p.tolist()
        for v, lo, hi in zip(q, self._lo_b, self._hi_b, strict=True):
            if v < lo or v > hi:
                return False
        idx = np.flatnonzero((self._aabb <= np.array(q + [-v for v in q])[:, None]).all(axis=0)).tolist()
        if not idx:
            return True
        m = self._m
        return self._point_free_scalar(p, [self._box_rows[i] for i in idx if i < m],
                                       [self._ball_rows[i - m] for i in idx if i >= m])

    def _point_free_scalar(self, p: NDArray[np.float64], boxes: list[tuple[float, ...]] | None = None,
                           balls: list[tuple[float, ...]] | None = None) -> bool:
        """Float-loop twin of :meth:`point_free` (over all obstacles or the given rows)."""
        q = p.tolist()
        for v, lo, hi in zip(q, self._lo_b, self._hi_b, strict=True):
            if v < lo or v > hi:
                return False
        d = len(q)
        for row in self._box_rows if boxes is None else boxes:
            if all(row[i] <= q[i] <= row[d + i] for i in range(d)):
                return False
        for row in self._ball_rows if balls is None else balls:
            if sum((q[i] - row[i]) * (q[i] - row[i]) for i in range(d)) <= row[d]:  # products, as the kernels
                return False
        return True

    def segment_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
        """True when the closed segment a->b touches no obstacle."""
        return self.segment_first_hit(a, b) > 1.0

    def segments_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n,) first-hit fraction of each segment a[i]->b[i] (a, b: (n, d)); ``inf`` where free."""
        a = np.asarray(a, dtype=float).reshape(-1, self.dim)
        b = np.asarray(b, dtype=float).reshape(-1, self.dim)
        out = np.full(a.shape[0], np.inf)
        d = b - a  # (n, d)
        if self._has_boxes:
            zero = np.abs(d) < _TINY  # (n, d): parallel to that axis
            dd = np.where(zero, 1.0, d)[:, None, :]
            t1 = (self.box_lo - a[:, None, :]) / dd  # (n, m, d)
            t2 = (self.box_hi - a[:, None, :]) / dd
            if zero.any():  # inside the slab for every t, or never
                z = np.broadcast_to(zero[:, None, :], t1.shape)
                inside = (self.box_lo <= a[:, None, :]) & (a[:, None, :] <= self.box_hi)
                t1 = np.where(z, np.where(inside, -np.inf, np.inf), t1)
                t2 = np.where(z, np.inf, t2)
            tmin = np.minimum(t1, t2).max(axis=2)  # (n, m)
            tmax = np.maximum(t1, t2).min(axis=2)
            hit = (tmin <= tmax) & (tmax >= 0.0) & (tmin <= 1.0)
            t_box = np.where(hit, np.maximum(tmin, 0.0), np.inf).min(axis=1)
            out = np.minimum(out, t_box)
        if self._has_balls:
            f = a[:, None, :] - self.ball_centers  # (n, k, d)
            c = np.einsum("nkd,nkd->nk", f, f) - self._r2
            dd2 = np.einsum("nd,nd->n", d, d)[:, None]  # (n, 1)
            bq = np.einsum("nkd,nd->nk", f, d)
            disc = bq * bq - dd2 * c
            ok = (disc >= 0.0) & (bq < 0.0) & (dd2 > 0.0)
            with np.errstate(invalid="ignore", divide="ignore"):
                t = (-bq - np.sqrt(np.where(ok, disc, 0.0))) / np.where(dd2 > 0.0, dd2, 1.0)
            t = np.where(ok & (t <= _T_END), np.minimum(t, 1.0), np.inf)
            t = np.where(c <= 0.0, 0.0, t)
            out = np.minimum(out, t.min(axis=1))
        return out

    def segments_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) True where segment a[i]->b[i] touches no obstacle.

        2D and 3D answer the yes/no question directly, without the first-hit fraction: separating axes
        for the boxes (the coordinate axes, then the segment's direction crossed with each axis, all on
        the boxes' exact corners) and the closest point for the balls. That is 3-7x cheaper per
        segment than :meth:`segments_first_hit`; other dimensions use that.
        """
        if self.dim not in (2, 3):
            return self.segments_first_hit(a, b) > 1.0
        a = np.asarray(a, dtype=float).reshape(-1, self.dim)
        b = np.asarray(b, dtype=float).reshape(-1, self.dim)
        n = a.shape[0]
        if n <= SMALL_BATCH and self._loop_free is not None:  # a few segments: the float loop is cheaper
            one = self._loop_free
            return np.array([one(a[i], b[i]) > 1.0 for i in range(n)], dtype=bool)
        hit = np.zeros(n, dtype=bool)
        if n == 0:
            return ~hit
        dim = self.dim
        # obstacles on rows, segments on columns: numpy runs the (obstacles, n) arrays along the long axis
        # and reduces over the obstacles cheaply ((segments, obstacles) arrays took 1.7x as long)
        at, bt = a.T, b.T  # (d, n)
        dt = bt - at
        if self._has_boxes:
            lo_end, hi_end = np.minimum(at, bt), np.maximum(at, bt)
            lo, hi = self._box_lo_t, self._box_hi_t  # (m, 1) per axis
            touch = (hi_end[0] >= lo[0]) & (lo_end[0] <= hi[0])  # (m, n): the coordinate axes
            for k in range(1, dim):
                touch &= (hi_end[k] >= lo[k]) & (lo_end[k] <= hi[k])
            for i, j in self._cross_pairs:
                # f(p) = d_i (p_j - a_j) - d_j (p_i - a_i) vanishes on the segment's line; the box touches
                # the line iff f's range over the box's corners contains 0 (f is linear: ends at corners)
                di, dj = dt[i], dt[j]
                u_lo, u_hi = di * (lo[j] - at[j]), di * (hi[j] - at[j])
                v_lo, v_hi = dj * (lo[i] - at[i]), dj * (hi[i] - at[i])
                touch &= ((np.minimum(u_lo, u_hi) - np.maximum(v_lo, v_hi) <= 0.0)
                          & (np.maximum(u_lo, u_hi) - np.minimum(v_lo, v_hi) >= 0.0))
            hit |= touch.any(axis=0)
        if self._has_balls:
            f = [self._ball_c_t[k] - at[k] for k in range(dim)]  # (k, n): a -> centre
            dd = sum(dt[k] * dt[k] for k in range(dim))  # (n,)
            proj = sum(f[k] * dt[k] for k in range(dim))
            t = np.minimum(np.maximum(proj / np.where(dd > 0.0, dd, 1.0), 0.0), 1.0)  # the closest point's
            e2 = sum((f[k] - t * dt[k]) ** 2 for k in range(dim))
            hit |= (e2 <= self._ball_r2_t).any(axis=0)
        return ~hit
