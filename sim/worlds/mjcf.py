"""A world in MuJoCo: :func:`world_spec` (a ``mujoco.MjSpec``: a floor, the world's boxes as static geoms,
lights, and the robot), and :func:`world_mjcf`, the same as MJCF text."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco

from ..robot.constants import TUNED_INTEGRATOR, TUNED_TIMESTEP, WORLD_GEOM_GROUP
from ..robot.model import INTEGRATORS, add_fleet_robot, mark_fleet_robot, robot_spec
from .constants import WALL_LABEL
from .world import World

__all__ = [
    "world_mjcf",
    "world_spec",
]

_RGBA = {
    WALL_LABEL: (0.86, 0.84, 0.80, 1.0),
    "bed": (0.55, 0.62, 0.78, 1.0),
    "sofa": (0.45, 0.55, 0.45, 1.0),
    "shelf": (0.55, 0.40, 0.28, 1.0),
    "cabinet": (0.62, 0.50, 0.38, 1.0),
    "table": (0.70, 0.55, 0.38, 1.0),
    "desk": (0.70, 0.60, 0.45, 1.0),
    "meeting_table": (0.60, 0.48, 0.35, 1.0),
}
_OTHER_RGBA = (0.6, 0.6, 0.6, 1.0)


def world_spec(world: World, robot: bool = True, *, timestep: float = TUNED_TIMESTEP,
               integrator: str = TUNED_INTEGRATOR, robots: int = 1) -> mujoco.MjSpec:
    """A ``mujoco.MjSpec`` (radians) of ``world``: a floor, its boxes as static geoms, lights, and the robot
    (:func:`sim.robot.model.robot_spec`) unless ``robot`` is False.

    Every world geom is in geom group ``WORLD_GEOM_GROUP`` (0) with MuJoCo's default contype/conaffinity
    (1/1); boxes are named ``<label>_<index>`` (``wall_0``, ``table_31``, ...) and the floor ``floor``.
    timestep [s]; integrator: a MuJoCo integrator name. ``world_spec(world).compile()`` gives the ``MjModel``.
    ``robots`` > 1: a fleet; robot ``i`` >= 1 has the names of robot 0 prefixed ``robot<i>/``
    (:func:`sim.robot.model.fleet_prefix`), every robot's base touches the others' and their lidars see each other
    (:func:`sim.robot.model.mark_fleet_robot`).
    """
    if robots < 1 or (robots > 1 and not robot):
        raise ValueError(f"world_spec: robots must be >= 1 (and needs robot=True for more than one), got {robots}")
    if robot:
        spec = robot_spec(floor=False, timestep=timestep, integrator=integrator)
    else:  # the same options, without the robot
        if integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {integrator!r}; choose one of: {', '.join(INTEGRATORS)}")
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        spec.option.timestep = timestep
        spec.option.integrator = INTEGRATORS[integrator]
    spec.modelname = f"sapling_{world.name}"
    (x0, x1), (y0, y1) = world.bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    hx, hy = 0.5 * (x1 - x0) + 1.0, 0.5 * (y1 - y0) + 1.0
    spec.stat.center = [cx, cy, 0.5]
    spec.stat.extent = math.hypot(hx, hy)
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.visual.headlight.diffuse = [0.4, 0.4, 0.4]
    spec.add_texture(name="floor_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.82, 0.82, 0.80], rgb2=[0.74, 0.74, 0.72],
                     width=256, height=256, mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.6, 0.6, 0.6])
    material = spec.add_material(name="floor", texrepeat=[1.0, 1.0], texuniform=True)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor_grid"
    body = spec.worldbody
    for name, direction, diffuse in (("sun", [0.3, 0.2, -1.0], 0.6), ("fill", [-0.3, -0.2, -1.0], 0.3)):
        body.add_light(name=name, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, pos=[cx, cy, 10.0], dir=direction,
                       diffuse=[diffuse] * 3, castshadow=False)
    body.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[cx, cy, 0.0], size=[hx, hy, 0.1],
                  material="floor", group=WORLD_GEOM_GROUP)
    for i, ((bx, by, bz, sx, sy, sz), lab) in enumerate(zip(world.boxes.tolist(), world.labels, strict=True)):
        body.add_geom(name=f"{lab}_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[bx, by, bz],
                      size=[sx / 2, sy / 2, sz / 2], group=WORLD_GEOM_GROUP, rgba=list(_RGBA.get(lab, _OTHER_RGBA)))
    if robots > 1:
        for i in range(1, robots):
            add_fleet_robot(spec, i)
        for i in range(robots):
            mark_fleet_robot(spec, i)
    return spec


def world_mjcf(world: World, robot_xml: str | None = None, robot_actuators: str | None = None, *,
               timestep: float = TUNED_TIMESTEP, integrator: str = TUNED_INTEGRATOR) -> str:
    """:func:`world_spec` without the robot as MJCF text (MuJoCo's writer: 6 significant digits), with a robot
    written by hand inserted as is: ``robot_xml`` a ``<worldbody>`` fragment (e.g.
    :func:`sim.robot.model.robot_body_xml`), ``robot_actuators`` the contents of an ``<actuator>`` element
    (e.g. :func:`sim.robot.model.robot_actuators_xml`; a fragment that starts with ``<actuator`` is taken
    whole). The exact model is ``world_spec(world).compile()``."""
    root = ET.fromstring(world_spec(world, robot=False, timestep=timestep, integrator=integrator).to_xml())
    if robot_xml and robot_xml.strip():
        worldbody = root.find("./worldbody")
        assert worldbody is not None
        worldbody.extend(ET.fromstring(f"<x>{robot_xml}</x>"))
    if robot_actuators and robot_actuators.strip():
        frag = robot_actuators.strip()
        root.append(ET.fromstring(frag if frag.startswith("<actuator") else f"<actuator>{frag}</actuator>"))
    return ET.tostring(root, encoding="unicode") + "\n"
