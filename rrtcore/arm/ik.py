"""Inverse kinematics of one tool pose for the planner: the closed form first, Pinocchio where it does not apply.

:func:`solve_pose` returns every distinct configuration within the given joint limits that puts the tool at a
pose (4, 4) in frame {0}, any orientation:

* **closed form** (:func:`rrtcore.arm.pieper.ik_all`, the spherical wrist's eight branches, exact to 1e-9): the
  answer whenever it finds a solution within the limits;
* **Pinocchio** (:class:`rrtcore.arm.kinematics.ArmKinematics`: damped least squares on the model parsed from the
  generated URDF) where the closed form finds none although the pose passes the reach test: poses at the edge
  of the workspace, where the closed form's clipped ``asin`` fails its 1e-9 check, and singular poses (a straight
  wrist, the wrist centre on z0), where the closed form takes the free angle from ``q_ref`` and the limits may
  need another. Each DLS run starts from a closed-form branch candidate (ignoring limits, clamped into them), then
  ``q_ref`` and ``ARM_HOME``, then random restarts; a result counts only when FK reproduces the pose within
  :data:`NUMERIC_POSITION_TOLERANCE` / :data:`NUMERIC_ORIENTATION_TOLERANCE` and it lies within the limits.

An unreachable pose yields no solution and a ``message`` that says why (out of reach, or within reach but no
configuration within the limits found), never a wrong configuration. ``method="pinocchio"`` skips the closed
form (for tests and for kinematics the closed form does not model); ``"closed_form"`` never calls Pinocchio.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import ARM_DOF, ARM_HOME, ARM_LOWER_LIMITS, ARM_UPPER_LIMITS
from .errors import ArmError
from .kinematics import ArmKinematics, IKOptions, pose_error
from .pieper import as_pose, branch_candidates, ik_all, unreachable_reason

__all__ = ["IK_METHODS", "NUMERIC_ORIENTATION_TOLERANCE", "NUMERIC_POSITION_TOLERANCE", "PoseIK", "solve_pose"]

IK_METHODS: tuple[str, ...] = ("auto", "closed_form", "pinocchio")
"""Valid ``method`` values of :func:`solve_pose`."""
NUMERIC_POSITION_TOLERANCE = 1e-6
"""[m] the largest tool position error of a Pinocchio solution."""
NUMERIC_ORIENTATION_TOLERANCE = 1e-5
"""[rad] the largest tool rotation error of a Pinocchio solution."""
_DUPLICATE = 1e-4  # [rad] numeric solutions closer than this (max abs) are one
_RESTARTS = 20  # random restarts after the seeded attempts


class PoseIK(NamedTuple):
    """What :func:`solve_pose` found: q (k, 6) [rad] the solutions within the limits ((0, 6): none); method the
    solver that produced them ("closed_form" or "pinocchio"); message "" or why there is none."""

    q: NDArray[np.float64]
    method: str
    message: str


@functools.cache
def _kinematics() -> ArmKinematics:
    """One Pinocchio model per process (the solver is only used from the planning thread)."""
    return ArmKinematics()


def _limits(lower: ArrayLike | None, upper: ArrayLike | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    lo = np.asarray(ARM_LOWER_LIMITS if lower is None else lower, dtype=np.float64)
    hi = np.asarray(ARM_UPPER_LIMITS if upper is None else upper, dtype=np.float64)
    if lo.shape != (ARM_DOF,) or hi.shape != (ARM_DOF,) or not np.all(np.isfinite(lo) & np.isfinite(hi)) or np.any(
            lo > hi):
        raise ArmError(f"joint limits must be finite ({ARM_DOF},) arrays with lower <= upper; got {lo.tolist()}, "
                       f"{hi.tolist()}")
    return lo, hi


def _numeric(pose: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
             q_ref: NDArray[np.float64] | None, rng: np.random.Generator) -> tuple[NDArray[np.float64], str]:
    """The Pinocchio solutions within lo..hi, and a message when there is none."""
    kin = _kinematics()
    seeds = [np.clip(q, lo, hi) for q in branch_candidates(pose, q_ref)]
    seeds += [np.clip(q, lo, hi) for q in ((q_ref,) if q_ref is not None else ()) + (np.asarray(ARM_HOME),)]
    opt = IKOptions(position_tolerance=NUMERIC_POSITION_TOLERANCE, orientation_tolerance=NUMERIC_ORIENTATION_TOLERANCE,
                    max_restarts=0)
    found: list[NDArray[np.float64]] = []
    best = (np.inf, np.inf)

    def keep(q: NDArray[np.float64]) -> None:
        e_p, e_o = pose_error(kin.fk(q), pose)
        if (e_p <= NUMERIC_POSITION_TOLERANCE and e_o <= NUMERIC_ORIENTATION_TOLERANCE and np.all(q >= lo)
                and np.all(q <= hi) and all(np.abs(q - f).max() > _DUPLICATE for f in found)):
            found.append(q)

    for seed in seeds:
        res = kin.ik(pose, seed, rng=rng, options=opt, limits=(lo, hi))
        best = min(best, (res.position_error, res.orientation_error))
        if res.success:
            keep(res.q)
    if not found:
        res = kin.ik(pose, seeds[0], rng=rng, options=IKOptions(
            position_tolerance=NUMERIC_POSITION_TOLERANCE, orientation_tolerance=NUMERIC_ORIENTATION_TOLERANCE,
            max_restarts=_RESTARTS), limits=(lo, hi))
        best = min(best, (res.position_error, res.orientation_error))
        if res.success:
            keep(res.q)
    if found:
        return np.array(found), ""
    p = pose[:3, 3]
    return np.empty((0, ARM_DOF)), (
        f"target ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) is within reach, but neither the closed form nor Pinocchio's "
        f"numeric IK ({len(seeds)} seeded attempts and {_RESTARTS} random restarts) finds a configuration within the "
        f"joint limits (best numeric error {best[0]:.2e} m, {best[1]:.2e} rad)")


def solve_pose(target: ArrayLike, lower: ArrayLike | None = None, upper: ArrayLike | None = None, *,
               q_ref: ArrayLike | None = None, method: str = "auto", rng: np.random.Generator | int | None = None
               ) -> PoseIK:
    """Every configuration within lower..upper (6,) [rad] (default the arm's limits) that puts the tool at
    ``target`` (4, 4) in frame {0} (module docstring). ``q_ref`` (6,) picks the 2 pi shifts and the free angle at
    a singularity; ``rng`` (a Generator or seed; default 0) draws Pinocchio's random restarts. Malformed input
    raises ArmError; an unsolvable pose returns no solution and a message."""
    if method not in IK_METHODS:
        raise ArmError(f"unknown IK method {method!r}; choose one of: {', '.join(IK_METHODS)}")
    pose = as_pose(target)
    lo, hi = _limits(lower, upper)
    ref = None if q_ref is None else np.asarray(q_ref, dtype=np.float64)
    if ref is not None and (ref.shape != (ARM_DOF,) or not np.all(np.isfinite(ref))):
        raise ArmError(f"q_ref must be a finite ({ARM_DOF},) joint vector; got {np.asarray(q_ref).tolist()}")
    if method != "pinocchio":
        sols = ik_all(pose, ref)
        sols = sols[np.all((sols >= lo) & (sols <= hi), axis=1)]
        if len(sols) or method == "closed_form":
            return PoseIK(sols, "closed_form", "" if len(sols) else "no closed-form solution within the limits")
    reason = unreachable_reason(pose)
    if reason is not None:
        return PoseIK(np.empty((0, ARM_DOF)), "pinocchio", reason)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(0 if rng is None else rng)
    q, message = _numeric(pose, lo, hi, ref, gen)
    return PoseIK(q, "pinocchio", message)
