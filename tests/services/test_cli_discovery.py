"""What a new user finds without reading code: every command's help says what it does with one example that
parses, ``sapling --version`` names the package's version, and ``sapling worlds`` / ``sapling scenes`` list what
``--world`` / ``--scene`` accept, one line each."""

from __future__ import annotations

import shlex
import tomllib
from pathlib import Path

import pytest

from rrtcore.arm.scene import shipped_arm_scenes
from rrtcore.scene import shipped_scenes
from services.catalog import first_clause
from services.cli import COMMANDS, build_parser, main, version
from sim.worlds.registry import WORLDS


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_has_a_description_and_an_example_that_parses(name: str,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    cmd = COMMANDS[name]
    argv = shlex.split(cmd.example)
    assert argv[:2] == ["sapling", name], cmd.example
    args = build_parser(name).parse_args(argv[1:])  # a wrong option would exit 2 here
    assert args.command == name
    with pytest.raises(SystemExit):
        main([name, "--help"])
    out = capsys.readouterr().out
    assert cmd.description.split()[0] in out and f"example:\n  {cmd.example}" in out


def test_the_top_level_help_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert all(name in out for name in COMMANDS)


def test_version_comes_from_the_package(capsys: pytest.CaptureFixture[str]) -> None:
    pyproject = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text(encoding="utf-8"))
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out == f"sapling {version()}"
    assert version().split()[0] == pyproject["project"]["version"]


def test_worlds_lists_every_registered_world_one_line_each(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["worlds"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for name in WORLDS:
        (line,) = [ln for ln in lines if ln.split()[0] == name]
        assert first_clause(WORLDS[name].description, 110) in line


def test_scenes_lists_every_shipped_scene_one_line_each(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for name in [*shipped_scenes(), *shipped_arm_scenes()]:
        (line,) = [ln for ln in lines if ln.split()[0] == name]
        assert len(line.split(maxsplit=1)[1]) > 10, line


def test_first_clause_keeps_parentheses_whole_and_cuts_long_text_at_a_word() -> None:
    assert first_clause("A house (see a.yaml; 1 m walls): more") == "A house (see a.yaml; 1 m walls)"
    assert first_clause("The 50 x 30 scene. Then 2.5 more") == "The 50 x 30 scene"
    cut = first_clause("word " * 40, limit=30)
    assert cut.endswith("...") and len(cut) <= 30
