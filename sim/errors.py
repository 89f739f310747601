"""The exception tree of :mod:`sim`, and the check of numeric arguments that raises it.

::

    ValueError
    ├── MappingError              an invalid mapper option, scan or map argument (sim.mapping)
    │   └── MapFileError          a ROS map_server file that cannot be used (sim.mapping.files)
    │       └── WorldFileError    ... when read as a World (sim.worlds.files); also a WorldError
    ├── WorldError                a world that cannot be built, loaded or found (sim.worlds)
    └── MovingObstacleError       people or doors that cannot be set up (sim.worlds.movers, .doors)

Every message names the bad value (and the file and field, for map files).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rrtcore.validate import check_number as _check

__all__ = [
    "MapFileError",
    "MappingError",
    "MovingObstacleError",
    "WorldError",
    "WorldFileError",
    "check_number",
    "check_range",
]


class MappingError(ValueError):
    """An invalid mapper option or scan: the message names the argument and its value."""


class MapFileError(MappingError):
    """A map file (YAML or image) that cannot be used; the message names the file and the field."""

    def __init__(self, message: str, *, source: str | Path | None = None, field: str | None = None) -> None:
        self.source = None if source is None else str(source)
        self.field = field
        where = ": ".join(part for part in (self.source, field) if part)
        super().__init__(f"{where}: {message}" if where else message)


class WorldError(ValueError):
    """A world cannot be built, loaded or found; the message names the world, file or field and the value."""


class MovingObstacleError(ValueError):
    """People (:mod:`sim.worlds.movers`) or doors (:mod:`sim.worlds.doors`) that cannot be set up: an invalid
    option, a world without room for them or without doorways; the message names the value and the world."""


class WorldFileError(WorldError, MapFileError):
    """A map file (YAML or image) cannot be used: also a :class:`sim.mapping.MapFileError`.

    The message starts with the file and the field (``map.yaml: resolution: must be ...``).
    """

    def __init__(self, message: str, *, source: str | Path | None = None, field: str | None = None) -> None:
        MapFileError.__init__(self, message, source=source, field=field)


def check_number(owner: str, name: str, value: Any, *, positive: bool = False) -> float:
    """``value`` as a finite float (``> 0`` when ``positive``), else :class:`MappingError` naming ``owner``
    (the function or class) and the argument ``name``: rrtcore's rule and wording
    (:func:`rrtcore.validate.check_number`), ``map_accuracy: resolution must be a finite number > 0, got 0``."""
    return _check(value, f"{owner}: {name}", low=0.0 if positive else None, strict=True, error=MappingError)


def check_range(owner: str, name: str, value: Any, low: float) -> tuple[float, float]:
    """``value`` as a (low, high) pair of finite floats, each >= ``low``, low <= high; else
    :class:`MovingObstacleError` naming ``owner`` and ``name`` (``MoverOptions: speed must be (low, high) ...``)."""
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise MovingObstacleError(f"{owner}: {name} must be (low, high), got {value!r}")
    lo, hi = (_check(v, f"{owner}: {name}", low=low, error=MovingObstacleError) for v in value)
    if lo > hi:
        raise MovingObstacleError(f"{owner}: {name} must be (low, high) with low <= high, got {value!r}")
    return (lo, hi)
