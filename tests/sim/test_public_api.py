"""The public API of sim: sub-packages by kind, every module's ``__all__`` complete, the front doors
(``sim.worlds``, ``sim.mapping``, ``sim.control``) still export everything they did before they were split, and
no module reaches into another's private names. (``tests/test_layout.py`` checks that every ``__all__``
imports.)"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import sim

MODULES = sorted(m.name for m in pkgutil.walk_packages(sim.__path__, prefix="sim.")
                 if not m.name.endswith("__main__"))
SIM_DIR = Path(sim.__file__).parent

# sim.worlds and sim.mapping before the split into one module per concept; these names must stay importable
WORLDS_ALL = [
    "BUILDING_KINDS", "DEFAULT_RESOLUTION", "DEFAULT_WALL_HEIGHT", "DEFAULT_WORLD_YAML", "ROBOT_RADIUS",
    "START_CLEARANCE", "TOUR_CLEARANCE", "WORLDS", "Room", "World", "WorldEntry", "WorldError", "WorldFileError",
    "boxes_from_cells", "generate_building", "generate_default", "load_map_server", "merge_cells",
    "rasterize_boxes", "resolve_world", "save_map_server", "tour_violations", "unreachable_rooms", "world_mjcf",
]
MAPPING_ALL = [
    "CellBox", "MapFileError", "MapMetadata", "MapperOptions", "MappingError", "OccupancyMapper", "UpdateInfo",
    "load_map_server", "map_accuracy", "ray_cells", "save_map_server",
]
MAPPING_OTHER_PUBLIC = [
    "EMPTY_BOX", "FREE", "MAP_SERVER_FREE_THRESH", "MAP_SERVER_OCCUPIED_THRESH", "OCCUPIED", "PGM_FREE",
    "PGM_OCCUPIED", "PGM_UNKNOWN", "UNKNOWN",
]
SUBPACKAGES = ("control", "mapping", "robot", "worlds")


def test_sim_is_sub_packages_by_kind() -> None:
    top = sorted(m.name for m in pkgutil.iter_modules(sim.__path__))
    assert top == sorted(["errors", "moved", "simulation", *SUBPACKAGES])
    for name in ("worlds.building", "worlds.layout", "worlds.cell_boxes", "worlds.furniture", "worlds.world",
                 "worlds.constants", "worlds.files", "worlds.mjcf", "worlds.registry", "mapping.accuracy",
                 "mapping.files", "mapping.images", "mapping.options", "mapping.grid", "mapping.mapper",
                 "robot.constants", "robot.model", "robot.lidar", "control.path_follower",
                 "control.waypoint_follower"):
        assert f"sim.{name}" in MODULES


@pytest.mark.parametrize("module_name", MODULES)
def test_every_name_in_all_imports(module_name: str) -> None:
    module = importlib.import_module(module_name)
    names = module.__all__
    assert len(names) == len(set(names)), f"{module_name}.__all__ lists a name twice"
    namespace: dict[str, object] = {}
    exec(f"from {module_name} import *", namespace)  # what `import *` users get
    for name in names:
        assert name in namespace, f"{module_name}.__all__ names {name!r}, which it does not define"


@pytest.mark.parametrize("module_name", MODULES)
def test_all_lists_every_public_class_and_function(module_name: str) -> None:
    module = importlib.import_module(module_name)
    defined = [name for name, obj in vars(module).items()
               if not name.startswith("_") and (inspect.isclass(obj) or inspect.isfunction(obj))
               and obj.__module__ == module_name]
    assert [name for name in defined if name not in module.__all__] == []


def test_worlds_still_exports_what_it_did() -> None:
    worlds = importlib.import_module("sim.worlds")
    assert set(WORLDS_ALL) <= set(worlds.__all__) and set(worlds.__all__) - set(WORLDS_ALL) == {
        "world_spec", "Doorway", "MoverOptions", "Movers", "add_movers", "DoorOptions", "Doors", "add_doors"}
    homes = {"World": "sim.worlds.world", "Room": "sim.worlds.world", "tour_violations": "sim.worlds.world",
             "unreachable_rooms": "sim.worlds.world", "load_map_server": "sim.worlds.files",
             "save_map_server": "sim.worlds.files", "generate_building": "sim.worlds.building",
             "generate_default": "sim.worlds.building", "world_mjcf": "sim.worlds.mjcf",
             "merge_cells": "sim.worlds.cell_boxes", "boxes_from_cells": "sim.worlds.cell_boxes",
             "rasterize_boxes": "sim.worlds.cell_boxes", "resolve_world": "sim.worlds.registry",
             "WorldError": "sim.errors", "WorldFileError": "sim.errors", "TOUR_CLEARANCE": "sim.worlds.constants",
             "DEFAULT_WORLD_YAML": "sim.worlds.constants", "Doorway": "sim.worlds.world",
             "Movers": "sim.worlds.movers", "add_movers": "sim.worlds.movers", "Doors": "sim.worlds.doors",
             "add_doors": "sim.worlds.doors"}
    for name, home in homes.items():
        assert getattr(worlds, name) is getattr(importlib.import_module(home), name), name


def test_mapping_still_exports_what_it_did() -> None:
    mapping = importlib.import_module("sim.mapping")
    assert sorted(mapping.__all__) == sorted(MAPPING_ALL + MAPPING_OTHER_PUBLIC)
    from sim.mapping import files as map_files

    assert mapping.load_map_server is map_files.load_map_server
    assert mapping.save_map_server is map_files.save_map_server
    assert mapping.MapFileError is map_files.MapFileError
    assert (mapping.PGM_FREE, mapping.PGM_OCCUPIED, mapping.PGM_UNKNOWN) == (254, 0, 205)


def test_the_error_tree() -> None:
    from sim.errors import MapFileError, MappingError, MovingObstacleError, WorldError, WorldFileError

    assert issubclass(MapFileError, MappingError) and issubclass(MappingError, ValueError)
    assert issubclass(MovingObstacleError, ValueError) and not issubclass(MovingObstacleError, WorldError)
    assert issubclass(WorldFileError, WorldError) and issubclass(WorldFileError, MapFileError)
    err = WorldFileError("must be > 0", source="map.yaml", field="resolution")
    assert str(err) == "map.yaml: resolution: must be > 0" and (err.source, err.field) == ("map.yaml", "resolution")


def _private_uses(path: Path) -> list[str]:
    """``from <sim module> import _name`` and ``<sim module>._name`` in one source file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    modules: set[str] = set()  # local names bound to sim modules
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("sim")):
            for alias in node.names:
                if alias.name.startswith("_"):
                    out.append(f"{path.name}:{node.lineno} imports {alias.name}")
                elif node.module in (None, "sim"):
                    modules.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            modules.update(a.asname for a in node.names if a.name.startswith("sim.") and a.asname)
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in modules
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            out.append(f"{path.name}:{node.lineno} uses {node.value.id}.{node.attr}")
    return out


def test_no_module_uses_another_modules_private_names() -> None:
    assert [use for path in sorted(SIM_DIR.rglob("*.py")) for use in _private_uses(path)] == []
