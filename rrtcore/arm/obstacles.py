"""Obstacles of an arm scene: axis-aligned boxes, spheres and upright cylinders in the arm base frame {0}.

Every obstacle is given in MDH frame {0} (z up, metres) and is immutable. Scene files describe one as a
dict; :func:`obstacle_from_dict` parses it and names the field of every bad value::

    {"type": "box", "center": [x, y, z], "size": [dx, dy, dz]}
    {"type": "sphere", "center": [x, y, z], "radius": r}
    {"type": "cylinder", "center": [x, y, z], "radius": r, "height": h}    # axis along z of frame {0}

``inflated(margin)`` grows an obstacle by ``margin`` [m] on every side (a box by ``margin`` per face, a
sphere's radius by ``margin``, a cylinder's radius by ``margin`` and its height by ``2 margin``): a superset
of the set of points within ``margin`` of the obstacle, exact for spheres, with square edges/corners for
boxes and cylinders.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..validate import LARGEST_LENGTH_M, check_length, check_number
from .errors import ArmSceneError

__all__ = [
    "OBSTACLE_TYPES",
    "BoxObstacle",
    "CylinderObstacle",
    "Obstacle",
    "SphereObstacle",
    "obstacle_from_dict",
    "obstacles_from_list",
    "wireframe",
    "wireframe_segments",
]

Vec3 = tuple[float, float, float]


def _number(value: object, *, field: str, source: str | None, positive: bool, limit: bool = False) -> float:
    """``value`` [m] as a finite float (> 0 when ``positive``; with ``limit``, as a scene file gives it, also of
    magnitude <= LARGEST_LENGTH_M), or ArmSceneError naming field and value. An obstacle built in code is not
    limited, so that inflating one at the limit still works."""
    def error(message: str) -> ArmSceneError:
        return ArmSceneError(message, source=source, field=field)

    if limit:
        return check_length(value, positive=positive, got="; got", error=error)
    return check_number(value, low=0.0 if positive else None, strict=True, unit=" [m]", got="; got", error=error)


def _vec3(value: object, *, field: str, source: str | None, positive: bool = False, limit: bool = False) -> Vec3:
    """``value`` as 3 finite floats (each > 0 when ``positive``; ``limit``: see :func:`_number`), or ArmSceneError
    naming field and value."""
    what = f"3 {'positive ' if positive else ''}finite numbers [m]"
    what += f" of magnitude <= {LARGEST_LENGTH_M:g}" if limit else ""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 3:
        raise ArmSceneError(f"must be {what}; got {value!r}", source=source, field=field)
    try:
        out = tuple(_number(v, field=field, source=source, positive=positive, limit=limit) for v in value)
    except ArmSceneError:
        raise ArmSceneError(f"must be {what}; got {value!r}", source=source, field=field) from None
    return out  # type: ignore[return-value]


@dataclass(frozen=True)
class BoxObstacle:
    """An axis-aligned box: ``center`` (3,) [m] in frame {0}, full edge lengths ``size`` (3,) [m], each > 0."""

    center: Vec3
    size: Vec3
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, field="center", source=None))
        object.__setattr__(self, "size", _vec3(self.size, field="size", source=None, positive=True))

    def aabb(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lo (3,), hi (3,)) [m]: the box itself."""
        c, h = np.array(self.center), np.array(self.size) / 2.0
        return c - h, c + h

    def inflated(self, margin: float) -> BoxObstacle:
        """The box grown by ``margin`` [m] >= 0 on every face."""
        return BoxObstacle(self.center, tuple(s + 2.0 * margin for s in self.size))  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        """The scene-file dict that :func:`obstacle_from_dict` parses back to this box."""
        return {"type": self.kind, "center": list(self.center), "size": list(self.size)}


@dataclass(frozen=True)
class SphereObstacle:
    """A ball: ``center`` (3,) [m] in frame {0}, ``radius`` [m] > 0."""

    center: Vec3
    radius: float
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, field="center", source=None))
        object.__setattr__(self, "radius", _number(self.radius, field="radius", source=None, positive=True))

    def aabb(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lo (3,), hi (3,)) [m]: the bounding cube."""
        c = np.array(self.center)
        return c - self.radius, c + self.radius

    def inflated(self, margin: float) -> SphereObstacle:
        """The ball with radius grown by ``margin`` [m] >= 0 (exactly the points within margin)."""
        return SphereObstacle(self.center, self.radius + margin)

    def to_dict(self) -> dict[str, Any]:
        """The scene-file dict that :func:`obstacle_from_dict` parses back to this sphere."""
        return {"type": self.kind, "center": list(self.center), "radius": self.radius}


@dataclass(frozen=True)
class CylinderObstacle:
    """An upright cylinder: ``center`` (3,) [m] in frame {0}, ``radius`` [m] > 0, ``height`` [m] > 0 along z."""

    center: Vec3
    radius: float
    height: float
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, field="center", source=None))
        object.__setattr__(self, "radius", _number(self.radius, field="radius", source=None, positive=True))
        object.__setattr__(self, "height", _number(self.height, field="height", source=None, positive=True))

    def aabb(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lo (3,), hi (3,)) [m]: the bounding box."""
        c, h = np.array(self.center), np.array([self.radius, self.radius, self.height / 2.0])
        return c - h, c + h

    def inflated(self, margin: float) -> CylinderObstacle:
        """The cylinder with radius grown by ``margin`` [m] >= 0 and height by ``2 margin``."""
        return CylinderObstacle(self.center, self.radius + margin, self.height + 2.0 * margin)

    def to_dict(self) -> dict[str, Any]:
        """The scene-file dict that :func:`obstacle_from_dict` parses back to this cylinder."""
        return {"type": self.kind, "center": list(self.center), "radius": self.radius, "height": self.height}


Obstacle = BoxObstacle | SphereObstacle | CylinderObstacle
"""Any obstacle of an arm scene."""

OBSTACLE_TYPES: dict[str, type[BoxObstacle] | type[SphereObstacle] | type[CylinderObstacle]] = {
    "box": BoxObstacle,
    "sphere": SphereObstacle,
    "cylinder": CylinderObstacle,
}
"""Scene-file ``type`` -> obstacle class."""

_KEYS: dict[str, tuple[str, ...]] = {
    "box": ("center", "size"),
    "sphere": ("center", "radius"),
    "cylinder": ("center", "radius", "height"),
}


def obstacle_from_dict(d: Mapping[str, Any], *, source: str | None = None, field: str = "obstacle") -> Obstacle:
    """Parse one scene-file obstacle dict (see the module docstring).

    source: the file (or other origin) named in errors; field: this dict's place in it, e.g. ``obstacles[2]``.
    Raises ArmSceneError naming ``{field}.{key}`` and the bad value: not a dict, unknown or missing ``type``
    (lists the valid ones), missing or unknown keys, wrong lengths, non-finite or non-positive numbers, lengths
    beyond :data:`~rrtcore.validate.LARGEST_LENGTH_M`.
    """
    if not isinstance(d, Mapping):
        raise ArmSceneError(f"must be an object with a 'type'; got {d!r}", source=source, field=field)
    kind = d.get("type")
    if kind not in OBSTACLE_TYPES:
        valid = ", ".join(OBSTACLE_TYPES)
        raise ArmSceneError(f"unknown obstacle type {kind!r}; choose one of: {valid}", source=source,
                            field=f"{field}.type")
    keys = _KEYS[kind]
    extra = sorted(set(d) - {"type", *keys})
    if extra:
        raise ArmSceneError(f"unknown key {extra[0]!r} for a {kind}; valid keys: type, {', '.join(keys)}",
                            source=source, field=f"{field}.{extra[0]}")
    for key in keys:
        if key not in d:
            raise ArmSceneError(f"missing {key!r} for a {kind}", source=source, field=f"{field}.{key}")
    center = _vec3(d["center"], field=f"{field}.center", source=source, limit=True)
    if kind == "box":
        return BoxObstacle(center, _vec3(d["size"], field=f"{field}.size", source=source, positive=True, limit=True))
    radius = _number(d["radius"], field=f"{field}.radius", source=source, positive=True, limit=True)
    if kind == "sphere":
        return SphereObstacle(center, radius)
    return CylinderObstacle(center, radius, _number(d["height"], field=f"{field}.height", source=source,
                                                    positive=True, limit=True))


def obstacles_from_list(
    items: object, *, source: str | None = None, field: str = "obstacles"
) -> tuple[Obstacle, ...]:
    """Parse a scene file's list of obstacle dicts; errors name ``{field}[i].{key}``."""
    if isinstance(items, (str, bytes, Mapping)) or not isinstance(items, Sequence):
        raise ArmSceneError(f"must be a list of obstacles; got {items!r}", source=source, field=field)
    return tuple(obstacle_from_dict(item, source=source, field=f"{field}[{i}]") for i, item in enumerate(items))


def wireframe(ob: Obstacle) -> list[NDArray[np.float64]]:
    """Polylines (k, 3) [m] in frame {0} that draw ``ob``: a box's 12 edges, a sphere's three great circles, a
    cylinder's two rings and four posts."""
    c = np.asarray(ob.center, dtype=float)
    if isinstance(ob, BoxObstacle):
        h = np.asarray(ob.size) / 2.0
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h + c
        edges = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]
        return [corners[[a, b]] for a, b in edges]
    a = np.linspace(0.0, 2.0 * math.pi, 33)
    if isinstance(ob, SphereObstacle):
        r = ob.radius
        return [c + r * np.stack(v, axis=1) for v in ((np.cos(a), np.sin(a), 0 * a), (np.cos(a), 0 * a, np.sin(a)),
                                                      (0 * a, np.cos(a), np.sin(a)))]
    r, hz = ob.radius, ob.height / 2.0
    rings = [c + np.stack([r * np.cos(a), r * np.sin(a), np.full_like(a, z)], axis=1) for z in (-hz, hz)]
    posts = [c + np.array([[r * math.cos(t), r * math.sin(t), -hz], [r * math.cos(t), r * math.sin(t), hz]])
             for t in np.linspace(0.0, 2.0 * math.pi, 4, endpoint=False)]
    return rings + posts


def wireframe_segments(obstacles: Sequence[Obstacle]) -> NDArray[np.float64]:
    """(n, 2, 3) [m] the segments of every obstacle's :func:`wireframe`, in frame {0}."""
    segs = [np.stack([line[:-1], line[1:]], axis=1) for ob in obstacles for line in wireframe(ob)]
    return np.concatenate(segs) if segs else np.empty((0, 2, 3))
