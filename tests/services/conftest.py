"""Fixtures for bus tests: a rendezvous endpoint on a free loopback port, multicast scouting off."""

from __future__ import annotations

import pytest

from services.bus import BusConfig, free_tcp_endpoint


@pytest.fixture
def bus_pair() -> tuple[BusConfig, BusConfig]:
    """Two configs on a fresh robot namespace: the first listens on a free port, the second connects."""
    ep = free_tcp_endpoint()
    robot = "test" + ep.rsplit(":", 1)[1]
    return (BusConfig(robot=robot, listen=(ep,), connect=()),
            BusConfig(robot=robot, listen=("tcp/127.0.0.1:0",), connect=(ep,)))
