"""A time-parameterised joint trajectory: uniformly spaced samples of q, qd, qdd, as produced by retiming.

The samples are what a joint controller consumes (and what the JSON form carries); :meth:`JointTrajectory.sample`
interpolates between them (cubic Hermite on ``q, qd``, linear on ``qdd``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import ARM_ACCEL_LIMITS, ARM_DOF, ARM_VELOCITY_LIMITS
from .errors import ArmPlanningError

__all__ = ["JointState", "JointTrajectory", "sample_times"]


class JointState(NamedTuple):
    """Positions [rad], velocities [rad/s] and accelerations [rad/s^2]: (6,) at one time, (k, 6) at k times."""

    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]


def sample_times(duration: float, dt: float) -> NDArray[np.float64]:
    """(m,) [s] uniform times from 0 to exactly ``duration``, spaced by ``duration / ceil(duration / dt) <= dt``."""
    if not (math.isfinite(dt) and dt > 0):
        raise ArmPlanningError(f"dt must be a finite positive time in s, got {dt!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise ArmPlanningError(f"trajectory duration must be finite and > 0 s, got {duration!r}")
    n = max(1, math.ceil(duration / dt))
    if duration / n > dt:  # rounding
        n += 1
    t = np.linspace(0.0, duration, n + 1)
    t[-1] = duration
    return t


def _ro(values: ArrayLike) -> NDArray[np.float64]:
    arr = np.array(values, dtype=np.float64)
    arr.setflags(write=False)
    return arr


def _limits(limits: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(limits, dtype=np.float64)
    if arr.shape != (ARM_DOF,) or not np.all(np.isfinite(arr)) or not np.all(arr > 0):
        raise ArmPlanningError(f"{name} limits must be ({ARM_DOF},) finite values > 0, got {arr.tolist()!r}")
    return arr


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Samples of a joint trajectory, read-only arrays.

    ``t`` (m,) [s] strictly increasing from 0 to :attr:`duration`; ``q`` (m, 6) [rad], ``qd`` (m, 6) [rad/s] and
    ``qdd`` (m, 6) [rad/s^2] at those times. ``path_deviation`` [rad] is the largest joint-space (Euclidean)
    distance of the traced path from the input polyline: 0 when the polyline is traced exactly, ``nan`` when
    unknown (e.g. after :meth:`from_dict`). Where it is > 0 the swept path was not the one collision-checked.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    path_deviation: float = 0.0
    method: str = field(default="")

    def __post_init__(self) -> None:
        t, q, qd, qdd = (_ro(getattr(self, name)) for name in ("t", "q", "qd", "qdd"))
        m = t.shape[0] if t.ndim == 1 else -1
        if m < 2:
            raise ArmPlanningError(f"t must be a 1-d array of at least 2 times, got shape {t.shape}")
        for name, arr in (("q", q), ("qd", qd), ("qdd", qdd)):
            if arr.shape != (m, ARM_DOF):
                raise ArmPlanningError(f"{name} must have shape ({m}, {ARM_DOF}) to match t, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ArmPlanningError(f"{name} has non-finite values")
        if not np.all(np.isfinite(t)) or t[0] != 0.0 or not np.all(np.diff(t) > 0):
            raise ArmPlanningError(f"t must start at 0 and increase strictly, got t[0] = {t[0]!r}")
        if not (math.isnan(self.path_deviation) or self.path_deviation >= 0):
            raise ArmPlanningError(f"path_deviation must be >= 0 rad or nan, got {self.path_deviation!r}")
        for name, arr in (("t", t), ("q", q), ("qd", qd), ("qdd", qdd)):
            object.__setattr__(self, name, arr)

    @property
    def duration(self) -> float:
        """Total time [s] (the last sample's time)."""
        return float(self.t[-1])

    @property
    def max_dt(self) -> float:
        """Largest spacing between consecutive samples [s]."""
        return float(np.max(np.diff(self.t)))

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def to_dict(self) -> dict[str, list[Any]]:
        """The JSON form ``{"t": [m], "q": [[6], ...], "qd": [[6], ...], "qdd": [[6], ...]}`` (plain floats)."""
        return {"t": self.t.tolist(), "q": self.q.tolist(), "qd": self.qd.tolist(), "qdd": self.qdd.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, method: str = "") -> JointTrajectory:
        """The inverse of :meth:`to_dict`; ``path_deviation`` is unknown (``nan``)."""
        missing = [key for key in ("t", "q", "qd", "qdd") if key not in data]
        if missing:
            raise ArmPlanningError(f"trajectory dict lacks {missing}; it needs keys t, q, qd, qdd")
        return cls(np.asarray(data["t"], dtype=np.float64), np.asarray(data["q"], dtype=np.float64),
                   np.asarray(data["qd"], dtype=np.float64), np.asarray(data["qdd"], dtype=np.float64),
                   path_deviation=math.nan, method=method)

    def max_velocity_ratio(self, limits: ArrayLike = ARM_VELOCITY_LIMITS) -> float:
        """max over samples and joints of ``|qd| / limits`` (limits (6,) [rad/s]); <= 1 means within the limits."""
        return float(np.max(np.abs(self.qd) / _limits(limits, "velocity")))

    def max_accel_ratio(self, limits: ArrayLike = ARM_ACCEL_LIMITS) -> float:
        """max over samples and joints of ``|qdd| / limits`` (limits (6,) [rad/s^2])."""
        return float(np.max(np.abs(self.qdd) / _limits(limits, "acceleration")))

    def sample(self, t: float | ArrayLike) -> JointState:
        """The state at time(s) ``t`` [s], clamped to [0, duration]: (6,) arrays for a scalar, (k, 6) for (k,).

        Between samples ``q, qd`` follow the cubic Hermite polynomial through the neighbouring samples' ``q``
        and ``qd``; ``qdd`` is interpolated linearly. At a sample time the sample is returned exactly.
        """
        scalar = np.ndim(t) == 0
        ts = np.clip(np.atleast_1d(np.asarray(t, dtype=np.float64)), 0.0, self.duration)  # (k,)
        if not np.all(np.isfinite(ts)):
            raise ArmPlanningError("sample times must be finite")
        i = np.clip(np.searchsorted(self.t, ts, side="right") - 1, 0, len(self) - 2)  # (k,) interval index
        h = (self.t[i + 1] - self.t[i])[:, None]  # (k, 1)
        s = (ts[:, None] - self.t[i][:, None]) / h  # (k, 1) in [0, 1]
        q0, q1, v0, v1 = self.q[i], self.q[i + 1], self.qd[i] * h, self.qd[i + 1] * h
        s2, s3 = s * s, s * s * s
        q = (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * v0 + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * v1
        qd = ((6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * v0 + (-6 * s2 + 6 * s) * q1 + (3 * s2 - 2 * s) * v1) / h
        qdd = (1 - s) * self.qdd[i] + s * self.qdd[i + 1]
        if scalar:
            return JointState(q[0], qd[0], qdd[0])
        return JointState(q, qd, qdd)
