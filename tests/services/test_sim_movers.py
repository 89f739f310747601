"""The sim service with people and doors (``--movers 2 --doors``), a real sim process on loopback: it publishes the
people (walking) on sim/movers and the closed doors on sim/doors, and its metrics count contacts by kind."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from services.bus import BusConfig, Node, free_tcp_endpoint
from services.bus import messages as m
from services.supervisor.launch import load_launch, shipped_launch
from sim.worlds import resolve_world
from sim.worlds.movers import MOVER_RADIUS


@pytest.mark.slow
def test_the_sim_publishes_people_and_doors(wait_for, tmp_path) -> None:
    ep = free_tcp_endpoint()
    robot = "movers" + ep.rsplit(":", 1)[1]
    sim = subprocess.Popen([sys.executable, "-m", "services.sim_service", "--world", "default", "--speed", "max",
                            "--no-wait", "--movers", "2", "--doors", "--seed", "4", "--scan-hz", "2",
                            "--max-sim-time", "40", "--run-dir", str(tmp_path), "--robot", robot, "--listen", ep],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    movers: list[m.Points] = []
    doors: list[m.TreeEdges] = []
    try:
        cfg = BusConfig(robot=robot, listen=("tcp/127.0.0.1:0",), connect=(ep,))
        with Node("watcher", cfg, handle_signals=False) as watcher:
            watcher.subscribe("movers", m.Points, movers.append)
            watcher.subscribe("doors", m.TreeEdges, doors.append)
            assert wait_for(lambda: len(movers) >= 20 and doors, timeout=90), (len(movers), len(doors))
            # a door closes after open_s (30-90 s of sim time; with seed 4 door 7 at 31.6 s), published as it does
            assert wait_for(lambda: any(d.segments.shape[0] for d in doors), timeout=120), len(doors)
            closed_at = next(d.stamp_ns for d in doors if d.segments.shape[0]) / 1e9
    finally:
        sim.terminate()
        out, _ = sim.communicate(timeout=30)
    assert sim.returncode == 0, out[-2000:]
    for msg in movers:
        assert msg.points.shape[0] == 2 and np.allclose(msg.values, MOVER_RADIUS)  # (n, 3) on the wire, z = 0
    first, last = movers[0].points[:, :2], movers[-1].points[:, :2]
    assert np.linalg.norm(last - first, axis=1).max() > 1.0, "the people did not walk"
    assert movers[-1].stamp_ns > movers[0].stamp_ns
    world = resolve_world("default")
    jambs = {tuple(np.round(d, 3)) for d in world.doors}
    for msg in doors:
        assert msg.segments.shape[1:] == (2, 2)
        for seg in msg.segments:
            assert tuple(np.round(seg.ravel(), 3)) in jambs  # every closed door is one of the world's doorways
    assert 30.0 <= closed_at <= 90.5, closed_at  # the first closing comes after open_s (30-90 s)
    assert "people walking; doors" in out
    metrics = json.loads((tmp_path / "metrics" / "sim.json").read_text())
    assert metrics["mover_collisions"] == metrics["door_collisions"] == 0  # the robot stood still, out of the way
    assert metrics["collisions"] == 0


def test_a_world_without_room_for_the_people_is_a_clear_error() -> None:
    out = subprocess.run([sys.executable, "-m", "services.sim_service", "--world", "default", "--movers", "500",
                          "--doors", "0", "--no-wait"], check=False, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "--movers/--doors: Movers: world 'default' has room for only" in out.stderr, out.stderr[-2000:]
    assert "Traceback" not in out.stderr


@pytest.mark.parametrize("name", ["explore", "main", "tour"])
def test_shipped_launch_files_pass_movers_and_doors_to_the_sim(name: str) -> None:
    """`sapling explore/up/tour --movers N --doors` reach the sim's command line ({movers}, {doors} = 1 or 0)."""
    sim = next(s for s in load_launch(shipped_launch(name)).services if s.name == "sim")
    values = {k: "x" for k in ("world", "start", "speed", "max_sim_time", "seed", "robot", "run_dir", "arm_task",
                               "robots", "starts", "impl", "python")}
    values.update(movers="3", doors="1")
    argv = sim.argv(values)
    assert argv[argv.index("--movers") + 1] == "3" and argv[argv.index("--doors") + 1] == "1"
