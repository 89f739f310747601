"""Which service instances are the supervisor's own: it issues each process it starts a secret instance id
and believes liveliness tokens, heartbeats and routes only for those.

Anyone on the bus can declare a liveliness token ``alive/global_planner/<anything>``; before this, a fake one
became the routed planner. An id here is ``<service>-<16 random hex digits>``, handed to the child in its
environment (``SAPLING_INSTANCE``) and never reused, so a token or heartbeat under any other id is foreign:
ignored, counted and logged. (A stranger who copies a live id only duplicates a token the supervisor already
believes; keeping strangers off the bus altogether is what the run's keys and access control are for.)
"""

from __future__ import annotations

import secrets
import threading

__all__ = ["InstanceRegistry"]


class InstanceRegistry:
    """Instance ids issued to services, and which of them hold a liveliness token now."""

    def __init__(self) -> None:
        self._owner: dict[str, str] = {}  # instance -> service
        self._retired: set[str] = set()
        self._alive: dict[str, set[str]] = {}  # service -> instances with a token
        self._lock = threading.Lock()

    def issue(self, service: str) -> str:
        """A new secret instance id for a process of ``service`` about to start."""
        instance = f"{service}-{secrets.token_hex(8)}"
        with self._lock:
            self._owner[instance] = service
        return instance

    def retire(self, instance: str | None) -> None:
        """``instance``'s process has ended: its id is never valid again."""
        if instance is None:
            return
        with self._lock:
            service = self._owner.pop(instance, None)
            if service is not None:
                self._retired.add(instance)
                self._alive.get(service, set()).discard(instance)

    def is_own(self, service: str, instance: str) -> bool:
        """Whether ``instance`` is a live id this supervisor issued to ``service``."""
        with self._lock:
            return self._owner.get(instance) == service

    def token(self, service: str, instance: str, present: bool) -> bool:
        """Note that ``instance``'s token appeared (``present``) or vanished; False (and nothing noted) for an
        instance this supervisor did not issue to ``service``."""
        with self._lock:
            if self._owner.get(instance) != service:
                return False
            live = self._alive.setdefault(service, set())
            (live.add if present else live.discard)(instance)
            return True

    def alive(self, service: str) -> set[str]:
        """The issued instances of ``service`` that hold a token now."""
        with self._lock:
            return set(self._alive.get(service, set()))
