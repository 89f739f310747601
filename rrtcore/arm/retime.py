"""Time parameterisation of a joint-space polyline: LSPB (linear segments, parabolic blends) and TOPPRA.

Input is the planner's polyline ``waypoints`` (n, 6) [rad], n >= 2, with joint limits ``velocity`` (6,) [rad/s]
and ``acceleration`` (6,) [rad/s^2]. Both methods start and end exactly at the first and last waypoint at rest
and return a :class:`~rrtcore.arm.trajectory.JointTrajectory` sampled every <= ``dt``; every result is checked
against the limits sample by sample and by finite differences of ``q`` before it is returned.

**Geometry: the blends cut corners.** A 6-joint arm cannot turn a polyline corner at speed, so both methods
round each interior via with a parabolic blend: the path is the polyline except within the blends, where it
passes the via at a distance. ``JointTrajectory.path_deviation`` [rad] is the largest joint-space (Euclidean)
distance of the traced path from the polyline; when it is > 0 the caller must re-check the swept path for
collision (the polyline was checked, the blends were not). ``max_deviation=d`` [rad] bounds every blend's
distance from the polyline by ``d``; ``stop_at_vias=True`` (the same as ``max_deviation=0``) stops at every
via and traces the polyline exactly: the safe fallback when a blend collides.

**LSPB** (the course report's method): each segment is a straight line in joint space, all joints synchronised;
a segment's duration is set by its slowest joint at the velocity limit, a blend's by the joint with the largest
velocity change at its acceleration limit; segments too short to hold their two half blends are slowed until
they do. Velocities are interpolated linearly within a blend, so the limits hold everywhere by construction.
A blend passes its via at ``|v_out - v_in| * t_blend / 8`` and its size grows with the square of the segment
speeds, so under ``max_deviation`` LSPB slows the two whole segments around a corner that is too wide.

**TOPPRA** (time-optimal path parameterisation by reachability analysis, the ``toppra`` package) retimes the
*same geometric path* as LSPB with the same options: the polyline with LSPB's blends, a C1 curve made of lines
and parabolas, parametrised by joint-space arc length on the lines (and a closed-form stand-in for it within
the blends, ``|q'(s)| = 1`` at every junction). A blend that reverses the motion (``|q'|`` would vanish) becomes
a stop. We do not fit a cubic spline through the waypoints: through sharp corners it overshoots and leaves the
polyline by an amount nobody controls, and a spline on a densified polyline has curvature ~ angle / spacing at
each corner, which forces a near stop there anyway. Constraints use ``DiscretizationType.Interpolation`` and
the output ``ParametrizeConstAccel`` (the spline parametriser overshoots the acceleration limit); the grid has
>= 64 intervals per blend and is graded towards the blends, and the samples are checked (<= 1 % over a limit).

LSPB's timing is one feasible timing of that path, so TOPPRA is never slower (up to its grid discretisation,
~1e-4 relative). How much faster depends on how far LSPB is from saturating a limit: on long segments LSPB
cruises at a velocity limit and turns at an acceleration limit, and TOPPRA gains almost nothing; it gains where
LSPB slows a whole segment, i.e. short segments and, above all, a ``max_deviation`` tighter than LSPB's natural
blends (TOPPRA then slows only near the corner). ``python -m rrtcore.arm.bench_retime`` measures both.

Consecutive waypoints closer than 1e-4 rad are rejected as repeated: such a segment makes a near-kink of the
blend geometry that TOPPRA reports as uncontrollable.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..kernels.backend import default_backend
from .blend_kernel import blend_peaks_kernel
from .constants import ARM_ACCEL_LIMITS, ARM_DOF, ARM_VELOCITY_LIMITS
from .errors import ArmPlanningError
from .trajectory import JointState, JointTrajectory, sample_times

__all__ = ["RETIME_METHODS", "RetimeMethod", "lspb", "polyline_deviation", "retime", "toppra_retime",
           "warm_up_kernels"]

RetimeMethod = Literal["toppra", "lspb"]
RETIME_METHODS: tuple[str, ...] = ("toppra", "lspb")
"""Valid ``method`` names of :func:`retime`."""

_REPEAT_TOL = 1e-4  # [rad] consecutive waypoints closer than this are "repeated" (TOPPRA cannot turn there)
_TOPPRA_TOL = 0.01  # TOPPRA samples may exceed a limit by this fraction
_LSPB_TOL = 1e-6  # LSPB is exact up to rounding
_END_TOL = 1e-7  # [rad], [rad/s] endpoint position / velocity errors up to this are snapped to exact
_BLEND_SAMPLES = 65  # points per blend when measuring its deviation
_MIN_BLEND_GRID = 64  # TOPPRA grid intervals per blend, at least
_MIN_LINE_GRID = 4  # ... per line
_SINGULAR = 1e-3  # a blend where |q'(s)| drops below this (1 on the lines) becomes a stop
_SIGMA = np.linspace(-0.5, 0.5, _BLEND_SAMPLES)  # blend time / blend duration


# ------------------------------------------------------------------------------------------------ validation
def _check_inputs(waypoints: ArrayLike, velocity: ArrayLike, acceleration: ArrayLike,
                  dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Validated copies: waypoints (n, 6) [rad], vmax (6,) [rad/s], amax (6,) [rad/s^2]."""
    pts = np.array(waypoints, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != ARM_DOF:
        raise ArmPlanningError(f"waypoints must have shape (n, {ARM_DOF}), got {pts.shape}")
    if pts.shape[0] < 2:
        raise ArmPlanningError(f"retiming needs at least 2 waypoints (start and goal), got {pts.shape[0]}")
    bad = np.flatnonzero(~np.all(np.isfinite(pts), axis=1))
    if bad.size:
        raise ArmPlanningError(f"waypoints[{bad[0]}] is not finite: {pts[bad[0]].tolist()}")
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)  # (n-1,) [rad]
    rep = np.flatnonzero(steps < _REPEAT_TOL)
    if rep.size:
        i = int(rep[0])
        raise ArmPlanningError(f"waypoints {i} and {i + 1} coincide (|dq| = {steps[i]:.3g} rad < {_REPEAT_TOL:g} rad);"
                               " drop repeated waypoints before retiming")
    limits = []
    for name, unit, values in (("velocity", "rad/s", velocity), ("acceleration", "rad/s^2", acceleration)):
        arr = np.array(values, dtype=np.float64)
        if arr.shape != (ARM_DOF,):
            raise ArmPlanningError(f"{name} limits must have shape ({ARM_DOF},), got {arr.shape}")
        for j, value in enumerate(arr):
            if not (math.isfinite(value) and value > 0):
                raise ArmPlanningError(
                    f"{name} limit of joint {j + 1} must be finite and > 0 {unit}, got {float(value)}")
        limits.append(arr)
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (math.isfinite(dt) and dt > 0):
        raise ArmPlanningError(f"dt must be a finite positive time in s, got {dt!r}")
    return pts, limits[0], limits[1]


def _check_cap(stop_at_vias: bool, max_deviation: float | None) -> float | None:
    """The effective deviation cap [rad]: None (LSPB's natural blends), 0 (stop at every via) or > 0."""
    if max_deviation is not None and (isinstance(max_deviation, bool) or not isinstance(
            max_deviation, (int, float, np.floating)) or not (math.isfinite(max_deviation) and max_deviation >= 0)):
        raise ArmPlanningError(f"max_deviation must be a finite distance >= 0 rad or None, got {max_deviation!r}")
    if stop_at_vias:
        if max_deviation not in (None, 0):
            raise ArmPlanningError(f"stop_at_vias=True contradicts max_deviation={max_deviation!r} (it means 0)")
        return 0.0
    return None if max_deviation is None else float(max_deviation)


# ---------------------------------------------------------------------------------- lines with parabolic blends
@dataclass(frozen=True)
class _Blended:
    """Piecewise-linear motion through ``points`` at knot times ``tau``, with a parabolic blend at each via.

    ``tau`` (n,) [s] knot times; ``points`` (n, 6) [rad]; ``vel`` (n+1, 6) [rad/s]: ``vel[k + 1]`` is the
    velocity on the line from via k to via k+1, ``vel[0]``/``vel[n]`` those before the first/after the last via;
    ``tb`` (n,) [s] blend durations: blend i spans ``tau[i] -+ tb[i] / 2`` and changes the velocity linearly from
    ``vel[i]`` to ``vel[i + 1]``. As an LSPB plan ``vel[0] = vel[n] = 0``; as the curve of a TOPPRA path piece the
    end blends are dropped (``tb[0] = tb[-1] = 0``) and :class:`_PathPiece` maps its path parameter to ``tau``.
    """

    tau: NDArray[np.float64]
    points: NDArray[np.float64]
    vel: NDArray[np.float64]
    tb: NDArray[np.float64]

    def evaluate(self, x: NDArray[np.float64]) -> JointState:
        """q, q', q'' (k, 6) at parameters ``x`` (k,) [s]; at a blend's ends q'' is the blend's (conservative)."""
        n = self.tau.shape[0]
        seg = np.searchsorted(self.tau, x, side="right") - 1  # (k,) in [-1, n-1]: on the line after via seg
        anchor = np.clip(seg, 0, n - 1)
        q = self.points[anchor] + self.vel[seg + 1] * (x - self.tau[anchor])[:, None]
        qd = self.vel[seg + 1].copy()
        qdd = np.zeros_like(q)
        slack = 1e-12 * max(1.0, float(np.max(np.abs(self.tau))))  # [s] blend ends count as inside
        for via in (anchor, np.minimum(seg + 1, n - 1)):
            half = 0.5 * self.tb[via]
            inside = (np.abs(x - self.tau[via]) <= half + slack) & (half > 0)
            if not inside.any():
                continue
            i, xi = via[inside], x[inside]
            tb = self.tb[i, None]
            dv = self.vel[i + 1] - self.vel[i]  # (k', 6)
            r = (xi - self.tau[i])[:, None] + 0.5 * tb  # (k', 1) time into the blend
            q[inside] = self.points[i] + self.vel[i] * (xi - self.tau[i])[:, None] + dv * r * r / (2 * tb)
            qd[inside] = self.vel[i] + dv * r / tb
            qdd[inside] = dv / tb
        return JointState(q, qd, qdd)

    def blend_points(self, i: NDArray[np.intp], sigma: NDArray[np.float64]) -> NDArray[np.float64]:
        """(m, k, 6) [rad] points of the blends at vias ``i`` (m,), at ``sigma`` (m, k) or (k,) in [-1/2, 1/2]
        (time from the via / blend duration)."""
        sig = np.broadcast_to(sigma, (i.shape[0], np.shape(sigma)[-1]))[..., None]  # (m, k, 1)
        v_in, dv = self.vel[i][:, None, :], (self.vel[i + 1] - self.vel[i])[:, None, :]  # (m, 1, 6)
        return self.points[i][:, None, :] + self.tb[i][:, None, None] * (v_in * sig + dv * 0.5 * (sig + 0.5) ** 2)

    def blend_peaks(self) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
        """Interior vias with a blend (m,), points along each blend (m, k, 6) [rad] including its farthest from
        the via's two segments, and that distance (m,) [rad].

        Distance to the nearer segment peaks where the distances to both are equal (a kink), so samples alone
        are off by a few %: the peak is refined by golden-section search between the samples around the best one.
        """
        i = np.arange(1, self.tau.shape[0] - 1)
        i = i[self.tb[i] > 0]
        if i.size == 0:
            return i, np.empty((0, _SIGMA.shape[0] + 1, ARM_DOF)), np.empty(0)
        if default_backend() == "compiled":  # rrtcore.arm.blend_kernel: the same search, compiled
            out_points, out_dev = np.empty((i.shape[0], _SIGMA.shape[0] + 1, ARM_DOF)), np.empty(i.shape[0])
            blend_peaks_kernel(np.ascontiguousarray(self.points), np.ascontiguousarray(self.vel),
                               np.ascontiguousarray(self.tb), i.astype(np.int64), _SIGMA, out_points, out_dev)
            return i, out_points, out_dev
        return self.blend_peaks_reference(i)

    def blend_peaks_reference(self, i: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.float64],
                                                                  NDArray[np.float64]]:
        """:meth:`blend_peaks` in numpy for the vias i (m,) with a blend (the compiled kernel's reference)."""
        a, p, b = self.points[i - 1], self.points[i], self.points[i + 1]

        def dist(sigma: NDArray[np.float64]) -> NDArray[np.float64]:
            x = self.blend_points(i, sigma)
            return np.minimum(_segment_distance(x, a, p), _segment_distance(x, p, b))  # (m, k)

        coarse = dist(_SIGMA)  # (m, K)
        best = np.argmax(coarse, axis=1)
        lo = _SIGMA[np.maximum(best - 1, 0)]
        hi = _SIGMA[np.minimum(best + 1, _SIGMA.shape[0] - 1)]
        g = 0.5 * (math.sqrt(5.0) - 1.0)  # golden-section search, one new point per round
        c, d = hi - g * (hi - lo), lo + g * (hi - lo)
        fc, fd = dist(c[:, None])[:, 0], dist(d[:, None])[:, 0]
        for _ in range(30):
            right = fc < fd  # the peak is in [c, hi]
            lo, hi = np.where(right, c, lo), np.where(right, hi, d)
            new = np.where(right, lo + g * (hi - lo), hi - g * (hi - lo))
            fnew = dist(new[:, None])[:, 0]
            c, fc, d, fd = (np.where(right, d, new), np.where(right, fd, fnew),
                            np.where(right, new, c), np.where(right, fnew, fc))
        peak = 0.5 * (lo + hi)[:, None]
        sigma = np.concatenate([np.broadcast_to(_SIGMA, (i.shape[0], _SIGMA.shape[0])), peak], axis=1)
        return i, self.blend_points(i, sigma), np.maximum(coarse.max(axis=1), dist(peak)[:, 0])

    def via_deviations(self) -> NDArray[np.float64]:
        """(n,) [rad] how far each via's blend leaves the via's two segments (0 without a blend)."""
        out = np.zeros(self.tau.shape[0])
        i, _, dev = self.blend_peaks()
        out[i] = dev
        return out


def _fit_blends(points: NDArray[np.float64], floor: NDArray[np.float64], amax: NDArray[np.float64]) -> _Blended:
    """The LSPB plan through ``points`` (n, 6) from rest to rest, each segment lasting >= ``floor`` (n-1,) [s]."""
    n = points.shape[0]
    delta = np.diff(points, axis=0)  # (n-1, 6)
    seg_t = floor.copy()
    for _ in range(10_000):
        vel = np.zeros((n + 1, ARM_DOF))
        vel[1:n] = delta / seg_t[:, None]
        tb = np.max(np.abs(np.diff(vel, axis=0)) / amax, axis=1)  # (n,) slowest joint at its accel limit
        need = 0.5 * (tb[:-1] + tb[1:])  # (n-1,) the two half blends must fit in the segment
        short = seg_t < need * (1 - 1e-12)
        if not short.any():
            return _Blended(np.concatenate([[0.0], np.cumsum(seg_t)]), points, vel, tb)
        # lengthening by sqrt(need / T) is exact for an isolated segment (it gives the triangle profile)
        seg_t[short] *= np.maximum(np.sqrt(need[short] / seg_t[short]), 1 + 1e-9)
    raise ArmPlanningError(f"LSPB: blends do not fit in the segments after 10000 iterations ({n} waypoints)")


def _lspb_plans(points: NDArray[np.float64], vmax: NDArray[np.float64], amax: NDArray[np.float64],
                cap: float | None) -> list[_Blended]:
    """LSPB plans to run one after the other: one per segment when ``cap == 0``, else one whose blends leave the
    polyline by <= ``cap`` [rad] (None: unbounded), slowing the segments around a too-wide blend."""
    if cap == 0:
        return [_lspb_plans(points[i:i + 2], vmax, amax, None)[0] for i in range(points.shape[0] - 1)]
    floor = np.max(np.abs(np.diff(points, axis=0)) / vmax, axis=1)  # (n-1,) [s] slowest joint at vmax
    for _ in range(200):
        plan = _fit_blends(points, floor, amax)
        if cap is None:
            return [plan]
        dev = plan.via_deviations()  # (n,)
        over = dev > cap
        if not over.any():
            return [plan]
        # both neighbouring speeds times f scale a blend by f^2
        shrink = np.ones_like(dev)
        shrink[over] = np.sqrt(cap / dev[over]) * (1 - 1e-3)
        seg = np.minimum(shrink[:-1], shrink[1:])  # (n-1,)
        floor = np.where(seg < 1, np.diff(plan.tau) / seg, floor)
    raise ArmPlanningError(f"LSPB: could not bring the blends within max_deviation = {cap} rad after 200 rounds")


def warm_up_kernels() -> None:
    """Call the compiled blend-peak search once (numba compiles it on a machine's first run, then loads it)."""
    if default_backend() == "compiled":
        points = np.array([[0.0] * ARM_DOF, [1.0] * ARM_DOF, [1.0, 2.0, 1.0, 2.0, 1.0, 2.0]])
        _fit_blends(points, np.ones(2), np.ones(ARM_DOF)).blend_peaks()


# ------------------------------------------------------------------------------------------ deviation measure
def _segment_distance(x: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distances [rad] from points ``x`` (..., k, 6) to segments ``a -> b`` (..., 6): (..., k), broadcast."""
    ab = b - a
    w = np.sum(ab * ab, axis=-1, keepdims=True)  # (..., 1)
    lam = np.sum((x - a[..., None, :]) * ab[..., None, :], axis=-1) / np.where(w > 0, w, 1.0)
    foot = a[..., None, :] + np.clip(lam, 0.0, 1.0)[..., None] * ab[..., None, :]
    return np.linalg.norm(x - foot, axis=-1)


def polyline_deviation(points: ArrayLike, waypoints: ArrayLike) -> float:
    """Largest Euclidean joint-space distance [rad] from ``points`` (k, 6) to the polyline ``waypoints`` (n, 6)."""
    x = np.asarray(points, dtype=np.float64).reshape(-1, ARM_DOF)
    w = np.asarray(waypoints, dtype=np.float64).reshape(-1, ARM_DOF)
    if x.shape[0] == 0:
        return 0.0
    if w.shape[0] == 1:
        return float(np.max(np.linalg.norm(x - w[0], axis=1)))
    return float(np.max(np.min(_segment_distance(x[None], w[:-1], w[1:]), axis=0)))


def _plans_deviation(plans: Sequence[_Blended], points: NDArray[np.float64]) -> float:
    """[rad] how far the interior blends of ``plans`` leave the whole polyline ``points``."""
    blends = [plan.blend_peaks()[1].reshape(-1, ARM_DOF) for plan in plans]
    return polyline_deviation(np.vstack(blends), points)


# ------------------------------------------------------------------------------------------------ profiles
class _Profile(Protocol):
    @property
    def duration(self) -> float: ...

    def state(self, t: NDArray[np.float64]) -> JointState: ...


@dataclass(frozen=True)
class _LSPBProfile:
    """An LSPB plan in time: t = 0 is the start of the first blend."""

    plan: _Blended

    @property
    def duration(self) -> float:
        return float(self.plan.tau[-1] - self.plan.tau[0] + 0.5 * (self.plan.tb[0] + self.plan.tb[-1]))

    def state(self, t: NDArray[np.float64]) -> JointState:
        return self.plan.evaluate(t + self.plan.tau[0] - 0.5 * self.plan.tb[0])


class _ToppraProfile:
    """TOPPRA's solution on one path piece, timed under constant path acceleration between grid points.

    The same law as ``toppra.ParametrizeConstAccel`` (whose duration it checks against), evaluated vectorised:
    grid ``ss`` (N+1,) [rad of path parameter], path speeds ``sd`` (N+1,) [rad/s]; per interval the path
    acceleration is ``u = (sd1^2 - sd0^2) / (2 ds)`` [rad/s^2].
    """

    def __init__(self, path: _PathPiece, ss: NDArray[np.float64], sd: NDArray[np.float64]) -> None:
        self.path = path
        self.ss, self.sd = ss, np.maximum(sd, 0.0)
        ds = np.diff(ss)
        self.u = (self.sd[1:] ** 2 - self.sd[:-1] ** 2) / (2 * ds)  # (N,) path acceleration per interval
        self.ts = np.concatenate([[0.0], np.cumsum(2 * ds / (self.sd[:-1] + self.sd[1:]))])  # (N+1,) [s]

    @property
    def duration(self) -> float:
        return float(self.ts[-1])

    def state(self, t: NDArray[np.float64]) -> JointState:
        i = np.clip(np.searchsorted(self.ts, t, side="right") - 1, 0, self.u.shape[0] - 1)
        h = t - self.ts[i]
        u = self.u[i]
        sdot = np.maximum(self.sd[i] + u * h, 0.0)
        s = np.minimum(self.ss[i] + self.sd[i] * h + 0.5 * u * h * h, self.ss[-1])
        q, dq, ddq = self.path.evaluate(s)
        return JointState(q, dq * sdot[:, None], ddq * (sdot * sdot)[:, None] + dq * u[:, None])


def _sample(pieces: Sequence[_Profile], dt: float) -> tuple[NDArray[np.float64], JointState]:
    """Sample consecutive pieces every <= dt: times (m,) [s] and states (m, 6)."""
    ends = np.cumsum([p.duration for p in pieces])  # (pieces,) [s]
    t = sample_times(float(ends[-1]), dt)
    which = np.minimum(np.searchsorted(ends, t, side="left"), len(pieces) - 1)
    starts = np.concatenate([[0.0], ends[:-1]])
    q, qd, qdd = (np.empty((t.shape[0], ARM_DOF)) for _ in range(3))
    for k, piece in enumerate(pieces):
        sel = which == k
        if sel.any():
            q[sel], qd[sel], qdd[sel] = piece.state(np.clip(t[sel] - starts[k], 0.0, piece.duration))
    return t, JointState(q, qd, qdd)


def _verified(t: NDArray[np.float64], s: JointState, points: NDArray[np.float64], vmax: NDArray[np.float64],
              amax: NDArray[np.float64], tol: float, method: str, deviation: float) -> JointTrajectory:
    """The checked trajectory: exact ends at rest, limits within ``tol`` on samples and finite differences."""
    q, qd, qdd = s.q, s.qd, s.qdd
    for name, got, want in (("start", q[0], points[0]), ("goal", q[-1], points[-1]),
                            ("start velocity", qd[0], 0.0), ("goal velocity", qd[-1], 0.0)):
        err = float(np.max(np.abs(got - want)))
        if err > _END_TOL:
            raise ArmPlanningError(f"{method}: the {name} is off by {err:.3g} (> {_END_TOL}); internal error")
    q[0], q[-1], qd[0], qd[-1] = points[0], points[-1], 0.0, 0.0
    h = np.diff(t)[:, None]  # (m-1, 1) [s], uniform
    checks = (("velocity", np.abs(qd) / vmax, t),
              ("acceleration", np.abs(qdd) / amax, t),
              ("finite-difference velocity", np.abs(np.diff(q, axis=0)) / h / vmax, t[:-1]),
              ("finite-difference acceleration", np.abs(np.diff(q, 2, axis=0)) / (h[1:] * h[:-1]) / amax, t[1:-1]))
    for name, ratio, times in checks:
        if ratio.size and ratio.max() > 1 + tol:
            k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            raise ArmPlanningError(f"{method}: joint {j + 1} reaches {ratio[k, j]:.4f} x its {name} limit at "
                                   f"t = {times[k]:.3f} s (allowed {1 + tol:.4f})")
    return JointTrajectory(t, q, qd, qdd, path_deviation=deviation, method=method)


# ------------------------------------------------------------------------------------------------------ LSPB
def lspb(waypoints: ArrayLike, velocity: ArrayLike = ARM_VELOCITY_LIMITS, acceleration: ArrayLike = ARM_ACCEL_LIMITS,
         *, dt: float = 0.01, stop_at_vias: bool = False, max_deviation: float | None = None) -> JointTrajectory:
    """Linear segments with parabolic blends, all joints synchronised, from rest at ``waypoints[0]`` to rest at
    ``waypoints[-1]``.

    waypoints (n, 6) [rad], n >= 2; velocity (6,) [rad/s]; acceleration (6,) [rad/s^2]; dt [s] sample spacing
    (at most). Interior vias are passed within their blends (``path_deviation`` [rad] on the result says how far
    the path leaves the polyline). ``max_deviation`` [rad] bounds that by slowing the segments around wide
    blends; ``stop_at_vias=True`` (= ``max_deviation=0``) runs one synchronised trapezoid (or triangle) per
    segment, at rest at every via, tracing the polyline exactly. Raises :class:`ArmPlanningError` for bad input.
    """
    points, vmax, amax = _check_inputs(waypoints, velocity, acceleration, dt)
    cap = _check_cap(stop_at_vias, max_deviation)
    plans = _lspb_plans(points, vmax, amax, cap)
    t, states = _sample([_LSPBProfile(p) for p in plans], dt)
    method = "lspb_stop" if cap == 0 else "lspb"
    return _verified(t, states, points, vmax, amax, _LSPB_TOL, method, _plans_deviation(plans, points))


# ---------------------------------------------------------------------------------------------------- TOPPRA
class _PathPiece:
    """A geometric path for toppra (duck-typed ``toppra.interpolator.AbstractGeometricPath``): a
    :class:`_Blended` without end blends, traced by a path parameter ``s`` [rad] that is the arc length on the
    lines and, within a blend at LSPB time ``tau``, grows at ``ds/dtau`` interpolated linearly between the speeds
    of the lines on either side. So ``|q'(s)| = 1`` at every line/blend junction (C1), ``<= 1`` inside a blend,
    and ``s`` in a blend is a quadratic in ``tau`` (inverted in closed form). The LSPB time itself would make
    ``|q'|`` as small as LSPB's speed on a slowed segment, which TOPPRA cannot cope with (uncontrollable).
    """

    def __init__(self, curve: _Blended) -> None:
        self.curve = curve
        n = curve.tau.shape[0]
        speed = np.linalg.norm(curve.vel, axis=1)  # (n+1,) [rad/s] |vel|
        # consecutive stretches of the path: (is_blend, tau at start, tau length, speed at start, speed at end)
        stretches: list[tuple[bool, float, float, float, float]] = []
        tau = float(curve.tau[0])
        for i in range(1, n):
            start = float(curve.tau[i] - 0.5 * curve.tb[i]) if i < n - 1 else float(curve.tau[i])
            stretches.append((False, tau, max(start - tau, 0.0), speed[i], speed[i]))
            if i < n - 1 and curve.tb[i] > 0:
                stretches.append((True, start, float(curve.tb[i]), speed[i], speed[i + 1]))
                tau = start + float(curve.tb[i])
            else:
                tau = max(start, tau)
        self.blend = np.array([st[0] for st in stretches])  # (k,)
        self.tau0 = np.array([st[1] for st in stretches])  # (k,) [s]
        self.dtau = np.array([st[2] for st in stretches])  # (k,) [s]
        self.w0 = np.array([st[3] for st in stretches])  # (k,) [rad/s] ds/dtau at the start
        self.w1 = np.array([st[4] for st in stretches])  # (k,) ... at the end
        lengths = 0.5 * (self.w0 + self.w1) * self.dtau  # (k,) [rad]
        self.bounds = np.concatenate([[0.0], np.cumsum(lengths)])  # (k+1,) [rad]

    @property
    def dof(self) -> int:
        return ARM_DOF

    @property
    def length(self) -> float:
        """Parameter length [rad]."""
        return float(self.bounds[-1])

    @property
    def path_interval(self) -> NDArray[np.float64]:
        return np.array([0.0, self.length])

    def evaluate(self, s: NDArray[np.float64]) -> JointState:
        """q, q'(s), q''(s) (k, 6) at ``s`` (k,) [rad]; a blend's end points belong to the blend."""
        s = np.clip(s, 0.0, self.length)
        k = np.clip(np.searchsorted(self.bounds, s, side="right") - 1, 0, self.blend.shape[0] - 1)
        back = (k > 0) & (s == self.bounds[k]) & self.blend[np.maximum(k - 1, 0)] & ~self.blend[k]
        k = np.where(back, k - 1, k)  # a blend's end point: evaluate it in the blend
        r = s - self.bounds[k]  # [rad] into the stretch
        w0, dw, dtau = self.w0[k], self.w1[k] - self.w0[k], self.dtau[k]
        # s = w0 tau' + dw tau'^2 / (2 dtau) within a stretch, tau' = tau - tau0 (dw = 0 on lines)
        tau_in = 2 * r / (w0 + np.sqrt(np.maximum(w0 * w0 + 2 * dw * r / np.where(dtau > 0, dtau, 1.0), 0.0)))
        tau_in = np.minimum(tau_in, dtau)
        w = w0 + dw * tau_in / np.where(dtau > 0, dtau, 1.0)  # (k,) ds/dtau
        dwdtau = np.where(dtau > 0, dw / np.where(dtau > 0, dtau, 1.0), 0.0)
        q, qt, qtt = self.curve.evaluate(self.tau0[k] + tau_in)
        inv = (1.0 / w)[:, None]
        return JointState(q, qt * inv, qtt * inv**2 - qt * (dwdtau[:, None] * inv**3))

    def __call__(self, s: float | NDArray[np.float64], order: int = 0) -> NDArray[np.float64]:
        scalar = np.ndim(s) == 0
        out = self.evaluate(np.atleast_1d(np.asarray(s, dtype=np.float64)))[order]
        return out[0] if scalar else out

    def gridpoints(self, count: int) -> NDArray[np.float64]:
        """About ``count`` grid intervals, proportional to length, every line/blend junction on the grid, at least
        ``_MIN_BLEND_GRID`` intervals per blend and ``_MIN_LINE_GRID`` per line.

        Lines are graded towards their blends (spacing doubling from the blend's), because the junction grid
        point carries the blend's curvature: the line interval that ends there must be as short as the blend's.
        """
        lengths = np.diff(self.bounds)
        counts = [max(_MIN_BLEND_GRID if blend else _MIN_LINE_GRID, math.ceil(count * length / self.length))
                  for blend, length in zip(self.blend, lengths, strict=True)]
        step = lengths / np.array(counts)
        grid = [self.bounds[:1]]
        for k, (length, n) in enumerate(zip(lengths, counts, strict=True)):
            if length <= 0:
                continue
            lo, hi = self.bounds[k], self.bounds[k + 1]
            pts = [np.linspace(lo, hi, n + 1)[1:]]
            if not self.blend[k]:  # a line: grade towards the neighbouring blends
                for near, side, sign in ((k - 1, lo, 1.0), (k + 1, hi, -1.0)):
                    if 0 <= near < lengths.shape[0] and self.blend[near] and lengths[near] > 0:
                        h = step[near] * 2.0 ** np.arange(64)
                        pts.append(side + sign * h[h < min(step[k], 0.5 * length)])
            grid.extend(pts)
        out = np.unique(np.concatenate(grid))
        out[-1] = self.length
        return out


def _path_pieces(plans: Sequence[_Blended]) -> list[_PathPiece]:
    """LSPB's plans as geometric paths for toppra, split (a stop) at every blend where |q'(s)| nearly vanishes
    (a reversal)."""
    lam = _SIGMA + 0.5  # (K,) in [0, 1]
    pieces = []
    for plan in plans:
        n = plan.tau.shape[0]
        stops = [0]
        for i in range(1, n - 1):
            v_in, v_out = plan.vel[i], plan.vel[i + 1]
            w = np.linalg.norm(v_in) + lam * (np.linalg.norm(v_out) - np.linalg.norm(v_in))  # (K,) ds/dtau
            if np.min(np.linalg.norm(v_in + lam[:, None] * (v_out - v_in), axis=1) / w) < _SINGULAR:
                stops.append(i)
        stops.append(n - 1)
        for a, b in itertools.pairwise(stops):
            tb = plan.tb[a:b + 1].copy()
            tb[0] = tb[-1] = 0.0
            pieces.append(_PathPiece(_Blended(plan.tau[a:b + 1].copy(), plan.points[a:b + 1], plan.vel[a:b + 2], tb)))
    return pieces


def toppra_retime(waypoints: ArrayLike, velocity: ArrayLike = ARM_VELOCITY_LIMITS,
                  acceleration: ArrayLike = ARM_ACCEL_LIMITS, *, dt: float = 0.01, gridpoints: int | None = None,
                  stop_at_vias: bool = False, max_deviation: float | None = None) -> JointTrajectory:
    """Time-optimal retiming (TOPPRA) of ``waypoints`` along LSPB's geometric path, from rest to rest.

    waypoints (n, 6) [rad], n >= 2; velocity (6,) [rad/s]; acceleration (6,) [rad/s^2]; dt [s] sample spacing
    (at most). ``gridpoints``: TOPPRA grid intervals over the whole path, spread by length (default
    ``100 + 40 n``; each costs about 20 us; every blend gets at least 64, the lines next to it graded ones).
    ``stop_at_vias`` and ``max_deviation`` [rad] choose the path as in :func:`lspb` (the same blends; with
    ``max_deviation`` LSPB's blends are built from slowed segments, TOPPRA only slows near the corner).
    ``path_deviation`` on the result is measured. The samples are checked against the limits within 1 % (also
    by finite differences of q). Raises
    :class:`ArmPlanningError` for bad input, when TOPPRA fails (e.g. an infeasible instance) or a check fails.
    """
    points, vmax, amax = _check_inputs(waypoints, velocity, acceleration, dt)
    cap = _check_cap(stop_at_vias, max_deviation)
    if gridpoints is not None and (isinstance(gridpoints, bool) or not isinstance(gridpoints, int) or gridpoints < 2):
        raise ArmPlanningError(f"gridpoints must be an int >= 2 (grid intervals over the path), got {gridpoints!r}")
    import toppra.algorithm
    import toppra.constraint
    import toppra.exceptions

    plans = _lspb_plans(points, vmax, amax, cap)
    pieces = _path_pieces(plans)
    count = gridpoints if gridpoints is not None else 100 + 40 * points.shape[0]
    total = sum(piece.length for piece in pieces)
    constraints = [toppra.constraint.JointVelocityConstraint(vmax),
                   toppra.constraint.JointAccelerationConstraint(
                       amax, discretization_scheme=toppra.constraint.DiscretizationType.Interpolation)]
    profiles: list[_Profile] = []
    first = 0
    for k, piece in enumerate(pieces):
        last = first + piece.curve.tau.shape[0] - 1
        where = f"piece {k + 1}/{len(pieces)} (waypoints {first} to {last})"
        first = last
        try:
            algo = toppra.algorithm.TOPPRA(constraints, piece, gridpoints=piece.gridpoints(
                max(2, math.ceil(count * piece.length / total))), solver_wrapper="seidel",
                                           parametrizer="ParametrizeConstAccel")
            traj = algo.compute_trajectory(0.0, 0.0)
        except (ValueError, ArithmeticError, AssertionError, toppra.exceptions.ToppraError) as exc:
            raise ArmPlanningError(f"toppra failed on {where}: {type(exc).__name__}: {exc}") from exc
        if traj is None or not (math.isfinite(traj.duration) and traj.duration > 0):
            raise ArmPlanningError(f"toppra found no feasible parametrisation of {where}: "
                                   f"{algo.problem_data.return_code}")
        data = algo.problem_data
        profile = _ToppraProfile(piece, np.asarray(data.gridpoints, dtype=np.float64),
                                 np.asarray(data.sd_vec, dtype=np.float64))
        if not math.isclose(profile.duration, traj.duration, rel_tol=1e-9):
            raise ArmPlanningError(f"toppra: {where} lasts {traj.duration} s by ParametrizeConstAccel but "
                                   f"{profile.duration} s by its grid; internal error")
        profiles.append(profile)
    t, states = _sample(profiles, dt)
    method = "toppra_stop" if cap == 0 else "toppra"
    return _verified(t, states, points, vmax, amax, _TOPPRA_TOL, method, _plans_deviation(plans, points))


# --------------------------------------------------------------------------------------------------- dispatch
def retime(waypoints: ArrayLike, method: RetimeMethod = "toppra", velocity: ArrayLike = ARM_VELOCITY_LIMITS,
           acceleration: ArrayLike = ARM_ACCEL_LIMITS, *, dt: float = 0.01, stop_at_vias: bool = False,
           max_deviation: float | None = None, gridpoints: int | None = None) -> JointTrajectory:
    """Retime ``waypoints`` (n, 6) [rad] with ``method``, one of :data:`RETIME_METHODS` (``"toppra"``: time-optimal,
    ``"lspb"``: the report's method); the keywords are those of :func:`toppra_retime` and :func:`lspb`
    (``gridpoints`` applies to ``"toppra"`` only)."""
    if method == "toppra":
        return toppra_retime(waypoints, velocity, acceleration, dt=dt, gridpoints=gridpoints,
                             stop_at_vias=stop_at_vias, max_deviation=max_deviation)
    if method == "lspb":
        if gridpoints is not None:
            raise ArmPlanningError(f"gridpoints={gridpoints!r} applies to method 'toppra' only, not 'lspb'")
        return lspb(waypoints, velocity, acceleration, dt=dt, stop_at_vias=stop_at_vias, max_deviation=max_deviation)
    raise ArmPlanningError(f"unknown retiming method {method!r}; choose one of: {', '.join(RETIME_METHODS)}")
