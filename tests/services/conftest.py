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
