"""The loop every service shares: session, liveliness, checked pub/sub, requests, heartbeats, stats, logs, stop.

A service is a thin wiring of a library object to the bus::

    def main(argv=None):
        args = parser.parse_args(argv)
        with Node("mapper", BusConfig.from_args(args)) as node:
            core = OccupancyMapper(...)
            node.subscribe("scan", LaserScan, lambda msg: core.integrate(...))
            node.ready()
            node.spin()

**Validation at the edge.** Every payload a node receives (topic samples, requests, replies) goes through
one gate before any handler sees it: the key's size limit (``too_large``, unread), the Sapling header with
the payload's CRC-32 (``header``, ``checksum``), the type the key is registered with (``type``), protobuf
parsing (``parse``), required fields (``missing``), every field's limits (``nonfinite``, ``range``,
``shape``, ``value``), and a stamp that does not jump ahead of the sim clock (``stamp``). A rejected
payload is counted per key and reason (``ServiceStats.rejected``), logged (at most once per key and reason
every few seconds), and never acted on.

**No silent death.** Every subscriber callback and request handler runs behind one guard: an exception is
counted (``handler_errors``) and logged with its traceback, and the thread goes on; a handler that raises on
every message makes the node's heartbeat say ``failing``. Worker threads (:meth:`Node.spawn`, the request
workers of :meth:`Node.serve`) that die anyway are restarted after a short backoff, and the node reports
itself ``unhealthy`` until they are back; so does a handler stuck in one message for ``STUCK_S``.

**Health.** Twice a second of wall time the node publishes a :class:`~services.bus.messages.Heartbeat` on
``health/<service>`` (messages handled, the newest handled stamp, its state); once a second its
:class:`~services.bus.messages.ServiceStats` on ``stats/<service>`` (rates per key, timings, CPU,
rejections). The supervisor marks a service whose heartbeat stops ``stalled``. SIGTERM/SIGINT end
:meth:`Node.spin`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import time
import traceback
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import replace
from typing import Any, TypeVar

import zenoh

from . import messages as m
from . import wire
from .keys import QUERIES, Keys, KeySpec, new_instance_id, relative
from .session import BusConfig, open_session

__all__ = ["INSTANCE_ENV", "ROUTED_RPC_ENV", "Node", "RequestError", "routed_rpc_names", "setup_logging"]

ROUTED_RPC_ENV = "SAPLING_ROUTED_RPC"
"""Comma-separated rpc names the supervisor routes to this process (it answers them on its instance key)."""
INSTANCE_ENV = "SAPLING_INSTANCE"
"""The instance id the supervisor gave this process (a secret it routes by: a stranger cannot guess it)."""
PACE_HEARTBEAT_S = 0.25
"""How often [s of wall time] :meth:`Node.hold_sim` repeats the latest hold (the sim lets go after 10 s)."""
PACE_CYCLE_S = 1.0
"""[s of sim time] the decision cycle of the decider that paces the sim (the explorer). A lead shorter than one
cycle would stop the sim before the next cycle comes: it would wait for a decision that waits for it."""
DEFAULT_PACE_LEAD_S = PACE_CYCLE_S
"""[s of sim time] how far the decider lets the sim run past its latest decision by default (``--pace-lead``):
one cycle is lock-step, the sim runs to the next cycle and waits there for its decision, so sim-time figures
do not depend on how fast the machine decides."""
HEARTBEAT_PERIOD_S = 0.5
"""[s of wall time] between two heartbeats."""
FAILING_WINDOW_S = 5.0
"""[s of wall time] a node whose handlers raised within this window reports itself ``failing``."""
STUCK_S = 60.0
"""[s of wall time] a handler busy with one message for longer makes the node ``unhealthy`` (stuck)."""
RESTART_BACKOFF_S = (0.5, 8.0)
"""[s] first and longest wait before a dead worker thread is started again (doubling in between)."""
MAX_SIM_RATE = 200.0
"""Sim seconds per wall second no sim reaches: a stamp further ahead of the clock than this rate allows
since the clock last advanced (plus ``STAMP_SLACK_S``) is a stamp from the future, and rejected."""
STAMP_SLACK_S = 2.0
"""[s of sim time] how far ahead of the newest clock a message may be stamped (the clock is published at 50 Hz
of sim time; other messages of the same instant may arrive first)."""


def routed_rpc_names() -> set[str]:
    """The rpc names this process answers through the supervisor's router (from ``SAPLING_ROUTED_RPC``)."""
    return {n for n in os.environ.get(ROUTED_RPC_ENV, "").split(",") if n}


M = TypeVar("M", bound=m.Message)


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
    """At most one log line per key every ``period`` seconds (counts what it held back)."""

    def __init__(self, period: float = 5.0) -> None:
        self.period = period
        self.last: dict[str, float] = {}
        self.held: Counter[str] = Counter()
        self._lock = threading.Lock()

    def allow(self, key: str) -> tuple[bool, int]:
        """(whether to log now, how many were held back since the last line of this key)."""
        now = time.monotonic()
        with self._lock:
            if now - self.last.get(key, -1e9) >= self.period:
                self.last[key] = now
                return True, self.held.pop(key, 0)
            self.held[key] += 1
            return False, 0


def _sample_bytes(z: Any) -> bytes | None:
    return None if z is None else z.to_bytes()


class Node:
    """One running service instance on the bus."""

    def __init__(self, service: str, bus: BusConfig | None = None, *, impl: str = "",
                 instance: str | None = None, stats_period_s: float = 1.0, handle_signals: bool = True,
                 heartbeat_period_s: float = HEARTBEAT_PERIOD_S) -> None:
        self.bus = bus or BusConfig.from_env()
        self.role = service  # what it is (its certificate's identity); ``service``: which one, on the bus
        # a fleet robot's copy of a per-robot service is <role>-<robot> (the launch file's for_fleet names it)
        self.service = f"{service}-{self.bus.member}" if self.bus.member else service
        if self.bus.keys is not None and not self.bus.identity:
            self.bus = replace(self.bus, identity=service)  # a service shows its own certificate
        self.keys = Keys(self.bus.robot, self.bus.member or None)
        self.impl = impl
        self.instance = instance or os.environ.get(INSTANCE_ENV) or new_instance_id()
        self.log = setup_logging(self.service)
        self.stopping = threading.Event()
        self.sim_time_ns = 0
        self.clock_heard = threading.Event()  # set by the first clock message (the sim's routes are up)
        self.rejected: Counter[tuple[str, str]] = Counter()  # (relative key, reason) -> payloads rejected
        self.handler_errors = 0
        self.handled = 0
        self.last_handled_stamp_ns = 0
        self.dropped = 0  # items a service's own bounded queues dropped (see note_dropped)
        self.in_flight = 0  # requests being answered right now
        self.workers: list[threading.Thread] = []  # threads blocked on this node's queryables (joined at exit)
        self._stats_period = stats_period_s
        self._heartbeat_period = heartbeat_period_s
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
        self._clock_wall = time.monotonic()
        self._signal_fds: tuple[int, int] | None = None
        self._hold: tuple[int, float] | None = None  # the latest pace hold (stamp ns, lead s), kept up by a thread
        self._hold_started = False
        self._errors_at: deque[float] = deque(maxlen=64)  # wall times of recent handler errors
        self._last_error = ""
        self._dead: dict[str, str] = {}  # worker name -> why it is down (until it runs again)
        self._busy: dict[int, tuple[str, float]] = {}  # thread id -> (what it handles, since)

    # -- lifecycle ------------------------------------------------------------------------------
    def __enter__(self) -> Node:
        self._session = open_session(self.bus)
        if self._handle_signals and threading.current_thread() is threading.main_thread():
            self._install_signal_handlers()
        self.subscribe("clock", m.Clock, self._on_clock, count=False)
        self.spawn("stats", self._stats_loop)
        self.spawn("heartbeat", self._heartbeat_loop)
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

    # -- guarded threads ------------------------------------------------------------------------------
    def spawn(self, name: str, target: Callable[[], None], *, restart: bool = True) -> threading.Thread:
        """Run ``target`` in a daemon thread of this node. If it raises (or returns while the node is not
        stopping, for a ``restart`` thread) it is counted, logged with its traceback, the node reports itself
        unhealthy, and it is started again after a backoff (0.5 s doubling to 8 s) until the node stops."""

        def run() -> None:
            delay = RESTART_BACKOFF_S[0]
            while not self.stopping.is_set():
                with self._lock:
                    self._dead.pop(name, None)
                started = time.monotonic()
                try:
                    target()
                    if not restart or self.stopping.is_set():
                        return
                    why = "returned"
                except BaseException as exc:
                    if self.stopping.is_set():
                        return
                    why = f"died: {exc!r}"
                    self._count_handler_error(f"worker {name}", exc, traceback.format_exc())
                if not restart:
                    with self._lock:
                        self._dead[name] = f"thread {name} {why}"
                    return
                if time.monotonic() - started > 30.0:
                    delay = RESTART_BACKOFF_S[0]  # it ran a good while: start over from the short backoff
                with self._lock:
                    self._dead[name] = f"thread {name} {why}; restarting in {delay:.1f} s"
                self.log.error(f"thread {name} {why}; restarting it in {delay:.1f} s")
                if self.stopping.wait(delay):
                    return
                delay = min(delay * 2, RESTART_BACKOFF_S[1])

        thread = threading.Thread(target=run, name=name, daemon=True)
        thread.start()
        return thread

    def _count_handler_error(self, where: str, exc: BaseException, trace: str) -> None:
        with self._lock:
            self.handler_errors += 1
            self._errors_at.append(time.monotonic())
            self._last_error = f"{where}: {exc!r}"
            total = self.handler_errors
        ok, held = self._limiter.allow(f"handler:{where}")
        if ok:
            more = f" (+{held} more since the last report)" if held else ""
            self.log.error(f"{where} failed: {exc!r} ({total} handler errors so far){more}\n{trace}")

    def _guarded(self, where: str, stamp_ns: int, fn: Callable[[], Any]) -> tuple[bool, Any]:
        """Run one handler call: (True, its result), or (False, the exception's text) when it raised (counted,
        logged). The exception itself is not kept: its traceback would hold the handler's frames (and a Zenoh
        query in them, whose final reply then waited for the garbage collector)."""
        ident = threading.get_ident()
        with self._lock:
            self._busy[ident] = (where, time.monotonic())
        try:
            result = fn()
        except Exception as exc:  # the guard: a service survives a failing handler
            self._count_handler_error(where, exc, traceback.format_exc())
            return False, str(exc) or type(exc).__name__
        finally:
            with self._lock:
                self._busy.pop(ident, None)
        with self._lock:
            self.handled += 1
            self.last_handled_stamp_ns = max(self.last_handled_stamp_ns, int(stamp_ns))
        return True, result

    def _safe(self, what: str, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """A Zenoh callback that never raises into Zenoh: whatever ``fn`` raises is a counted handler error."""

        def callback(arg: Any) -> None:
            try:
                fn(arg)
            except Exception as exc:  # the guard around the guard: bookkeeping code must not escape either
                self._count_handler_error(what, exc, traceback.format_exc())

        return callback

    def health(self) -> tuple[str, str]:
        """(state, reason): ``unhealthy`` (a worker thread down or a handler stuck), ``failing`` (handlers
        raised in the last ``FAILING_WINDOW_S``) or ``ok``."""
        now = time.monotonic()
        with self._lock:
            if self._dead:
                return "unhealthy", "; ".join(sorted(self._dead.values()))
            stuck = [(what, now - since) for what, since in self._busy.values() if now - since > STUCK_S]
            if stuck:
                what, for_s = max(stuck, key=lambda s: s[1])
                return "unhealthy", f"stuck in {what} for {for_s:.0f} s"
            recent = sum(1 for t in self._errors_at if now - t <= FAILING_WINDOW_S)
            if recent:
                return "failing", (f"{recent} handler errors in the last {FAILING_WINDOW_S:g} s; "
                                   f"last: {self._last_error}")
        return "ok", ""

    # -- time -------------------------------------------------------------------------------------
    def _on_clock(self, msg: m.Clock) -> None:
        self.set_sim_time(msg.stamp_ns)
        self.clock_heard.set()

    def set_sim_time(self, stamp_ns: int) -> None:
        """Advance this node's sim time (the clock's callback, or the sim, which owns the clock)."""
        if stamp_ns > self.sim_time_ns:
            self.sim_time_ns = int(stamp_ns)
            self._clock_wall = time.monotonic()

    def now_ns(self) -> int:
        """Latest sim time heard on the clock [ns] (0 before the sim speaks)."""
        return self.sim_time_ns

    def _stamp_ahead(self, stamp_ns: int) -> str | None:
        """Why ``stamp_ns`` cannot be a real sim stamp yet (None if it can): it lies further ahead of the
        clock than the sim could have run since the clock last advanced."""
        if self.sim_time_ns == 0:
            return None  # no clock yet: the first one (a late joiner's) sets it
        ahead = (stamp_ns - self.sim_time_ns) / 1e9
        if ahead <= STAMP_SLACK_S:
            return None
        allowance = STAMP_SLACK_S + MAX_SIM_RATE * max(0.0, time.monotonic() - self._clock_wall)
        if ahead > allowance:
            return (f"stamped {stamp_ns / 1e9:.3f} s, {ahead:.1f} s ahead of the sim clock "
                    f"({self.sim_time_ns / 1e9:.3f} s); at most {allowance:.1f} s are possible")
        return None

    def hold_sim(self, stamp_ns: int, lead_s: float) -> None:
        """Pace the sim: it may run at most ``lead_s`` of sim time past ``stamp_ns`` (run/pace/<service>).

        A thread repeats the latest hold every :data:`PACE_HEARTBEAT_S` of wall time until the node
        closes, so the hold stands while this process is busy (a long decision, a blocking request);
        the sim lets go of a hold it has not heard for a few seconds (a decider that died)."""
        hold = (int(stamp_ns), float(lead_s))
        with self._lock:
            self._hold = hold
            start, self._hold_started = not self._hold_started, True
        self._publish_hold(hold)
        if start:
            self.spawn("pace", self._hold_loop)

    def _publish_hold(self, hold: tuple[int, float]) -> None:
        self.publish(self.keys.of("pace", self.service), m.PaceHold(stamp_ns=hold[0], lead_s=hold[1]))

    def _hold_loop(self) -> None:
        while not self.stopping.wait(PACE_HEARTBEAT_S):
            hold = self._hold
            if hold is not None:
                self._publish_hold(hold)  # publish() drops it quietly once the node is closing

    # -- the gate -----------------------------------------------------------------------------------
    def _spec(self, key: str) -> KeySpec | None:
        return self.keys.spec_of(key)

    def limit_of(self, spec: KeySpec | None) -> int:
        """The payload limit [bytes] of a key (the bus config's override, else the registry's)."""
        if spec is None:
            return self.bus.payload_limits.get("*", 64 * 1024)
        return self.bus.payload_limits.get(spec.name, spec.max_bytes)

    def reject(self, key: str, error: m.DecodeError) -> None:
        """Count (per key and reason) and log (rate limited) a payload that did not pass the gate."""
        rel = relative(key)
        with self._lock:
            self.rejected[(rel, error.kind)] += 1
            n = self.rejected[(rel, error.kind)]
        ok, held = self._limiter.allow(f"reject:{rel}:{error.kind}")
        if ok:
            more = f", +{held} since the last report" if held else ""
            self.log.warning(f"rejected a payload on {rel}: {error} ({error.kind}; {n} on this key so far{more})")

    def check_payload(self, key: str, payload: bytes, encoding: str | None, attachment: bytes | None,
                      expected: type[M] | None, spec: KeySpec | None = None) -> M:
        """The gate (see the module docstring): the checked message, or raises DecodeError."""
        spec = spec if spec is not None else self._spec(key)
        limit = self.limit_of(spec)
        if len(payload) > limit:
            raise m.DecodeError("too_large", f"a payload of {len(payload)} bytes is over this key's limit of {limit}")
        if expected is None:
            if spec is None:
                raise m.DecodeError("type", f"{key} is not a registered key")
            expected = spec.message  # type: ignore[assignment]
        msg = wire.decode(payload, expected, encoding=encoding, attachment=attachment)
        why = self._stamp_ahead(msg.stamp_ns)
        if why is not None:
            raise m.DecodeError("stamp", f"{type(msg).__name__} {why}")
        return msg

    # -- pub/sub ----------------------------------------------------------------------------------
    def _full(self, key: str) -> str:
        return key if "/" in key else getattr(self.keys, key)

    def _next_seq(self, full: str, msg: m.Message) -> None:
        with self._lock:
            self._seq[full] += 1
            if msg.seq == 0:
                msg.seq = self._seq[full]
            self._sent[full] += 1
        if msg.stamp_ns == 0:
            msg.stamp_ns = self.sim_time_ns

    def publish(self, key: str, msg: m.Message) -> None:
        """Publish ``msg`` on ``key`` (a registry name like "scan", or a full key); stamps sim time and the
        next sequence number unless already set. An invalid message raises DecodeError here, at its source."""
        full = self._full(key)
        self._next_seq(full, msg)
        payload, encoding = wire.encode(msg)
        if self._session is None and self.stopping.is_set():
            return  # closing: a callback still running may publish once more; nobody would hear it
        try:
            self.session.put(full, payload, encoding=encoding, attachment=wire.header(msg.seq, payload))
        except zenoh.ZError:
            if not self.stopping.is_set():
                raise

    def subscribe(self, key: str, msg_type: type[M] | None, callback: Callable[[M], None], *,
                  count: bool = True) -> None:
        """Call ``callback(msg)`` for each valid message on ``key`` (registry name, full key or wildcard).

        ``msg_type`` None: each key's registered type. Rejected payloads and callback exceptions are counted
        and logged, never raised."""
        self.subscribe_checked(key, msg_type, lambda _k, msg, _p: callback(msg), count=count)

    def subscribe_checked(self, key: str, msg_type: type[M] | None, callback: Callable[[str, M, bytes], None], *,
                          count: bool = True) -> None:
        """Like :meth:`subscribe`, with ``callback(key, msg, payload)``: the sample's key and exact payload
        bytes too (the recorder stores the payload as published)."""
        full = self._full(key)

        def on_sample(sample: zenoh.Sample) -> None:
            if sample.kind != zenoh.SampleKind.PUT:
                return
            k = str(sample.key_expr)
            if count:
                with self._lock:
                    self._received[k] += 1
            payload = sample.payload.to_bytes()
            try:
                msg = self.check_payload(k, payload, str(sample.encoding), _sample_bytes(sample.attachment), msg_type)
            except m.DecodeError as exc:
                self.reject(k, exc)
                return
            self._guarded(f"handler for {relative(k)}", msg.stamp_ns,
                          lambda: callback(k, msg, payload))

        self._keep.append(self.session.declare_subscriber(full, self._safe(f"subscriber of {full}", on_sample)))

    def subscribe_raw(self, key: str, callback: Callable[[str, bytes, str | None, bytes | None], None]) -> None:
        """Call ``callback(key, payload, encoding, attachment)`` with each sample on ``key`` unchecked, for a
        relay that hands samples to another thread (the recorder): it must pass each one through
        :meth:`check_payload` (and :meth:`reject` what fails) before using it. Counted in the stats;
        exceptions are guarded."""
        full = self._full(key)

        def on_sample(sample: zenoh.Sample) -> None:
            if sample.kind != zenoh.SampleKind.PUT:
                return
            k = str(sample.key_expr)
            with self._lock:
                self._received[k] += 1
            payload = sample.payload.to_bytes()
            self._guarded(f"raw handler for {k}", 0, lambda: callback(k, payload, str(sample.encoding),
                                                                       _sample_bytes(sample.attachment)))

        self._keep.append(self.session.declare_subscriber(full, self._safe(f"subscriber of {full}", on_sample)))

    def subscribe_liveliness(self, key: str, callback: Callable[[str, bool], None]) -> None:
        """Call ``callback(key, present)`` for every liveliness token on ``key`` (a wildcard), those already
        declared included; behind the same guard as every handler."""

        def on_sample(sample: zenoh.Sample) -> None:
            k = str(sample.key_expr)
            self._guarded(f"liveliness handler for {k}", 0,
                          lambda: callback(k, sample.kind == zenoh.SampleKind.PUT))

        self._keep.append(self.session.liveliness().declare_subscriber(
            key, self._safe(f"liveliness subscriber of {key}", on_sample), history=True))

    # -- requests ---------------------------------------------------------------------------------
    def serve(self, name: str, handler: Callable[[Any], m.Message], *, workers: int = 0, at: str = "") -> None:
        """Answer requests on ``rpc/<name>``: ``handler(request)`` gets the checked request (of the endpoint's
        registered type) and returns the reply; an exception (or a rejected request) becomes an
        :class:`ErrorReply` with its reason, never silence.

        ``workers`` 0 runs the handler in Zenoh's callback thread (fine for quick answers); ``workers`` > 0
        hands each query to one of that many guarded threads of this node (for handlers that block or wait on
        the bus themselves). When the supervisor routes ``name`` to this service (it lists it in
        ``SAPLING_ROUTED_RPC``), the node answers on its instance key instead and the supervisor forwards.
        ``at``: one more key chunk, for an endpoint per host (``rpc/agent/start/<host>``).
        """
        spec = QUERIES.get(name)
        if spec is None:
            raise AttributeError(f"no query endpoint {name!r}; registered: {', '.join(QUERIES)}")
        key = self.keys.query(name) + (f"/{at}" if at else "")
        listen = self.keys.instance_query(self.instance, name) if name in routed_rpc_names() else key

        def answer(query: zenoh.Query) -> None:
            with self._lock:
                self.in_flight += 1
            try:
                reply = self._handle(key, spec, query, handler)
                if reply.stamp_ns == 0:
                    reply.stamp_ns = self.sim_time_ns
                try:
                    payload, encoding = wire.encode(reply)
                except m.DecodeError as exc:  # the handler built an invalid reply: say so instead
                    self._count_handler_error(f"reply on {name}", exc, "")
                    why = f"{self.service} built an invalid reply: {exc}"
                    payload, encoding = wire.encode(m.ErrorReply(stamp_ns=self.sim_time_ns, reason=why))
                query.reply(listen, payload, encoding=encoding, attachment=wire.header(0, payload))
            finally:
                with self._lock:
                    self.in_flight -= 1

        def answer_and_close(query: zenoh.Query) -> None:
            try:
                answer(query)
            finally:
                query.drop()  # the final reply goes out now, not when the object is collected

        if workers <= 0:
            self._keep.append(self.session.declare_queryable(listen, self._safe(f"queryable {listen}",
                                                                                answer_and_close)))
            return
        queryable = self.session.declare_queryable(listen)
        self._keep.append(queryable)

        def work() -> None:
            while not self.stopping.is_set():
                try:
                    query = queryable.recv()
                except zenoh.ZError:  # the queryable was undeclared: the node is closing
                    if self.stopping.is_set():
                        return
                    raise
                try:
                    answer(query)
                finally:
                    query.drop()

        for i in range(workers):
            self.workers.append(self.spawn(f"serve-{name}-{i}", work))

    def _handle(self, key: str, spec: KeySpec, query: zenoh.Query, handler: Callable[[Any], m.Message]
                ) -> m.Message:
        rel = key.removeprefix(self.keys.prefix + "/")
        payload = query.payload
        try:
            if payload is None:
                raise m.DecodeError("missing", "the request has no payload")
            request = self.check_payload(key, payload.to_bytes(), str(query.encoding),
                                         _sample_bytes(query.attachment), spec.message, spec)
        except m.DecodeError as exc:
            self.reject(key, exc)
            return m.ErrorReply(stamp_ns=self.sim_time_ns, reason=f"bad request: {exc}")
        ok, reply = self._guarded(f"request on {rel}", request.stamp_ns, lambda: handler(request))
        if not ok:
            return m.ErrorReply(reason=f"{self.service} failed: {reply}")
        if not isinstance(reply, m.ErrorReply | spec.reply):  # type: ignore[arg-type]
            return m.ErrorReply(reason=f"{self.service} answered {rel} with a {type(reply).__name__}, "
                                       f"not a {spec.reply.__name__}")  # type: ignore[union-attr]
        return reply

    def request(self, name: str, msg: m.Message, timeout_s: float = 5.0, *, at: str = "") -> Any:
        """Send a request to ``rpc/<name>`` (``at``: one more key chunk, as in :meth:`serve`) and return the
        checked reply (of the endpoint's registered reply type); raises :class:`RequestError` with the
        server's reason, when the reply is rejected, or when nobody answers within ``timeout_s``."""
        if name not in QUERIES:
            raise AttributeError(f"no query endpoint {name!r}; registered: {', '.join(QUERIES)}")
        spec = QUERIES[name]
        key = self.keys.query(name) + (f"/{at}" if at else "")
        if msg.stamp_ns == 0:
            msg.stamp_ns = self.sim_time_ns
        payload, encoding = wire.encode(msg)
        replies = self.session.get(key, payload=payload, encoding=encoding, attachment=wire.header(0, payload),
                                   timeout=timeout_s, consolidation=zenoh.ConsolidationMode.NONE)
        for reply in replies:
            if reply.ok is None:
                err = reply.err
                text = err.payload.to_bytes().decode(errors="replace") if err is not None else "unknown error"
                raise RequestError(f"{key}: {text}")
            sample = reply.ok
            data, enc, att = sample.payload.to_bytes(), str(sample.encoding), _sample_bytes(sample.attachment)
            try:
                if enc == wire.encoding_of(m.ErrorReply):
                    out = wire.decode(data, m.ErrorReply, encoding=enc, attachment=att)
                    raise RequestError(f"{key}: {out.reason}")
                return self.check_payload(key, data, enc, att, spec.reply, spec)
            except m.DecodeError as exc:
                self.reject(key, exc)
                raise RequestError(f"{key}: the reply was rejected: {exc}") from None
        raise RequestError(f"{key}: no reply within {timeout_s:g} s (is the service running?)")

    # -- logs, stats, heartbeats ----------------------------------------------------------------------
    def _emit(self, level: str, text: str) -> None:
        if self._session is not None:
            with contextlib.suppress(Exception):  # logging must never take a service down
                self.publish(self.keys.of("log", self.service), m.LogLine(level=level, service=self.service,
                                                                          text=text[:100_000]))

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
        (``timings_ms``: the recording draws them)."""
        with self._lock:
            self._timings.setdefault(name, []).append(seconds)

    def note_dropped(self, n: int = 1) -> None:
        """Count items a bounded queue of this service dropped (they show in the stats)."""
        with self._lock:
            self.dropped += n

    def rates(self) -> dict[str, dict[str, float]]:
        """Messages sent and received per key since start."""
        with self._lock:
            return {"sent": dict(self._sent), "received": dict(self._received)}

    @property
    def rejected_total(self) -> int:
        with self._lock:
            return sum(self.rejected.values())

    def _stats_loop(self) -> None:
        last_sent: Counter[str] = Counter()
        last_recv: Counter[str] = Counter()
        last_t = time.monotonic()
        while not self.stopping.wait(self._stats_period):
            now = time.monotonic()
            dt = max(now - last_t, 1e-6)
            with self._lock:
                sent, recv = Counter(self._sent), Counter(self._received)
                timings = {f"{k}": round(1e3 * sorted(v)[len(v) // 2], 4) for k, v in self._timings.items() if v}
                self._timings = {}
                rejected = {f"{k}|{why}": n for (k, why), n in self.rejected.items()}
                errors, dropped = self.handler_errors, self.dropped
            last_sent, last_recv, last_t = sent, recv, now
            if self._session is None:
                return
            with contextlib.suppress(zenoh.ZError):  # the session may be closing
                self.publish(self.keys.of("stats", self.service), m.ServiceStats(
                    service=self.service, instance=self.instance, impl=self.impl, pid=os.getpid(),
                    cpu_s=time.process_time(),
                    rate_out={k: round((v - last_sent[k]) / dt, 2) for k, v in sent.items()},
                    rate_in={k: round((v - last_recv[k]) / dt, 2) for k, v in recv.items()},
                    timings_ms=timings, rejected=rejected, handler_errors=errors, dropped=dropped))

    def heartbeat(self) -> m.Heartbeat:
        """The heartbeat this node would send now."""
        state, reason = self.health()
        with self._lock:
            handled, last, errors = self.handled, self.last_handled_stamp_ns, self.handler_errors
            rejected = sum(self.rejected.values())
        return m.Heartbeat(service=self.service, instance=self.instance, pid=os.getpid(), state=state,
                           reason=reason[:10_000], handled=handled, last_handled_stamp_ns=last, rejected=rejected,
                           handler_errors=errors, wall_ns=time.time_ns())

    def _heartbeat_loop(self) -> None:
        while not self.stopping.wait(self._heartbeat_period):
            if self._session is None:
                return
            with contextlib.suppress(zenoh.ZError):
                self.publish(self.keys.of("health", self.service), self.heartbeat())

