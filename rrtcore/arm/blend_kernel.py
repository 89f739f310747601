"""The compiled blend-peak search of the retiming's LSPB plans (:meth:`rrtcore.arm.retime._Blended.blend_peaks`).

For each interior via with a blend: the blend's distance from the via's two segments at the coarse samples
``sigma`` (blend time / blend duration in [-1/2, 1/2]), then a golden-section search between the samples around
the farthest one, 30 rounds, one new point per round: the same steps, in the same order, as the numpy reference,
which the tests compare it against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["blend_peaks_kernel"]


@njit(cache=True, nogil=True)
def _blend_distance(points, vel, tb, i, s, x):  # pragma: no cover - compiled
    """Distance [rad] of blend i's point at sigma ``s`` (written to x (6,)) from the segments i-1 -> i -> i+1."""
    for j in range(6):
        v_in = vel[i, j]
        dv = vel[i + 1, j] - v_in
        x[j] = points[i, j] + tb[i] * (v_in * s + dv * 0.5 * (s + 0.5) ** 2)
    best = math.inf
    for a_i, b_i in ((i - 1, i), (i, i + 1)):
        w = 0.0
        dot = 0.0
        for j in range(6):
            ab = points[b_i, j] - points[a_i, j]
            w += ab * ab
            dot += (x[j] - points[a_i, j]) * ab
        lam = dot / (w if w > 0 else 1.0)
        lam = min(max(lam, 0.0), 1.0)
        d2 = 0.0
        for j in range(6):
            e = x[j] - (points[a_i, j] + lam * (points[b_i, j] - points[a_i, j]))
            d2 += e * e
        best = min(best, math.sqrt(d2))
    return best


@njit(cache=True, nogil=True)
def blend_peaks_kernel(points, vel, tb, vias, sigma, out_points, out_dev):  # pragma: no cover - compiled
    """For vias (m,) of the plan (points (n, 6), vel (n + 1, 6), tb (n,)): out_points (m, K + 1, 6) the blend
    points at sigma (K,) and at the refined peak, out_dev (m,) the largest distance from the two segments."""
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    k_count = sigma.shape[0]
    x = np.empty(6)
    for v in range(vias.shape[0]):
        i = vias[v]
        best_k = 0
        best_d = -math.inf
        for k in range(k_count):
            d = _blend_distance(points, vel, tb, i, sigma[k], x)
            for j in range(6):
                out_points[v, k, j] = x[j]
            if d > best_d:
                best_d = d
                best_k = k
        lo = sigma[max(best_k - 1, 0)]
        hi = sigma[min(best_k + 1, k_count - 1)]
        c = hi - g * (hi - lo)
        d_ = lo + g * (hi - lo)
        fc = _blend_distance(points, vel, tb, i, c, x)
        fd = _blend_distance(points, vel, tb, i, d_, x)
        for _ in range(30):
            if fc < fd:  # the peak is in [c, hi]
                lo = c
                new = lo + g * (hi - lo)
                fnew = _blend_distance(points, vel, tb, i, new, x)
                c, fc, d_, fd = d_, fd, new, fnew
            else:
                hi = d_
                new = hi - g * (hi - lo)
                fnew = _blend_distance(points, vel, tb, i, new, x)
                c, fc, d_, fd = new, fnew, c, fc
        peak = 0.5 * (lo + hi)
        fp = _blend_distance(points, vel, tb, i, peak, x)
        for j in range(6):
            out_points[v, k_count, j] = x[j]
        out_dev[v] = max(best_d, fp)
