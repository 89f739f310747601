"""The exception tree of :mod:`sim`, and the check of numeric arguments that raises it.

::

    ValueError
    ├── MappingError              an invalid mapper option, scan or map argument (sim.mapping)
    │   └── MapFileError          a ROS map_server file that cannot be used (sim.mapping.files)
    │       └── WorldFileError    ... when read as a World (sim.worlds.files); also a WorldError
    └── WorldError                a world that cannot be built, loaded or found (sim.worlds)

Every message names the bad value (and the file and field, for map files).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rrtcore.validate import check_number as _check

__all__ = [
    "MapFileError",
    "MappingError",
    "WorldError",
    "WorldFileError",
    "check_number",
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
