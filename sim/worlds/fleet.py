"""Where a fleet starts: distinct free poses near the world's start, and ``--starts`` text.

    fleet_starts(world, 3)        -> [(x, y, yaw), ...]: the world's start first, then free cells near it
    parse_starts("1,2,0;3,2,0")  -> [(1.0, 2.0, 0.0), (3.0, 2.0, 0.0)]
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import distance_transform_edt, label

from ..errors import WorldError
from .constants import START_CLEARANCE
from .world import World, tour_violations

__all__ = ["FLEET_SPACING", "check_starts", "fleet_start_poses", "fleet_starts", "parse_starts"]

FLEET_SPACING = 1.2
"""[m] the least distance between two robots' starts (base centre to centre): two bases (0.5 x 0.4 m) with
room for the lidar to see past each other and for either to turn."""


def fleet_starts(world: World, n: int, spacing: float = FLEET_SPACING,
                 clearance: float = START_CLEARANCE) -> list[tuple[float, float, float]]:
    """``n`` start poses: the world's own first, then the free cells nearest to it (by travel on the map, at
    ``clearance`` [m] from every obstacle, reachable from the start) at least ``spacing`` [m] from every pose
    chosen before, all with the world's start yaw. Raises WorldError when the world has no room for ``n``."""
    if n < 1:
        raise WorldError(f"a fleet needs at least one robot, got {n}")
    x0, y0, yaw = world.start
    starts = [(float(x0), float(y0), float(yaw))]
    if n == 1:
        return starts
    res = world.resolution
    padded = np.pad(world.occupied, 1, constant_values=True)
    # a cell's centre this far from every occupied cell's centre keeps ``clearance`` from the obstacle itself
    free = distance_transform_edt(~padded, sampling=res)[1:-1, 1:-1] > clearance + res * math.sqrt(2)
    labels, _ = label(free)
    c0, r0 = (int((v - o) / res) for v, o in zip((x0, y0), world.origin, strict=True))
    rows, cols = np.nonzero(labels == labels[r0, c0]) if labels[r0, c0] else (np.array([], int), np.array([], int))
    xs, ys = world.origin[0] + (cols + 0.5) * res, world.origin[1] + (rows + 0.5) * res
    order = np.argsort(np.hypot(xs - x0, ys - y0), kind="stable")
    for k in order:
        x, y = float(xs[k]), float(ys[k])
        if all(math.hypot(x - sx, y - sy) >= spacing for sx, sy, _ in starts):
            starts.append((round(x, 3), round(y, 3), float(yaw)))
            if len(starts) == n:
                return starts
    raise WorldError(f"world {world.name}: no room for {n} robots {spacing:g} m apart in the free space "
                     f"reachable from its start (found {len(starts)})")


def parse_starts(text: str) -> list[tuple[float, float, float]]:
    """``"X,Y,YAW;X,Y,YAW;..."`` -> poses; raises ValueError naming the bad item."""
    out = []
    for i, item in enumerate(p for p in text.split(";") if p.strip()):
        parts = item.split(",")
        try:
            if len(parts) != 3:
                raise ValueError
            pose = tuple(float(p) for p in parts)
            if not all(math.isfinite(v) for v in pose):
                raise ValueError
        except ValueError:
            raise ValueError(f"start {i + 1} {item.strip()!r} must be X,Y,YAW (three finite numbers)") from None
        out.append(pose)
    if not out:
        raise ValueError(f"no start pose in {text!r}: expected X,Y,YAW;X,Y,YAW;...")
    return out  # type: ignore[return-value]


def check_starts(world: World, starts: list[tuple[float, float, float]], spacing: float = FLEET_SPACING,
                 clearance: float = START_CLEARANCE) -> list[str]:
    """Why these starts cannot be used on ``world`` (on the map, ``clearance`` from obstacles, ``spacing``
    apart); empty when they can."""
    problems = []
    for i, (x, y, _) in enumerate(starts):
        if tour_violations(world, [(x, y)], clearance):
            problems.append(f"start {i + 1} ({x:g}, {y:g}) is off the map of {world.name} or within {clearance:g} m "
                            "of an obstacle")
        for j in range(i):
            d = math.hypot(x - starts[j][0], y - starts[j][1])
            if d < spacing:
                problems.append(f"starts {j + 1} and {i + 1} are {d:.2f} m apart (at least {spacing:g} m: the "
                                "bases would touch)")
    return problems


def fleet_start_poses(world: World, n: int, first: tuple[float, float, float] | None = None,
                      text: str = "") -> list[tuple[float, float, float]]:
    """The ``n`` robots' start poses: ``text`` (``X,Y,YAW;...``, one per robot), or ``first`` (default: the
    world's start) and then free cells near it (:func:`fleet_starts`), checked (:func:`check_starts`) when there is
    more than one robot or ``text`` names them. Raises ValueError / WorldError saying what is wrong."""
    if text:
        starts = parse_starts(text)
        if len(starts) != n:
            raise ValueError(f"it gives {len(starts)} pose(s) for {n} robot(s)")
    else:
        head = tuple(float(v) for v in (first if first is not None else world.start))
        starts = [head, *fleet_starts(world, n)[1:]] if n > 1 else [head]  # type: ignore[list-item]
    problems = check_starts(world, starts) if n > 1 or text else []
    if problems:
        raise ValueError("; ".join(problems))
    return starts
