"""Scene files: the JSON scenes a package ships and any the user brings, read the same way for every kind.

A :class:`SceneFiles` knows one kind (the base planners' scenes, :mod:`rrtcore.scene`; the arm's,
:mod:`rrtcore.arm.scene`): the package folder its shipped files live in, how to validate a decoded document,
and the error to raise. It reads a file with errors that name it (unreadable, not UTF-8, bad JSON at line and
column), lists the shipped names and finds a scene by path or by shipped name, listing what exists when
neither matches.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any, Generic, TypeVar

from .errors import SceneError

__all__ = ["SceneFiles"]

T = TypeVar("T")


class SceneFiles(Generic[T]):
    """The ``kind`` of scene shipped as ``<package>/<folder>/*.json``, parsed by ``parse(data, source)`` (which
    raises ``error`` naming the field and value); file problems raise ``error`` too."""

    def __init__(self, package: str, folder: str, kind: str, parse: Callable[[Any, str], T],
                 error: type[SceneError] = SceneError) -> None:
        self.package, self.folder, self.kind, self.parse, self.error = package, folder, kind, parse, error

    def names(self) -> list[str]:
        """The shipped scenes' names (file stems), sorted."""
        folder = resources.files(self.package) / self.folder
        return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json"))

    def load(self, path: str | Path) -> T:
        """Read and validate a scene JSON file; errors name the file, field and value."""
        path = Path(path)
        src = str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise self.error(f"cannot read the file: {exc.strerror or exc}", source=src) from None
        except UnicodeDecodeError as exc:
            bad = f"byte {exc.object[exc.start]:#04x} at offset {exc.start}"
            raise self.error(f"the file is not UTF-8 text: {bad}", source=src) from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise self.error(f"bad JSON at line {exc.lineno} column {exc.colno}: {exc.msg}", source=src) from None
        return self.parse(data, src)

    def resolve(self, name_or_path: str | Path) -> T:
        """A scene from a file path, or by the name of a shipped one."""
        path = Path(name_or_path)
        if path.is_file():
            return self.load(path)
        name = str(name_or_path)
        if name in self.names():
            with resources.as_file(resources.files(self.package) / self.folder / f"{name}.json") as p:
                return self.load(p)
        raise self.error(f"no scene file '{name}' and no shipped {self.kind} of that name; shipped scenes: "
                         + ", ".join(self.names()))
