"""Forward kinematics, Jacobian and numeric inverse kinematics of the RobotAnno v6 arm, on Pinocchio.

All poses are the tool frame (``NAMES.ee_link`` = MDH frame 6, ``TOOL_TRANSFORM``) in the arm's frame {0},
as (4, 4) homogeneous matrices in [m]; joint vectors are (6,) in [rad].

The numeric IK is damped least squares on the pose error ``e = (p* - p, log3(R* R^T))`` (position [m] and
rotation vector [rad], both in frame {0} axes) with the LOCAL_WORLD_ALIGNED frame Jacobian, whose rows are
exactly the rates of those two terms. Step: ``dq = J^T (J J^T + lambda I)^-1 e`` with
``lambda = damping + |e|^2 / 2`` (large damping far from the target, almost none near it), scaled to at most
``max_step`` rad per joint, then clamped into the joint limits (a joint pinned at a limit that the step would
push further out is dropped from that step's solve, so the others make up for it). An attempt ends when both
errors are within tolerance, after ``max_iterations`` or when it stalls; the next attempt starts from a uniform
random configuration within the limits (``rng``), up to ``max_restarts`` times.

For a full pose along a path, :func:`rrtcore.arm.pieper.ik_nearest` (closed form, exact, branch-continuous) is the
first choice; this solver covers position-only targets and serves as an independent check.

Failure policy: :meth:`ArmKinematics.ik` never raises for an unsolvable target; it returns ``success=False``
and a ``message`` naming the reason (out of reach, or not converged). :meth:`ArmKinematics.solve_or_raise`
raises :class:`~rrtcore.arm.errors.IKError` with that message. Malformed inputs raise ArmError (a ValueError).

An ArmKinematics holds one ``pin.Data`` and is not thread-safe; build one per thread.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dposv

from ..validate import check_integer, check_number
from .constants import ARM_DOF, ARM_HOME
from .errors import ArmError, IKError
from .pieper import as_pose, ik_all, unreachable_reason
from .urdf import build_pinocchio_model

__all__ = ["ArmKinematics", "IKOptions", "IKResult", "pose_error"]


@dataclass(frozen=True)
class IKOptions:
    """Options of the numeric IK (:meth:`ArmKinematics.ik`)."""

    position_tolerance: float = 1e-5  # [m] success needs |p* - p| below this
    orientation_tolerance: float = 1e-4  # [rad] ... and the rotation angle of R* R^T below this
    max_iterations: int = 50  # DLS iterations per attempt
    max_restarts: int = 30  # random restarts after the first attempt (0: only the seed)
    damping: float = 1e-6  # base DLS damping lambda_0 [m^2 ~ rad^2], added to |e|^2 / 2
    max_step: float = 0.5  # [rad] largest change of any joint in one iteration
    stall_iterations: int = 10  # restart when the error has not halved over this many iterations
    position_only: bool = False  # solve for the position only (orientation free, still reported)

    def __post_init__(self) -> None:
        for name in ("position_tolerance", "orientation_tolerance", "damping", "max_step"):
            check_number(getattr(self, name), f"IKOptions: {name}", low=0.0, strict=name != "damping", error=ArmError)
        for name, low in (("max_iterations", 1), ("max_restarts", 0), ("stall_iterations", 1)):
            check_integer(getattr(self, name), f"IKOptions: {name}", low=low, error=ArmError)
        if not isinstance(self.position_only, bool):
            raise ArmError(f"IKOptions: position_only must be a bool, got {self.position_only!r}")


class IKResult(NamedTuple):
    """What :meth:`ArmKinematics.ik` found. On failure ``q`` is the best configuration seen (within limits)."""

    q: NDArray[np.float64]  # (6,) [rad]
    success: bool
    position_error: float  # [m] |p* - p| at q
    orientation_error: float  # [rad] rotation angle between R* and R at q
    iterations: int  # DLS iterations over all attempts
    restarts: int  # random restarts used (0: the seed attempt was enough)
    message: str  # "" on success, else why it failed


def pose_error(pose: ArrayLike, target: ArrayLike) -> tuple[float, float]:
    """(position error [m], rotation angle [rad]) between two (4, 4) poses."""
    a = np.asarray(pose, dtype=np.float64)
    b = np.asarray(target, dtype=np.float64)
    pos = float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
    rot = float(np.linalg.norm(pin.log3(b[:3, :3] @ a[:3, :3].T)))
    return pos, rot


def _fmt(v: NDArray[np.float64]) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in v) + ")"


class ArmKinematics:
    """The arm's kinematics on one Pinocchio model (built once): FK, Jacobian, numeric IK.

    Attributes: ``model`` / ``data`` (``pin.Model`` / ``pin.Data``), ``ee_frame`` (the tool frame id),
    ``lower`` / ``upper`` (6,) [rad] the joint position limits.
    """

    def __init__(self) -> None:
        self.model, self.ee_frame = build_pinocchio_model()
        self.data = self.model.createData()
        self.lower: NDArray[np.float64] = np.array(self.model.lowerPositionLimit)  # (6,) [rad]
        self.upper: NDArray[np.float64] = np.array(self.model.upperPositionLimit)  # (6,) [rad]
        self._eye6 = np.eye(ARM_DOF)
        self._eye3 = np.eye(3)

    # ------------------------------------------------------------------------------------------- FK, J
    def _q(self, q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
        arr = np.asarray(q, dtype=np.float64)
        if arr.shape != (ARM_DOF,) or not np.all(np.isfinite(arr)):
            raise ArmError(f"{name} must be a finite ({ARM_DOF},) joint vector [rad]; got {np.asarray(q).tolist()}")
        return arr

    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """(4, 4) the tool pose in frame {0} at q (6,) [rad]."""
        pin.forwardKinematics(self.model, self.data, self._q(q))
        return pin.updateFramePlacement(self.model, self.data, self.ee_frame).homogeneous.copy()

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """(6, 6) the tool Jacobian at q (6,): rows (v [m/s], omega [rad/s]) of the tool origin in frame {0}
        axes (LOCAL_WORLD_ALIGNED), columns per joint rate [rad/s]."""
        return pin.computeFrameJacobian(
            self.model, self.data, self._q(q), self.ee_frame, pin.LOCAL_WORLD_ALIGNED
        ).copy()

    def within_limits(self, q: ArrayLike, tol: float = 0.0) -> bool:
        """Whether every joint of q (6,) [rad] is within the position limits widened by ``tol`` [rad]."""
        arr = self._q(q)
        return bool(np.all(arr >= self.lower - tol) and np.all(arr <= self.upper + tol))

    # ---------------------------------------------------------------------------------------------- IK
    def _attempt(
        self, q: NDArray[np.float64], p_t: NDArray[np.float64], r_t: NDArray[np.float64], opt: IKOptions,
        lower: NDArray[np.float64], upper: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], float, float, int, bool]:
        """One DLS run from q within lower..upper: (q, position error, orientation error, iterations, converged)."""
        model, data, fid = self.model, self.data, self.ee_frame
        lwa = pin.LOCAL_WORLD_ALIGNED
        tol_p, tol_o = opt.position_tolerance, opt.orientation_tolerance
        pos_only = opt.position_only
        eye = self._eye3 if pos_only else self._eye6
        history: list[float] = []
        e_p = e_o = 0.0
        for it in range(opt.max_iterations + 1):
            jac = pin.computeFrameJacobian(model, data, q, fid, lwa)  # also updates data.oMf[fid]
            frame = data.oMf[fid]
            dp = p_t - frame.translation
            dr = pin.log3(r_t @ frame.rotation.T)
            e_p = math.sqrt(dp @ dp)
            e_o = math.sqrt(dr @ dr)
            if e_p <= tol_p and (pos_only or e_o <= tol_o):
                return q, e_p, e_o, it, True
            if it == opt.max_iterations:
                break
            if pos_only:
                err, jac = dp, jac[:3]
                sq = e_p * e_p
            else:
                err = np.concatenate((dp, dr))
                sq = e_p * e_p + e_o * e_o
            history.append(sq)
            k = opt.stall_iterations
            if len(history) > k and sq > 0.25 * history[-1 - k]:  # |e| not halved over k iterations
                break
            _, y, info = dposv(jac @ jac.T + (opt.damping + 0.5 * sq) * eye, err)
            if info != 0:
                break
            dq = jac.T @ y
            blocked = ((q <= lower) & (dq < 0.0)) | ((q >= upper) & (dq > 0.0))
            if blocked.any():  # joints pinned at a limit: solve again with the others only
                jac = jac.copy()
                jac[:, blocked] = 0.0
                _, y, info = dposv(jac @ jac.T + (opt.damping + 0.5 * sq) * eye, err)
                if info != 0:
                    break
                dq = jac.T @ y
            big = np.abs(dq).max()
            if big > opt.max_step:
                dq *= opt.max_step / big
            q = np.minimum(np.maximum(q + dq, lower), upper)
        return q, e_p, e_o, it, False

    def ik(
        self,
        target: ArrayLike,
        q_seed: ArrayLike | None = None,
        *,
        rng: np.random.Generator | None = None,
        options: IKOptions | None = None,
        limits: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> IKResult:
        """Numeric IK for the tool pose ``target`` (4, 4) in frame {0}.

        ``limits`` (lower (6,), upper (6,)) [rad]: narrower joint limits to stay within (a scene's; default the
        model's): the iterations are clamped into them and the restarts drawn from them.

        ``q_seed`` (6,) [rad] is the first start (clamped into the limits; ``ARM_HOME`` without it); each
        further attempt starts from a uniform random configuration drawn from ``rng``
        (``np.random.default_rng(0)`` without it, so results are repeatable). Never raises for an unsolvable
        target: see :class:`IKResult` ``success`` / ``message``.
        """
        opt = IKOptions() if options is None else options
        pose = as_pose(target)
        p_t = pose[:3, 3].copy()
        r_t = pose[:3, :3].copy()
        q0 = np.array(ARM_HOME, dtype=np.float64) if q_seed is None else self._q(q_seed, "q_seed")
        lower, upper = self.lower, self.upper
        if limits is not None:
            lower = np.maximum(self._q(limits[0], "limits[0]"), self.lower)
            upper = np.minimum(self._q(limits[1], "limits[1]"), self.upper)
            if np.any(lower > upper):
                raise ArmError(f"limits must satisfy lower <= upper within the model's; got {lower.tolist()}, "
                               f"{upper.tolist()}")
        q = np.minimum(np.maximum(q0, lower), upper)
        reason = unreachable_reason(pose, position_only=opt.position_only)
        if reason is not None:
            return IKResult(q, False, math.inf, math.inf, 0, 0, reason)
        gen = np.random.default_rng(0) if rng is None else rng
        best: tuple[float, NDArray[np.float64], float, float] | None = None
        total = 0
        for attempt in range(opt.max_restarts + 1):
            if attempt > 0:
                q = gen.uniform(lower, upper)
            q, e_p, e_o, its, ok = self._attempt(q, p_t, r_t, opt, lower, upper)
            total += its
            if ok:
                return IKResult(q, True, e_p, e_o, total, attempt, "")
            score = e_p + (0.0 if opt.position_only else 0.1 * e_o)  # 0.1 m per rad
            if best is None or score < best[0]:
                best = (score, q, e_p, e_o)
        assert best is not None
        _, q, e_p, e_o = best
        message = (
            f"target {_fmt(p_t)}: numeric IK did not converge within the joint limits after "
            f"{opt.max_restarts} restarts (best position error {e_p:.2e} m, orientation error {e_o:.2e} rad)"
        )
        return IKResult(q, False, e_p, e_o, total, opt.max_restarts, message)

    def solve_or_raise(
        self,
        target: ArrayLike,
        q_seed: ArrayLike | None = None,
        *,
        rng: np.random.Generator | None = None,
        options: IKOptions | None = None,
    ) -> IKResult:
        """:meth:`ik`, raising IKError when it fails. For a full pose the message says whether the closed
        form (:mod:`rrtcore.arm.pieper`) finds any solution within the limits (then only the search failed)."""
        result = self.ik(target, q_seed, rng=rng, options=options)
        if result.success:
            return result
        message = result.message
        if not math.isinf(result.position_error) and not (options is not None and options.position_only):
            n = len(ik_all(target))
            message += (
                f"; the closed form finds {n} solution(s) within the limits (use rrtcore.arm.pieper.ik_nearest)"
                if n
                else "; no configuration within the joint limits reaches this pose (the closed form finds none)"
            )
        raise IKError(message)
