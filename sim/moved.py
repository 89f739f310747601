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
}
"""{old module path: new module path}."""
