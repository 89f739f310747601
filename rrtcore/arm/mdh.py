"""Modified DH (Craig) kinematics in plain numpy: one link transform, the forward kinematics of the arm.

Convention: ``T(i-1, i) = RotX(alpha_i) TransX(a_i) RotZ(theta_i) TransZ(d_i)`` with
``theta_i = q_i + theta_offset_i``. All transforms are (4, 4) homogeneous matrices (metres, radians);
"base" here means the arm's MDH frame {0}, not the mobile base.
"""

from __future__ import annotations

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


def _check_q(q: ArrayLike, n: int) -> NDArray[np.float64]:
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (n,):
        raise ValueError(f"joint vector must have shape (..., {n}); got shape {q.shape}")
    return q


def fk_mdh_batch(
    q: ArrayLike, table: Sequence[MDHRow] = MDH_TABLE, tool: ArrayLike = TOOL_TRANSFORM
) -> NDArray[np.float64]:
    """Vectorised forward kinematics: q (..., n) [rad] -> (..., n + 1, 4, 4).

    Entry i (0-based, i < n) is frame {0} -> frame {i+1}; the last entry is frame {0} -> tool frame.
    """
    alpha, a, offset, d = mdh_arrays(table)
    n = alpha.shape[0]
    q = _check_q(q, n)
    links = mdh_transform(alpha, a, q + offset, d)  # (..., n, 4, 4)
    out = np.empty((*q.shape[:-1], n + 1, 4, 4))
    acc = np.broadcast_to(np.eye(4), (*q.shape[:-1], 4, 4))
    for i in range(n):
        acc = acc @ links[..., i, :, :]
        out[..., i, :, :] = acc
    out[..., n, :, :] = acc @ np.asarray(tool, dtype=np.float64)
    return out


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
