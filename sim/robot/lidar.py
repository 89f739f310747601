"""A planar 360-degree lidar on MuJoCo's ray caster: one ``mujoco.mj_multiRay`` call per scan.

Beams lie in the x-y plane of the sensor frame, at angles ``-pi + 2 pi i / n`` (i = 0..n-1, so the end
``+pi`` is excluded), counter-clockwise about the frame's z axis; angle 0 is the frame's +x axis. Ranges
follow ROS REP 117: a return in ``[min_range, max_range]`` is its distance [m], no return within
``max_range`` is ``+inf``, a return closer than ``min_range`` is ``-inf``.

Robot geoms are not hit: geoms in ``exclude_group`` (the robot's geom group by default) are masked out
through ``mj_multiRay``'s ``geomgroup`` argument. Static (world body) geoms are included.

The scan uses the geom and sensor poses stored in ``data`` (``data.geom_xpos``, ``data.site_xpos``, ...), so
``data`` must have current kinematics: call it after ``mujoco.mj_forward`` or ``mujoco.mj_kinematics``. After
``mujoco.mj_step`` those poses belong to the state at the *start* of the step (MuJoCo computes positions
before integrating), i.e. one timestep behind ``data.qpos``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrtcore.validate import check_integer, check_number

from .constants import LIDAR_MAX_RANGE, LIDAR_MIN_RANGE, NAMES, ROBOT_GEOM_GROUP

__all__ = ["N_GEOM_GROUPS", "Lidar", "LidarError"]

N_GEOM_GROUPS = 6
"""MuJoCo's number of geom groups a ray caster can mask (``mjNGROUP``)."""


class LidarError(ValueError):
    """An invalid lidar option or frame; the message names the argument, its value and the valid choices."""


def _names(model: mujoco.MjModel, objtype: mujoco.mjtObj, count: int) -> list[str]:
    return [n for n in (mujoco.mj_id2name(model, objtype, i) for i in range(count)) if n]


class Lidar:
    """A planar lidar in a compiled MuJoCo model.

    Args:
        model: the compiled model.
        frame: where the sensor is: a site name, else a body name (the body's frame, ``data.xpos``/``xmat``;
            sites are looked up first), or a fixed world pose: a (3,) position [m] (axes aligned with the
            world's) or a (4, 4) homogeneous transform sensor -> world. Defaults to the robot's lidar site.
        n_beams: number of beams, >= 1.
        max_range: [m] farthest return; beyond it a beam reports ``+inf``.
        min_range: [m] closest return, in [0, max_range); closer hits report ``-inf``.
        noise_std: [m] standard deviation of the zero-mean Gaussian noise added to every return, >= 0. A
            noisy range that leaves ``[min_range, max_range]`` becomes ``-inf`` / ``+inf``.
        exclude_group: geom group(s) the beams pass through (0..5), or None to hit every group. Defaults
            to the robot's geom group.
        exclude_body: a body (name or id) whose geoms the beams pass through, or None; ``mj_multiRay``
            takes one such body.
        rng: seed or Generator of the noise.

    Attributes:
        angles: (n_beams,) [rad] beam angles in the sensor frame, ascending from ``-pi``.
        angle_min: [rad] ``-pi``.
        angle_increment: [rad] ``2 pi / n_beams``.

    Raises:
        LidarError: an invalid argument, or a frame name that is neither a site nor a body (the message
            lists the model's sites and bodies).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        frame: str | ArrayLike = NAMES.lidar_site,
        n_beams: int = 360,
        max_range: float = LIDAR_MAX_RANGE,
        min_range: float = LIDAR_MIN_RANGE,
        noise_std: float = 0.0,
        exclude_group: int | Sequence[int] | None = ROBOT_GEOM_GROUP,
        exclude_body: str | int | None = None,
        rng: int | np.random.Generator | None = None,
    ) -> None:
        check_integer(n_beams, "Lidar: n_beams", low=1, error=LidarError)
        check_number(max_range, "Lidar: max_range", low=0.0, strict=True, unit=" [m]", error=LidarError)
        check_number(min_range, "Lidar: min_range", unit=" [m]", error=LidarError)
        check_number(noise_std, "Lidar: noise_std", low=0.0, unit=" [m]", error=LidarError)
        if not 0.0 <= min_range < max_range:
            raise LidarError(f"Lidar: min_range must be in [0, max_range={max_range!r}) [m], got {min_range!r}")

        self.model = model
        self.n_beams = int(n_beams)
        self.max_range = float(max_range)
        self.min_range = float(min_range)
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(rng)
        self.angle_increment = 2.0 * math.pi / self.n_beams
        self.angle_min = -math.pi
        self.angles: NDArray[np.float64] = self.angle_min + self.angle_increment * np.arange(self.n_beams)
        self.angles.setflags(write=False)

        groups = () if exclude_group is None else (
            (exclude_group,) if isinstance(exclude_group, int | np.integer) else tuple(exclude_group))
        self.geomgroup = np.ones(N_GEOM_GROUPS, dtype=np.uint8)
        for g in groups:
            if isinstance(g, bool) or not isinstance(g, int | np.integer) or not 0 <= g < N_GEOM_GROUPS:
                raise LidarError(f"Lidar: exclude_group must be geom groups in 0..{N_GEOM_GROUPS - 1} or None, "
                                 f"got {exclude_group!r}")
            self.geomgroup[g] = 0
        self.exclude_group = tuple(int(g) for g in groups)
        self.bodyexclude = self._body_id(exclude_body)

        self._site = self._body = -1
        self._fixed_pos: NDArray[np.float64] | None = None
        self._fixed_rot: NDArray[np.float64] | None = None
        if isinstance(frame, str):
            self._site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, frame)
            if self._site < 0:
                self._body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, frame)
            if self._site < 0 and self._body < 0:
                raise LidarError(
                    f"Lidar: no site or body named {frame!r}; sites: "
                    f"{', '.join(_names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)) or '(none)'}; bodies: "
                    f"{', '.join(_names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)) or '(none)'}")
        else:
            f = np.asarray(frame, dtype=np.float64)
            if f.shape == (3,):
                pos, rot = f.copy(), np.eye(3)
            elif f.shape == (4, 4):
                pos, rot = f[:3, 3].copy(), f[:3, :3].copy()
                if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0.0:
                    raise LidarError("Lidar: a (4, 4) frame must hold a rotation (orthonormal, det +1)")
            else:
                raise LidarError(f"Lidar: frame must be a site or body name, a (3,) position or a (4, 4) "
                                 f"transform, got an array of shape {f.shape}")
            if not np.isfinite(pos).all():
                raise LidarError(f"Lidar: frame position must be finite, got {pos.tolist()}")
            self._fixed_pos, self._fixed_rot = pos, np.ascontiguousarray(rot)
        self.frame = frame

        # Preallocated buffers: the beam directions in the sensor frame and the ray caster's outputs.
        self._local = np.stack([np.cos(self.angles), np.sin(self.angles), np.zeros(self.n_beams)], axis=1)
        self._vec = np.zeros(3 * self.n_beams)  # (3n,) world directions, filled in place each scan
        self._vec3 = self._vec.reshape(self.n_beams, 3)
        self._dist = np.zeros(self.n_beams)
        self._geomid = np.zeros(self.n_beams, dtype=np.int32)

    def _body_id(self, body: str | int | None) -> int:
        if body is None:
            return -1
        if isinstance(body, str):
            bid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, body)
        elif isinstance(body, int | np.integer) and not isinstance(body, bool):
            bid = int(body) if 0 <= int(body) < self.model.nbody else -1
        else:
            bid = -1
        if bid < 0:
            raise LidarError(f"Lidar: exclude_body {body!r} is not a body of the model; bodies: "
                             f"{', '.join(_names(self.model, mujoco.mjtObj.mjOBJ_BODY, self.model.nbody))}")
        return int(bid)

    def pose(self, data: mujoco.MjData) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(position (3,) [m], rotation (3, 3) sensor -> world) of the sensor frame in ``data`` (views for
        site and body frames: copy them to keep them)."""
        if self._site >= 0:
            return data.site_xpos[self._site], data.site_xmat[self._site].reshape(3, 3)
        if self._body >= 0:
            return data.xpos[self._body], data.xmat[self._body].reshape(3, 3)
        assert self._fixed_pos is not None and self._fixed_rot is not None
        return self._fixed_pos, self._fixed_rot

    def pose2d(self, data: mujoco.MjData) -> tuple[float, float, float]:
        """(x [m], y [m], yaw [rad]) of the sensor frame in the world's x-y plane."""
        pos, rot = self.pose(data)
        return float(pos[0]), float(pos[1]), math.atan2(float(rot[1, 0]), float(rot[0, 0]))

    def cast(self, data: mujoco.MjData) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
        """The raw ray cast: (distances (n,) [m], -1 for no hit within ``max_range``; geom ids (n,), -1 for
        no hit). Buffers owned by the lidar, overwritten by the next call."""
        pos, rot = self.pose(data)
        np.matmul(self._local, rot.T, out=self._vec3)  # world direction of each beam
        mujoco.mj_multiRay(self.model, data, pos, self._vec, self.geomgroup, 1, self.bodyexclude,
                           self._geomid, self._dist, None, self.n_beams, self.max_range)
        return self._dist, self._geomid

    def scan(self, data: mujoco.MjData) -> NDArray[np.float32]:
        """(n_beams,) float32 ranges [m] at ``self.angles``: ``+inf`` for no return within ``max_range``,
        ``-inf`` for a return closer than ``min_range``, noise added when ``noise_std`` > 0."""
        dist, _ = self.cast(data)
        hit = dist >= 0.0
        r = dist + self.rng.normal(0.0, self.noise_std, self.n_beams) if self.noise_std > 0.0 else dist.copy()
        r[~hit | (r > self.max_range)] = np.inf
        r[hit & (r < self.min_range)] = -np.inf
        return r.astype(np.float32)

    def endpoints(self, data: mujoco.MjData, ranges: ArrayLike) -> NDArray[np.float64]:
        """(n, 3) world points [m] of the finite ``ranges`` (n,) of a scan taken at the current pose; NaN rows
        where the range is not finite."""
        r = np.asarray(ranges, dtype=np.float64).reshape(self.n_beams)
        pos, rot = self.pose(data)
        pts = pos + (self._local @ rot.T) * r[:, None]
        pts[~np.isfinite(r)] = np.nan
        return pts

    def __repr__(self) -> str:
        return (f"Lidar(frame={self.frame!r}, n_beams={self.n_beams}, max_range={self.max_range:g}, "
                f"min_range={self.min_range:g}, noise_std={self.noise_std:g}, exclude_group={self.exclude_group})")
