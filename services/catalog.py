"""``sapling worlds`` and ``sapling scenes``: what ships with Sapling, one line each.

The lines come from the registries themselves (:data:`sim.worlds.registry.WORLDS`, the shipped scene files of
:mod:`rrtcore.scene` and :mod:`rrtcore.arm.scene`), so they cannot drift from what ``--world`` and ``--scene``
accept. A scene's line is the first clause of its ``description`` (an arm scene has none: its line counts its
obstacles and says where the tool goes).
"""

from __future__ import annotations

import argparse

__all__ = ["add_scenes_arguments", "add_worlds_arguments", "first_clause", "run_scenes", "run_worlds"]

_LINE_CHARS = 90  # a description longer than this is cut at a word, with "..."


def first_clause(text: str, limit: int = _LINE_CHARS) -> str:
    """The first clause of ``text`` (up to its first ': ', '; ' or '. ' outside parentheses), at most ``limit``
    characters (cut at a word, with "...")."""
    text = text.strip()
    depth, end = 0, len(text)
    for i, ch in enumerate(text):
        depth += (ch == "(") - (ch == ")")
        if depth == 0 and ch in ".:;" and text[i + 1:i + 2] == " ":
            end = i
            break
    clause = text[:end]
    if len(clause) <= limit:
        return clause
    return clause[: limit - 3].rsplit(" ", 1)[0].rstrip(",;") + "..."


def add_worlds_arguments(p: argparse.ArgumentParser) -> None:
    """``sapling worlds`` has no options."""
    del p


def run_worlds(args: argparse.Namespace) -> int:
    """Print each registered world: its name and what it is."""
    from sim.worlds.registry import WORLDS

    del args
    width = max(map(len, WORLDS))
    for name, entry in WORLDS.items():
        print(f"{name:<{width}}  {first_clause(entry.description, 110)}")
    print("(or --world PATH.yaml: any ROS map_server map; 'sapling up --scenario tour' makes a tour for it)")
    return 0


def add_scenes_arguments(p: argparse.ArgumentParser) -> None:
    """``sapling scenes`` has no options."""
    del p


def run_scenes(args: argparse.Namespace) -> int:
    """Print the shipped planning scenes (``sapling bench --scene``) and arm scenes (``sapling arm-plan --scene``)."""
    from rrtcore.arm.scene import resolve_arm_scene, shipped_arm_scenes
    from rrtcore.scene import resolve_scene, shipped_scenes

    del args
    names = [*shipped_scenes(), *shipped_arm_scenes()]
    width = max(map(len, names))
    print("for sapling bench --scene NAME:")
    for name in shipped_scenes():
        scene = resolve_scene(name)
        print(f"  {name:<{width}}  {scene.dim}D: {first_clause(scene.description)}")
    print("for sapling arm-plan --scene NAME:")
    for name in shipped_arm_scenes():
        arm = resolve_arm_scene(name)
        kinds = ", ".join(sorted({ob.kind for ob in arm.obstacles})) or "none"
        start = "a joint configuration" if arm.start_position is None else _xyz(arm.start_position)
        print(f"  {name:<{width}}  {len(arm.obstacles)} obstacle(s) ({kinds}); tool from {start} to "
              f"{_xyz(arm.goal_position)}")
    print("(or --scene PATH.json: a scene file of your own, see the file formats in README.md)")
    return 0


def _xyz(p: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ") m"
