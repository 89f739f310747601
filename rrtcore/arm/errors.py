"""The arm's branch of rrtcore's exception tree: every error a user can cause while planning arm motions.

::

    RRTCoreError, ValueError
    └── ArmError                  base class
        ├── ArmSceneError         a scene file/field that cannot be used (names the file, field and value);
        │                         also a :class:`rrtcore.errors.SceneError`
        ├── IKError               no inverse-kinematics solution (target unreachable or outside the limits)
        ├── ArmCollisionError     a start or goal configuration in collision (names the links/obstacle)
        └── ArmPlanningError      the search, smoothing or retiming failed (budget exceeded, limits, ...)
"""

from __future__ import annotations

from ..errors import RRTCoreError, SceneError

__all__ = ["ArmCollisionError", "ArmError", "ArmPlanningError", "ArmSceneError", "IKError"]


class ArmError(RRTCoreError, ValueError):
    """Base class of every arm-planning error."""


class ArmSceneError(ArmError, SceneError):
    """An arm scene is invalid; the message names the file, field and value (``source``, ``field``)."""


class IKError(ArmError):
    """Inverse kinematics found no solution within the joint limits."""


class ArmCollisionError(ArmError):
    """A configuration the caller asked for is in collision."""


class ArmPlanningError(ArmError):
    """The planner could not produce a valid trajectory (budget exceeded, no path, limits violated)."""
