"""The sim service paced by a decider's hold, a real sim process on loopback: it waits at the hold while the
hold is repeated, and runs on (saying so) once its decider has gone quiet."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from services.bus import BusConfig, Node, free_tcp_endpoint
from services.bus import messages as m
from services.sim_service import PACE_SILENCE_S


@pytest.mark.slow
def test_the_sim_waits_at_a_hold_and_lets_go_of_a_silent_one(wait_for) -> None:
    ep = free_tcp_endpoint()
    robot = "pace" + ep.rsplit(":", 1)[1]
    sim = subprocess.Popen([sys.executable, "-m", "services.sim_service", "--world", "default", "--speed", "max",
                            "--no-wait", "--robot", robot, "--listen", ep],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        clock: list[int] = []
        cfg = BusConfig(robot=robot, listen=("tcp/127.0.0.1:0",), connect=(ep,))
        with Node("watcher", cfg, handle_signals=False) as watcher:
            watcher.subscribe("clock", m.Clock, lambda c: clock.append(c.stamp_ns))
            with Node("decider", cfg, handle_signals=False) as decider:
                assert wait_for(lambda: bool(clock), timeout=60), "the sim never ticked"
                time.sleep(0.5)  # the decider's publisher is matched with the sim by now
                hold = max(clock) + 3_000_000_000  # ahead of where the sim is when it hears the hold
                decider.hold_sim(hold, 0.5)
                limit = hold + 500_000_000
                time.sleep(5.0)  # at max speed (2-3x real time here) the sim would run past the limit unheld
                waited = max(clock)
                assert limit <= waited <= limit + 200_000_000, (limit, waited)
                time.sleep(2.0)
                assert max(clock) == waited  # still held: the decider's heartbeat repeats the hold
            t_quiet = time.monotonic()  # the decider is closed: nothing repeats its hold
            assert wait_for(lambda: max(clock) > waited + 1_000_000_000, timeout=PACE_SILENCE_S + 20)
            assert time.monotonic() - t_quiet >= PACE_SILENCE_S - 1.0
    finally:
        sim.terminate()
        out, _ = sim.communicate(timeout=30)
    assert "was not repeated for" in out and "running on without it" in out, out[-2000:]
