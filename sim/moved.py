"""What moved out of (or within) ``sim``, old import path -> new one; the old paths work for one release.

:func:`rrtcore.moved.install` serves them (with a DeprecationWarning). README's "What moved" lists the same.
"""

from __future__ import annotations

__all__ = ["MOVED"]

_ARM_MODULES = ("bench_arm", "bench_collision", "bench_ik", "bench_retime", "cli", "collision", "errors",
                "kinematics", "obstacles", "pieper", "pipeline", "retime", "scene", "task_planner", "task_space",
                "trajectory")

MOVED: dict[str, str] = {
    # arm planning is planning, not simulation
    "sim.arm": "rrtcore.arm",
    **{f"sim.arm.{name}": f"rrtcore.arm.{name}" for name in _ARM_MODULES},
    "sim.mdh": "rrtcore.arm.mdh",
    # sub-packages instead of flat modules
    "sim.robot_constants": "sim.robot.constants",
    "sim.robot_model": "sim.robot.model",
    "sim.lidar": "sim.robot.lidar",
    "sim.bench_lidar": "sim.robot.bench_lidar",
    "sim.world": "sim.worlds.world",
    "sim.world_constants": "sim.worlds.constants",
    "sim.world_files": "sim.worlds.files",
    "sim.world_mjcf": "sim.worlds.mjcf",
    "sim.building": "sim.worlds.building",
    "sim.building_layout": "sim.worlds.layout",
    "sim.furniture": "sim.worlds.furniture",
    "sim.cell_boxes": "sim.worlds.cell_boxes",
    "sim.mapper_types": "sim.mapping.options",
    "sim.occupancy_grid": "sim.mapping.grid",
    "sim.map_accuracy": "sim.mapping.accuracy",
    "sim.map_files": "sim.mapping.files",
    "sim.map_images": "sim.mapping.images",
    "sim.ray_traversal": "rrtcore.traversal",
    "sim.mapping.ray_traversal": "rrtcore.traversal",
    "sim.bench_mapping": "sim.mapping.bench",
    "sim.path_follower": "sim.control.path_follower",
}
"""{old module path: new module path}."""
