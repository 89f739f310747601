"""Arm motion planning for the RobotAnno v6 arm: kinematics, collision, task-space planning, retiming.

No Zenoh imports; everything here is usable without any process. Submodules import lazily heavy
dependencies (Pinocchio, python-fcl, toppra) where they are used.
"""

from __future__ import annotations

from .errors import ArmCollisionError, ArmError, ArmPlanningError, ArmSceneError, IKError

__all__ = ["ArmCollisionError", "ArmError", "ArmPlanningError", "ArmSceneError", "IKError"]
