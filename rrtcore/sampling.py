"""Samplers: uniform in a box, and uniform in the informed ellipsoid of Gammell et al. (2014)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .polyline import arc_lengths, points_at

__all__ = ["GuidedSampler", "InformedSampler", "UniformSampler", "make_sampler", "unit_ball_volume"]


def unit_ball_volume(d: int) -> float:
    """Lebesgue measure of the unit ball in R^d (zeta_d)."""
    return math.pi ** (d / 2) / math.gamma(d / 2 + 1)


class UniformSampler:
    """Uniform points in the box ``bounds`` (d, 2), drawn from ``rng`` in blocks (same stream, faster)."""

    def __init__(self, bounds: NDArray[np.float64], rng: np.random.Generator, block: int = 256) -> None:
        self._lo = bounds[:, 0]
        self._span = bounds[:, 1] - bounds[:, 0]
        self._rng = rng
        self._block = block
        self._buf = np.empty((0, bounds.shape[0]))
        self._i = 0

    def __call__(self) -> NDArray[np.float64]:
        if self._i == self._buf.shape[0]:
            self._buf = self._lo + self._span * self._rng.random((self._block, self._lo.shape[0]))
            self._i = 0
        self._i += 1
        return self._buf[self._i - 1]


class GuidedSampler:
    """Uniform points in ``bounds`` mixed with points near a guide polyline (a coarse path, e.g. a grid
    wavefront's), which finds narrow passages (doors) that uniform sampling rarely hits.

    With probability ``fraction`` a sample is a uniform point along the guide (by arc length) plus Gaussian
    noise of standard deviation ``spread`` [m] per axis, clipped to the bounds; otherwise it is uniform in
    the box. The uniform share keeps the planners probabilistically complete (and RRT* asymptotically
    optimal): the guide only speeds them up where it is right.
    """

    def __init__(self, bounds: NDArray[np.float64], guide: NDArray[np.float64], rng: np.random.Generator, *,
                 fraction: float = 0.5, spread: float = 0.1, block: int = 256) -> None:
        guide = np.asarray(guide, dtype=float)
        if guide.ndim != 2 or guide.shape[1] != bounds.shape[0] or guide.shape[0] < 1:
            raise ValueError(f"guide must be (k, {bounds.shape[0]}) with k >= 1, got shape {guide.shape}")
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"fraction must be in [0, 1], got {fraction}")
        self._lo, self._hi = bounds[:, 0], bounds[:, 1]
        self._guide = guide
        self._cum = arc_lengths(guide)
        self._fraction = fraction
        self._spread = spread
        self._rng = rng
        self._block = block
        self._buf = np.empty((0, bounds.shape[0]))
        self._i = 0

    def _refill(self) -> None:
        n, d = self._block, self._lo.shape[0]
        rng = self._rng
        pts = self._lo + (self._hi - self._lo) * rng.random((n, d))
        near = rng.random(n) < self._fraction
        k = int(near.sum())
        if k:
            if self._guide.shape[0] == 1 or self._cum[-1] <= 0:
                base = np.repeat(self._guide[:1], k, axis=0)
            else:
                base = points_at(self._guide, self._cum, rng.random(k) * self._cum[-1])
            pts[near] = np.clip(base + rng.normal(0.0, self._spread, (k, d)), self._lo, self._hi)
        self._buf, self._i = pts, 0

    def __call__(self) -> NDArray[np.float64]:
        if self._i == self._buf.shape[0]:
            self._refill()
        self._i += 1
        return self._buf[self._i - 1]


def make_sampler(bounds: NDArray[np.float64], rng: np.random.Generator,
                 guide: NDArray[np.float64] | None = None) -> UniformSampler | GuidedSampler:
    """The planners' free-space sampler: uniform in ``bounds``, or guided by ``guide`` (k, d) when given."""
    if guide is None:
        return UniformSampler(bounds, rng)
    return GuidedSampler(bounds, guide, rng)


class InformedSampler:
    """Uniform points in the prolate hyperspheroid {x : |x - a| + |x - b| <= c_best}, inside ``bounds``.

    Direct sampling: a uniform point of the unit ball, scaled by the ellipsoid radii and rotated so
    its first axis runs from a to b. Points outside the bounds are rejected and redrawn.
    """

    def __init__(self, a: NDArray[np.float64], b: NDArray[np.float64], bounds: NDArray[np.float64],
                 rng: np.random.Generator, block: int = 128) -> None:
        self._a, self._b = a, b
        self._bounds = bounds
        self._rng = rng
        self._block = block
        self.c_min = float(np.linalg.norm(b - a))
        self._center = (a + b) / 2
        d = a.shape[0]
        self._d = d
        # Rotation C with C @ e1 = (b - a) / c_min (SVD construction of Gammell et al.)
        a1 = ((b - a) / self.c_min).reshape(d, 1) if self.c_min > 0 else np.eye(d)[:, :1]
        u, _, vt = np.linalg.svd(a1 @ np.eye(d)[:1, :])
        diag = np.ones(d)
        diag[-1] = np.linalg.det(u) * np.linalg.det(vt.T)
        self._rot = u @ np.diag(diag) @ vt
        self._buf = np.empty((0, d))
        self._i = 0
        self._c_best = math.inf

    def set_cost(self, c_best: float) -> None:
        """Shrink (or set) the ellipsoid to the current best solution cost."""
        if c_best != self._c_best:
            self._c_best = c_best
            self._buf = np.empty((0, self._d))
            self._i = 0

    def _refill(self) -> None:
        d, n = self._d, self._block
        g = self._rng.standard_normal((n, d))
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        ball = g * self._rng.random((n, 1)) ** (1.0 / d)
        c = self._c_best
        radii = np.full(d, math.sqrt(max(c * c - self.c_min**2, 0.0)) / 2)
        radii[0] = c / 2
        pts = (ball * radii) @ self._rot.T + self._center
        inside = np.all((pts >= self._bounds[:, 0]) & (pts <= self._bounds[:, 1]), axis=1)
        self._buf = pts[inside]
        self._i = 0

    def __call__(self) -> NDArray[np.float64]:
        while self._i == self._buf.shape[0]:
            self._refill()
        self._i += 1
        return self._buf[self._i - 1]

    @property
    def block(self) -> int:
        """How many points one refill draws (fewer are kept: those outside the bounds are rejected)."""
        return self._block

    def take_block(self) -> NDArray[np.float64]:
        """(k, d) the samples that the next k calls would return, k >= 1, drawing exactly as those calls
        would (for the compiled planners, which consume them one by one)."""
        while self._i == self._buf.shape[0]:
            self._refill()
        out = self._buf[self._i:]
        self._i = self._buf.shape[0]
        return out
