"""The exception tree of :mod:`rrtcore.arm`: every error a user can cause while planning arm motions.

::

    ValueError
    └── ArmError                  base class
        ├── ArmSceneError         a scene file/field that cannot be used (names the file, field and value)
        ├── IKError               no inverse-kinematics solution (target unreachable or outside the limits)
        ├── ArmCollisionError     a start or goal configuration in collision (names the links/obstacle)
        └── ArmPlanningError      the search, smoothing or retiming failed (budget exceeded, limits, ...)
"""

from __future__ import annotations

__all__ = ["ArmCollisionError", "ArmError", "ArmPlanningError", "ArmSceneError", "IKError"]


class ArmError(ValueError):
    """Base class of every arm-planning error."""


class ArmSceneError(ArmError):
    """An arm scene is invalid; the message names the file, field and value."""

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None) -> None:
        self.source = source
        self.field = field
        where = ": ".join(part for part in (source, field) if part)
        super().__init__(f"{where}: {message}" if where else message)


class IKError(ArmError):
    """Inverse kinematics found no solution within the joint limits."""


class ArmCollisionError(ArmError):
    """A configuration the caller asked for is in collision."""


class ArmPlanningError(ArmError):
    """The planner could not produce a valid trajectory (budget exceeded, no path, limits violated)."""
