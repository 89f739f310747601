"""The registry of named worlds (:data:`WORLDS`, :func:`resolve_world`): a name, a ROS map_server YAML path or
a :class:`~sim.worlds.world.World`.

``python -m sim.worlds`` describes the registered worlds (``--write-default`` regenerates the shipped default
world).
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

from ..errors import WorldError
from .building import generate_building, generate_default
from .constants import (
    DEFAULT_WORLD_YAML,
)
from .files import load_map_server, save_map_server
from .world import World

__all__ = ["WORLDS", "WorldEntry", "main", "resolve_world"]


class WorldEntry(NamedTuple):
    """A registered world: what it is, and how to build it (a call without arguments)."""

    description: str
    build: Callable[[], World]


WORLDS: dict[str, WorldEntry] = {
    "default": WorldEntry("16 x 12 m house shipped as map_server files (sim/worlds/default.yaml + .pgm; "
                          "generate_building(7, 'house', (16, 12)), all boxes 1 m tall)",
                          lambda: load_map_server(DEFAULT_WORLD_YAML)),
    "house": WorldEntry("the default house straight from the generator, with furniture at its own heights",
                        lambda: generate_default("house")),
    "house_small": WorldEntry("10 x 8 m house", lambda: generate_building(3, "house", (10.0, 8.0),
                                                                          name="house_small")),
    "house_large": WorldEntry("24 x 18 m house", lambda: generate_building(5, "house", (24.0, 18.0),
                                                                           name="house_large")),
    "office": WorldEntry("24 x 14 m office: corridor with offices on both sides",
                         lambda: generate_building(11, "office", (24.0, 14.0), name="office")),
    # held out: no assigner was tuned on these three (docs/benchmarks.md, "Assigners on held-out worlds")
    "hall": WorldEntry("25 x 20 m open hall: rows of pillars, tables, crates, shelves and benches scattered "
                       "between them, a tour sweeping it lane by lane",
                       lambda: generate_building(1, "hall", (25.0, 20.0), name="hall")),
    "corridors": WorldEntry("30 x 20 m long corridors, two 26 m ones with 32 small rooms (2.6-3.6 m wide) beside them, "
                            "joined by cross corridors at both ends",
                            lambda: generate_building(1, "corridors", (30.0, 20.0), name="corridors")),
    "campus": WorldEntry("40 x 30 m campus: a main corridor; south of it a pillared hall and a wing of house "
                         "rooms, north of it a corridor with offices on both sides (the fleet's large world)",
                         lambda: generate_building(1, "campus", (40.0, 30.0), name="campus")),
}
"""Named worlds; :func:`resolve_world` builds (and caches) them."""


@functools.cache
def _registered(name: str) -> World:
    return WORLDS[name].build()


def resolve_world(name_or_path: str | Path | World) -> World:
    """A world by registry name (``WORLDS``), by map_server YAML path, or a :class:`World` as is.

    Registered worlds are built once and cached (worlds are immutable).

    Raises:
        WorldError: an unknown name (the message lists the registered names), or a file that cannot be
            loaded (:class:`WorldFileError`).
    """
    if isinstance(name_or_path, World):
        return name_or_path
    if isinstance(name_or_path, str) and name_or_path in WORLDS:
        return _registered(name_or_path)
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or text.endswith((".yaml", ".yml")) or "/" in text:
        return load_map_server(text)
    raise WorldError(f"unknown world {text!r}; choose one of: {', '.join(WORLDS)}; or give the path of a ROS "
                     f"map_server .yaml file")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sim.worlds``: describe the registered worlds; ``--write-default`` regenerates the default."""
    parser = argparse.ArgumentParser(prog="python -m sim.worlds", description="Describe the registered worlds.")
    parser.add_argument("--write-default", action="store_true",
                        help=f"regenerate {DEFAULT_WORLD_YAML} (+ .pgm) with generate_default()")
    args = parser.parse_args(argv)
    if args.write_default:
        paths = save_map_server(generate_default("default"), DEFAULT_WORLD_YAML.with_suffix(""))
        print("wrote", *paths)
    for name, entry in WORLDS.items():
        print(f"{name:12s} {resolve_world(name).describe()}\n{'':12s} {entry.description}")
    return 0

