"""A MuJoCo MJCF model of a world: :func:`world_mjcf` (a floor, the world's boxes as static geoms, lights,
and optionally the robot)."""

from __future__ import annotations

import math

from ..robot.constants import TUNED_INTEGRATOR, TUNED_TIMESTEP, WORLD_GEOM_GROUP
from .constants import WALL_LABEL
from .world import World

__all__ = [
    "world_mjcf",
]

_RGBA = {
    WALL_LABEL: "0.86 0.84 0.80 1",
    "bed": "0.55 0.62 0.78 1",
    "sofa": "0.45 0.55 0.45 1",
    "shelf": "0.55 0.40 0.28 1",
    "cabinet": "0.62 0.50 0.38 1",
    "table": "0.70 0.55 0.38 1",
    "desk": "0.70 0.60 0.45 1",
    "meeting_table": "0.60 0.48 0.35 1",
}
_OTHER_RGBA = "0.6 0.6 0.6 1"


def _f(v: float) -> str:
    return f"{float(v):.6g}"


def world_mjcf(world: World, robot_xml: str | None = None, robot_actuators: str | None = None, *,
               timestep: float = TUNED_TIMESTEP, integrator: str = TUNED_INTEGRATOR) -> str:
    """A MuJoCo MJCF model (radians) of ``world``: a floor, its boxes as static geoms, lights, and optionally
    the robot.

    Every world geom is in geom group ``WORLD_GEOM_GROUP`` (0) with MuJoCo's default contype/conaffinity
    (1/1); boxes are named ``<label>_<index>`` (``wall_0``, ``table_31``, ...) and the floor ``floor``.

    Args:
        world: the world.
        robot_xml: a ``<worldbody>`` fragment (e.g. :func:`sim.robot.model.robot_body_xml`), inserted as is.
        robot_actuators: the contents of an ``<actuator>`` element (e.g.
            :func:`sim.robot.model.robot_actuators_xml`); a fragment that already starts with
            ``<actuator`` (or holds other top-level elements) is inserted unwrapped.
        timestep: [s] the simulation timestep.
        integrator: a MuJoCo integrator name.

    Compile with ``mujoco.MjModel.from_xml_string(world_mjcf(world))``.
    """
    (x0, x1), (y0, y1) = world.bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    hx, hy = 0.5 * (x1 - x0) + 1.0, 0.5 * (y1 - y0) + 1.0
    extent = math.hypot(hx, hy)
    lines = [
        f'<mujoco model="sapling_{world.name}">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{_f(timestep)}" integrator="{integrator}"/>',
        f'  <statistic center="{_f(cx)} {_f(cy)} 0.5" extent="{_f(extent)}"/>',
        '  <visual><headlight ambient="0.3 0.3 0.3" diffuse="0.4 0.4 0.4"/></visual>',
        "  <asset>",
        '    <texture name="floor_grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.74 0.74 0.72" '
        'width="256" height="256" mark="edge" markrgb="0.6 0.6 0.6"/>',
        '    <material name="floor" texture="floor_grid" texrepeat="1 1" texuniform="true"/>',
        "  </asset>",
        "  <worldbody>",
        f'    <light name="sun" type="directional" pos="{_f(cx)} {_f(cy)} 10" dir="0.3 0.2 -1" '
        'diffuse="0.6 0.6 0.6" castshadow="false"/>',
        f'    <light name="fill" type="directional" pos="{_f(cx)} {_f(cy)} 10" dir="-0.3 -0.2 -1" '
        'diffuse="0.3 0.3 0.3" castshadow="false"/>',
        f'    <geom name="floor" type="plane" pos="{_f(cx)} {_f(cy)} 0" size="{_f(hx)} {_f(hy)} 0.1" '
        f'material="floor" group="{WORLD_GEOM_GROUP}"/>',
    ]
    for i, ((bx, by, bz, sx, sy, sz), lab) in enumerate(zip(world.boxes.tolist(), world.labels, strict=True)):
        lines.append(f'    <geom name="{lab}_{i}" type="box" pos="{_f(bx)} {_f(by)} {_f(bz)}" '
                     f'size="{_f(sx / 2)} {_f(sy / 2)} {_f(sz / 2)}" group="{WORLD_GEOM_GROUP}" '
                     f'rgba="{_RGBA.get(lab, _OTHER_RGBA)}"/>')
    if robot_xml:
        lines.extend("    " + ln for ln in robot_xml.strip().splitlines())
    lines.append("  </worldbody>")
    if robot_actuators and robot_actuators.strip():
        frag = robot_actuators.strip()
        body = frag.splitlines()
        if frag.startswith("<actuator"):
            lines.extend("  " + ln for ln in body)
        else:
            lines.append("  <actuator>")
            lines.extend("    " + ln for ln in body)
            lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"
