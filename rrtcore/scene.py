"""Planning scenes: the JSON scene format, its validation, and the scenes shipped with rrtcore.

Format (see ``rrtcore/scenes/seed_2d.json``)::

    {"name": str, "description": str, "dim": 2 | 3,
     "bounds": [[lo, hi], ...],                      # one pair per axis
     "start": [...], "goal": [...],                  # dim numbers each
     "goal_tolerance": float >= 0, "clearance": float >= 0,
     "rectangles": [[x, y, w, h], ...], "circles": [[x, y, r], ...],          # dim 2
     "boxes": [[x, y, z, dx, dy, dz], ...], "spheres": [[x, y, z, r], ...],   # dim 3
     "dynamic": {"add_rectangles"|"add_circles"|"add_boxes"|"add_spheres": [...]}}

Rectangles and boxes are given by min corner and size. Every obstacle is inflated by ``clearance``
before collision checks: a box grows by ``clearance`` on every side, a ball's radius by ``clearance``.
Dynamic obstacles appear after the first solution (for ``dynamic_rrt``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .collision import ObstacleChecker
from .errors import SceneError
from .scene_files import SceneFiles
from .validate import check_length

__all__ = ["SCENE_FILES", "Scene", "load_scene", "parse_scene", "resolve_scene", "shipped_scenes"]

_BOX_KEY = {2: "rectangles", 3: "boxes"}
_BALL_KEY = {2: "circles", 3: "spheres"}
_BOX_FORMAT = {2: "[x, y, w, h]", 3: "[x, y, z, dx, dy, dz]"}
_BALL_FORMAT = {2: "[x, y, r]", 3: "[x, y, z, r]"}
_TOP_KEYS = {
    "name", "description", "dim", "bounds", "start", "goal", "goal_tolerance", "clearance",
    "rectangles", "circles", "boxes", "spheres", "dynamic",
}


def _empty(d: int) -> NDArray[np.float64]:
    return np.empty((0, d))


@dataclass(frozen=True, eq=False)
class Scene:
    """A validated planning scene. Arrays are raw (not inflated); :meth:`checker` inflates them."""

    name: str
    dim: int
    bounds: NDArray[np.float64]  # (d, 2)
    start: NDArray[np.float64]  # (d,)
    goal: NDArray[np.float64]  # (d,)
    goal_tolerance: float = 0.5
    clearance: float = 0.0
    box_lo: NDArray[np.float64] = field(default_factory=lambda: _empty(2))  # (m, d) min corners
    box_hi: NDArray[np.float64] = field(default_factory=lambda: _empty(2))  # (m, d) max corners
    ball_centers: NDArray[np.float64] = field(default_factory=lambda: _empty(2))  # (k, d)
    ball_radii: NDArray[np.float64] = field(default_factory=lambda: np.empty(0))  # (k,)
    dynamic_box_lo: NDArray[np.float64] = field(default_factory=lambda: _empty(2))
    dynamic_box_hi: NDArray[np.float64] = field(default_factory=lambda: _empty(2))
    dynamic_ball_centers: NDArray[np.float64] = field(default_factory=lambda: _empty(2))
    dynamic_ball_radii: NDArray[np.float64] = field(default_factory=lambda: np.empty(0))
    description: str = ""
    source: str = "<memory>"

    @property
    def extent(self) -> float:
        """Length of the diagonal of the bounds [m]: OMPL's "maximum extent" of the space."""
        return float(np.linalg.norm(self.bounds[:, 1] - self.bounds[:, 0]))

    @property
    def has_dynamic(self) -> bool:
        """True when the scene adds obstacles after the first solution."""
        return bool(self.dynamic_box_lo.shape[0] or self.dynamic_ball_centers.shape[0])

    def checker(self, *, dynamic: bool = False) -> ObstacleChecker:
        """An exact checker over the inflated obstacles (with the dynamic ones when ``dynamic``)."""
        c = self.clearance
        lo, hi, centers, radii = self.box_lo, self.box_hi, self.ball_centers, self.ball_radii
        if dynamic:
            lo = np.vstack([lo, self.dynamic_box_lo])
            hi = np.vstack([hi, self.dynamic_box_hi])
            centers = np.vstack([centers, self.dynamic_ball_centers])
            radii = np.concatenate([radii, self.dynamic_ball_radii])
        return ObstacleChecker(self.bounds, lo - c, hi + c, centers, radii + c)

    def dynamic_checker(self) -> ObstacleChecker:
        """A checker over the inflated dynamic obstacles alone (what appears after the first solution)."""
        c = self.clearance
        return ObstacleChecker(
            self.bounds, self.dynamic_box_lo - c, self.dynamic_box_hi + c,
            self.dynamic_ball_centers, self.dynamic_ball_radii + c,
        )


# -- loading --------------------------------------------------------------------------------------
def shipped_scenes() -> list[str]:
    """Names of the scenes shipped with rrtcore (usable as ``--scene NAME``)."""
    return SCENE_FILES.names()


def resolve_scene(name_or_path: str | Path) -> Scene:
    """Load a scene from a file path, or by the name of a shipped scene (``seed_2d``)."""
    return SCENE_FILES.resolve(name_or_path)


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene JSON file; errors name the file, field and value."""
    return SCENE_FILES.load(path)


def _fmt(value: Any) -> str:
    return json.dumps(value) if not isinstance(value, np.ndarray) else json.dumps(value.tolist())


def _number(value: Any, src: str, fld: str) -> float:
    """A coordinate or length [m]: finite and at most LARGEST_LENGTH_M in magnitude."""
    return check_length(value, error=lambda message: SceneError(message, source=src, field=fld), show=_fmt)


def _vector(value: Any, n: int, src: str, fld: str, what: str = "") -> NDArray[np.float64]:
    if not isinstance(value, list) or len(value) != n:
        shape = what or f"{n} numbers"
        got = f"{len(value)} values: {_fmt(value)}" if isinstance(value, list) else _fmt(value)
        raise SceneError(f"must be a list of {shape}, got {got}", source=src, field=fld)
    return np.array([_number(v, src, f"{fld}[{i}]") for i, v in enumerate(value)])


def _boxes(items: Any, d: int, src: str, fld: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if not isinstance(items, list):
        raise SceneError(f"must be a list of {_BOX_FORMAT[d]}, got {_fmt(items)}", source=src, field=fld)
    lo, hi = [], []
    for i, item in enumerate(items):
        v = _vector(item, 2 * d, src, f"{fld}[{i}]", _BOX_FORMAT[d])
        if np.any(v[d:] <= 0):
            raise SceneError(
                f"sizes must be positive, got {_BOX_FORMAT[d]} = {_fmt(item)}", source=src, field=f"{fld}[{i}]"
            )
        lo.append(v[:d])
        hi.append(v[:d] + v[d:])
    return (np.array(lo).reshape(-1, d), np.array(hi).reshape(-1, d))


def _balls(items: Any, d: int, src: str, fld: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if not isinstance(items, list):
        raise SceneError(f"must be a list of {_BALL_FORMAT[d]}, got {_fmt(items)}", source=src, field=fld)
    centers, radii = [], []
    for i, item in enumerate(items):
        v = _vector(item, d + 1, src, f"{fld}[{i}]", _BALL_FORMAT[d])
        if v[d] <= 0:
            raise SceneError(
                f"radius must be positive, got {_BALL_FORMAT[d]} = {_fmt(item)}", source=src, field=f"{fld}[{i}]"
            )
        centers.append(v[:d])
        radii.append(v[d])
    return (np.array(centers).reshape(-1, d), np.array(radii))


def _blocker(p: NDArray[np.float64], scene: Scene, dynamic: bool) -> str | None:
    """Name the first inflated obstacle that contains point p, or None."""
    c, d = scene.clearance, scene.dim
    groups = [("", scene.box_lo, scene.box_hi, scene.ball_centers, scene.ball_radii)]
    if dynamic:
        groups.append(("dynamic.add_", scene.dynamic_box_lo, scene.dynamic_box_hi,
                       scene.dynamic_ball_centers, scene.dynamic_ball_radii))
    for prefix, lo, hi, centers, radii in groups:
        for i in range(lo.shape[0]):
            if np.all(p >= lo[i] - c) and np.all(p <= hi[i] + c):
                spec = [*lo[i].tolist(), *(hi[i] - lo[i]).tolist()]
                return f"{prefix}{_BOX_KEY[d]}[{i}] {_BOX_FORMAT[d]} = {_fmt(spec)} inflated by clearance {c:g}"
        for i in range(centers.shape[0]):
            if np.linalg.norm(p - centers[i]) <= radii[i] + c:
                spec = [*centers[i].tolist(), float(radii[i])]
                return f"{prefix}{_BALL_KEY[d]}[{i}] {_BALL_FORMAT[d]} = {_fmt(spec)} inflated by clearance {c:g}"
    return None


def parse_scene(data: Any, *, source: str = "<memory>") -> Scene:
    """Validate a decoded scene document and build a :class:`Scene`."""
    src = source
    if not isinstance(data, dict):
        raise SceneError(f"the top level must be a JSON object, got {type(data).__name__}", source=src)
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise SceneError(
            f"unknown field(s) {', '.join(unknown)}; known fields: {', '.join(sorted(_TOP_KEYS))}", source=src
        )
    for key in ("dim", "bounds", "start", "goal"):
        if key not in data:
            raise SceneError("is missing (required: dim, bounds, start, goal)", source=src, field=key)
    d = data["dim"]
    if d not in (2, 3) or not isinstance(d, int) or isinstance(d, bool):
        raise SceneError(f"must be 2 or 3, got {_fmt(d)}", source=src, field="dim")
    for key, allowed in ((_BOX_KEY[5 - d], _BOX_KEY[d]), (_BALL_KEY[5 - d], _BALL_KEY[d])):
        if key in data:
            raise SceneError(f"is for dim {5 - d} scenes; a dim {d} scene uses '{allowed}'", source=src, field=key)
    bounds_raw = data["bounds"]
    if not isinstance(bounds_raw, list) or len(bounds_raw) != d:
        raise SceneError(f"must be {d} pairs [lo, hi], got {_fmt(bounds_raw)}", source=src, field="bounds")
    bounds = np.array([_vector(b, 2, src, f"bounds[{i}]", "[lo, hi]") for i, b in enumerate(bounds_raw)])
    for i in range(d):
        if bounds[i, 0] >= bounds[i, 1]:
            raise SceneError(f"lo must be below hi, got {_fmt(bounds_raw[i])}", source=src, field=f"bounds[{i}]")
    start = _vector(data["start"], d, src, "start")
    goal = _vector(data["goal"], d, src, "goal")
    tol = _number(data.get("goal_tolerance", 0.5), src, "goal_tolerance")
    clearance = _number(data.get("clearance", 0.0), src, "clearance")
    if tol < 0:
        raise SceneError(f"must be >= 0, got {tol:g}", source=src, field="goal_tolerance")
    if clearance < 0:
        raise SceneError(f"must be >= 0, got {clearance:g}", source=src, field="clearance")
    box_lo, box_hi = _boxes(data.get(_BOX_KEY[d], []), d, src, _BOX_KEY[d])
    centers, radii = _balls(data.get(_BALL_KEY[d], []), d, src, _BALL_KEY[d])
    dyn = data.get("dynamic", {})
    if not isinstance(dyn, dict):
        raise SceneError(f"must be an object, got {_fmt(dyn)}", source=src, field="dynamic")
    dyn_keys = {f"add_{_BOX_KEY[d]}", f"add_{_BALL_KEY[d]}"}
    bad = sorted(set(dyn) - dyn_keys)
    if bad:
        raise SceneError(
            f"unknown field(s) {', '.join(bad)}; a dim {d} scene knows {', '.join(sorted(dyn_keys))}",
            source=src, field="dynamic",
        )
    dlo, dhi = _boxes(dyn.get(f"add_{_BOX_KEY[d]}", []), d, src, f"dynamic.add_{_BOX_KEY[d]}")
    dc, dr = _balls(dyn.get(f"add_{_BALL_KEY[d]}", []), d, src, f"dynamic.add_{_BALL_KEY[d]}")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise SceneError(f"must be a non-empty string, got {_fmt(name)}", source=src, field="name")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise SceneError(f"must be a string, got {_fmt(description)}", source=src, field="description")
    scene = Scene(
        name=name, dim=d, bounds=bounds, start=start, goal=goal, goal_tolerance=tol, clearance=clearance,
        box_lo=box_lo, box_hi=box_hi, ball_centers=centers, ball_radii=radii,
        dynamic_box_lo=dlo, dynamic_box_hi=dhi, dynamic_ball_centers=dc, dynamic_ball_radii=dr,
        description=description, source=src,
    )
    for key, p in (("start", start), ("goal", goal)):
        if np.any(p < bounds[:, 0]) or np.any(p > bounds[:, 1]):
            raise SceneError(f"{_fmt(p)} is outside the bounds {_fmt(bounds)}", source=src, field=key)
        blocker = _blocker(p, scene, dynamic=True)
        if blocker:
            raise SceneError(f"{_fmt(p)} is inside an obstacle: {blocker}", source=src, field=key)
    return scene


SCENE_FILES: SceneFiles[Scene] = SceneFiles("rrtcore", "scenes", "scene",
                                            lambda data, src: parse_scene(data, source=src))
"""The shipped scenes (``rrtcore/scenes/*.json``) and the reader of scene files."""
