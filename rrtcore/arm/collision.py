"""The arm's collision model: FCL capsules and cylinders for the links and tool, the base and scene as static boxes.

Geometry (all in MDH frame {0}, metres). Each link i = 0..6 of :func:`rrtcore.arm.description.link_shapes` is its
housing, an FCL cylinder along frame {i}'s z axis centred at its origin, plus (where it has one) its segment, an
FCL capsule of the link radius from frame {i}'s origin to the next frame's origin: the MuJoCo model's shapes. The
tool is a cylinder along z6 from the flange face (:class:`ToolGeometry`; default a ``TOOL_RADIUS`` x
``TOOL_LENGTH`` gripper stub). The mobile base is a static box below frame {0} (:func:`base_box`); an optional
``table`` box and the scene's obstacles (:mod:`rrtcore.arm.obstacles`) are static too.

Allowed-collision convention. Self-collision is checked between the *parts* (housing, segment, tool) of
non-adjacent bodies; the bodies are link0..link6 and the tool, adjacent means (link i, link i+1) or (link6, tool).
A part pair of non-adjacent bodies is also allowed when it overlaps at *every* one of ``ACM_SAMPLES`` seeded
uniform in-limit configurations (and q = 0): those overlap by construction (link0's column with link2's housing
and segment at the shoulder, link3's forearm with link5's housing and segment at the wrist centre, link5's segment
with the tool). Every other part pair is checked. At q = 0 and ``ARM_STOW`` the closest checked pairs are the
wrist ones (link3's forearm to link6's flange 12 mm, link4's housing to the flange 17 mm). Within the joint
limits the model self-collides when the wrist bends past |q5| = 111 deg (the flange meets the forearm) and when
the elbow folds below q3 = -70 deg (the wrist meets the shoulder). Against the base, link0 and link1 are allowed.

Clearance convention. ``clearance`` [m] is a margin to the *environment* (obstacles, table, base): a
configuration is valid only if every part is farther than ``clearance`` from each of them. It is implemented by
inflation (:meth:`~rrtcore.arm.obstacles.BoxObstacle.inflated`: boxes grow by ``clearance`` per face, spheres'
radii by ``clearance``, cylinders' radii by ``clearance`` and heights by ``2 clearance``): exact for spheres,
conservative by at most ``(sqrt(3) - 1) clearance`` at box corners and cylinder rims. Self-collision has no
margin (contact at distance 0): with the wrist parts structurally 12-17 mm apart, a larger self margin would
forbid the straight wrist.

How a check runs: a numpy forward kinematics gives the world centre and axis of every part, hence its exact
AABB; every checked pair whose AABBs overlap goes to FCL ``collide`` (after that pair's FCL transforms are set).
Part pairs whose relative pose depends on one joint only (the parts are solids of revolution about the other
joints' axes: the wrist pairs on q5, link4's housing against link2 on q3, link3's housing against link0 on q2)
are not sent to FCL: their colliding intervals of that joint angle are computed once per tool by FCL on a
``_LOOKUP_GRID``-point circle (6 mrad apart) refined by bisection, and looked up (a colliding interval narrower
than the grid, a contact of micrometres, would be missed). An :class:`ArmCollisionModel` owns mutable FCL
objects: it is not thread-safe; build one per thread. Timings: ``python -m rrtcore.arm.bench_collision``.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..kernels.backend import BACKENDS, default_backend
from ..validate import check_number
from . import collision_filter as cf
from .constants import (
    ARM_DOF,
    ARM_LOWER_LIMITS,
    ARM_MOUNT_POS,
    ARM_MOUNT_YAW,
    ARM_UPPER_LIMITS,
    BASE,
    HOUSING_HALF_LENGTHS,
    NAMES,
)
from .description import link_shapes
from .errors import ArmCollisionError, ArmError, ArmSceneError
from .mdh import fk_mdh_batch, joint_placements, link_terms
from .obstacles import BoxObstacle, CylinderObstacle, Obstacle, SphereObstacle, obstacle_from_dict

__all__ = [
    "ACM_SAMPLES",
    "BODY_NAMES",
    "MIN_EDGE_STEP",
    "TOOL_LENGTH",
    "TOOL_OFFSET",
    "TOOL_RADIUS",
    "ArmCollisionModel",
    "CollisionPair",
    "CollisionReport",
    "ToolGeometry",
    "base_box",
]

TOOL_RADIUS = 0.02
"""[m] radius of the default tool, a gripper stub (the sim has no gripper; ``TOOL_TRANSFORM`` is identity)."""
TOOL_LENGTH = 0.06
"""[m] length of the default tool along z6, from the flange face outwards."""
TOOL_OFFSET = float(HOUSING_HALF_LENGTHS[ARM_DOF])
"""[m] where the tool starts on z6: the flange disc's outer face (link6's housing half-length, 8 mm)."""
MIN_EDGE_STEP = 0.005
"""[m] the default ``edge_free`` resolution when the clearance is smaller: ``max(clearance, MIN_EDGE_STEP)``."""
ACM_SAMPLES = 2000
"""Seeded in-limit configurations used to find the part pairs that overlap by construction."""
_ACM_SEED = 0
_LOOKUP_GRID = 1024  # points on the circle for the one-joint pair intervals (6 mrad apart)
_LOOKUP_PAD = 1e-7  # [rad] each colliding interval is widened by this on both sides
_SYM_TOL = 1e-9  # [m], [-] tolerance of the symmetry tests
_TWO_PI = 2.0 * math.pi

BODY_NAMES: tuple[str, ...] = (*NAMES.arm_links, "tool")
"""The collision bodies in order: link0..link6 (on MDH frames 0..6) and the tool (on frame 6)."""
_TOOL_BODY = len(NAMES.arm_links)
_BASE_ALLOWED_BODIES = (0, 1)  # link0 stands on the deck, link1 turns on it


@dataclass(frozen=True)
class ToolGeometry:
    """The tool as a cylinder along z6 from ``offset`` to ``offset + length`` [m], of ``radius`` [m].

    ``length = 0`` means no tool. Defaults: the gripper stub ``TOOL_RADIUS``, ``TOOL_LENGTH``, ``TOOL_OFFSET``.
    """

    radius: float = TOOL_RADIUS
    length: float = TOOL_LENGTH
    offset: float = TOOL_OFFSET

    def __post_init__(self) -> None:
        for name, positive in (("radius", True), ("length", False), ("offset", False)):
            check_number(getattr(self, name), low=0.0, strict=positive, unit=" [m]", got="; got",
                         error=lambda message, name=name: ArmSceneError(message, field=f"tool.{name}"))


def base_box() -> BoxObstacle:
    """The mobile base's box in frame {0}: ``BASE`` below the deck, frame {0} at ``ARM_MOUNT_POS`` on it."""
    quarter_turns = ARM_MOUNT_YAW / (math.pi / 2.0)
    if abs(quarter_turns - round(quarter_turns)) > 1e-9:
        raise ArmError(f"ARM_MOUNT_YAW = {ARM_MOUNT_YAW} rad is not a multiple of pi/2: the base box would tilt")
    c, s = math.cos(ARM_MOUNT_YAW), math.sin(ARM_MOUNT_YAW)
    centre = np.array([0.0, 0.0, BASE.clearance + BASE.height / 2.0]) - np.asarray(ARM_MOUNT_POS)
    rot_t = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # base-frame vectors -> frame {0}
    size = np.abs(rot_t) @ np.array([BASE.length, BASE.width, BASE.height])
    return BoxObstacle(tuple((rot_t @ centre).tolist()), tuple(size.round(12).tolist()))


class CollisionPair(NamedTuple):
    """A colliding pair: ``first`` a body (``BODY_NAMES``); ``second`` a body, "base", "table" or
    "obstacle[i]"; ``kind`` "self", "base", "table" or the obstacle's kind ("box", "sphere", "cylinder")."""

    first: str
    second: str
    kind: str

    @property
    def label(self) -> str:
        """E.g. ``link3 vs obstacle[1] (box)``, ``link5 vs link2 (self)``, ``tool vs base``."""
        if self.kind in ("base", "table"):
            return f"{self.first} vs {self.second}"
        return f"{self.first} vs {self.second} ({self.kind})"


@dataclass(frozen=True)
class CollisionReport:
    """Every colliding pair of one configuration ``q`` (6,) [rad], one per pair of bodies."""

    q: tuple[float, ...]
    pairs: tuple[CollisionPair, ...]

    @property
    def in_collision(self) -> bool:
        """Whether any pair collides."""
        return bool(self.pairs)

    def __str__(self) -> str:
        return "; ".join(p.label for p in self.pairs) if self.pairs else "collision-free"


# ------------------------------------------------------------------------------------------------- parts
class _Part(NamedTuple):
    """One FCL primitive of a body in its frame: centre (3,), unit axis (3,), half-length and radius [m]."""

    body: int
    frame: int  # MDH frame 0..6
    kind: str  # "housing", "segment", "tool"
    centre: tuple[float, float, float]
    axis: tuple[float, float, float]
    half_length: float  # capsule: half the segment (between the cap centres); cylinder: half the height
    radius: float
    capsule: bool

    @property
    def name(self) -> str:
        return f"{BODY_NAMES[self.body]}.{self.kind}"


def _parts(tool: ToolGeometry) -> tuple[_Part, ...]:
    """Each link's housing (cylinder) and segment (capsule), then the tool (cylinder); link0's first."""
    out = []
    for shape in link_shapes():
        i = shape.index
        out.append(_Part(i, i, "housing", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), shape.housing_half_length,
                         shape.radius, False))
        if shape.has_segment:
            end = np.asarray(shape.segment_end)
            out.append(_Part(i, i, "segment", tuple((end / 2.0).tolist()), tuple((end / shape.segment_length).tolist()),
                             shape.segment_length / 2.0, shape.radius, True))
    if tool.length > 0.0:
        out.append(_Part(_TOOL_BODY, ARM_DOF, "tool", (0.0, 0.0, tool.offset + tool.length / 2.0), (0.0, 0.0, 1.0),
                         tool.length / 2.0, tool.radius, False))
    return tuple(out)


def _fcl_part(part: _Part) -> fcl.CollisionObject:
    cls = fcl.Capsule if part.capsule else fcl.Cylinder
    return fcl.CollisionObject(cls(part.radius, 2.0 * part.half_length))


def _fcl_obstacle(ob: Obstacle) -> fcl.CollisionObject:
    if isinstance(ob, BoxObstacle):
        geom = fcl.Box(*ob.size)
    elif isinstance(ob, SphereObstacle):
        geom = fcl.Sphere(ob.radius)
    else:
        geom = fcl.Cylinder(ob.radius, ob.height)
    return fcl.CollisionObject(geom, fcl.Transform(np.array(ob.center)))


def _quaternion(ax: float, ay: float, az: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the shortest rotation taking z onto +-(ax, ay, az) (a unit vector).

    Capsules and cylinders are symmetric under z -> -z and about z, so the axis is flipped into z >= 0, where
    ``(1 + a_z, -a_y, a_x, 0) / sqrt(2 (1 + a_z))`` has no singularity.
    """
    if az < 0.0:
        ax, ay, az = -ax, -ay, -az
    w = 1.0 + az
    n = math.sqrt(2.0 * w)
    return (w / n, -ay / n, ax / n, 0.0)


def _place(obj: fcl.CollisionObject, centre: NDArray[np.float64], axis: Sequence[float]) -> None:
    obj.setQuatRotation(_quaternion(*axis))
    obj.setTranslation(centre)


def _aabb_extent(axis: NDArray[np.float64], half_length: NDArray[np.float64], r_capsule: NDArray[np.float64],
                 r_cylinder: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., 3, n) half-extents of the world AABBs of parts with unit axes (..., 3, n) [m]."""
    ext = half_length * np.abs(axis) + r_capsule
    ext += r_cylinder * np.sqrt(np.abs(1.0 - axis * axis))
    return ext


# ------------------------------------------------------------------------------------------- kinematics
def _chain(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """q (6,) or (B, 6) [rad] -> (..., 4, 24): the frames {0} -> {1..6} side by side, [F1 | F2 | ... | F6]."""
    frames = fk_mdh_batch(q)  # (..., 7, 4, 4): frames {1..6} and the tool
    if q.ndim == 1:
        return frames[:ARM_DOF].transpose(1, 0, 2).reshape(4, 4 * ARM_DOF)
    return frames[:, :ARM_DOF].transpose(0, 2, 1, 3).reshape(q.shape[0], 4, 4 * ARM_DOF)


# -------------------------------------------------------------------------------------- robot geometry
def _symmetric_about(part: _Part, origin: NDArray[np.float64], direction: NDArray[np.float64]) -> bool:
    """Whether ``part`` (in the same frame) is a solid of revolution about the line origin + t direction."""
    axis, centre = np.array(part.axis), np.array(part.centre) - origin
    return bool(np.linalg.norm(np.cross(axis, direction)) < _SYM_TOL
                and np.linalg.norm(np.cross(centre, direction)) < _SYM_TOL)


def _pair_joints(a: _Part, b: _Part) -> frozenset[int]:
    """The joints (1..6) the relative pose of parts a and b depends on, given their symmetries.

    Between frames fa < fb the joints fa+1..fb act; joint fb turns b about its own z (no effect when b is
    symmetric about z_fb), joint fa+1 turns everything past it about an axis fixed in frame fa (no effect when
    a is symmetric about that axis).
    """
    if a.frame > b.frame:
        a, b = b, a
    if a.frame == b.frame:
        return frozenset()
    joints = set(range(a.frame + 1, b.frame + 1))
    z = np.array([0.0, 0.0, 1.0])
    if _symmetric_about(b, np.zeros(3), z):
        joints.discard(b.frame)
    placement = joint_placements()[a.frame]  # joint a.frame + 1's frame in frame a.frame
    if _symmetric_about(a, placement[:3, 3], placement[:3, 2]):
        joints.discard(a.frame + 1)
    return frozenset(joints)


class _Lookup(NamedTuple):
    """A self pair decided by one joint: collides iff ((q_j + pi) mod 2 pi) lies in one of the intervals."""

    first: int  # part index (the higher body)
    second: int
    joint: int  # 0-based joint index
    intervals: tuple[tuple[float, float], ...]  # [rad] in [0, 2 pi]


class _RobotGeometry(NamedTuple):
    """Everything about the arm that does not depend on the scene; built once per tool (cached)."""

    parts: tuple[_Part, ...]
    moving: tuple[int, ...]  # part indices on frames 1..6, in the order of the world arrays
    static: tuple[int, ...]  # part indices on frame 0 (link0)
    local: NDArray[np.float64]  # (24, 2 n) block matrix: [F1 | ... | F6][:3] @ local = [centres | axes]
    half_length: NDArray[np.float64]  # (n,) of the moving parts
    r_capsule: NDArray[np.float64]  # (n,)
    r_cylinder: NDArray[np.float64]  # (n,)
    allowed: frozenset[tuple[int, int]]  # part pairs (k < m) overlapping by construction
    self_pairs: tuple[tuple[int, int], ...]  # every non-adjacent, not allowed part pair (higher part first)
    checked: tuple[tuple[int, int], ...]  # those that depend on several joints: the AABB + FCL path
    lookups: tuple[_Lookup, ...]  # those that depend on one joint and collide somewhere
    sweep: NDArray[np.float64]  # (6,) [m] sweep radii R_j


def _local_matrix(parts: Sequence[_Part], moving: Sequence[int]) -> NDArray[np.float64]:
    n = len(moving)
    local = np.zeros((4 * ARM_DOF, 2 * n))
    for col, k in enumerate(moving):
        p = parts[k]
        row = 4 * (p.frame - 1)
        local[row:row + 3, col], local[row + 3, col] = p.centre, 1.0
        local[row:row + 3, n + col] = p.axis
    return local


def _world(geom: _RobotGeometry, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """q (6,) or (B, 6) -> centres and unit axes (..., 3, n) of the moving parts in frame {0}."""
    chain = _chain(q)[..., :3, :]
    world = chain.dot(geom.local) if q.ndim == 1 else chain @ geom.local
    n = len(geom.moving)
    return world[..., :n], world[..., n:]


def _reach(part: _Part) -> float:
    """[m] the largest distance of a point of the part from its frame's origin."""
    c, a = np.array(part.centre), np.array(part.axis)
    if part.capsule:
        return float(max(np.linalg.norm(c + part.half_length * a), np.linalg.norm(c - part.half_length * a)))\
            + part.radius
    along = abs(float(c @ a))
    across = float(np.linalg.norm(c - (c @ a) * a))
    return math.hypot(along + part.half_length, across + part.radius)


def _sweep_radii(parts: Sequence[_Part]) -> NDArray[np.float64]:
    """(6,) [m] R_j >= the distance of any point of the parts moved by joint j from joint j's axis.

    A part on frame f >= j lies within (the link lengths from frame j to frame f) + (the part's reach from frame
    f's origin) of frame j's origin, which is on joint j's axis.
    """
    seg = [float(np.linalg.norm(s.segment_end)) for s in link_shapes()]  # |origin_i -> origin_i+1|
    out = np.zeros(ARM_DOF)
    for j in range(1, ARM_DOF + 1):
        for p in parts:
            if p.frame >= j:
                out[j - 1] = max(out[j - 1], sum(seg[j:p.frame]) + _reach(p))
    return out


def _collides_at(geom: _RobotGeometry, objs: Sequence[fcl.CollisionObject], pairs: Sequence[tuple[int, int]],
                 qs: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(B, len(pairs)) FCL collision of part pairs at configurations qs (B, 6); the slow reference path."""
    centre, axis = _world(geom, qs)
    slot = {k: i for i, k in enumerate(geom.moving)}
    needed = sorted({k for pair in pairs for k in pair if k in slot})
    cols = [slot[k] for k in needed]
    centres = np.ascontiguousarray(centre[:, :, cols].transpose(0, 2, 1))  # (B, len(needed), 3)
    axes = axis[:, :, cols].transpose(0, 2, 1).tolist()
    request = fcl.CollisionRequest()
    out = np.zeros((qs.shape[0], len(pairs)), dtype=bool)
    for b in range(qs.shape[0]):
        for i, k in enumerate(needed):
            _place(objs[k], centres[b, i], axes[b][i])
        for p, (k, m) in enumerate(pairs):
            out[b, p] = fcl.collide(objs[k], objs[m], request, fcl.CollisionResult()) > 0
    return out


def _intervals(geom: _RobotGeometry, objs: Sequence[fcl.CollisionObject], pair: tuple[int, int],
               joint: int) -> tuple[tuple[float, float], ...]:
    """The colliding intervals of (q_joint + pi) mod 2 pi in [0, 2 pi] (other joints at 0) of a one-joint pair."""
    def at(theta: NDArray[np.float64]) -> NDArray[np.bool_]:
        qs = np.zeros((theta.shape[0], ARM_DOF))
        qs[:, joint] = theta - math.pi
        return _collides_at(geom, objs, [pair], qs)[:, 0]

    grid = np.arange(_LOOKUP_GRID) * (_TWO_PI / _LOOKUP_GRID)
    hit = at(grid)
    if hit.all():
        return ((0.0, _TWO_PI),)
    if not hit.any():
        return ()

    def edge(free: float, hitting: float) -> float:  # bisect to the boundary, return the colliding side
        for _ in range(30):  # 6 mrad / 2^30: 6e-12 rad
            mid = 0.5 * (free + hitting)
            if at(np.array([mid]))[0]:
                hitting = mid
            else:
                free = mid
        return hitting

    step = _TWO_PI / _LOOKUP_GRID
    start = int(np.flatnonzero(~hit)[0])  # walk the circle from a free point
    out: list[tuple[float, float]] = []
    lo = None
    for i in range(1, _LOOKUP_GRID + 1):
        k = (start + i) % _LOOKUP_GRID
        theta = (start + i) * step  # unwrapped, in (start step, start step + 2 pi]
        if hit[k] and lo is None:
            lo = edge(theta - step, theta)
        elif not hit[k] and lo is not None:
            out.append((lo - _LOOKUP_PAD, edge(theta, theta - step) + _LOOKUP_PAD))
            lo = None
    wrapped: list[tuple[float, float]] = []
    for lo, hi in out:  # back into [0, 2 pi], splitting an interval across 2 pi
        lo_w = lo % _TWO_PI
        hi_w = lo_w + (hi - lo)
        if hi_w > _TWO_PI:
            wrapped += [(lo_w, _TWO_PI), (0.0, hi_w - _TWO_PI)]
        else:
            wrapped.append((lo_w, hi_w))
    return tuple(wrapped)


def _adjacent(a: int, b: int) -> bool:
    return abs(a - b) <= 1  # link i / link i+1 and link6 / tool (bodies 6, 7); a body with itself


@functools.cache
def _robot_geometry(tool: ToolGeometry) -> _RobotGeometry:
    """Parts, FK matrices, the allowed pairs (sampled), the one-joint lookups and the sweep radii."""
    parts = _parts(tool)
    moving = tuple(k for k, p in enumerate(parts) if p.frame > 0)
    static = tuple(k for k, p in enumerate(parts) if p.frame == 0)
    on = [parts[k] for k in moving]
    geom = _RobotGeometry(
        parts=parts,
        moving=moving,
        static=static,
        local=_local_matrix(parts, moving),
        half_length=np.array([p.half_length for p in on]),
        r_capsule=np.array([p.radius if p.capsule else 0.0 for p in on]),
        r_cylinder=np.array([0.0 if p.capsule else p.radius for p in on]),
        allowed=frozenset(),
        self_pairs=(),
        checked=(),
        lookups=(),
        sweep=_sweep_radii(parts),
    )
    objs = [_fcl_part(p) for p in parts]
    for k in static:
        _place(objs[k], np.array(parts[k].centre), parts[k].axis)
    candidates = [(k, m) for k, m in itertools.combinations(range(len(parts)), 2)
                  if not _adjacent(parts[k].body, parts[m].body)]
    rng = np.random.default_rng(_ACM_SEED)
    qs = np.vstack([np.zeros(ARM_DOF), rng.uniform(ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, (ACM_SAMPLES, ARM_DOF))])
    alive = candidates
    for start in range(0, qs.shape[0], 100):  # drop a pair at its first free sample
        if not alive:
            break
        hits = _collides_at(geom, objs, alive, qs[start:start + 100])
        alive = [pair for pair, always in zip(alive, hits.all(axis=0), strict=True) if always]
    allowed = frozenset(alive)
    checked, lookups = [], []
    for k, m in candidates:
        if (k, m) in allowed:
            continue
        joints = _pair_joints(parts[k], parts[m])
        if len(joints) > 1:
            checked.append((m, k))
            continue
        if not joints:  # a constant relative pose that is not always overlapping: never collides
            continue
        joint = next(iter(joints)) - 1
        intervals = _intervals(geom, objs, (m, k), joint)
        if intervals:
            lookups.append(_Lookup(m, k, joint, intervals))
    self_pairs = tuple((m, k) for k, m in candidates if (k, m) not in allowed)
    return geom._replace(allowed=allowed, self_pairs=self_pairs, checked=tuple(checked), lookups=tuple(lookups))


# ------------------------------------------------------------------------------------------------ model
class _Static(NamedTuple):
    """A static object: link0's parts and the environment (base, table, obstacles)."""

    name: str  # "link0", "base", "table", "obstacle[i]"
    kind: str  # "self", "base", "table", "box", "sphere", "cylinder"
    collide: fcl.CollisionObject  # inflated by the clearance for the environment
    nominal: fcl.CollisionObject
    centre: NDArray[np.float64]  # (3,)
    extent: NDArray[np.float64]  # (3,) AABB half-extents of ``collide``
    extent_nominal: NDArray[np.float64]  # (3,)
    part: int  # robot part index for link0's parts, else -1


class _PairTable(NamedTuple):
    """The checked pairs: first a moving slot, second a moving slot or n + static index."""

    first: NDArray[np.int64]  # (P,)
    second: NDArray[np.int64]  # (P,)
    is_self: NDArray[np.bool_]  # (P,)
    labels: tuple[CollisionPair, ...]
    objects: tuple[tuple[int, int, fcl.CollisionObject, fcl.CollisionObject], ...]  # (k, m or -1, collide, nominal)


def _check_q(q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
    arr = np.asarray(q, dtype=np.float64)
    if arr.shape != (ARM_DOF,):
        raise ArmError(f"{name} must have shape ({ARM_DOF},); got shape {arr.shape}")
    return arr


class ArmCollisionModel:
    """Collision checks of arm configurations q (6,) [rad] against itself, the base, a table and obstacles.

    obstacles: :data:`~rrtcore.arm.obstacles.Obstacle` instances (or scene dicts) in frame {0}, nominal size;
    clearance [m] >= 0: the margin to the environment (module docstring); include_base: check the base box;
    tool: the tool cylinder (None: the default gripper stub; ``ToolGeometry(length=0)``: no tool); table: an
    optional static box. Joint limits are not checked here. Bad arguments raise ArmSceneError naming the field.
    """

    def __init__(
        self,
        obstacles: Iterable[Obstacle | Mapping[str, object]] = (),
        *,
        clearance: float = 0.0,
        include_base: bool = True,
        tool: ToolGeometry | None = None,
        table: BoxObstacle | None = None,
        backend: str = "auto",
    ) -> None:
        if backend not in BACKENDS:
            raise ArmError(f"unknown collision backend {backend!r}; choose one of: {', '.join(BACKENDS)}")
        self._compiled = backend == "compiled" or (backend == "auto" and default_backend() == "compiled")
        check_number(clearance, low=0.0, unit=" [m]", got="; got",
                     error=lambda message: ArmSceneError(message, field="clearance"))
        if tool is not None and not isinstance(tool, ToolGeometry):
            raise ArmSceneError(f"must be a ToolGeometry or None; got {tool!r}", field="tool")
        if table is not None and not isinstance(table, BoxObstacle):
            raise ArmSceneError(f"must be a BoxObstacle or None; got {table!r}", field="table")
        self._clearance = float(clearance)
        self._tool = tool if tool is not None else ToolGeometry()
        self._include_base = bool(include_base)
        self._table = table
        self._geom = _robot_geometry(self._tool)
        self._objs = [_fcl_part(p) for p in self._geom.parts]
        self._slot = {k: i for i, k in enumerate(self._geom.moving)}
        lookups = self._geom.lookups
        self._lookup_rows = [(lk.joint, lk.intervals, i) for i, lk in enumerate(lookups)]
        self._lookup_joint = np.array([lk.joint for lk in lookups for _ in lk.intervals], dtype=np.int64)
        self._lookup_lo = np.array([iv[0] for lk in lookups for iv in lk.intervals])
        self._lookup_hi = np.array([iv[1] for lk in lookups for iv in lk.intervals])
        self._lookup_of = np.array([i for i, lk in enumerate(lookups) for _ in lk.intervals], dtype=np.int64)
        parts = self._geom.parts
        self._lookup_labels = tuple(CollisionPair(BODY_NAMES[parts[lk.first].body], BODY_NAMES[parts[lk.second].body],
                                                  "self") for lk in lookups)
        self._request = fcl.CollisionRequest()
        self._result = fcl.CollisionResult()
        self._distance_request = fcl.DistanceRequest()
        self._obstacles: tuple[Obstacle, ...] = ()
        self.set_obstacles(obstacles)

    # ---------------------------------------------------------------------------------------- properties
    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The scene's obstacles (nominal size), in frame {0}."""
        return self._obstacles

    @property
    def clearance(self) -> float:
        """[m] the margin to obstacles, table and base."""
        return self._clearance

    @property
    def tool(self) -> ToolGeometry:
        """The tool cylinder on the flange."""
        return self._tool

    @property
    def table(self) -> BoxObstacle | None:
        """The optional static table box."""
        return self._table

    @property
    def sweep_radii(self) -> NDArray[np.float64]:
        """(6,) [m] R_j, a bound on the distance of any arm point from joint j's axis (used by ``edge_free``)."""
        return self._geom.sweep.copy()

    @property
    def allowed_self_pairs(self) -> tuple[tuple[str, str], ...]:
        """Non-adjacent part pairs never checked (they overlap by construction), e.g. ``("tool.tool",
        "link5.segment")``."""
        parts = self._geom.parts
        return tuple((parts[m].name, parts[k].name) for k, m in sorted(self._geom.allowed))

    @property
    def checked_self_pairs(self) -> tuple[tuple[str, str], ...]:
        """Every self part pair that is checked (those depending on one joint by a lookup of its colliding
        intervals, or never colliding at all) and enters ``min_distance``."""
        parts = self._geom.parts
        return tuple((parts[k].name, parts[m].name) for k, m in self._geom.self_pairs)

    # ------------------------------------------------------------------------------------------- scene
    def set_obstacles(self, obstacles: Iterable[Obstacle | Mapping[str, object]]) -> None:
        """Replace the obstacles (nominal size, frame {0}); the arm, base, table and clearance stay."""
        parsed: list[Obstacle] = []
        for i, ob in enumerate(obstacles):
            if isinstance(ob, Mapping):
                ob = obstacle_from_dict(ob, field=f"obstacles[{i}]")
            if not isinstance(ob, BoxObstacle | SphereObstacle | CylinderObstacle):
                raise ArmSceneError(f"must be a BoxObstacle, SphereObstacle or CylinderObstacle; got {ob!r}",
                                    field=f"obstacles[{i}]")
            parsed.append(ob)
        self._obstacles = tuple(parsed)
        geom, c = self._geom, self._clearance
        statics: list[_Static] = []
        for k in geom.static:  # link0's parts: fixed, no margin
            p = geom.parts[k]
            obj = self._objs[k]
            _place(obj, np.array(p.centre), p.axis)
            axis = np.array(p.axis)[:, None]
            ext = _aabb_extent(axis, np.array([p.half_length]), np.array([p.radius if p.capsule else 0.0]),
                               np.array([0.0 if p.capsule else p.radius]))[:, 0]
            statics.append(_Static(BODY_NAMES[p.body], "self", obj, obj, np.array(p.centre), ext, ext, k))
        env: list[tuple[str, str, Obstacle]] = []
        if self._include_base:
            env.append(("base", "base", base_box()))
        if self._table is not None:
            env.append(("table", "table", self._table))
        env += [(f"obstacle[{i}]", ob.kind, ob) for i, ob in enumerate(self._obstacles)]
        for name, kind, ob in env:
            lo, hi = ob.aabb()
            big = ob.inflated(c) if c > 0.0 else ob
            nominal = _fcl_obstacle(ob)
            statics.append(_Static(name, kind, _fcl_obstacle(big) if c > 0.0 else nominal, nominal, (lo + hi) / 2.0,
                                   (hi - lo) / 2.0 + c, (hi - lo) / 2.0, -1))
        self._statics = tuple(statics)
        n = len(geom.moving)
        shape = (6, n + len(statics))
        self._template = np.zeros(shape)  # rows: centre (3), AABB half-extent (3); columns: moving, static
        self._template_nominal = np.zeros(shape)
        for s, st in enumerate(statics):
            self._template[:3, n + s] = self._template_nominal[:3, n + s] = st.centre
            self._template[3:, n + s] = st.extent
            self._template_nominal[3:, n + s] = st.extent_nominal
        self._collide_pairs = self._pair_table(geom.checked)
        self._distance_pairs = self._pair_table(geom.self_pairs)
        self._filter_args = self._filter_arrays()

    def _filter_arrays(self) -> tuple[NDArray, ...]:
        """The compiled filter's description of the parts, the statics and the collide pairs
        (:func:`rrtcore.arm.collision_filter.filter_batch`)."""
        geom = self._geom
        on = [geom.parts[k] for k in geom.moving]
        frame = np.array([p.frame for p in on], dtype=np.int64)
        loc_c = np.array([p.centre for p in on], dtype=np.float64)
        loc_a = np.array([p.axis for p in on], dtype=np.float64)
        radius = np.array([p.radius for p in on], dtype=np.float64)
        cyl = np.array([not p.capsule for p in on], dtype=np.bool_)
        half = np.ascontiguousarray(geom.half_length, dtype=np.float64)
        rad_in = np.where(cyl, np.minimum(radius, half), radius)  # a cylinder holds this capsule
        half_in = np.where(cyl, half - rad_in, half)
        s_count = len(self._statics)
        kind = np.full(s_count, cf.STATIC_BOX, dtype=np.int64)
        lo, hi = np.zeros((s_count, 3)), np.zeros((s_count, 3))
        p0, p1, rad = np.zeros((s_count, 3)), np.zeros((s_count, 3)), np.zeros(s_count)
        in_kind = np.full(s_count, cf.STATIC_BOX, dtype=np.int64)
        in_p0, in_p1, in_r = np.zeros((s_count, 3)), np.zeros((s_count, 3)), np.zeros(s_count)
        exact = np.ones(s_count, dtype=np.bool_)
        c = self._clearance
        obstacle_of = {f"obstacle[{i}]": ob for i, ob in enumerate(self._obstacles)}
        z = np.array([0.0, 0.0, 1.0])
        for s, st in enumerate(self._statics):
            lo[s], hi[s] = st.centre - st.extent, st.centre + st.extent
            ob = obstacle_of.get(st.name)
            if st.part >= 0:  # link0's parts: capsules around their axis segments
                part = geom.parts[st.part]
                centre, axis = np.array(part.centre), np.array(part.axis)
                kind[s] = in_kind[s] = cf.STATIC_CAPSULE
                p0[s], p1[s], rad[s] = centre - part.half_length * axis, centre + part.half_length * axis, part.radius
                if part.capsule:
                    in_p0[s], in_p1[s], in_r[s] = p0[s], p1[s], rad[s]
                else:
                    r_in = min(part.radius, part.half_length)
                    h_in = part.half_length - r_in
                    in_p0[s], in_p1[s], in_r[s] = centre - h_in * axis, centre + h_in * axis, r_in
                    exact[s] = False
            elif isinstance(ob, SphereObstacle):
                kind[s] = in_kind[s] = cf.STATIC_CAPSULE
                p0[s] = p1[s] = in_p0[s] = in_p1[s] = np.array(ob.center)
                rad[s] = in_r[s] = ob.radius + c
            elif isinstance(ob, CylinderObstacle):  # outer: its AABB; inner: the capsule inside it
                big = ob.inflated(c) if c > 0.0 else ob
                r_in = min(big.radius, big.height / 2.0)
                h_in = big.height / 2.0 - r_in
                in_kind[s] = cf.STATIC_CAPSULE
                in_p0[s], in_p1[s], in_r[s] = np.array(big.center) - h_in * z, np.array(big.center) + h_in * z, r_in
                exact[s] = False
        table = self._collide_pairs
        return (np.ascontiguousarray(link_terms()), frame, loc_c, loc_a, half, radius, cyl, half_in, rad_in,
                kind, lo, hi, p0, p1, rad, in_kind, in_p0, in_p1, in_r, exact, table.first, table.second,
                self._lookup_joint, self._lookup_lo, self._lookup_hi)

    def _filtered(self, qs: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.int8]]:
        """qs (B, 6) -> moving centres, axes (B, 3, n), the pairs FCL must decide (B, P) and the (B,) status
        (0 free, 1 in collision, 2 undecided): the compiled filter (:mod:`rrtcore.arm.collision_filter`)."""
        qs = np.ascontiguousarray(qs, dtype=np.float64)
        b, n, p = qs.shape[0], len(self._geom.moving), self._collide_pairs.first.shape[0]
        centre, axis = np.empty((b, 3, n)), np.empty((b, 3, n))
        cand, bound = np.empty((b, p), dtype=np.bool_), np.empty((b, p))
        status = cf.filter_batch(qs, *self._filter_args, centre, axis, cand, bound)
        return centre, axis, cand, status

    def _pair_table(self, self_pairs: Sequence[tuple[int, int]]) -> _PairTable:
        """Every part against the environment statics (but link0/link1 against the base), then ``self_pairs``."""
        geom, n = self._geom, len(self._geom.moving)
        rows: list[tuple[int, int, CollisionPair, tuple]] = []
        for s, st in enumerate(self._statics):
            if st.kind == "self":
                continue
            for k in geom.moving:
                body = geom.parts[k].body
                if st.kind == "base" and body in _BASE_ALLOWED_BODIES:
                    continue
                rows.append((self._slot[k], n + s, CollisionPair(BODY_NAMES[body], st.name, st.kind),
                             (k, -1, st.collide, st.nominal)))
        static_index = {st.part: s for s, st in enumerate(self._statics) if st.part >= 0}
        for k, m in self_pairs:
            label = CollisionPair(BODY_NAMES[geom.parts[k].body], BODY_NAMES[geom.parts[m].body], "self")
            if m in static_index:
                st = self._statics[static_index[m]]
                rows.append((self._slot[k], n + static_index[m], label, (k, -1, st.collide, st.nominal)))
            else:
                rows.append((self._slot[k], self._slot[m], label, (k, m, self._objs[m], self._objs[m])))
        return _PairTable(
            first=np.array([r[0] for r in rows], dtype=np.int64),
            second=np.array([r[1] for r in rows], dtype=np.int64),
            is_self=np.array([r[2].kind == "self" for r in rows], dtype=bool),
            labels=tuple(r[2] for r in rows),
            objects=tuple(r[3] for r in rows),
        )

    # -------------------------------------------------------------------------------------- broadphase
    def _layout(self, q: NDArray[np.float64], nominal: bool = False
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """q (6,) or (B, 6) -> moving centres, axes (..., 3, n) and X (..., 6, n + S): centres and AABB
        half-extents of the moving parts then the statics."""
        geom = self._geom
        centre, axis = _world(geom, q)
        n = centre.shape[-1]
        template = self._template_nominal if nominal else self._template
        if q.ndim == 1:
            x = template.copy()
        else:
            x = np.empty((q.shape[0], *template.shape))
            x[:] = template
        x[..., :3, :n] = centre
        x[..., 3:, :n] = _aabb_extent(axis, geom.half_length, geom.r_capsule, geom.r_cylinder)
        return centre, axis, x

    @staticmethod
    def _overlap(x: NDArray[np.float64], table: _PairTable) -> NDArray[np.bool_]:
        """(..., P) whether the AABBs of each pair overlap."""
        a = x.take(table.first, axis=-1)
        b = x.take(table.second, axis=-1)
        ok = np.abs(a[..., :3, :] - b[..., :3, :]) <= a[..., 3:, :] + b[..., 3:, :]
        return ok[..., 0, :] & ok[..., 1, :] & ok[..., 2, :]

    def _lookup_hits(self, q: Sequence[float], first_only: bool) -> list[int]:
        """Indices of the one-joint pairs colliding at q (a list of 6 floats)."""
        hits = []
        for joint, intervals, i in self._lookup_rows:
            theta = (q[joint] + math.pi) % _TWO_PI
            if any(lo <= theta <= hi for lo, hi in intervals):
                hits.append(i)
                if first_only:
                    break
        return hits

    def _narrow(self, centre: NDArray[np.float64], axis: NDArray[np.float64], pairs: NDArray[np.int64],
                first_only: bool) -> list[int]:
        """The colliding pairs among ``pairs`` (collide table) for one configuration (centre, axis (3, n))."""
        axes = axis.T.tolist()
        slot = self._slot
        placed: set[int] = set()
        hits: list[int] = []
        objects, objs, request, result = self._collide_pairs.objects, self._objs, self._request, self._result
        for p in pairs.tolist():
            k, m, other, _ = objects[p]
            for j in (k, m):
                if j >= 0 and j not in placed:
                    _place(objs[j], centre[:, slot[j]], axes[slot[j]])
                    placed.add(j)
            if fcl.collide(objs[k], other, request, result):
                result.contacts.clear()
                result.is_collision = False
                hits.append(p)
                if first_only:
                    break
        return hits

    def _lookup_batch(self, qs: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(B,) whether a one-joint pair collides at each configuration of qs (B, 6)."""
        if not self._lookup_lo.size:
            return np.zeros(qs.shape[0], dtype=bool)
        theta = np.mod(qs[:, self._lookup_joint] + math.pi, _TWO_PI)
        return ((self._lookup_lo <= theta) & (theta <= self._lookup_hi)).any(axis=1)

    def _first_collision(self, qs: NDArray[np.float64]) -> int:
        """Index of the first configuration of qs (B, 6) in collision, in order, or -1 (compiled: in chunks of
        growing size, so that an early collision stops the filter too)."""
        if self._compiled and qs.shape[0] > 16:
            start, size = 0, 8
            while start < qs.shape[0]:
                hit = self._first_collision_chunk(qs[start:start + size])
                if hit >= 0:
                    return start + hit
                start += size
                size = min(2 * size, 64)
            return -1
        return self._first_collision_chunk(qs)

    def _first_collision_chunk(self, qs: NDArray[np.float64]) -> int:
        if self._compiled:
            centre, axis, overlap, status = self._filtered(qs)  # the lookups included
            lookup = status == 1
            any_pair = status == 2
        else:
            centre, axis, x = self._layout(qs)
            overlap = self._overlap(x, self._collide_pairs)  # (B, P)
            any_pair = overlap.any(axis=1)
            lookup = self._lookup_batch(qs)
        for b in np.flatnonzero(lookup | any_pair).tolist():
            if lookup[b] or self._narrow(centre[b], axis[b], np.flatnonzero(overlap[b]), first_only=True):
                return b
        return -1

    # -------------------------------------------------------------------------------------------- checks
    def first_collision(self, qs: ArrayLike) -> int:
        """Index of the first configuration of qs (B, 6) [rad] that collides, in order, or -1 (one compiled or
        vectorised filter over the batch, then FCL in order until a hit)."""
        qs = np.asarray(qs, dtype=np.float64)
        if qs.ndim != 2 or qs.shape[1] != ARM_DOF:
            raise ArmError(f"qs must have shape (B, {ARM_DOF}); got shape {qs.shape}")
        return self._first_collision(qs) if qs.shape[0] else -1

    def in_collision(self, q: ArrayLike) -> bool:
        """Whether q (6,) [rad] collides: self, or within ``clearance`` of the obstacles, table or base."""
        q = _check_q(q)
        if self._lookup_hits(q.tolist(), first_only=True):
            return True
        if self._compiled:
            centre, axis, cand, status = self._filtered(q[None])
            if status[0] == 1:
                return True
            candidates = np.flatnonzero(cand[0])
            return bool(candidates.size) and bool(self._narrow(centre[0], axis[0], candidates, first_only=True))
        centre, axis, x = self._layout(q)
        candidates = np.flatnonzero(self._overlap(x, self._collide_pairs))
        return bool(candidates.size) and bool(self._narrow(centre, axis, candidates, first_only=True))

    def in_collision_batch(self, qs: ArrayLike) -> NDArray[np.bool_]:
        """(B,) whether each configuration of qs (B, 6) [rad] collides (one vectorised broadphase)."""
        qs = np.asarray(qs, dtype=np.float64)
        if qs.ndim != 2 or qs.shape[1] != ARM_DOF:
            raise ArmError(f"qs must have shape (B, {ARM_DOF}); got shape {qs.shape}")
        if self._compiled:
            centre, axis, overlap, status = self._filtered(qs)  # the lookups included
            out = status == 1
            any_pair = status == 2
        else:
            centre, axis, x = self._layout(qs)
            overlap = self._overlap(x, self._collide_pairs)
            any_pair = overlap.any(axis=1)
            out = self._lookup_batch(qs)
        for b in np.flatnonzero(~out & any_pair).tolist():
            out[b] = bool(self._narrow(centre[b], axis[b], np.flatnonzero(overlap[b]), first_only=True))
        return out

    def check(self, q: ArrayLike) -> CollisionReport:
        """Every colliding pair of q (6,) [rad], one per pair of bodies: environment first, then self."""
        q = _check_q(q)
        centre, axis, x = self._layout(q)
        hits = self._narrow(centre, axis, np.flatnonzero(self._overlap(x, self._collide_pairs)), first_only=False)
        found = [self._collide_pairs.labels[p] for p in hits]
        found += [self._lookup_labels[i] for i in self._lookup_hits(q.tolist(), first_only=False)]
        found.sort(key=lambda pair: pair.kind == "self")
        return CollisionReport(tuple(q.tolist()), tuple(dict.fromkeys(found)))

    def require_free(self, q: ArrayLike, *, what: str = "configuration") -> None:
        """Raise ArmCollisionError naming the colliding pairs if q (6,) [rad] collides; ``what`` names q."""
        report = self.check(q)
        if report.in_collision:
            values = ", ".join(f"{v:.4g}" for v in report.q)
            raise ArmCollisionError(f"{what} q = [{values}] is in collision: {report}")

    def min_distance(self, q: ArrayLike, *, include_self: bool = True) -> float:
        """[m] the smallest distance from a link/tool part to the obstacles, table or base (nominal size, no
        clearance) and, with ``include_self``, between checked self pairs (the wrist keeps that one at 12 mm or
        less). 0.0 when any pair touches or penetrates: no depth is reported (python-fcl's signed distance
        hangs on deep capsule overlaps). ``inf`` when nothing is checked. FCL's GJK distance is exact for
        spheres, boxes and capsule ends but up to ~2 % high between the curved sides of a cylinder and a
        capsule or cylinder; the collision tests (``in_collision``) do not have that error.
        """
        q = _check_q(q)
        table = self._distance_pairs
        centre, axis, x = self._layout(q, nominal=True)
        a, b = x.take(table.first, axis=-1), x.take(table.second, axis=-1)
        gap = np.maximum(np.abs(a[:3] - b[:3]) - a[3:] - b[3:], 0.0)
        bound = np.sqrt(np.einsum("ip,ip->p", gap, gap))  # (P,) AABB distance: a lower bound
        if not include_self:
            bound[table.is_self] = np.inf
        axes = axis.T.tolist()
        slot = self._slot
        placed: set[int] = set()
        best = math.inf
        for p in np.argsort(bound, kind="stable").tolist():
            if bound[p] >= best:
                break
            k, m, _, other = table.objects[p]
            for j in (k, m):
                if j >= 0 and j not in placed:
                    _place(self._objs[j], centre[:, slot[j]], axes[slot[j]])
                    placed.add(j)
            d = fcl.distance(self._objs[k], other, self._distance_request, fcl.DistanceResult())
            if d <= 0.0:
                return 0.0
            best = min(best, d)
        return best

    # --------------------------------------------------------------------------------------------- edges
    def edge_steps(self, q0: ArrayLike, q1: ArrayLike, *, resolution: float | None = None) -> int:
        """Segments ``edge_free`` cuts q0 -> q1 (6,) [rad] into: ceil(sum_j |dq_j| R_j / resolution), >= 1.

        resolution [m]: the largest displacement of any arm point per step (default
        ``max(clearance, MIN_EDGE_STEP)``).
        """
        q0, q1 = _check_q(q0, "q0"), _check_q(q1, "q1")
        return max(1, math.ceil(float(np.abs(q1 - q0) @ self._geom.sweep) / self._resolution(resolution)))

    def _resolution(self, resolution: float | None) -> float:
        if resolution is None:
            return max(self._clearance, MIN_EDGE_STEP)
        return check_number(resolution, "resolution", low=0.0, strict=True, unit=" [m]", got="; got", error=ArmError)

    def edge_free(self, q0: ArrayLike, q1: ArrayLike, *, resolution: float | None = None) -> bool:
        """Whether the straight joint-space segment q0 -> q1 (6,) [rad] is collision-free, both ends included.

        The segment is cut into ``edge_steps`` steps over each of which no point of the arm moves more than
        ``resolution`` [m] (|dp| <= sum_j |dq_j| R_j with R_j = ``sweep_radii``). Between two free samples every
        point stays within ``resolution / 2`` of where a sample had it, so with the default resolution
        ``max(clearance, MIN_EDGE_STEP)`` and ``clearance >= MIN_EDGE_STEP`` the arm keeps at least
        ``clearance / 2`` from the obstacles all along; a contact shallower than ``resolution / 2`` between
        samples (self-collision, or any contact at a smaller clearance) can be missed. Samples are checked
        coarse to fine (ends, middle, quarters, ...) in growing chunks, so a collision exits early.
        """
        q0, q1 = _check_q(q0, "q0"), _check_q(q1, "q1")
        n = self.edge_steps(q0, q1, resolution=resolution)
        qs = q0 + (_bisection_order(n) / n)[:, None] * (q1 - q0)  # (n + 1, 6) coarse to fine
        start = 0
        for size in _chunk_sizes(n + 1):
            if self._first_collision(qs[start:start + size]) >= 0:
                return False
            start += size
        return True


def _chunk_sizes(total: int) -> list[int]:
    """Chunk sizes 3, 12, 48, 64, 64, ... summing to ``total``: a few coarse checks, then big batches."""
    out, size = [], 3
    while total > 0:
        out.append(min(size, total))
        total -= out[-1]
        size = min(size * 4, 64)
    return out


@functools.lru_cache(maxsize=512)
def _bisection_order(n: int) -> NDArray[np.float64]:
    """(n + 1,) the sample indices 0..n coarse to fine: 0, n, then the midpoints of ever finer intervals."""
    out = [0, n] if n > 0 else [0]
    level = [(0, n)]
    while level:
        finer = []
        for a, b in level:
            if b - a > 1:
                m = (a + b) // 2
                out.append(m)
                finer += [(a, m), (m, b)]
        level = finer
    arr = np.array(out, dtype=np.float64)
    arr.setflags(write=False)
    return arr
