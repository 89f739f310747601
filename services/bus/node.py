"""The loop every service shares: session, liveliness, typed pub/sub, requests, stats, logs, stop.

A service is a thin wiring of a library object to the bus::

    def main(argv=None):
        args = parser.parse_args(argv)
        with Node("mapper", BusConfig.from_args(args)) as node:
            core = OccupancyMapper(...)
            node.subscribe("scan", LaserScan, lambda msg: core.integrate(...))
            node.ready()
            node.spin()

Decoding failures and handler exceptions are counted and logged (rate limited); they never stop the
process. SIGTERM/SIGINT end :meth:`Node.spin`. Every second the node publishes :class:`ServiceStats`
(message rates, decode errors, CPU seconds) on ``stats/<service>``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import sys
import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable
from typing import Any, TypeVar

import zenoh

from . import messages as m
from .keys import Keys, new_instance_id
from .session import BusConfig, open_session

__all__ = ["ROUTED_RPC_ENV", "Node", "RequestError", "routed_rpc_names", "setup_logging"]

ROUTED_RPC_ENV = "SAPLING_ROUTED_RPC"
"""Comma-separated rpc names the supervisor routes to this process (it answers them on its instance key)."""
PACE_HEARTBEAT_S = 0.25
"""How often [s of wall time] :meth:`Node.hold_sim` repeats the latest hold (the sim lets go after 10 s)."""
PACE_CYCLE_S = 1.0
"""[s of sim time] the decision cycle of the decider that paces the sim (the explorer). A lead shorter than one
cycle would stop the sim before the next cycle comes: it would wait for a decision that waits for it."""
DEFAULT_PACE_LEAD_S = PACE_CYCLE_S
"""[s of sim time] how far the decider lets the sim run past its latest decision by default (``--pace-lead``):
one cycle is lock-step, the sim runs to the next cycle and waits there for its decision, so sim-time figures
do not depend on how fast the machine decides."""


def routed_rpc_names() -> set[str]:
    """The rpc names this process answers through the supervisor's router (from ``SAPLING_ROUTED_RPC``)."""
    return {n for n in os.environ.get(ROUTED_RPC_ENV, "").split(",") if n}

M = TypeVar("M", bound=m.Message)
R = TypeVar("R", bound=m.Message)


class RequestError(RuntimeError):
    """A request that got an error reply, or no reply in time; the message says which and why."""


def setup_logging(service: str, level: int = logging.INFO) -> logging.Logger:
    """Log lines as ``time level service: text`` on stderr (the supervisor sends stderr to the log file)."""
    logger = logging.getLogger(f"sapling.{service}")
    if not logger.handlers:
        h = logging.StreamHandler(sys.stderr)
        h.setFormatter(logging.Formatter("%(asctime)s %(levelname)s " + service + ": %(message)s"))
        logger.addHandler(h)
        logger.setLevel(level)
        logger.propagate = False
    return logger


class _Limiter:
    """At most one log line per key every ``period`` seconds (counts what it swallowed)."""

    def __init__(self, period: float = 5.0) -> None:
        self.period = period
        self.last: dict[str, float] = {}
        self.dropped: Counter[str] = Counter()

    def allow(self, key: str) -> bool:
        now = time.monotonic()
        if now - self.last.get(key, -1e9) >= self.period:
            self.last[key] = now
            return True
        self.dropped[key] += 1
        return False


class Node:
    """One running service instance on the bus."""

    def __init__(self, service: str, bus: BusConfig | None = None, *, impl: str = "",
                 instance: str | None = None, stats_period_s: float = 1.0, handle_signals: bool = True) -> None:
        self.service = service
        self.bus = bus or BusConfig.from_env()
        self.keys = Keys(self.bus.robot)
        self.impl = impl
        self.instance = instance or new_instance_id()
        self.log = setup_logging(service)
        self.stopping = threading.Event()
        self.decode_errors = 0
        self.handler_errors = 0
        self.sim_time_ns = 0
        self.clock_heard = threading.Event()  # set by the first clock message (the sim's routes are up)
        self._stats_period = stats_period_s
        self._handle_signals = handle_signals
        self._session: zenoh.Session | None = None
        self._keep: list[Any] = []  # declared entities, kept alive
        self._token: Any = None
        self._sent: Counter[str] = Counter()
        self._received: Counter[str] = Counter()
        self._seq: Counter[str] = Counter()
        self._limiter = _Limiter()
        self._lock = threading.Lock()
        self._timings: dict[str, list[float]] = {}
        self._stats_thread: threading.Thread | None = None
        self.in_flight = 0  # requests being answered right now
        self._signal_fds: tuple[int, int] | None = None
        self.workers: list[threading.Thread] = []  # threads blocked on this node's queryables (joined at exit)
        self._hold: tuple[int, float] | None = None  # the latest pace hold (stamp ns, lead s), kept up by a thread
        self._hold_thread: threading.Thread | None = None

    # -- lifecycle ------------------------------------------------------------------------------
    def __enter__(self) -> Node:
        self._session = open_session(self.bus)
        if self._handle_signals and threading.current_thread() is threading.main_thread():
            self._install_signal_handlers()
        self.subscribe("clock", m.Clock, self._on_clock, count=False)
        self._stats_thread = threading.Thread(target=self._stats_loop, name="stats", daemon=True)
        self._stats_thread.start()
        return self

    def _install_signal_handlers(self) -> None:
        """SIGTERM/SIGINT set :attr:`stopping` through a pipe (the self-pipe trick).

        A handler must not set the Event itself: it runs in the main thread between two bytecodes, maybe
        while that thread holds the Event's lock inside ``stopping.wait()``, and a second signal then
        deadlocks the process (seen: a supervisor that ignored every SIGTERM). ``os.write`` takes no lock;
        a watcher thread reads the pipe and sets the Event."""
        read_fd, write_fd = os.pipe()
        self._signal_fds = (read_fd, write_fd)

        def watch() -> None:
            with contextlib.suppress(OSError):
                os.read(read_fd, 1)
            self.stopping.set()

        threading.Thread(target=watch, name="signals", daemon=True).start()

        def handler(*_: object) -> None:
            with contextlib.suppress(OSError):
                os.write(write_fd, b"s")

        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, handler)

    def __exit__(self, *exc: object) -> None:
        self.stopping.set()
        if self._signal_fds is not None:
            with contextlib.suppress(OSError):
                os.write(self._signal_fds[1], b"x")  # let the watcher end
            self._signal_fds = None
        if self._token is not None:
            self._token.undeclare()
            self._token = None
        for entity in self._keep:
            with contextlib.suppress(Exception):  # closing anyway; never mask the real exit reason
                entity.undeclare()
        self._keep.clear()
        if self._session is not None:
            self._session.close()
            self._session = None
        for thread in self.workers:  # a closed session ends their recv(); never leave a thread inside Zenoh
            thread.join(timeout=2.0)
        self.workers.clear()

    @property
    def session(self) -> zenoh.Session:
        if self._session is None:
            raise RuntimeError(f"{self.service}: the node is not open (use 'with Node(...) as node')")
        return self._session

    def ready(self) -> None:
        """Declare this instance's liveliness token: the supervisor waits for it."""
        self._token = self.session.liveliness().declare_token(self.keys.alive(self.service, self.instance))
        self.info(f"ready ({self.impl or 'default'} implementation, instance {self.instance}, pid {os.getpid()})")

    def spin(self, timeout_s: float | None = None) -> None:
        """Block until SIGTERM/SIGINT, :meth:`stop`, or ``timeout_s`` of wall time."""
        self.stopping.wait(timeout_s)

    def stop(self) -> None:
        self.stopping.set()

    # -- time -------------------------------------------------------------------------------------
    def _on_clock(self, msg: m.Clock) -> None:
        self.sim_time_ns = max(self.sim_time_ns, msg.stamp_ns)
        self.clock_heard.set()

    def now_ns(self) -> int:
        """Latest sim time heard on the clock [ns] (0 before the sim speaks)."""
        return self.sim_time_ns

    def hold_sim(self, stamp_ns: int, lead_s: float) -> None:
        """Pace the sim: it may run at most ``lead_s`` of sim time past ``stamp_ns`` (run/pace/<service>).

        A thread repeats the latest hold every :data:`PACE_HEARTBEAT_S` of wall time until the node
        closes, so the hold stands while this process is busy (a long decision, a blocking request);
        the sim lets go of a hold it has not heard for a few seconds (a decider that died)."""
        hold = (int(stamp_ns), float(lead_s))
        with self._lock:
            self._hold = hold
            thread = None
            if self._hold_thread is None:
                thread = self._hold_thread = threading.Thread(target=self._hold_loop, name="pace", daemon=True)
        self._publish_hold(hold)
        if thread is not None:
            thread.start()

    def _publish_hold(self, hold: tuple[int, float]) -> None:
        self.publish(self.keys.of("pace", self.service), m.Clock(stamp_ns=hold[0], speed=hold[1]))

    def _hold_loop(self) -> None:
        while not self.stopping.wait(PACE_HEARTBEAT_S):
            hold = self._hold
            if hold is not None:
                self._publish_hold(hold)  # publish() drops it quietly once the node is closing

    # -- pub/sub ----------------------------------------------------------------------------------
    def publish(self, key: str, msg: m.Message) -> None:
        """Publish ``msg`` on ``key`` (a registry name like "scan", or a full key); stamps sim time and
        the next sequence number unless already set."""
        full = key if "/" in key else getattr(self.keys, key)
        with self._lock:
            self._seq[full] += 1
            if msg.seq == 0:
                msg.seq = self._seq[full]
            self._sent[full] += 1
        if msg.stamp_ns == 0:
            msg.stamp_ns = self.sim_time_ns
        if self._session is None and self.stopping.is_set():
            return  # closing: a callback still running may publish once more; nobody would hear it
        try:
            self.session.put(full, m.encode(msg))
        except zenoh.ZError:
            if not self.stopping.is_set():
                raise

    def subscribe(self, key: str, msg_type: type[M] | None, callback: Callable[[M], None], *,
                  count: bool = True) -> None:
        """Call ``callback(msg)`` for each message on ``key`` (registry name, full key or wildcard).

        ``msg_type`` None accepts any message type. Bad payloads and callback exceptions are counted
        and logged, never raised."""
        full = key if "/" in key else getattr(self.keys, key)

        def on_sample(sample: zenoh.Sample) -> None:
            if count:
                with self._lock:
                    self._received[str(sample.key_expr)] += 1
            try:
                msg = m.decode(sample.payload.to_bytes(), msg_type)
            except m.DecodeError as exc:
                self.decode_errors += 1
                if self._limiter.allow(f"decode:{full}"):
                    self.log.warning(f"dropped a bad payload on {sample.key_expr}: {exc} "
                                     f"({self.decode_errors} so far)")
                return
            try:
                callback(msg)  # type: ignore[arg-type]
            except Exception as exc:  # a service survives a failing handler
                self.handler_errors += 1
                if self._limiter.allow(f"handler:{full}"):
                    self.log.error(f"handler for {sample.key_expr} failed: {exc!r}\n{traceback.format_exc()}")

        self._keep.append(self.session.declare_subscriber(full, on_sample))

    def subscribe_raw(self, key: str, callback: Callable[[str, bytes], None]) -> None:
        """Call ``callback(key, payload)`` with the exact bytes of each put on ``key`` (for the recorder);
        counted in the stats like :meth:`subscribe`, exceptions logged, never raised."""
        full = key if "/" in key else getattr(self.keys, key)

        def on_sample(sample: zenoh.Sample) -> None:
            if sample.kind != zenoh.SampleKind.PUT:
                return
            k = str(sample.key_expr)
            with self._lock:
                self._received[k] += 1
            try:
                callback(k, sample.payload.to_bytes())
            except Exception as exc:  # a service survives a failing handler
                self.handler_errors += 1
                if self._limiter.allow(f"handler:{full}"):
                    self.log.error(f"raw handler for {k} failed: {exc!r}")

        self._keep.append(self.session.declare_subscriber(full, on_sample))

    def count_decode_error(self) -> None:
        """Count a payload that failed to decode outside :meth:`subscribe` (it shows in the stats)."""
        with self._lock:
            self.decode_errors += 1

    # -- requests ---------------------------------------------------------------------------------
    def serve(self, name: str, request_type: type[M], handler: Callable[[M], m.Message], *,
              workers: int = 0) -> None:
        """Answer requests on ``rpc/<name>``: ``handler(request)`` returns the reply message; an exception
        (or a bad request) becomes an :class:`ErrorReply` with its reason, never silence.

        ``workers`` 0 runs the handler in Zenoh's callback thread (fine for quick answers); ``workers`` > 0
        hands each query to one of that many threads of this node (for handlers that block or wait on the
        bus themselves). When the supervisor routes ``name`` to this service (it lists it in
        ``SAPLING_ROUTED_RPC``), the node answers on its instance key instead and the supervisor forwards.
        """
        key = self.keys.query(name)
        listen = self.keys.instance_query(self.instance, name) if name in routed_rpc_names() else key

        def answer(query: zenoh.Query) -> None:
            with self._lock:
                self.in_flight += 1
            try:
                query.reply(listen, m.encode(self._handle(key, query, request_type, handler)))
            finally:
                with self._lock:
                    self.in_flight -= 1

        if workers <= 0:
            self._keep.append(self.session.declare_queryable(listen, answer))
            return
        queryable = self.session.declare_queryable(listen)
        self._keep.append(queryable)

        def work() -> None:
            while not self.stopping.is_set():
                try:
                    query = queryable.recv()
                except Exception:  # the queryable was undeclared: the node is closing
                    return
                try:
                    answer(query)
                finally:
                    query.drop()

        for i in range(workers):
            thread = threading.Thread(target=work, name=f"serve-{name}-{i}", daemon=True)
            thread.start()
            self.workers.append(thread)

    def _handle(self, key: str, query: zenoh.Query, request_type: type[M],
                handler: Callable[[M], m.Message]) -> m.Message:
        try:
            payload = query.payload
            if payload is None:
                raise m.DecodeError("the request has no payload")
            request = m.decode(payload.to_bytes(), request_type)
        except m.DecodeError as exc:
            self.decode_errors += 1
            return m.ErrorReply(stamp_ns=self.sim_time_ns, reason=f"bad request: {exc}")
        try:
            reply = handler(request)
        except Exception as exc:  # every failure becomes a readable error reply
            self.handler_errors += 1
            self.log.error(f"request on {key} failed: {exc!r}\n{traceback.format_exc()}")
            reply = m.ErrorReply(reason=f"{self.service} failed: {exc}")
        if reply.stamp_ns == 0:
            reply.stamp_ns = self.sim_time_ns
        return reply

    def request(self, name: str, msg: m.Message, reply_type: type[R], timeout_s: float = 5.0) -> R:
        """Send a request to ``rpc/<name>`` and return the reply; raises :class:`RequestError` with the
        server's reason, or when nobody answers within ``timeout_s``."""
        key = self.keys.query(name)
        if msg.stamp_ns == 0:
            msg.stamp_ns = self.sim_time_ns
        replies = self.session.get(key, payload=m.encode(msg), timeout=timeout_s)
        for reply in replies:
            if reply.ok is None:
                err = reply.err
                text = err.payload.to_bytes().decode(errors="replace") if err is not None else "unknown error"
                raise RequestError(f"{key}: {text}")
            try:
                out = m.decode(reply.ok.payload.to_bytes())
            except m.DecodeError as exc:
                raise RequestError(f"{key}: undecodable reply: {exc}") from None
            if isinstance(out, m.ErrorReply):
                raise RequestError(f"{key}: {out.reason}")
            if not isinstance(out, reply_type):
                raise RequestError(f"{key}: expected a {reply_type.__name__} reply, got {type(out).__name__}")
            return out
        raise RequestError(f"{key}: no reply within {timeout_s:g} s (is the service running?)")

    # -- logs and stats ---------------------------------------------------------------------------
    def _emit(self, level: str, text: str) -> None:
        if self._session is not None:
            with contextlib.suppress(Exception):  # logging must never take a service down
                self.publish(self.keys.of("log", self.service),
                             m.LogLine(level=level, service=self.service, text=text))

    def info(self, text: str) -> None:
        """Log a decision or event (stderr and the bus)."""
        self.log.info(text)
        self._emit("info", text)

    def warn(self, text: str) -> None:
        self.log.warning(text)
        self._emit("warn", text)

    def error(self, text: str) -> None:
        self.log.error(text)
        self._emit("error", text)

    def timing(self, name: str, seconds: float) -> None:
        """Report how long something took; the stats carry each name's median of the last second in ms
        (``timings`` in ``rates_json``: the recording draws them)."""
        with self._lock:
            self._timings.setdefault(name, []).append(seconds)

    def rates(self) -> dict[str, dict[str, float]]:
        """Messages sent and received per key since start."""
        with self._lock:
            return {"sent": dict(self._sent), "received": dict(self._received)}

    def _stats_loop(self) -> None:
        last_sent: Counter[str] = Counter()
        last_recv: Counter[str] = Counter()
        last_t = time.monotonic()
        while not self.stopping.wait(self._stats_period):
            now = time.monotonic()
            dt = max(now - last_t, 1e-6)
            with self._lock:
                sent, recv = Counter(self._sent), Counter(self._received)
                timings = {f"{k}_ms": round(1e3 * sorted(v)[len(v) // 2], 4) for k, v in self._timings.items() if v}
                self._timings = {}
            rates = {"out": {k: round((v - last_sent[k]) / dt, 2) for k, v in sent.items()},
                     "in": {k: round((v - last_recv[k]) / dt, 2) for k, v in recv.items()}}
            if timings:
                rates["timings"] = timings
            last_sent, last_recv, last_t = sent, recv, now
            with contextlib.suppress(Exception):  # the session may be closing
                self.publish(self.keys.of("stats", self.service), m.ServiceStats(
                    service=self.service, instance=self.instance, impl=self.impl, pid=os.getpid(),
                    cpu_s=time.process_time(), decode_errors=self.decode_errors, rates_json=json.dumps(rates)))
