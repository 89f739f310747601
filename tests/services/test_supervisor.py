"""The supervisor with real child processes on loopback: start, ready, restart, status, stop, no orphans."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from services.bus import BusConfig, free_tcp_endpoint
from services.supervisor import LaunchError, load_launch, shipped_launch
from services.supervisor.commands import _check_min_gain

from .conftest import _wait_for

WORKER = Path(__file__).with_name("worker_script.py")


def write_launch(tmp_path: Path, services: list[dict]) -> Path:
    lines = ['[run]\nname = "test"\n']
    for s in services:
        lines.append("[[service]]")
        for k, v in s.items():
            lines.append(f"{k} = {json.dumps(v)}")
        lines.append("")
    path = tmp_path / "launch.toml"
    path.write_text("\n".join(lines))
    return path


def worker(name: str, *extra: str, **fields) -> dict:
    return {"name": name, "command": [sys.executable, str(WORKER), name, *extra], "ready_timeout_s": 20,
            "grace_s": 2, **fields}


def sapling(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "services.cli", *args], capture_output=True, text=True,
                          timeout=timeout, check=False)


def start_up(launch: Path, run_dir: Path, endpoint: str, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "services.cli", "up", "--launch", str(launch), "--record",
                             str(run_dir), "--endpoint", endpoint, *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def wait_status(endpoint: str, predicate, timeout: float = 30.0) -> dict:
    end = time.monotonic() + timeout
    status: dict = {}
    while time.monotonic() < end:
        out = sapling("status", "--json", "--endpoint", endpoint, timeout=20)
        if out.returncode == 0:
            status = json.loads(out.stdout)
            if predicate(status):
                return status
        time.sleep(0.3)
    raise AssertionError(f"status never matched; last: {status}")


def by_name(status: dict) -> dict[str, dict]:
    return {s["name"]: s for s in status["services"]}


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.slow
def test_scenario_end_stops_everything_and_exits_zero(tmp_path: Path) -> None:
    launch = write_launch(tmp_path, [worker("helper"), worker("scenario", "--exit-after", "2", role="scenario")])
    run_dir = tmp_path / "run"
    proc = start_up(launch, run_dir, free_tcp_endpoint())
    out, _ = proc.communicate(timeout=90)
    assert proc.returncode == 0, out
    assert "scenario scenario finished" in out
    status = json.loads((run_dir / "status.json").read_text())
    states = by_name(status)
    assert states["helper"]["state"] == "stopped" and states["scenario"]["state"] == "exited"
    assert (run_dir / "logs" / "helper.log").exists() and (run_dir / "logs" / "scenario.log").exists()
    assert not pid_alive(states["helper"]["pid"])
    metrics = json.loads((run_dir / "metrics.json").read_text())  # one wall time in every file of the run
    assert metrics["wall_time_s"] == status["wall_time_s"] == status["uptime_s"] > 2.0
    assert all("wall_time_s" not in piece for piece in metrics["by_service"].values())


@pytest.mark.slow
def test_a_service_that_ignores_sigterm_is_killed_and_the_run_says_so(tmp_path: Path) -> None:
    launch = write_launch(tmp_path, [worker("stubborn", "--ignore-sigterm", grace_s=1),
                                     worker("scenario", "--exit-after", "2", role="scenario")])
    proc = start_up(launch, tmp_path / "run", free_tcp_endpoint())
    out, _ = proc.communicate(timeout=90)
    assert proc.returncode == 0, out
    assert "stubborn did not stop within 1 s of SIGTERM and was killed" in out
    assert "scenario did not stop" not in out


@pytest.mark.slow
def test_killed_service_is_restarted_and_run_completes(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    launch = write_launch(tmp_path, [worker("victim"), worker("scenario", "--exit-after", "8", role="scenario")])
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        status = wait_status(endpoint, lambda s: all(x["state"] == "ready" for x in s["services"]))
        first_pid = by_name(status)["victim"]["pid"]
        os.kill(first_pid, signal.SIGKILL)
        status = wait_status(endpoint, lambda s: by_name(s)["victim"]["restarts"] == 1
                             and by_name(s)["victim"]["state"] == "ready")
        assert by_name(status)["victim"]["pid"] != first_pid
        out, _ = proc.communicate(timeout=60)
        assert proc.returncode == 0, out
        assert "victim exited with code -9; restarting" in out
    finally:
        proc.kill()


@pytest.mark.slow
def test_lost_liveliness_gets_the_process_killed_and_restarted(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    launch = write_launch(tmp_path, [worker("zombie", "--drop-token-after", "1"),
                                     worker("scenario", "--exit-after", "12", role="scenario")])
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        wait_status(endpoint, lambda s: by_name(s)["zombie"]["restarts"] >= 1, timeout=40)
        sapling("stop", "--endpoint", endpoint)
        out, _ = proc.communicate(timeout=60)
        assert "lost its liveliness token" in out
    finally:
        proc.kill()


@pytest.mark.slow
def test_status_and_stop(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    launch = write_launch(tmp_path, [worker("a"), worker("b")])
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        status = wait_status(endpoint, lambda s: all(x["state"] == "ready" for x in s["services"]))
        for s in status["services"]:
            assert {"name", "pid", "state", "restarts", "uptime_s", "impl"} <= set(s)
            assert s["impl"] == "" and pid_alive(s["pid"])
        table = sapling("status", "--endpoint", endpoint)
        assert table.returncode == 0 and "a" in table.stdout and "ready" in table.stdout
        pids = [s["pid"] for s in status["services"]]
        assert sapling("stop", "--endpoint", endpoint).returncode == 0
        out, _ = proc.communicate(timeout=60)
        assert "stopped by request" in out
        assert proc.returncode == 0
        assert not any(pid_alive(p) for p in pids)
    finally:
        proc.kill()


@pytest.mark.slow
def test_crash_loop_backs_off(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    launch = write_launch(tmp_path, [worker("ok"), worker("flaky", "--exit-after", "0.2", "--code", "4",
                                                         wait_ready=False)])
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        status = wait_status(endpoint, lambda s: by_name(s)["flaky"]["restarts"] >= 3, timeout=40)
        assert by_name(status)["ok"]["restarts"] == 0
        sapling("stop", "--endpoint", endpoint)
        out, _ = proc.communicate(timeout=60)
        assert "restarting in 0.5 s" in out and "restarting in 1.0 s" in out and "restarting in 2.0 s" in out
    finally:
        proc.kill()


@pytest.mark.slow
def test_service_that_never_gets_ready_fails_the_run_clearly(tmp_path: Path) -> None:
    launch = write_launch(tmp_path, [worker("broken", "--crash-at-start")])
    proc = start_up(launch, tmp_path / "run", free_tcp_endpoint())
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert "broken did not start: exited with code 3 before it was ready" in out
    assert "crashing on purpose" in out  # the log tail is shown


@pytest.mark.slow
def test_cli_errors(tmp_path: Path) -> None:
    out = sapling("status", "--endpoint", free_tcp_endpoint())
    assert out.returncode == 2 and "no run is listening on" in out.stderr
    out = sapling("up", "--launch", "nope")
    assert out.returncode == 2 and "no shipped launch file 'nope'" in out.stderr
    out = sapling("up", "--launch", str(write_launch(tmp_path, [worker("a")])), "--speed", "fast")
    assert out.returncode == 2 and "--speed must be a positive number or 'max', got 'fast'" in out.stderr
    out = sapling("explore", "--pace-lead", "0.5", "--endpoint", free_tcp_endpoint())
    assert out.returncode == 2 and "--pace-lead must be >= 1 s (one decision cycle of the explorer), got 0.5" in \
        out.stderr
    out = sapling("up", "--min-gain", "-1", "--endpoint", free_tcp_endpoint())
    assert out.returncode == 2 and "--min-gain must be a number >= 0 (m^2 of unknown area), got -1" in out.stderr
    out = sapling("explore", "--assigner", "nearest", "--min-gain", "4", "--endpoint", free_tcp_endpoint())
    assert out.returncode == 2 and "--min-gain 4 can never be met: it is at least the 3.14 m^2 that nearest's gain " \
        "can count (visible gain within 1 m)" in out.stderr


@pytest.mark.parametrize("command", ["up", "explore", "status", "stop", "swap"])
def test_every_run_command_explains_itself(command: str) -> None:
    out = sapling(command, "--help")
    assert out.returncode == 0 and "usage: sapling" in out.stdout and "--endpoint" in out.stdout, out.stderr


def test_min_gain_near_what_the_assigner_can_count_is_warned(capsys: pytest.CaptureFixture[str]) -> None:
    assert _check_min_gain(2.0, "nearest") == "2"  # 64% of pi m^2: nearest ended runs at 15-21% with it
    assert "warning: --min-gain 2 is 64% of the 3.14 m^2 that nearest's gain can count" in capsys.readouterr().err
    assert _check_min_gain(2.0, "revenue") == "2"  # revenue counts within 3 m: 7% of 28.27 m^2
    assert _check_min_gain(1.5, "nearest") == "1.5"  # 48%: 0.945-0.978 coverage in the bench
    assert "warning: --min-gain 1.5 is 48% of the 3.14 m^2" in capsys.readouterr().err
    assert _check_min_gain(1.0, "nearest") == "1"  # 32%: 0.974-0.981
    assert _check_min_gain(0.5, "nearest") == "0.5"
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("name", ["explore", "main"])
def test_shipped_launch_files_pass_min_gain_to_the_explorer(name: str) -> None:
    """`sapling explore/up --min-gain` reaches the explorer's command line, and the explorer accepts it."""
    launch = load_launch(shipped_launch(name))
    explorer = next(s for s in launch.services if s.name == "explorer")
    values = {k: "x" for k in ("world", "start", "speed", "seed", "robot", "run_dir", "assigner", "planner",
                               "arm_task", "scenario", "impl", "python", "robots", "coordination", "starts")}
    values.update(max_sim_time="60", until_coverage="1", pace_lead="1", min_gain="2.5")
    argv = explorer.argv(values)
    assert argv[argv.index("--min-gain") + 1] == "2.5"


def test_a_fleet_launch_file_runs_each_per_robot_service_once_per_robot() -> None:
    launch = load_launch(shipped_launch("explore"))
    assert launch.for_fleet(["robot0"]) is launch  # a robot alone: the launch file as it is
    fleet = launch.for_fleet(["robot0", "robot1"], ["1,2,0", "3,2,0"])
    names = [s.name for s in fleet.services]
    assert {"controller-robot0", "controller-robot1", "frontier_local-robot0", "frontier_local-robot1"} <= set(names)
    assert "controller" not in names and names.count("sim") == 1 and names.count("explorer") == 1
    ctl = fleet.service("controller-robot1")
    assert ctl.env["SAPLING_MEMBER"] == "robot1" and ctl.values["member_start"] == "3,2,0"
    assert ctl.fill("{member}@{world}", {"world": "w"}) == "robot1@w"


@pytest.mark.parametrize(("text", "message"), [
    ("[[service]]\nname = 'a'\n", "needs exactly one of 'module' or 'command'"),
    ("[[service]]\nname = 'a b'\nmodule = 'x'\n", "service[0].name: must be letters"),
    ("[[service]]\nname = 'a'\nmodule = 'x'\nrestart = 'sometimes'\n", "restart: must be one of always"),
    ("[[service]]\nname = 'a'\nmodule = 'x'\nspeed = 1\n", "unknown field(s) speed"),
    ("[[service]]\nname = 'a'\nmodule = 'x'\n[[service]]\nname = 'a'\nmodule = 'y'\n", "'a' appears twice"),
    ("[run]\n", "needs at least one [[service]]"),
    ("[[service]\n", "bad TOML"),
])
def test_launch_file_errors(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(LaunchError) as info:
        load_launch(path)
    assert message in str(info.value) and str(path) in str(info.value)


@pytest.mark.slow
def test_sigterm_to_sapling_up_stops_every_child(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    launch = write_launch(tmp_path, [worker("a"), worker("b")])
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        status = wait_status(endpoint, lambda s: all(x["state"] == "ready" for x in s["services"]))
        pids = [s["pid"] for s in status["services"]]
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60)
        assert proc.returncode == 130, out
        assert "interrupted (SIGINT/SIGTERM)" in out
        assert _wait_for(lambda: not any(pid_alive(p) for p in pids), 10)
    finally:
        proc.kill()


@pytest.mark.slow
def test_swap_routes_new_requests_and_drops_none(tmp_path: Path) -> None:
    """Six swaps while a client keeps asking: every request is answered, by the implementation in use."""
    out_file = tmp_path / "client.json"
    planner = worker("planner", "--serve", "plan", "--impl", "{impl}", "--delay", "0.05", impl="fast",
                     impls=["fast", "slow"], routes=["plan"])
    stop_file = tmp_path / "enough"
    client = worker("client", "--client", "plan", "--until", str(stop_file), "--out", str(out_file), role="scenario")
    launch = write_launch(tmp_path, [planner, client])
    endpoint = free_tcp_endpoint()
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        wait_status(endpoint, lambda st: by_name(st)["client"]["state"] == "ready")
        for impl in ["slow", "fast"] * 3:
            done = sapling("swap", "planner", impl, "--endpoint", endpoint, timeout=90)
            assert done.returncode == 0, done.stderr
            assert f"-> {impl}" in done.stdout
        status = by_name(wait_status(endpoint, lambda st: True))
        assert status["planner"]["impl"] == "fast" and status["planner"]["swaps"] == 6
        same = sapling("swap", "planner", "fast", "--endpoint", endpoint)
        assert same.returncode == 0 and "already runs fast" in same.stdout
        bad = sapling("swap", "planner", "dijkstra", "--endpoint", endpoint)
        assert bad.returncode == 2
        assert "planner has no implementation 'dijkstra'; choose one of: fast, slow" in bad.stderr
        nobody = sapling("swap", "client", "fast", "--endpoint", endpoint)
        assert nobody.returncode == 2 and "has no alternative implementations" in nobody.stderr
        stop_file.touch()  # the client stops asking, writes what it got and ends the run
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    result = json.loads(out_file.read_text())
    assert result["failed"] == []
    assert len(result["ok"]) >= 50
    assert "slow" in result["ok"] and "fast" in result["ok"]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["router"]["failed"] == {} and metrics["router"]["forwarded"]["plan"] >= len(result["ok"])


@pytest.mark.slow
def test_a_killed_supervisor_leaves_no_services_behind(tmp_path: Path) -> None:
    launch = write_launch(tmp_path, [worker("helper"), worker("other")])
    endpoint = free_tcp_endpoint()
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        status = wait_status(endpoint, lambda st: all(s["state"] == "ready" for s in st["services"]))
        pids = [s["pid"] for s in status["services"]]
        proc.send_signal(signal.SIGKILL)  # no chance to stop anything itself
        proc.wait(10)
        assert _wait_for(lambda: not any(pid_alive(p) for p in pids), 15), "services outlived their supervisor"
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_a_frozen_service_shows_as_stalled_within_seconds_and_recovers_or_is_restarted(tmp_path: Path) -> None:
    """SIGSTOP: its heartbeat stops while its process lives; `sapling status` says stalled within 5 s; SIGCONT
    brings it back; frozen for longer than stall_restart_s, it is killed and restarted."""
    endpoint = free_tcp_endpoint()
    launch = write_launch(tmp_path, [worker("frozen", stall_restart_s=12), worker("other")])
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        status = wait_status(endpoint, lambda s: all(x["state"] == "ready" for x in s["services"]))
        pid = by_name(status)["frozen"]["pid"]
        os.kill(pid, signal.SIGSTOP)
        status = wait_status(endpoint, lambda s: by_name(s)["frozen"]["state"] == "stalled", timeout=30)
        row = by_name(status)["frozen"]
        assert "no heartbeat for" in row["last_reason"] and f"process {pid} lives" in row["last_reason"]
        # detected within 5 s of its last heartbeat, by the supervisor's own clock (this test's polling through
        # `sapling status` processes is slower than that on a loaded machine, so it cannot be the measure)
        detected_after = float(re.search(r"no heartbeat for ([0-9.]+) s", row["last_reason"]).group(1))
        assert detected_after < 5.0, row["last_reason"]
        assert by_name(status)["other"]["state"] == "ready"
        table = sapling("status", "--endpoint", endpoint, timeout=5).stdout  # a frozen peer does not slow it
        assert "stalled" in table and "no heartbeat for" in table
        os.kill(pid, signal.SIGCONT)
        status = wait_status(endpoint, lambda s: by_name(s)["frozen"]["state"] == "ready", timeout=10)
        assert by_name(status)["frozen"]["restarts"] == 0 and by_name(status)["frozen"]["pid"] == pid
        os.kill(pid, signal.SIGSTOP)  # now for good: killed and restarted (at the latest after 12 s)
        status = wait_status(endpoint, lambda s: by_name(s)["frozen"]["restarts"] == 1
                             and by_name(s)["frozen"]["state"] == "ready", timeout=40)
        assert by_name(status)["frozen"]["pid"] != pid and not pid_alive(pid)
        sapling("stop", "--endpoint", endpoint)
        out, _ = proc.communicate(timeout=60)
        assert "frozen is stalled: no heartbeat for" in out and "frozen is back" in out
        assert ("frozen sent no heartbeat for" in out and "(stalled; process killed)" in out) or \
            ("frozen was stalled (no heartbeat for" in out and "(process killed)" in out), out
    finally:
        proc.kill()


@pytest.mark.slow
def test_a_handler_that_raises_on_every_message_is_visible_in_status(tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    launch = write_launch(tmp_path, [worker("broken", "--fail-handler")])
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        status = wait_status(endpoint, lambda s: by_name(s)["broken"]["health"].startswith("failing"), timeout=60)
        row = by_name(status)["broken"]
        assert "cannot handle odometry" in row["health"] and row["handler_errors"] > 0 and row["restarts"] == 0
        assert "failing" in sapling("status", "--endpoint", endpoint).stdout
        sapling("stop", "--endpoint", endpoint)
        proc.communicate(timeout=60)
    finally:
        proc.kill()


@pytest.mark.slow
def test_a_fake_liveliness_token_does_not_take_over_routing(tmp_path: Path) -> None:
    """A stranger declares alive/planner/<ids> (guessable and not): requests still reach the real planner, the
    tokens are ignored and counted, and nothing restarts."""
    out_file = tmp_path / "client.json"
    stop_file = tmp_path / "enough"
    planner = worker("planner", "--serve", "plan", "--impl", "real", impl="real", routes=["plan"])
    client = worker("client", "--client", "plan", "--until", str(stop_file), "--out", str(out_file), role="scenario")
    launch = write_launch(tmp_path, [planner, client])
    endpoint = free_tcp_endpoint()
    proc = start_up(launch, tmp_path / "run", endpoint)
    try:
        status = wait_status(endpoint, lambda st: all(s["state"] == "ready" for s in st["services"]))
        real_pid = by_name(status)["planner"]["pid"]
        cfg = BusConfig(robot="robot0", listen=(), connect=(endpoint,))
        with zenoh.open(cfg.zenoh_config()) as stranger:
            fakes = [stranger.liveliness().declare_token(f"sapling/robot0/alive/planner/{fake}")
                     for fake in (f"{real_pid}-abcdef", "planner-0000000000000000", "x")]
            # a queryable behind one of the fake ids, that would answer if it were routed to
            bait = stranger.declare_queryable("sapling/robot0/inst/x/rpc/plan", lambda q: None)
            status = wait_status(endpoint, lambda st: st["foreign_tokens"] >= 3)
            for f in fakes:
                f.undeclare()
            bait.undeclare()
        status = wait_status(endpoint, lambda st: True)
        assert by_name(status)["planner"]["restarts"] == 0 and by_name(status)["planner"]["pid"] == real_pid
        stop_file.touch()
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    result = json.loads(out_file.read_text())
    assert result["failed"] == [] and set(result["ok"]) == {"real"} and len(result["ok"]) > 10
    assert "ignored a liveliness token for planner from instance" in out


def test_the_router_falls_back_to_another_live_instance_at_once(bus_pair) -> None:
    from services.bus import Node
    from services.supervisor.router import RpcRouter

    cfg, _ = bus_pair
    with Node("supervisor", cfg, handle_signals=False) as node:
        router = RpcRouter(node)
        router.set_current("planner", "a")
        router.drop_instance("planner", "a", fallback="b")
        assert router.current["planner"] == "b"
        router.drop_instance("planner", "b", fallback="a")  # a is gone: no route until a new instance comes
        assert "planner" not in router.current
