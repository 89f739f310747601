"""Old import paths of modules that moved, kept for one release: importing one warns and forwards.

A package lists what moved as ``{old dotted path: new dotted path}`` and calls :func:`install` from its
``__init__``. Importing an old path then gives a module that forwards every attribute to the new one (so
``from sim.arm.scene import ArmScene`` is ``rrtcore.arm.scene.ArmScene``) and emits a
:class:`DeprecationWarning` naming the new path; ``python -m OLD`` runs ``NEW`` as the main module. Only paths
that no longer exist as files are served (the finder is asked right after the path finder).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["MOVED", "MovedModuleFinder", "install"]

MOVED: dict[str, str] = {
    # one module per concept of exploration
    "rrtcore.assigner": "rrtcore.exploration",
    "rrtcore.frontier": "rrtcore.exploration",
}
"""What moved within rrtcore, {old module path: new module path} (README's "What moved" lists the same)."""


class _Forwarding(types.ModuleType):
    """A module whose attributes are those of the module it moved to."""

    def __init__(self, name: str, new: str) -> None:
        super().__init__(name, f"moved to {new}")
        self.__moved_to__ = new

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__") and attr.endswith("__") and attr not in ("__all__", "__doc__"):
            raise AttributeError(attr)
        return getattr(importlib.import_module(self.__moved_to__), attr)

    def __dir__(self) -> list[str]:
        return sorted(set(dir(importlib.import_module(self.__moved_to__))) | set(super().__dir__()))


class _MovedLoader(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        return _Forwarding(spec.name, self.new)

    def exec_module(self, module: types.ModuleType) -> None:
        warnings.warn(f"{module.__name__} moved to {self.new}; import it from there (the old path goes in the "
                      "next release)", DeprecationWarning, stacklevel=2)

    def get_code(self, fullname: str) -> types.CodeType:
        """For ``python -m OLD``: run the new module as ``__main__``."""
        source = (f"import runpy, warnings\nwarnings.warn({fullname!r} + ' moved to ' + {self.new!r}, "
                  f"DeprecationWarning, stacklevel=1)\nrunpy.run_module({self.new!r}, run_name='__main__', "
                  "alter_sys=True)\n")
        return compile(source, f"<moved {fullname}>", "exec")


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds the old paths of ``moved`` ({old: new}); an old path with moved children is a package."""

    def __init__(self, moved: Mapping[str, str]) -> None:
        self.moved = dict(moved)

    def find_spec(self, fullname: str, path: Sequence[str] | None = None,
                  target: types.ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        new = self.moved.get(fullname)
        if new is None:
            return None
        package = any(old.startswith(fullname + ".") for old in self.moved)
        return importlib.machinery.ModuleSpec(fullname, _MovedLoader(new), is_package=package)


def install(moved: Mapping[str, str]) -> MovedModuleFinder:
    """Serve the old paths of ``moved`` ({old dotted path: new dotted path}) from now on; returns the finder."""
    finder = MovedModuleFinder(moved)
    # right after the path finder: a module that exists as a file wins, and an old path is not looked up in
    # whatever other finders come later (an editable install of an older checkout would serve the old file)
    at = next((i + 1 for i, f in enumerate(sys.meta_path) if f is importlib.machinery.PathFinder),
              len(sys.meta_path))
    sys.meta_path.insert(at, finder)
    return finder
