"""Every user mistake on the run commands gets one clear line and exit code 2, never a traceback, and nothing
starts. Table-driven: each case is a command line and the words its error must contain. ``DATA/`` stands for
``tests/services/data/``, the bad scene files the cases read."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from services.bus import free_tcp_endpoint
from services.cli import main

DATA = Path(__file__).parent / "data"
_NO_ENDPOINT = {"bench", "arm-plan"}  # commands that start no bus

CASES = [
    (["status", "--endpoint", "garbage"], "--endpoint must be tcp/HOST:PORT"),
    (["status", "--endpoint", "tcp/127.0.0.1:99999"], "with a port 1-65535"),
    (["stop", "--endpoint", ":1"], "--endpoint must be tcp/HOST:PORT"),
    (["swap", "global_planner", "rrt_connect", "--endpoint", "tcp/:7447"], "--endpoint must be tcp/HOST:PORT"),
    (["up", "--endpoint", "udp/127.0.0.1:7447"], "--endpoint must be tcp/HOST:PORT"),
    (["explore", "--endpoint", "garbage"], "--endpoint must be tcp/HOST:PORT"),
    (["up", "--speed", "nan"], "--speed must be a positive number or 'max', got 'nan'"),
    (["up", "--speed", "inf"], "--speed must be a positive number or 'max', got 'inf'"),
    (["up", "--speed", "-1"], "--speed must be a positive number or 'max', got '-1'"),
    (["explore", "--start", "0.1,0.1,0"], "(0.1, 0.1) is off the map of default or within 0.45 m of an obstacle"),
    (["explore", "--start", "nan,nan,nan"], "--start must be X,Y,YAW (three finite numbers), got 'nan,nan,nan'"),
    (["explore", "--start=-50,-50,0"], "(-50, -50) is off the map of default"),
    (["up", "--start", "1,2"], "--start must be X,Y,YAW"),
    (["up", "--seed", "-1"], "--seed must be >= 0, got -1"),
    (["up", "--zenoh-config", "/nonexistent/zenoh.json5"], "--zenoh-config /nonexistent/zenoh.json5: no such file"),
    (["explore", "--endpoint", "tcp/10.1.2.3:7447"], "is not on loopback: a run across hosts needs the run's keys"),
    (["agent", "--name", "ws", "--endpoint", "tcp/10.1.2.3:7447"], "is not on loopback"),
    (["up", "--max-sim-time", "nan"], "--max-sim-time must be a positive number of seconds, got nan"),
    (["explore", "--max-wall-time", "0"], "--max-wall-time must be a positive number of seconds, got 0"),
    (["explore", "--until-coverage", "1.5"], "--until-coverage must be in (0, 1], got 1.5"),
    (["up", "--world", "nowhere"], "--world nowhere"),
    (["up", "--view", "--serve-web"], "--view and --serve-web are two ways to watch: choose one"),
    (["up", "--serve-web", "70000"], "--serve-web 70000: a port is 1-65535"),
    (["up", "--record", "/proc/sapling-cannot-write-here"], "is not writable"),
    (["bench", "--planner", "rrt", "--scene", "DATA/scene_bounds_1e300.json"],
     "scene_bounds_1e300.json: bounds[0][1]: must be a finite number in [-1e+06, 1e+06] [m], got 1e+300"),
    (["bench", "--planner", "rrt", "--scene", "seed_2d", "--plot", "/sapling-no-such-folder/x.png"],
     "--plot /sapling-no-such-folder/x.png: the folder /sapling-no-such-folder does not exist"),
    (["bench", "--planner", "rrt", "--scene", "seed_2d", "--plot", "x.jpgg"],
     "--plot x.jpgg: the extension must be one of"),
    (["bench", "--planner", "rrt", "--scene", "seed_2d", "--json", "DATA"], "is a folder; give a file name"),
    (["bench", "--planner", "rrt", "--scene", "seed_2d", "--seed", "-1"], "--seed must be an integer >= 0, got -1"),
    (["arm-plan", "--scene", "DATA/arm_cylinder_1e308.json", "--plot", "x.png"],
     "obstacles[0].height: must be a finite number in (0, 1e+06] [m]; got 1e+308"),
    (["arm-plan", "--scene", "DATA/arm_cylinder_1e20.json", "--plot", "x.png"],
     "obstacles[0].height: must be a finite number in (0, 1e+06] [m]; got 1e+20"),
    (["up", "--world", "DATA/map_origin_1e300.yaml"],
     "map_origin_1e300.yaml: origin: must be [x, y, yaw] (finite numbers of magnitude <= 1e+06), got [1e+300"),
    (["arm-plan", "--plot", "x.jpgg"], "--plot x.jpgg: the extension must be one of"),
    (["arm-plan", "--seed", "-1"], "--seed must be an integer >= 0, got -1"),
]


@pytest.mark.parametrize(("argv", "words"), CASES, ids=[" ".join(a) for a, _ in CASES])
def test_a_mistake_is_one_line_and_exit_2(argv: list[str], words: str, capsys: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """In this process (the console script adds nothing but its exit): an exception would fail the test."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    argv = [a.replace("DATA", str(DATA)) for a in argv]
    if "--endpoint" not in " ".join(argv) and argv[0] not in _NO_ENDPOINT:
        argv = [*argv, "--endpoint", free_tcp_endpoint()]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors (a missing value): also exit 2 with one usage line
        code = exc.code
    out = capsys.readouterr()
    assert code == 2, (out.out, out.err)
    assert words in out.err, out.err
    assert "Traceback" not in out.err + out.out
    assert "starting" not in out.out  # refused before any service started
    assert len(out.err.strip().splitlines()) <= 2, out.err  # one line (a warning may come before it)


def test_view_without_a_display_says_what_to_do_instead(monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["up", "--view", "--endpoint", free_tcp_endpoint()]) == 2
    err = capsys.readouterr().err
    assert "--view needs a display" in err and "--serve-web" in err


def test_the_console_script_prints_no_traceback_for_a_mistake() -> None:
    out = subprocess.run([sys.executable, "-m", "services.cli", "status", "--endpoint", "garbage"],
                         capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 2 and "Traceback" not in out.stderr and "--endpoint must be" in out.stderr
