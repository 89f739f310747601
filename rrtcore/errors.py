"""The exception tree of rrtcore: every error a user can cause derives from :class:`RRTCoreError`."""

from __future__ import annotations

__all__ = ["OptionsError", "PlannerError", "RRTCoreError", "SceneError"]


class RRTCoreError(Exception):
    """Base class of every rrtcore error."""


class SceneError(RRTCoreError, ValueError):
    """A scene file or scene object is invalid; the message names the file, field and value."""

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None) -> None:
        self.source = source
        self.field = field
        where = ": ".join(part for part in (source, field) if part)
        super().__init__(f"{where}: {message}" if where else message)


class OptionsError(RRTCoreError, ValueError):
    """Planner options hold an invalid value; the message names the option and the valid range."""


class PlannerError(RRTCoreError, LookupError):
    """An unknown planner name, or a planner asked to do something it cannot."""
