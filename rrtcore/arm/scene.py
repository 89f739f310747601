"""An arm planning task ("arm scene"): start, goal, obstacles, limits and clearance, from a JSON file.

Everything is in the arm's MDH frame {0} (z up, metres, radians). The file contract::

    {
      "name": "report_task",
      "start": {"q": [6]}                                   # a joint configuration [rad], or
               {"position": [3], "rotation": [[3], [3], [3]]},  # a tool pose (rotation optional)
      "goal": {"position": [3], "rotation": [[3], [3], [3]]},   # rotation optional
      "obstacles": [{"type": "box", "center": [3], "size": [3]},
                    {"type": "sphere", "center": [3], "radius": r},
                    {"type": "cylinder", "center": [3], "radius": r, "height": h}],   # optional, default []
      "limits": {"lower": [6], "upper": [6], "velocity": [6], "acceleration": [6]},   # optional, each key too
      "clearance": 0.01                                                               # optional [m]
    }

A missing ``rotation`` is :data:`REPORT_ROTATION`, the course report's fixed tool orientation (tool z up).
Missing limits are the arm's (``ARM_LOWER_LIMITS`` .. ``ARM_ACCEL_LIMITS`` of :mod:`rrtcore.arm.constants`);
given ones must lie within them (the position limits inside the arm's range, velocity and acceleration in
``(0, ARM_*]``). ``clearance`` [m] is the margin to the obstacles, the base and a table, default
:data:`DEFAULT_CLEARANCE` (1 cm). Every bad value raises :class:`~rrtcore.arm.errors.ArmSceneError` naming the
file, the field (``goal.position``, ``limits.velocity[2]``, ``obstacles[1].radius``) and the value.

Shipped scenes live in ``rrtcore/arm/scenes/*.json``; :func:`resolve_arm_scene` takes one's name or a path.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..scene_files import SceneFiles
from ..validate import check_length, check_number
from .constants import ARM_ACCEL_LIMITS, ARM_DOF, ARM_LOWER_LIMITS, ARM_UPPER_LIMITS, ARM_VELOCITY_LIMITS
from .errors import ArmSceneError
from .obstacles import Obstacle, obstacles_from_list

__all__ = [
    "ARM_SCENE_FILES",
    "DEFAULT_ARM_SCENE",
    "DEFAULT_CLEARANCE",
    "REPORT_ROTATION",
    "SCENE_KEYS",
    "ArmLimits",
    "ArmScene",
    "arm_scene_from_dict",
    "load_arm_scene",
    "resolve_arm_scene",
    "shipped_arm_scenes",
]

Mat3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]

REPORT_ROTATION: Mat3 = ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
"""The report's fixed tool orientation R in frame {0}: tool z straight up, tool x along +y0."""
DEFAULT_CLEARANCE = 0.01
"""[m] margin to obstacles, base and table when a scene gives no ``clearance``."""
DEFAULT_ARM_SCENE = "report_task"
"""The shipped scene ``sapling arm-plan`` plans when given none."""
SCENE_KEYS: tuple[str, ...] = ("name", "start", "goal", "obstacles", "limits", "clearance")
"""The top-level keys of a scene file (``name``, ``start``, ``goal`` required)."""
_LIMIT_KEYS = ("lower", "upper", "velocity", "acceleration")
_ROTATION_TOL = 1e-6  # max |R^T R - I| entry of an accepted rotation (then projected onto SO(3))


# ----------------------------------------------------------------------------------------------- parsing
def _err(message: str, source: str | None, where: str) -> ArmSceneError:
    return ArmSceneError(message, source=source, field=where)


def _number(value: object, source: str | None, where: str, unit: str = "", low: float | None = None) -> float:
    """A finite number; a length or position (``unit`` " [m]") also at most LARGEST_LENGTH_M in magnitude."""
    def error(message: str) -> ArmSceneError:
        return ArmSceneError(message, source=source, field=where)

    if unit == " [m]":
        return check_length(value, nonnegative=low == 0.0, got="; got", error=error)
    return check_number(value, low=low, unit=unit, got="; got", error=error)


def _vector(value: object, n: int, source: str | None, where: str, unit: str) -> tuple[float, ...]:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence) or len(value) != n:
        raise _err(f"must be a list of {n} finite numbers [{unit}]; got {value!r}", source, where)
    return tuple(_number(v, source, f"{where}[{i}]", f" [{unit}]") for i, v in enumerate(value))


def _object(value: object, source: str | None, where: str, keys: Sequence[str]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _err(f"must be an object with keys {', '.join(keys)}; got {value!r}", source, where)
    extra = [k for k in value if k not in keys]
    if extra:
        raise _err(f"unknown key {extra[0]!r}; known keys: {', '.join(keys)}", source, f"{where}.{extra[0]}")
    return value


def _rotation(value: object, source: str | None, where: str) -> Mat3:
    """A 3 x 3 rotation matrix (rows), projected exactly onto SO(3) when within 1e-6 of it."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence) or len(value) != 3:
        raise _err(f"must be a 3 x 3 rotation matrix (3 rows of 3 numbers); got {value!r}", source, where)
    rows = [_vector(row, 3, source, f"{where}[{i}]", "-") for i, row in enumerate(value)]
    rot = np.array(rows)
    defect = float(np.abs(rot.T @ rot - np.eye(3)).max())
    det = float(np.linalg.det(rot))
    if defect > _ROTATION_TOL or det < 0.0:
        raise _err(f"is not a rotation matrix (R^T R - I up to {defect:.2e}, det {det:.4f}; need orthonormal, "
                   f"det +1); got {rows!r}", source, where)
    u, _, vt = np.linalg.svd(rot)
    return tuple(tuple(float(x) for x in row) for row in (u @ vt))  # type: ignore[return-value]


def _checked_limits(values: Mapping[str, object], source: str | None, where: str) -> dict[str, tuple[float, ...]]:
    """``values`` (the four limit vectors) validated against the arm's limits; errors name ``where.key[j]``."""
    rng = (ARM_LOWER_LIMITS, ARM_UPPER_LIMITS)
    bounds = {"lower": (*rng, "rad"), "upper": (*rng, "rad"),
              "velocity": (None, ARM_VELOCITY_LIMITS, "rad/s"), "acceleration": (None, ARM_ACCEL_LIMITS, "rad/s^2")}
    out: dict[str, tuple[float, ...]] = {}
    for key, (lo, hi, unit) in bounds.items():
        out[key] = vec = _vector(values[key], ARM_DOF, source, f"{where}.{key}", unit)
        for j, v in enumerate(vec):
            here = f"{where}.{key}[{j}]"
            if lo is None and not v > 0.0:
                raise _err(f"must be > 0 {unit}; got {v!r}", source, here)
            if lo is not None and not lo[j] - 1e-12 <= v <= hi[j] + 1e-12:
                raise _err(f"{v!r} {unit} is outside joint {j + 1}'s range [{lo[j]:.4f}, {hi[j]:.4f}] {unit}", source,
                           here)
            if lo is None and v > hi[j] + 1e-12:
                raise _err(f"{v!r} {unit} is above joint {j + 1}'s limit {hi[j]:.4f} {unit}", source, here)
    for j in range(ARM_DOF):
        if not out["lower"][j] < out["upper"][j]:
            raise _err(f"must be below upper[{j}] = {out['upper'][j]!r} rad; got {out['lower'][j]!r}", source,
                       f"{where}.lower[{j}]")
    return out


@dataclass(frozen=True)
class ArmLimits:
    """Joint limits of a plan, each (6,): ``lower`` / ``upper`` [rad], ``velocity`` [rad/s], ``acceleration``
    [rad/s^2]. Defaults are the arm's; values must lie within the arm's (ranges inside, rates in (0, ARM_*])."""

    lower: Vec6 = tuple(ARM_LOWER_LIMITS.tolist())  # type: ignore[assignment]
    upper: Vec6 = tuple(ARM_UPPER_LIMITS.tolist())  # type: ignore[assignment]
    velocity: Vec6 = tuple(ARM_VELOCITY_LIMITS.tolist())  # type: ignore[assignment]
    acceleration: Vec6 = tuple(ARM_ACCEL_LIMITS.tolist())  # type: ignore[assignment]

    def __post_init__(self) -> None:
        for key, values in _checked_limits({k: getattr(self, k) for k in _LIMIT_KEYS}, None, "limits").items():
            object.__setattr__(self, key, values)

    def within(self, q: NDArray[np.float64], tol: float = 1e-9) -> bool:
        """Whether q (6,) or every row of q (k, 6) [rad] lies within [lower, upper] (widened by ``tol``)."""
        return bool(np.all(q >= np.asarray(self.lower) - tol) and np.all(q <= np.asarray(self.upper) + tol))

    def to_dict(self) -> dict[str, list[float]]:
        """``{"lower": [6], "upper": [6], "velocity": [6], "acceleration": [6]}``."""
        return {key: list(getattr(self, key)) for key in _LIMIT_KEYS}


@dataclass(frozen=True)
class ArmScene:
    """One arm planning task in frame {0}.

    ``start_q`` (6,) [rad] or ``start_position`` (3,) [m] (exactly one of them) with ``start_rotation`` (3 x 3);
    ``goal_position`` (3,) [m] and ``goal_rotation``; ``obstacles`` (nominal size); ``limits``; ``clearance``
    [m] >= 0; ``source`` the file it came from (None when built in code), named in errors.
    """

    name: str
    goal_position: Vec3
    start_q: Vec6 | None = None
    start_position: Vec3 | None = None
    start_rotation: Mat3 = REPORT_ROTATION
    goal_rotation: Mat3 = REPORT_ROTATION
    obstacles: tuple[Obstacle, ...] = ()
    limits: ArmLimits = field(default_factory=ArmLimits)
    clearance: float = DEFAULT_CLEARANCE
    source: str | None = None

    def __post_init__(self) -> None:
        src = self.source
        if not isinstance(self.name, str) or not self.name.strip():
            raise _err(f"must be a non-empty string; got {self.name!r}", src, "name")
        if (self.start_q is None) == (self.start_position is None):
            raise _err("give exactly one of start.q and start.position", src, "start")
        if not isinstance(self.limits, ArmLimits):
            raise _err(f"must be an ArmLimits; got {self.limits!r}", src, "limits")
        if self.start_q is not None:
            q = _vector(self.start_q, ARM_DOF, src, "start.q", "rad")
            for j, v in enumerate(q):
                lo, hi = self.limits.lower[j], self.limits.upper[j]
                if not lo - 1e-12 <= v <= hi + 1e-12:
                    raise _err(f"{v!r} rad is outside joint {j + 1}'s limits [{lo:.4f}, {hi:.4f}]", src,
                               f"start.q[{j}]")
            object.__setattr__(self, "start_q", q)
        else:
            object.__setattr__(self, "start_position", _vector(self.start_position, 3, src, "start.position", "m"))
        object.__setattr__(self, "goal_position", _vector(self.goal_position, 3, src, "goal.position", "m"))
        object.__setattr__(self, "start_rotation", _rotation(self.start_rotation, src, "start.rotation"))
        object.__setattr__(self, "goal_rotation", _rotation(self.goal_rotation, src, "goal.rotation"))
        object.__setattr__(self, "clearance", _number(self.clearance, src, "clearance", " [m]", low=0.0))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))

    @property
    def goal_pose(self) -> NDArray[np.float64]:
        """(4, 4) the goal tool pose in frame {0}."""
        return _pose(self.goal_position, self.goal_rotation)

    @property
    def start_pose(self) -> NDArray[np.float64] | None:
        """(4, 4) the start tool pose when the start is a pose, else None (the start is ``start_q``)."""
        return None if self.start_position is None else _pose(self.start_position, self.start_rotation)

    def to_dict(self) -> dict[str, Any]:
        """The scene-file dict that :func:`arm_scene_from_dict` parses back to this scene."""
        start: dict[str, Any] = ({"q": list(self.start_q)} if self.start_q is not None else
                                 {"position": list(self.start_position or ()),
                                  "rotation": [list(r) for r in self.start_rotation]})
        return {"name": self.name, "start": start,
                "goal": {"position": list(self.goal_position), "rotation": [list(r) for r in self.goal_rotation]},
                "obstacles": [ob.to_dict() for ob in self.obstacles], "limits": self.limits.to_dict(),
                "clearance": self.clearance}


def _pose(position: Sequence[float], rotation: Mat3) -> NDArray[np.float64]:
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = position
    return pose


def arm_scene_from_dict(d: object, *, source: str | None = None) -> ArmScene:
    """Parse a scene dict (the module's contract). ``source`` (a file name) is named in every error."""
    if not isinstance(d, Mapping):
        raise ArmSceneError(f"a scene must be a JSON object with keys {', '.join(SCENE_KEYS)}; got {d!r}",
                            source=source)
    unknown = [k for k in d if k not in SCENE_KEYS]
    if unknown:
        raise _err(f"unknown top-level key {unknown[0]!r}; known keys: {', '.join(SCENE_KEYS)}", source,
                   str(unknown[0]))
    for key in ("name", "start", "goal"):
        if key not in d:
            raise _err(f"missing required key {key!r} (required: name, start, goal)", source, key)
    start = _object(d["start"], source, "start", ("q", "position", "rotation"))
    if ("q" in start) == ("position" in start):
        raise _err(f"give exactly one of 'q' (6 joint angles [rad]) and 'position' (3 [m]); got {dict(start)!r}",
                   source, "start")
    if "q" in start and "rotation" in start:
        raise _err("a start given by joint angles 'q' takes no 'rotation'", source, "start.rotation")
    goal = _object(d["goal"], source, "goal", ("position", "rotation"))
    if "position" not in goal:
        raise _err("missing required key 'position' (3 numbers [m])", source, "goal.position")
    limits_d = _object(d.get("limits", {}), source, "limits", _LIMIT_KEYS)
    defaults = ArmLimits()
    limits = ArmLimits(**_checked_limits({k: limits_d.get(k, getattr(defaults, k)) for k in _LIMIT_KEYS}, source,
                                         "limits"))  # type: ignore[arg-type]
    obstacles = obstacles_from_list(d.get("obstacles", []), source=source, field="obstacles")
    start_rotation = _rotation(start.get("rotation", REPORT_ROTATION), source, "start.rotation")
    goal_rotation = _rotation(goal.get("rotation", REPORT_ROTATION), source, "goal.rotation")
    start_q = _vector(start["q"], ARM_DOF, source, "start.q", "rad") if "q" in start else None
    start_position = _vector(start["position"], 3, source, "start.position", "m") if "position" in start else None
    return ArmScene(
        name=d["name"], goal_position=_vector(goal["position"], 3, source, "goal.position", "m"),  # type: ignore
        start_q=start_q, start_position=start_position, start_rotation=start_rotation,  # type: ignore[arg-type]
        goal_rotation=goal_rotation, obstacles=obstacles, limits=limits,
        clearance=d.get("clearance", DEFAULT_CLEARANCE), source=source,
    )


ARM_SCENE_FILES: SceneFiles[ArmScene] = SceneFiles("rrtcore.arm", "scenes", "arm scene",
                                                   lambda data, src: arm_scene_from_dict(data, source=src),
                                                   ArmSceneError)
"""The shipped arm scenes (``rrtcore/arm/scenes/*.json``) and the reader of arm scene files."""


def load_arm_scene(path: str | Path) -> ArmScene:
    """Read and validate a scene JSON file; errors name the file, field and value."""
    return ARM_SCENE_FILES.load(path)


def shipped_arm_scenes() -> tuple[str, ...]:
    """The names of the scenes shipped in ``rrtcore/arm/scenes`` (file stems), sorted."""
    return tuple(ARM_SCENE_FILES.names())


def resolve_arm_scene(name_or_path: str | Path) -> ArmScene:
    """A scene from a file path, or by the name of a shipped scene (:func:`shipped_arm_scenes`)."""
    return ARM_SCENE_FILES.resolve(name_or_path)
