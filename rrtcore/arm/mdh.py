"""Modified DH (Craig) kinematics in plain numpy: one link transform, and *the* forward kinematics of the arm.

Convention: ``T(i-1, i) = RotX(alpha_i) TransX(a_i) RotZ(theta_i) TransZ(d_i)`` with
``theta_i = q_i + theta_offset_i``. All transforms are (4, 4) homogeneous matrices (metres, radians);
"base" here means the arm's MDH frame {0}, not the mobile base.

:func:`fk_mdh_batch` is the one forward kinematics of the package: the collision model, the task-space IK
checks, the closed-form IK's verification and the recording all call it. It writes each link as
``T(i-1, i)(q_i) = P_i RotZ(q_i) = K0_i + cos(q_i) K1_i + sin(q_i) K2_i`` (``P_i``: the placement at q = 0,
:func:`joint_placements`; the K terms are worked out once per table) and multiplies the chain out, vectorised
over any leading batch shape.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import MDH_TABLE, TOOL_TRANSFORM, MDHRow

__all__ = [
    "MDHKinematics",
    "fk_mdh",
    "fk_mdh_batch",
    "joint_placements",
    "link_terms",
    "mdh_arrays",
    "mdh_transform",
]


def mdh_transform(alpha: ArrayLike, a: ArrayLike, theta: ArrayLike, d: ArrayLike) -> NDArray[np.float64]:
    """The MDH link transform ``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)``.

    alpha, theta in [rad]; a, d in [m]. Scalars give a (4, 4) matrix; arrays broadcast together and give
    (..., 4, 4).
    """
    alpha, a, theta, d = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (alpha, a, theta, d)))
    ca, sa = np.cos(alpha), np.sin(alpha)
    ct, st = np.cos(theta), np.sin(theta)
    out = np.zeros((*alpha.shape, 4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -st
    out[..., 0, 3] = a
    out[..., 1, 0] = st * ca
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = -sa
    out[..., 1, 3] = -sa * d
    out[..., 2, 0] = st * sa
    out[..., 2, 1] = ct * sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = ca * d
    out[..., 3, 3] = 1.0
    return out


def mdh_arrays(table: Sequence[MDHRow] = MDH_TABLE) -> tuple[NDArray[np.float64], ...]:
    """The table as four (n,) arrays: (alpha [rad], a [m], theta_offset [rad], d [m])."""
    names = ("alpha", "a", "theta_offset", "d")
    return tuple(np.array([getattr(row, f) for row in table], dtype=np.float64) for f in names)


def joint_placements(table: Sequence[MDHRow] = MDH_TABLE) -> NDArray[np.float64]:
    """(n, 4, 4) the transforms T(i-1, i) at q = 0 (theta = offset): where joint i's frame sits in frame i-1.

    Joint i then rotates about the z axis of that frame: ``T(i-1, i)(q) = placement_i @ RotZ(q_i)``.
    """
    alpha, a, offset, d = mdh_arrays(table)
    return mdh_transform(alpha, a, offset, d)


_EYE4 = np.eye(4)


def _check_q(q: ArrayLike, n: int) -> NDArray[np.float64]:
    q = q if isinstance(q, np.ndarray) and q.dtype == np.float64 else np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (n,):
        raise ValueError(f"joint vector must have shape (..., {n}); got shape {q.shape}")
    return q


@functools.lru_cache(maxsize=8)
def _link_terms(table: tuple[MDHRow, ...]) -> NDArray[np.float64]:
    """(3, n, 4, 4) K with ``T(i-1, i)(q_i) = K[0, i] + cos(q_i) K[1, i] + sin(q_i) K[2, i]``, read-only."""
    placements = joint_placements(table)  # T(i-1, i) at q = 0; joint i then turns about its z
    z0, zc, zs = np.diag([0.0, 0.0, 1.0, 1.0]), np.diag([1.0, 1.0, 0.0, 0.0]), np.zeros((4, 4))
    zs[0, 1], zs[1, 0] = -1.0, 1.0
    terms = np.stack([placements @ z for z in (z0, zc, zs)])
    terms.setflags(write=False)
    return terms


def fk_mdh_batch(
    q: ArrayLike, table: Sequence[MDHRow] = MDH_TABLE, tool: ArrayLike = TOOL_TRANSFORM
) -> NDArray[np.float64]:
    """Vectorised forward kinematics: q (..., n) [rad] -> (..., n + 1, 4, 4).

    Entry i (0-based, i < n) is frame {0} -> frame {i+1}; the last entry is frame {0} -> tool frame.
    """
    terms = _TERMS if table is MDH_TABLE else _link_terms(tuple(table))
    n = terms.shape[1]
    q = _check_q(q, n)
    c, s = np.cos(q)[..., None, None], np.sin(q)[..., None, None]
    links = terms[0] + c * terms[1] + s * terms[2]  # (..., n, 4, 4)
    out = np.empty((*q.shape[:-1], n + 1, 4, 4))
    if q.ndim == 1:  # one configuration: 4 x 4 dot products, about 3x cheaper than batched matmul
        acc = links[0]
        out[0] = acc
        for i in range(1, n):
            acc = acc.dot(links[i])
            out[i] = acc
    else:
        acc = links[..., 0, :, :]
        out[..., 0, :, :] = acc
        for i in range(1, n):
            acc = acc @ links[..., i, :, :]
            out[..., i, :, :] = acc
    if tool is TOOL_TRANSFORM and _TOOL_IS_IDENTITY:
        out[..., n, :, :] = acc
    else:
        tool = np.asarray(tool, dtype=np.float64)
        out[..., n, :, :] = acc if np.array_equal(tool, _EYE4) else acc @ tool
    return out


_TERMS = _link_terms(MDH_TABLE)


def link_terms() -> NDArray[np.float64]:
    """(3, 6, 4, 4) read-only K of the arm's MDH table: ``T(i-1, i)(q_i) = K[0, i] + cos q_i K[1, i] +
    sin q_i K[2, i]`` (what compiled kernels multiply out)."""
    return _TERMS
_TOOL_IS_IDENTITY = bool(np.array_equal(TOOL_TRANSFORM, _EYE4))


class MDHKinematics(NamedTuple):
    """Result of :func:`fk_mdh`: ``frames[i]`` is frame {0} -> frame {i+1} (4, 4); ``ee`` is {0} -> tool."""

    frames: list[NDArray[np.float64]]
    ee: NDArray[np.float64]


def fk_mdh(q: ArrayLike, table: Sequence[MDHRow] = MDH_TABLE, tool: ArrayLike = TOOL_TRANSFORM) -> MDHKinematics:
    """Forward kinematics of one configuration q (n,) [rad]: the plain product of the MDH transforms.

    Returns the n frame transforms base -> frame i (i = 1..n) and the end-effector (tool) pose, all (4, 4)
    in the arm's frame {0}. ``frames, ee = fk_mdh(q)`` unpacks it.
    """
    q = _check_q(q, len(table))
    if q.ndim != 1:
        raise ValueError(f"fk_mdh takes one configuration of shape ({len(table)},); use fk_mdh_batch for {q.shape}")
    all_frames = fk_mdh_batch(q, table, tool)
    return MDHKinematics(frames=list(all_frames[:-1]), ee=all_frames[-1])
