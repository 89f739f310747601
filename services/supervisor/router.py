"""The supervisor's request router: ``rpc/<name>`` is answered by whichever instance of a service is current.

A routed service answers on its instance key (``inst/<instance>/rpc/<name>``); the router answers the public
key and forwards each request to the instance the supervisor has made current. Switching the route is
atomic, and the router counts the requests each instance is answering, so a swap can start the new
instance, route new requests to it, wait until the old one has answered everything it was given, and only
then stop it: no request is dropped or fails because of a swap or a restart.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable

import zenoh

from ..bus import Node, wire
from ..bus import messages as m

__all__ = ["RpcRouter"]

FORWARD_TIMEOUT_S = 120.0
"""[s] how long the router waits for the instance's answer (the caller's own timeout usually ends first)."""
ROUTE_WAIT_S = 20.0
"""[s] how long a request waits for a current instance when there is none (a service restarting)."""


class RpcRouter:
    """Forwards ``rpc/<name>`` queries to the current instance of the service that answers them."""

    def __init__(self, node: Node, *, workers: int = 4, log: Callable[[str], None] | None = None) -> None:
        self.node = node
        self.workers = workers
        self.log = log or (lambda _text: None)
        self.service_of: dict[str, str] = {}  # rpc name -> service
        self.current: dict[str, str] = {}  # service -> instance
        self.in_flight: Counter[str] = Counter()  # instance -> requests being answered
        self.forwarded: Counter[str] = Counter()  # rpc name -> requests forwarded
        self.failed: Counter[str] = Counter()  # rpc name -> requests the router itself had to fail
        self.gone: set[str] = set()  # instances whose liveliness token vanished
        self._cond = threading.Condition()

    def add(self, rpc: str, service: str) -> None:
        """Answer ``rpc/<rpc>`` by forwarding to ``service``'s current instance."""
        key = self.node.keys.query(rpc)
        self.service_of[rpc] = service
        queryable = self.node.session.declare_queryable(key)
        self.node._keep.append(queryable)
        for i in range(self.workers):
            self.node.workers.append(self.node.spawn(f"route-{rpc}-{i}",
                                                     lambda: self._work(rpc, key, queryable)))

    # -- routes -----------------------------------------------------------------------------------
    def set_current(self, service: str, instance: str) -> str | None:
        """Route new requests for ``service`` to ``instance``; returns the instance that was current."""
        with self._cond:
            old = self.current.get(service)
            self.current[service] = instance
            self._cond.notify_all()
        return old

    def drop_instance(self, service: str, instance: str, fallback: str | None = None) -> None:
        """``instance`` is gone: stop routing to it, at once to ``fallback`` (another live instance of the
        service) when there is one, else requests wait for the next instance."""
        with self._cond:
            self.gone.add(instance)
            if self.current.get(service) == instance:
                if fallback is not None and fallback not in self.gone:
                    self.current[service] = fallback
                    self.log(f"{service} instance {instance} went away; routing to {fallback}")
                else:
                    del self.current[service]
            self._cond.notify_all()

    def wait_idle(self, instance: str, timeout_s: float) -> bool:
        """Wait until ``instance`` has answered every request forwarded to it; False on timeout."""
        end = time.monotonic() + timeout_s
        with self._cond:
            while self.in_flight[instance] > 0:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def _acquire(self, service: str) -> str | None:
        end = time.monotonic() + ROUTE_WAIT_S
        with self._cond:
            while service not in self.current:
                left = end - time.monotonic()
                if left <= 0 or self.node.stopping.is_set():
                    return None
                self._cond.wait(min(left, 0.5))
            instance = self.current[service]
            self.in_flight[instance] += 1
            return instance

    def _release(self, instance: str) -> None:
        with self._cond:
            self.in_flight[instance] -= 1
            if self.in_flight[instance] <= 0:
                del self.in_flight[instance]
            self._cond.notify_all()

    # -- forwarding -------------------------------------------------------------------------------
    def _work(self, rpc: str, key: str, queryable: zenoh.Queryable) -> None:
        while not self.node.stopping.is_set():
            try:
                query = queryable.recv()
            except zenoh.ZError:  # undeclared: the supervisor is closing
                if self.node.stopping.is_set():
                    return
                raise
            try:
                self._forward(rpc, key, query)
            except Exception as exc:  # never leave a caller without an answer
                self.failed[rpc] += 1
                self.log(f"routing a request on {key} failed: {exc!r}")
                self._error(query, key, f"the supervisor could not route the request: {exc}")
            finally:
                query.drop()

    def _forward(self, rpc: str, key: str, query: zenoh.Query) -> None:
        service = self.service_of[rpc]
        payload = query.payload.to_bytes() if query.payload is not None else b""
        encoding = query.encoding
        attachment = query.attachment.to_bytes() if query.attachment is not None else None
        for _attempt in range(2):  # a second try only if the instance vanished while it had the request
            instance = self._acquire(service)
            if instance is None:
                self.failed[rpc] += 1
                self._error(query, key, f"{service} is not running (no ready instance within {ROUTE_WAIT_S:g} s)")
                return
            try:
                self.forwarded[rpc] += 1
                replies = self.node.session.get(self.node.keys.instance_query(instance, rpc), payload=payload,
                                                encoding=encoding, attachment=attachment, timeout=FORWARD_TIMEOUT_S,
                                                consolidation=zenoh.ConsolidationMode.NONE)
                for reply in replies:
                    if reply.ok is not None:
                        ok = reply.ok
                        query.reply(key, ok.payload.to_bytes(), encoding=ok.encoding,
                                    attachment=ok.attachment.to_bytes() if ok.attachment is not None else None)
                    else:
                        err = reply.err
                        query.reply_err(err.payload.to_bytes() if err is not None else b"error")
                    return
            finally:
                self._release(instance)
            with self._cond:
                vanished = instance in self.gone
            if not vanished:
                break
            self.log(f"{service} instance {instance} went away with a request on {key}; retrying on the next one")
        self.failed[rpc] += 1
        self._error(query, key, f"{service} instance {instance} did not answer within {FORWARD_TIMEOUT_S:g} s")

    def _error(self, query: zenoh.Query, key: str, reason: str) -> None:
        payload, encoding = wire.encode(m.ErrorReply(stamp_ns=self.node.now_ns(), reason=reason))
        query.reply(key, payload, encoding=encoding, attachment=wire.header(0, payload))
