"""How the strategies score a candidate goal: revenue = lambda * h * gain - cost (Umari's, with the path cost or
a tour cost, or with the straight-line distance as the original), or the nearest by path cost.

h is ``hysteresis_gain`` for goals within ``hysteresis_radius`` of the robot, else 1 (Umari's hysteresis).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .cells import RTOL
from .decision import Candidate
from .options import AssignerOptions

__all__ = ["score", "score_terms"]


def score(options: AssignerOptions, gain: NDArray[np.float64], path: NDArray[np.float64],
          goals: NDArray[np.float64], robot: NDArray[np.float64], toured: NDArray[np.float64] | None = None,
          ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(cost [m], h, revenue), each (k,), of goals (k, 2) [m] with these gains [m^2] and path costs [m] (and
    tour costs [m], for ``cost_mode="tour"``), seen from ``robot`` (2,) [m]."""
    o = options
    straight = np.linalg.norm(goals - robot, axis=1)
    h = np.where(straight <= o.hysteresis_radius * (1.0 + RTOL), o.hysteresis_gain, 1.0)
    cost = toured if toured is not None else straight if o.strategy == "umari" else path
    revenue = -cost if o.strategy == "nearest" else o.gain_weight * h * gain - cost
    return cost, h, revenue


def score_terms(options: AssignerOptions, c: Candidate) -> str:
    """The terms of a candidate's score, as the decisions' reasons write them."""
    o = options
    if o.strategy == "nearest":
        return f"path cost {c.cost:.2f} m (nearest reachable frontier), gain {c.gain:.2f} m^2"
    kind = ("straight-line distance" if o.strategy == "umari" else
            f"tour cost (path {c.path_cost:.2f} m)" if o.cost_mode == "tour" else "path cost")
    return (f"revenue {c.revenue:.2f} = {o.gain_weight:g} x {c.hysteresis:g} x {c.gain:.2f} m^2 "
            f"- {c.cost:.2f} m {kind}")
