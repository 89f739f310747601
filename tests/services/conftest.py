"""Fixtures for bus tests: a rendezvous endpoint on a free loopback port, multicast scouting off; a poller."""

from __future__ import annotations

import time
from collections.abc import Callable

import pytest

from services.bus import BusConfig, free_tcp_endpoint


@pytest.fixture
def bus_pair() -> tuple[BusConfig, BusConfig]:
    """Two configs on a fresh robot namespace: the first listens on a free port, the second connects."""
    ep = free_tcp_endpoint()
    robot = "test" + ep.rsplit(":", 1)[1]
    return (BusConfig(robot=robot, listen=(ep,), connect=()),
            BusConfig(robot=robot, listen=("tcp/127.0.0.1:0",), connect=(ep,)))


def _wait_for(predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


@pytest.fixture
def wait_for() -> Callable[..., bool]:
    """``wait_for(predicate, timeout=10.0)``: poll until the predicate holds; its last value."""
    return _wait_for


def wait_matching(session, key: str, timeout: float = 10.0) -> bool:
    """Wait until a subscriber of ``key`` is reachable from ``session`` (Zenoh's matching status), so that a
    put that follows is heard; the condition, not a sleep."""
    pub = session.declare_publisher(key)
    try:
        return _wait_for(lambda: pub.matching_status.matching, timeout)
    finally:
        pub.undeclare()


@pytest.fixture
def matching() -> Callable[..., bool]:
    """``matching(node, key)``: wait until ``key`` (a registry name or full key) has a subscriber in reach."""
    return lambda node, key, timeout=10.0: wait_matching(node.session, key if "/" in key else getattr(node.keys, key),
                                                          timeout)


def wait_queryable(session, key: str, timeout: float = 10.0) -> bool:
    """Wait until a queryable of ``key`` is reachable from ``session``, so that a request that follows is heard."""
    querier = session.declare_querier(key)
    try:
        return _wait_for(lambda: querier.matching_status.matching, timeout)
    finally:
        querier.undeclare()


@pytest.fixture
def serving() -> Callable[..., bool]:
    """``serving(node, rpc_name)``: wait until someone answers ``rpc/<rpc_name>`` within reach of ``node``."""
    return lambda node, name, timeout=10.0: wait_queryable(node.session, node.keys.query(name), timeout)


@pytest.fixture
def cpu_burners():
    """Two processes that burn a CPU each for the length of the test (a loaded machine)."""
    import subprocess
    import sys

    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
            p.wait(10)
