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


def start_sim(tag: str) -> tuple[str, str, subprocess.Popen]:
    """A sim process at --speed max on a free loopback endpoint in a robot namespace of its own."""
    ep = free_tcp_endpoint()
    robot = tag + ep.rsplit(":", 1)[1]
    sim = subprocess.Popen([sys.executable, "-m", "services.sim_service", "--world", "default", "--speed", "max",
                            "--no-wait", "--robot", robot, "--listen", ep],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return ep, robot, sim


@pytest.mark.slow
def test_the_sim_waits_at_a_hold_and_lets_go_of_a_silent_one(wait_for, matching) -> None:
    ep, robot, sim = start_sim("pace")
    try:
        clock: list[int] = []
        cfg = BusConfig(robot=robot, listen=("tcp/127.0.0.1:0",), connect=(ep,))
        with Node("watcher", cfg, handle_signals=False) as watcher:
            watcher.subscribe("clock", m.Clock, lambda c: clock.append(c.stamp_ns))
            with Node("decider", cfg, handle_signals=False) as decider:
                assert wait_for(lambda: bool(clock), timeout=60), "the sim never ticked"
                assert matching(decider, decider.keys.of("pace", "decider"))  # the sim hears the decider
                hold = max(clock)  # as a decider does: the sim time it has caught up with, and a lead
                decider.hold_sim(hold, 10.0)  # well ahead of where the sim is when it hears the hold
                limit = hold + 10_000_000_000
                assert wait_for(lambda: max(clock) >= limit, timeout=60)  # it runs up to the limit ...
                settled = [max(clock)]
                while wait_for(lambda: max(clock) != settled[0], timeout=0.5):  # a step past it may be on its way
                    settled[0] = max(clock)
                waited = settled[0]
                assert limit <= waited <= limit + 200_000_000, (limit, waited)
                assert not wait_for(lambda: max(clock) > waited, timeout=2.0)  # ... and waits there, held
            t_quiet = time.monotonic()  # the decider is closed: nothing repeats its hold
            assert wait_for(lambda: max(clock) > waited + 1_000_000_000, timeout=PACE_SILENCE_S + 20)
            assert time.monotonic() - t_quiet >= PACE_SILENCE_S - 1.0
    finally:
        sim.terminate()
        out, _ = sim.communicate(timeout=30)
    assert "was not repeated for" in out and "running on without it" in out, out[-2000:]


@pytest.mark.slow
def test_a_decider_started_while_the_sim_is_held_hears_the_time_and_lets_it_go_on(wait_for, matching) -> None:
    """The explorer restarted while the sim stood at its predecessor's hold: it holds at 0 until it hears the
    clock, and a held sim still publishes its clock, so the newcomer learns the time and holds past it (before,
    the newcomer's repeated hold at 0 kept the sim held and silent: the run stalled for good)."""
    ep, robot, sim = start_sim("late")
    try:
        clock: list[int] = []
        cfg = BusConfig(robot=robot, listen=("tcp/127.0.0.1:0",), connect=(ep,))
        with Node("watcher", cfg, handle_signals=False) as watcher:
            watcher.subscribe("clock", m.Clock, lambda c: clock.append(c.stamp_ns))
            with Node("explorer", cfg, handle_signals=False) as first:
                assert wait_for(lambda: bool(clock), timeout=60), "the sim never ticked"
                assert matching(first, first.keys.of("pace", "explorer"))
                limit = max(clock) + 3_000_000_000
                first.hold_sim(max(clock), 3.0)
                assert wait_for(lambda: max(clock) >= limit, timeout=60)
            with Node("explorer", cfg, handle_signals=False) as late:  # the restarted one, as services/explorer.py
                late.hold_sim(0, 3.0)
                assert late.clock_heard.wait(10.0), "a held sim never said what time it is"
                assert late.now_ns() >= limit - 100_000_000
                late.hold_sim(late.now_ns(), 3.0)
                assert wait_for(lambda: max(clock) >= limit + 2_000_000_000, timeout=30), "the sim stayed held"
    finally:
        sim.terminate()
        sim.communicate(timeout=30)
