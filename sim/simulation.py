"""The stepping loop: one MuJoCo model of a world with the robot (or a fleet of them), driven by base and arm
commands.

No bus here: the sim service wires this object to Zenoh. Time is sim time; the caller decides how
fast to step it (real time, a factor, or as fast as possible).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray

from .robot.constants import (
    ARM_KP,
    ARM_KV,
    ARM_LOWER_LIMITS,
    ARM_STOW,
    ARM_UPPER_LIMITS,
    BASE_ACCEL_LIMITS,
    BASE_VELOCITY_LIMITS,
    ROBOT_GEOM_GROUP,
)
from .robot.model import RobotIndices, base_twist_to_ctrl, fleet_prefix, fleet_size
from .worlds.doors import DOOR_NAME
from .worlds.movers import MOVER_NAME
from .worlds.moving import step_moving_obstacles

if TYPE_CHECKING:
    from .worlds.doors import Doors
    from .worlds.movers import Movers

__all__ = ["CMD_TIMEOUT_S", "Contact", "ContactKind", "RobotState", "Scanner", "Simulation", "contact_kind"]

ContactKind = Literal["world", "robot", "mover", "door"]

#: A base command older than this (sim time) is dropped and the base brakes to a stop.
CMD_TIMEOUT_S = 0.5


class Scanner(Protocol):
    """What the sim needs from a lidar: ranges (n,) [m] (inf: no return) from the current state."""

    angles: NDArray[np.float64]
    max_range: float

    def scan(self, data: mujoco.MjData) -> NDArray[np.float32]: ...


@dataclass(frozen=True)
class Contact:
    """A contact between a robot geom and a world geom (the floor excluded), or between two robots of a fleet
    (``other`` >= 0: ``world_geom`` is then the other robot's geom)."""

    robot_geom: str
    world_geom: str
    position: tuple[float, float, float]
    depth: float  # penetration [m] (> 0 when the geoms overlap)
    robot: int = 0  # the fleet index of the robot whose geom ``robot_geom`` is
    other: int = -1  # the other robot's fleet index, -1: the world
    kind: ContactKind = "world"  # "robot" when other >= 0, else contact_kind(world_geom)


def contact_kind(world_geom: str) -> ContactKind:
    """What a world geom is, by its name: ``"mover"`` (a person, ``mover_<i>``: :mod:`sim.worlds.movers`), ``"door"``
    (``door_<i>``: :mod:`sim.worlds.doors`) or ``"world"`` (walls, furniture, anything else)."""
    if world_geom.startswith(MOVER_NAME.format("")):
        return "mover"
    if world_geom.startswith(DOOR_NAME.format("")):
        return "door"
    return "world"


@dataclass
class RobotState:
    """One robot of the simulation: where it lives in the model, its lidar and its command state."""

    index: int
    idx: RobotIndices
    lidar: Scanner | None = None
    cmd: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # body-frame twist asked for
    cmd_time: float = -math.inf
    applied: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # being applied (accel limited)
    traj: tuple[float, NDArray[np.float64], NDArray[np.float64]] | None = None
    traj_qd: NDArray[np.float64] | None = None  # (n, 6) [rad/s] for the velocity feedforward


class Simulation:
    """A world with one robot or a fleet. ``model``: the world with the robot(s) as a ``mujoco.MjSpec``
    (:func:`sim.worlds.world_spec`, ``robots=N`` for a fleet), a compiled ``mujoco.MjModel``, or MJCF text.

    Every per-robot method takes ``robot`` (the index in the fleet, default 0: a one-robot sim's only one).

    Args:
        start: initial base pose (x [m], y [m], yaw [rad]) of robot 0.
        lidar_factory: builds a robot's lidar from the compiled model and the robot's indices (optional).
        floor_geom: the floor's geom name, ignored in contact reports.
        starts: every robot's initial pose (a fleet's; overrides ``start``), one per robot of the model.
        movers: people walking in the world (:class:`sim.worlds.movers.Movers`; the model built with
            :func:`sim.worlds.movers.add_movers`), stepped by :meth:`step`; they yield to every robot.
        doors: doors closing and opening (:class:`sim.worlds.doors.Doors`; the model built with
            :func:`sim.worlds.doors.add_doors`), stepped by :meth:`step`; they never close onto a robot or a person.
    """

    def __init__(self, model: mujoco.MjSpec | mujoco.MjModel | str, start: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 lidar_factory: Callable[[mujoco.MjModel, RobotIndices], Scanner] | None = None,
                 floor_geom: str = "floor", starts: Sequence[tuple[float, float, float]] | None = None,
                 movers: Movers | None = None, doors: Doors | None = None) -> None:
        if isinstance(model, mujoco.MjSpec):
            model = model.compile()
        elif isinstance(model, str):
            model = mujoco.MjModel.from_xml_string(model)
        self.model: mujoco.MjModel = model
        self.data = mujoco.MjData(self.model)
        n = fleet_size(self.model)
        starts = list(starts) if starts is not None else [start]
        if len(starts) != n:
            raise ValueError(f"the model holds {n} robot(s) but {len(starts)} start pose(s) were given")
        self.robots: list[RobotState] = []
        for i in range(n):
            idx = RobotIndices.from_model(self.model, fleet_prefix(i))
            self.robots.append(RobotState(i, idx, lidar_factory(self.model, idx) if lidar_factory else None))
        self.idx = self.robots[0].idx
        self.lidar = self.robots[0].lidar
        self.dt = float(self.model.opt.timestep)
        self._floor = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, floor_geom)
        self._robot_geom = self.model.geom_group == ROBOT_GEOM_GROUP  # (ngeom,) bool
        roots = {r.idx.base_body: r.index for r in self.robots}
        # (ngeom,) the fleet index of the robot a geom belongs to, -1 for the world's
        self._geom_robot = np.array([roots.get(int(self.model.body_rootid[b]), -1) for b in self.model.geom_bodyid])
        self.movers = movers
        self.doors = doors
        self.reset(starts)

    # -- state ------------------------------------------------------------------------------------
    def reset(self, start: tuple[float, float, float] | Sequence[tuple[float, float, float]]) -> None:
        """Put the base(s) at ``start`` (one pose for robot 0, or one per robot) with the arm stowed
        (``ARM_STOW``), at rest, time 0."""
        starts = [start] if np.ndim(start) == 1 else list(start)  # type: ignore[list-item]
        mujoco.mj_resetData(self.model, self.data)
        for r, pose in zip(self.robots, starts, strict=False):
            self.data.qpos[r.idx.base_qpos] = pose
            self.data.qpos[r.idx.arm_qpos] = ARM_STOW
            self.data.ctrl[r.idx.arm_ctrl] = ARM_STOW
            r.cmd[:] = 0.0
            r.applied[:] = 0.0
            r.cmd_time = -math.inf
            r.traj = None
        if self.movers is not None:
            self.movers.place(self.model, self.data)
        if self.doors is not None:
            self.doors.place(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """Sim time [s]."""
        return float(self.data.time)

    @property
    def time_ns(self) -> int:
        """Sim time [ns]."""
        return round(self.data.time * 1e9)

    def base_pose(self, robot: int = 0) -> tuple[float, float, float]:
        """(x [m], y [m], yaw [rad]) of the base in the world."""
        x, y, yaw = self.data.qpos[self.robots[robot].idx.base_qpos]
        return float(x), float(y), float(math.atan2(math.sin(yaw), math.cos(yaw)))

    def base_twist(self, robot: int = 0) -> tuple[float, float, float]:
        """Body-frame velocity (vx [m/s], vy [m/s], wz [rad/s]) of the base."""
        idx = self.robots[robot].idx
        vxw, vyw, wz = self.data.qvel[idx.base_dof]
        yaw = float(self.data.qpos[idx.base_qpos[2]])
        c, s = math.cos(yaw), math.sin(yaw)
        return float(c * vxw + s * vyw), float(-s * vxw + c * vyw), float(wz)

    def joint_state(self, robot: int = 0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Arm joint positions [rad] and velocities [rad/s], (6,) each."""
        idx = self.robots[robot].idx
        return self.data.qpos[idx.arm_qpos].copy(), self.data.qvel[idx.arm_dof].copy()

    def lidar_pose(self, robot: int = 0) -> tuple[float, float, float]:
        """World (x, y, yaw) of the lidar site."""
        site = self.robots[robot].idx.lidar_site
        pos = self.data.site_xpos[site]
        mat = self.data.site_xmat[site].reshape(3, 3)
        return float(pos[0]), float(pos[1]), float(math.atan2(mat[1, 0], mat[0, 0]))

    # -- commands ---------------------------------------------------------------------------------
    def command_base(self, vx: float, vy: float, wz: float, robot: int = 0) -> bool:
        """Body-frame velocity command, clipped to the base limits; expires after CMD_TIMEOUT_S of sim time.
        Returns True when the command exceeded the limits and was clipped. Raises ValueError for a non-finite
        command (the base keeps the last valid one: a nan must never reach the physics)."""
        cmd = np.array([vx, vy, wz], dtype=float)
        if not np.all(np.isfinite(cmd)):
            raise ValueError(f"base command ({vx}, {vy}, {wz}) is not finite")
        clipped = np.clip(cmd, -BASE_VELOCITY_LIMITS, BASE_VELOCITY_LIMITS)
        r = self.robots[robot]
        r.cmd[:] = clipped
        r.cmd_time = self.time
        return bool(np.any(clipped != cmd))

    def command_arm(self, t: NDArray[np.float64], q: NDArray[np.float64], qd: NDArray[np.float64] | None = None,
                    robot: int = 0) -> None:
        """Follow a timed joint trajectory ``q`` (n, 6) at times ``t`` (n,) [s from now] (linear between
        samples, held at the end). With the velocities ``qd`` (n, 6) [rad/s] the servo gets a velocity
        feedforward: a position servo with damping ``ARM_KV`` lags ``ARM_KV / ARM_KP * qd`` behind a moving
        reference (25 ms x 2 rad/s = 50 mrad), so the command leads by that much. Raises ValueError for a
        malformed or out-of-limits trajectory."""
        t = np.asarray(t, dtype=float)
        q = np.asarray(q, dtype=float)
        if t.ndim != 1 or q.shape != (t.shape[0], 6) or t.shape[0] == 0:
            raise ValueError(f"arm trajectory needs t (n,) and q (n, 6), got {t.shape} and {q.shape}")
        if np.any(np.diff(t) < 0) or not np.all(np.isfinite(q)) or not np.all(np.isfinite(t)):
            raise ValueError("arm trajectory times must be finite and non-decreasing, positions finite")
        if np.any(q < ARM_LOWER_LIMITS - 1e-9) or np.any(q > ARM_UPPER_LIMITS + 1e-9):
            raise ValueError("arm trajectory leaves the joint limits")
        qd_arr = None if qd is None else np.asarray(qd, dtype=float)
        if qd_arr is not None and (qd_arr.shape != q.shape or not np.all(np.isfinite(qd_arr))):
            raise ValueError(f"arm trajectory velocities need shape {q.shape} and finite values, got {qd_arr.shape}")
        r = self.robots[robot]
        r.traj = (self.time, t, q)
        r.traj_qd = qd_arr

    def arm_busy(self, robot: int = 0) -> bool:
        """True while an arm trajectory is still running."""
        traj = self.robots[robot].traj
        return traj is not None and self.time - traj[0] <= traj[1][-1]

    def arm_reference(self, robot: int = 0) -> NDArray[np.float64] | None:
        """(6,) [rad] where the running arm trajectory wants the joints now (None without a trajectory)."""
        traj = self.robots[robot].traj
        if traj is None:
            return None
        t0, t, q = traj
        s = self.time - t0
        return np.array([np.interp(s, t, q[:, j]) for j in range(6)])

    def arm_tracking_error(self, robot: int = 0) -> float | None:
        """[rad] the largest joint deviation from the trajectory's reference now (None without one)."""
        ref = self.arm_reference(robot)
        return None if ref is None else float(np.max(np.abs(self.joint_state(robot)[0] - ref)))

    # -- stepping ---------------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps, applying the commands. People and doors move once per call, by
        ``n`` timesteps, before the physics."""
        if self.movers is not None or self.doors is not None:
            robot_xy = np.array([self.data.qpos[r.idx.base_qpos[:2]] for r in self.robots])  # (k, 2) [m]
            step_moving_obstacles(self.model, self.data, n * self.dt, robot_xy, self.movers, self.doors)
        for _ in range(n):
            for r in self.robots:
                self._apply_commands(r)
            mujoco.mj_step(self.model, self.data)

    def _apply_commands(self, r: RobotState) -> None:
        target = r.cmd if self.time - r.cmd_time <= CMD_TIMEOUT_S else np.zeros(3)
        dv = np.clip(target - r.applied, -BASE_ACCEL_LIMITS * self.dt, BASE_ACCEL_LIMITS * self.dt)
        r.applied += dv
        yaw = float(self.data.qpos[r.idx.base_qpos[2]])
        self.data.ctrl[r.idx.base_ctrl] = base_twist_to_ctrl(r.applied, yaw)
        if r.traj is not None:
            ref = self.arm_reference(r.index)
            if r.traj_qd is not None:
                t0, t, _ = r.traj
                s = self.time - t0
                qd_ref = np.array([np.interp(s, t, r.traj_qd[:, j]) for j in range(6)])
                ref = ref + (ARM_KV / ARM_KP) * qd_ref
            self.data.ctrl[r.idx.arm_ctrl] = ref

    def scan(self, robot: int = 0) -> NDArray[np.float32]:
        """A lidar scan of robot ``robot`` at the current state (needs a lidar)."""
        lidar = self.robots[robot].lidar
        if lidar is None:
            raise RuntimeError("this simulation has no lidar")
        return lidar.scan(self.data)

    def contacts(self) -> list[Contact]:
        """Contacts of robot geoms with world geoms (not the floor), and between two robots of a fleet, at the
        current state."""
        out = []
        model, data = self.model, self.data
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if self._floor in (g1, g2):
                continue
            o1, o2 = int(self._geom_robot[g1]), int(self._geom_robot[g2])
            if o1 == o2:  # the world with itself, or a robot with itself
                continue
            robot, world = (g1, g2) if o1 >= 0 and (o2 < 0 or o1 < o2) else (g2, g1)
            other = int(self._geom_robot[world])
            world_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, world) or f"geom{world}"
            out.append(Contact(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, robot) or f"geom{robot}",
                               world_name, tuple(float(v) for v in c.pos), float(-c.dist), int(self._geom_robot[robot]),
                               other, "robot" if other >= 0 else contact_kind(world_name)))
        return out
