"""An :class:`~rrtcore.collision.ObstacleChecker` whose queries run the compiled checks."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..collision import ObstacleChecker
from . import geometry as g

__all__ = ["CompiledObstacleChecker", "world_arrays"]


class CompiledObstacleChecker(ObstacleChecker):
    """Same world, same answers as :class:`ObstacleChecker` (the numpy reference), computed by
    :mod:`rrtcore.kernels.geometry`: about 1 us per one-segment call from Python (mostly numba's call
    overhead) and tens of nanoseconds per segment inside a batch.

    Batches answer yes/no with the first-hit test (``first_hit > 1``), where the reference uses
    separating axes: the two agree except on contacts shallower than float rounding.
    """

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        k = self.dim
        self._k_lo = np.ascontiguousarray(self.box_lo, dtype=float).reshape(-1, k)
        self._k_hi = np.ascontiguousarray(self.box_hi, dtype=float).reshape(-1, k)
        self._k_c = np.ascontiguousarray(self.ball_centers, dtype=float).reshape(-1, k)
        self._k_r2 = np.ascontiguousarray(self._r2, dtype=float)
        self._k_blo = np.ascontiguousarray(self.bounds[:, 0])
        self._k_bhi = np.ascontiguousarray(self.bounds[:, 1])
        # the reference picks a float-loop or filtered method per instance; these override them all
        self.segment_first_hit = self._c_first_hit  # type: ignore[method-assign]
        self.point_free = self._c_point_free  # type: ignore[method-assign]
        self.clearance = self._c_clearance  # type: ignore[method-assign]
        self._loop_free = None

    @property
    def world(self) -> tuple[NDArray[np.float64], ...]:
        """(bounds lo (d,), bounds hi (d,), box lo (m, d), box hi (m, d), ball centres (k, d), radii^2 (k,))."""
        return self._k_blo, self._k_bhi, self._k_lo, self._k_hi, self._k_c, self._k_r2

    @staticmethod
    def _vec(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x if x.dtype == np.float64 and x.flags.c_contiguous else np.ascontiguousarray(x, dtype=float)

    def _c_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
        return g.first_hit(self._vec(a), self._vec(b), self._k_lo, self._k_hi, self._k_c, self._k_r2)

    def segment_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
        """True when the closed segment a->b touches no obstacle."""
        return g.segment_free(self._vec(a), self._vec(b), self._k_lo, self._k_hi, self._k_c, self._k_r2)

    def _c_point_free(self, p: NDArray[np.float64]) -> bool:
        return g.point_free(self._vec(np.asarray(p, dtype=float)), self._k_blo, self._k_bhi, self._k_lo,
                            self._k_hi, self._k_c, self._k_r2)

    def _c_clearance(self, p: NDArray[np.float64]) -> float:
        return g.clearance(self._vec(p), self._k_lo, self._k_hi, self._k_c, self._k_r2)

    def _rows(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.ascontiguousarray(np.asarray(x, dtype=float).reshape(-1, self.dim))

    def segments_first_hit(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n,) first-hit fraction of each segment a[i]->b[i]; ``inf`` where free."""
        return g.segments_first_hit(self._rows(a), self._rows(b), self._k_lo, self._k_hi, self._k_c, self._k_r2)

    def segments_free(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) True where segment a[i]->b[i] touches no obstacle."""
        return g.segments_free(self._rows(a), self._rows(b), self._k_lo, self._k_hi, self._k_c, self._k_r2)

    def points_free(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) True where a point of (n, d) is inside the bounds and outside every obstacle."""
        return g.points_free(self._rows(points), self._k_blo, self._k_bhi, self._k_lo, self._k_hi, self._k_c,
                             self._k_r2)

    def clearances(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n,) exact distance from each point of (n, d) to the nearest obstacle (0 inside)."""
        return g.clearances(self._rows(points), self._k_lo, self._k_hi, self._k_c, self._k_r2)


def world_arrays(checker: ObstacleChecker) -> tuple[NDArray[np.float64], ...]:
    """The kernels' view of any ObstacleChecker (reference or compiled), as
    :attr:`CompiledObstacleChecker.world`; cached on the checker."""
    if isinstance(checker, CompiledObstacleChecker):
        return checker.world
    cached = getattr(checker, "_kernel_world", None)
    if cached is None:
        d = checker.dim
        cached = (np.ascontiguousarray(checker.bounds[:, 0]), np.ascontiguousarray(checker.bounds[:, 1]),
                  np.ascontiguousarray(checker.box_lo, dtype=float).reshape(-1, d),
                  np.ascontiguousarray(checker.box_hi, dtype=float).reshape(-1, d),
                  np.ascontiguousarray(checker.ball_centers, dtype=float).reshape(-1, d),
                  np.ascontiguousarray(checker.ball_radii, dtype=float) ** 2)
        checker._kernel_world = cached  # type: ignore[attr-defined]
    return cached
