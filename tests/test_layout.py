"""The layout's rules: the dependency direction between the packages, every ``__all__`` importable, and the old
import paths of moved modules still working (with a DeprecationWarning) for one release."""

from __future__ import annotations

import ast
import importlib
import pkgutil
import sys
import warnings
from pathlib import Path

import pytest

import rrtcore
import services
import sim
from rrtcore.moved import MOVED as RRTCORE_MOVED
from sim.moved import MOVED as SIM_MOVED

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"rrtcore": rrtcore, "sim": sim, "services": services}
MOVED = {**RRTCORE_MOVED, **SIM_MOVED}
LIBRARIES = ("rrtcore", "sim")
# what each package may not import: rrtcore nothing of ours (and no process, simulator or recorder library);
# sim no bus
FORBIDDEN = {"rrtcore": ("sim", "services", "zenoh", "mujoco", "rerun", "mcap"), "sim": ("services", "zenoh", "rerun")}


def _modules(package: str) -> list[str]:
    pkg = PACKAGES[package]
    found = [m.name for m in pkgutil.walk_packages(pkg.__path__, prefix=f"{package}.")]
    return sorted([package] + [name for name in found if not name.endswith(".__main__")])  # __main__ runs


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, top-level module) of every absolute import in the file."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name.split(".")[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module.split(".")[0]))
    return out


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_dependency_direction(package: str) -> None:
    bad = [f"{path.relative_to(ROOT)}:{line} imports {name}"
           for path in sorted((ROOT / package).rglob("*.py"))
           for line, name in _imports(path) if name in FORBIDDEN[package]]
    assert bad == []


@pytest.mark.parametrize("module_name", [m for p in PACKAGES for m in _modules(p)])
def test_every_name_in_all_imports(module_name: str) -> None:
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if names is None:  # the libraries' packages list their public names (STYLE.md); services' need not
        assert not (hasattr(module, "__path__") and module_name.split(".", maxsplit=1)[0] in LIBRARIES), \
            f"the package {module_name} lists no __all__"
        return
    assert len(names) == len(set(names)), f"{module_name}.__all__ lists a name twice"
    namespace: dict[str, object] = {}
    exec(f"from {module_name} import *", namespace)  # what `import *` users get
    missing = [name for name in names if name not in namespace]
    assert missing == [], f"{module_name}.__all__ names {missing}, which it does not define"


@pytest.mark.parametrize(("old", "new"), sorted(MOVED.items()))
def test_an_old_path_warns_and_forwards(old: str, new: str, monkeypatch: pytest.MonkeyPatch) -> None:
    assert not (ROOT / f"{old.replace('.', '/')}.py").exists(), f"{old} still exists as a file"
    monkeypatch.delitem(sys.modules, old, raising=False)  # an earlier import would not warn again
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    assert any(issubclass(w.category, DeprecationWarning) and f"moved to {new}" in str(w.message) for w in caught)
    target = importlib.import_module(new)
    for name in getattr(target, "__all__", []):
        assert getattr(module, name) is getattr(target, name), f"{old}.{name}"


def test_readme_says_what_moved() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## What moved", 1)[1] if "## What moved" in readme else ""

    def named(old: str) -> bool:  # by its own name, or by a parent's `parent.*`
        parts = old.split(".")
        return f"`{old}`" in section or any(f"`{'.'.join(parts[:k])}.*`" in section for k in range(1, len(parts)))

    missing = [old for old in MOVED if not named(old)]
    assert missing == [], f"README's 'What moved' does not name {missing}"
