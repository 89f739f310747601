"""A run across hosts, on network namespaces this test makes (as root): TLS with mutual authentication and
access control on; the supervisor on the robot's host, an agent on a workstation running the planners, the
detectors and the explorer; a third host that tries to read, drive and stop the run; a killed agent; a run
through a Zenoh router between hosts that cannot reach each other, with docker/compose.yaml's own commands."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from services.recording.mcap_writer import segment_paths
from services.recording.recover import mcap_state
from services.recording.replay import iter_messages

from .intruder import FORGED_CLOCK_NS, MARKER_VX
from .netns import Host, Hosts, require_netns
from .test_faults import rrd_ok

pytestmark = pytest.mark.slow

PLANNERS_ON_WS = "explorer=ws,global_planner=ws,frontier_global=ws,frontier_local=ws"
PORT = 7447


def sapling(*args: str) -> list[str]:
    return [sys.executable, "-m", "services.cli", *args]


def make_keys(tmp_path: Path, hosts: str = "robot,ws") -> Path:
    keys = tmp_path / "keys"
    subprocess.run(sapling("keys", "init", str(keys), "--hosts", hosts), check=True, capture_output=True)
    return keys


def status(net: Hosts, host: Host, endpoint: str, keys: Path) -> dict | None:
    out = net.run(host, sapling("status", "--json", "--endpoint", endpoint, "--keys", str(keys)), timeout=60)
    return json.loads(out.stdout) if out.returncode == 0 else None


def wait_status(net: Hosts, host: Host, endpoint: str, keys: Path, ok, timeout: float = 180.0) -> dict:
    end = time.monotonic() + timeout
    s = None
    while time.monotonic() < end:  # each status is a new process's round trip: the poll needs no sleep
        s = status(net, host, endpoint, keys)
        if s and ok(s):
            return s
    raise AssertionError(f"the run never got there: {s}")


def all_ready(s: dict) -> bool:
    return all(x["state"] == "ready" for x in s["services"])


def agent(net: Hosts, ws: Host, endpoint: str, keys: Path, work: Path) -> subprocess.Popen:
    return net.popen(ws, sapling("agent", "--name", "ws", "--endpoint", endpoint, "--keys", str(keys),
                                 "--work", str(work)))


def unreachable(net: Hosts, host: Host, address: str) -> bool:
    """Whether ``host`` has no route to ``address`` (a TCP connect fails with ENETUNREACH)."""
    probe = ("import socket, sys\ntry:\n    socket.create_connection((sys.argv[1], 7447), 2)\n"
             "except OSError as exc:\n    print(exc.errno)\nelse:\n    print('connected')")
    out = net.run(host, [sys.executable, "-c", probe, address])
    return out.stdout.strip() == str(errno.ENETUNREACH)


def recorded(run: Path, topic_end: str) -> list:
    return [r.decoded() for r in iter_messages(run) if r.topic.endswith(topic_end)]


@pytest.fixture
def lan():
    require_netns()
    with Hosts() as net:
        yield net, *net.lan("robot", "ws", "eve")


def test_an_exploration_across_two_hosts_with_an_intruder_on_the_third(lan, tmp_path: Path) -> None:
    """Planners, detectors and the explorer on the workstation's agent; TLS and access control on: the
    exploration completes (coverage >= 0.95, no failed plan, no collision, the recording whole). From a third
    host meanwhile: a plain TCP peer and a peer with another CA's certificate get nothing; the run's viewer
    gets scans, but none of its cmd/base puts, forged clocks or stop/swap requests has any effect; the
    operator's `sapling status` works from there and shows each service's host."""
    net, robot, ws, eve = lan
    keys = make_keys(tmp_path)
    other = tmp_path / "other-keys"
    subprocess.run(sapling("keys", "init", str(other)), check=True, capture_output=True)
    endpoint = f"tls/{robot.address}:{PORT}"
    run, out = tmp_path / "run", tmp_path / "explore.json"
    ag = agent(net, ws, endpoint, keys, tmp_path / "ws-work")
    proc = net.popen(robot, sapling("explore", "--record", str(run), "--json", str(out), "--endpoint", endpoint,
                                    "--keys", str(keys), "--place", PLANNERS_ON_WS, "--max-wall-time", "900"))
    try:
        s = wait_status(net, eve, endpoint, keys, all_ready)  # the operator, from the third host
        hosts = {x["name"]: x["host"] for x in s["services"]}
        assert hosts["explorer"] == hosts["global_planner"] == "ws" and hosts["sim"] == "main", hosts
        intruders = [net.popen(eve, [sys.executable, "-m", "tests.services.intruder", mode, endpoint, "20", *extra],
                               cwd=Path(__file__).resolve().parents[2])
                     for mode, extra in (("plain", ()), ("other-ca", (str(other),)), ("viewer", (str(keys),)))]
        found = {}
        for p in intruders:
            text, _ = p.communicate(timeout=120)
            assert p.returncode == 0, text
            doc = json.loads(text.strip().splitlines()[-1])
            found[doc["mode"]] = doc
        stdout, _ = proc.communicate(timeout=900)
    finally:
        for p in (proc, ag):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
    assert proc.returncode == 0, stdout[-4000:]
    assert found["plain"]["samples"] == 0 and found["other-ca"]["samples"] == 0, found
    viewer = found["viewer"]
    assert viewer["scans"] > 20, viewer  # 20 s of a 10 Hz scan, less its start
    assert viewer["puts"] > 100 and viewer["queries"] >= 10 and viewer["answered"] == 0, viewer
    doc = json.loads(out.read_text())
    assert doc["final_coverage"] >= 0.95 and doc["plan_failures"] == 0 and doc["collisions"] == 0, doc
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["done_reason"] == "scenario explorer finished", metrics["done_reason"]
    assert all(x["restarts"] == 0 for x in metrics["services"].values()), metrics["services"]
    assert metrics["foreign_tokens"] == 0  # the intruder's fake planner token never reached the supervisor
    assert metrics["services"]["global_planner"]["impl"] == "rrt_star"  # no swap got through
    # the robot heard only its own: no command at the intruder's speed, no forged clock
    commands = recorded(run, "cmd/base")
    assert commands and not any(abs(c.vx - MARKER_VX) < 1e-9 for c in commands)
    assert not any(c.stamp_ns == FORGED_CLOCK_NS for c in recorded(run, "sim/clock"))
    # the recording is whole, and the workstation's figures and logs came home
    assert segment_paths(run) and all(mcap_state(p) == "complete" for p in segment_paths(run))
    assert rrd_ok(run / "run.rrd")
    assert (run / "logs" / "explorer.log").stat().st_size > 0 and (run / "metrics" / "explore.json").exists()


def test_a_killed_agent_loses_its_services_and_a_new_one_brings_them_back(lan, tmp_path: Path) -> None:
    """SIGKILL the workstation's agent mid-run: the supervisor reports the services lost with it; a new agent
    on that host gets them back and the exploration completes."""
    net, robot, ws, _eve = lan
    keys = make_keys(tmp_path)
    endpoint = f"tls/{robot.address}:{PORT}"
    run, out = tmp_path / "run", tmp_path / "explore.json"
    work = tmp_path / "ws-work"
    first = agent(net, ws, endpoint, keys, work)
    proc = net.popen(robot, sapling("explore", "--record", str(run), "--json", str(out), "--endpoint", endpoint,
                                    "--keys", str(keys), "--place", PLANNERS_ON_WS, "--max-wall-time", "900"))
    try:
        wait_status(net, robot, endpoint, keys, all_ready)
        os.kill(first.pid, signal.SIGKILL)  # `ip netns exec` execs: its pid is the agent's
        first.wait(10)
        lost = wait_status(net, robot, endpoint, keys, lambda s: all(
            x["state"] != "ready" for x in s["services"] if x["host"] == "ws"), timeout=60)
        reasons = [x["last_reason"] for x in lost["services"] if x["host"] == "ws"]
        assert all("agent on host ws" in r for r in reasons), reasons
        second = agent(net, ws, endpoint, keys, work)
        back = wait_status(net, robot, endpoint, keys, all_ready, timeout=120)
        assert all(x["restarts"] >= 1 for x in back["services"] if x["host"] == "ws"), back
        stdout, _ = proc.communicate(timeout=900)
    finally:
        for p in net.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
    assert proc.returncode == 0, stdout[-4000:]
    assert "lost the agent on host ws" in stdout and "the agent on host ws is back" in stdout
    doc = json.loads(out.read_text())
    assert doc["final_coverage"] >= 0.95 and doc["collisions"] == 0, doc
    assert second.poll() is None or second.returncode == 0


COMPOSE = Path(__file__).resolve().parents[2] / "docker" / "compose.yaml"


def compose_commands(keys: Path, data: Path) -> dict[str, list[str]]:
    """docker/compose.yaml's command per service, with its volumes (/keys, /data) replaced by these folders."""
    doc = yaml.safe_load(COMPOSE.read_text())
    out = {}
    for name, svc in doc["services"].items():
        argv = [str(a) for a in svc["command"]]
        assert argv[0] == "sapling", (name, argv)
        argv = [a.replace("/keys", str(keys)).replace("/data", str(data)) for a in argv[1:]]
        out[name] = sapling(*argv)
    return out


def test_the_compose_file_s_commands_run_across_hosts_that_only_reach_a_router(tmp_path: Path) -> None:
    """robot -- router -- ws, no forwarding, the router's name resolved through each namespace's /etc/hosts:
    docker/compose.yaml's three commands (router, workstation agent, robot's `sapling explore`), read from the
    file, run the main job through `sapling router` with TLS and access control (the robot's processes peers
    linked to the router, the workstation's its clients: a router relays between those, not between peers);
    the exploration completes and the workstation's figures and logs come home."""
    require_netns()
    keys, data = make_keys(tmp_path), tmp_path / "data"
    data.mkdir()
    cmd = compose_commands(keys, data)
    assert set(cmd) == {"router", "ws", "robot"}, cmd
    with Hosts() as net:
        robot, ws, rt = net.host("robot"), net.host("ws"), net.host("rt")
        _robot_addr, rt_robot_side = net.join(robot, rt, 1)
        ws_addr, rt_ws_side = net.join(ws, rt, 2)
        net.names(robot, {"router": rt_robot_side})
        net.names(ws, {"router": rt_ws_side})
        assert unreachable(net, robot, ws_addr)  # no route: only the router
        router = net.popen(rt, cmd["router"])
        ag = net.popen(ws, cmd["ws"])
        proc = net.popen(robot, [*cmd["robot"], "--max-wall-time", "900"])
        try:
            stdout, _ = proc.communicate(timeout=1000)
        finally:
            for p in (router, ag):
                p.send_signal(signal.SIGINT)
    assert proc.returncode == 0, stdout[-4000:]
    doc = json.loads((data / "explore.json").read_text())
    assert doc["final_coverage"] >= 0.95 and doc["plan_failures"] == 0 and doc["collisions"] == 0, doc
    run = data / "run"
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["done_reason"] == "scenario explorer finished", metrics["done_reason"]
    assert metrics["services"]["explorer"]["host"] == "ws" and metrics["services"]["sim"]["host"] == "main"
    assert (run / "logs" / "explorer.log").stat().st_size > 0 and (run / "metrics" / "explore.json").exists()
    assert segment_paths(run) and all(mcap_state(p) == "complete" for p in segment_paths(run))
