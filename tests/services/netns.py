"""The network-namespace hosts of services/netns.py, for tests: :func:`require_netns` skips a test, saying why,
where namespaces cannot be made."""

from __future__ import annotations

import pytest

from services.netns import Host, Hosts, netns_unavailable

__all__ = ["Host", "Hosts", "require_netns"]


def require_netns() -> None:
    """Skip the calling test, saying why, where network namespaces cannot be made."""
    reason = netns_unavailable()
    if reason is not None:
        pytest.skip(reason)
