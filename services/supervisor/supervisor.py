"""The supervisor: starts every service of a launch file, watches them, restarts, stops them all.

It is itself a bus node listening on the run's rendezvous endpoint, which every service connects to. Each
process it starts gets a secret instance id (:class:`~services.supervisor.instances.InstanceRegistry`); a
service counts as up once the liveliness token ``alive/<service>/<that id>`` appears, and tokens or
heartbeats under any other id are foreign: ignored, counted, logged.

Watching, per service:

* its process exits: restarted per its policy with exponential backoff (0.5 s doubling to 8 s);
* its token vanishes for longer than ``liveliness_grace_s`` while the process lives: killed and restarted;
* its heartbeat (``health/<service>``, every 0.5 s) stops for ``STALL_AFTER_S`` (3 s) while the process
  lives: shown as ``stalled`` (frozen, or starved of CPU), and killed and restarted when that lasts
  ``stall_restart_s`` (20 s by default); a heartbeat that comes back ends the stall;
* its heartbeat's own word: ``failing`` (handlers raising) or ``unhealthy`` (a worker thread down or stuck),
  shown in ``sapling status``.

When the service with ``role = "scenario"`` exits with code 0, the run is complete: everything is stopped
(SIGTERM, then SIGKILL after the service's grace period) and ``run`` returns 0 (3 when the recording was
truncated: the summary says at which sim time and why).

Requests it answers: ``rpc/status``, ``rpc/stop`` and ``rpc/swap``. It also routes the rpc endpoints a
service lists under ``routes`` to that service's current instance (:class:`~services.supervisor.router.RpcRouter`),
which is what lets ``sapling swap SERVICE IMPL`` replace a running planner without a dropped request: start the
new implementation, wait until it is ready, route new requests to it, let the old instance finish what it is
answering, then stop it. Nothing the supervisor writes (``status.json``, ``metrics.json``) can end the run: a
write error (a full disk) is reported once and the run goes on.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path
from typing import Any

from ..bus import BusConfig, Node
from ..bus import messages as m
from ..bus.node import INSTANCE_ENV, ROUTED_RPC_ENV
from ..runinfo import merge_metrics, write_json
from .instances import InstanceRegistry
from .launch import STALL_AFTER_S, LaunchError, LaunchFile, ServiceSpec
from .process import ChildProcess, ProcessState
from .remote import AgentLink, AgentUnavailable, RemoteProcess
from .router import RpcRouter

__all__ = ["EXIT_RECORDING_TRUNCATED", "Supervisor"]

BACKOFF_START_S = 0.5
BACKOFF_MAX_S = 8.0
SWAP_DRAIN_TIMEOUT_S = 120.0
"""[s] how long a swap waits for the old instance to answer the requests it already has."""
EXIT_RECORDING_TRUNCATED = 3
"""Exit code of a run that completed but whose recording had to stop early (a full or failing disk)."""
FOREIGN_LOG_PERIOD_S = 5.0
AGENT_WAIT_S = 120.0
"""[s] how long a run waits at its start for the agents of the hosts it places services on."""
AGENT_TIMEOUT_S = 60.0
"""[s] an agent gone this long (its host down, the agent killed and not restarted) ends the run."""
MAIN_HOST = "main"
"""The host column of a service the supervisor runs itself."""


def free_listen(endpoint: str) -> str:
    """Where a child listens: the same protocol and interface as the supervisor's endpoint, any free port."""
    proto, _, rest = endpoint.partition("/")
    host = rest.rpartition(":")[0] or "127.0.0.1"
    return f"{proto}/{host}:0"


class Supervisor:
    """Runs one launch file to completion (or until told to stop)."""

    def __init__(self, launch: LaunchFile, run_dir: Path, bus: BusConfig, values: dict[str, str], *,
                 child_bus: BusConfig | None = None, liveliness_grace_s: float = 3.0, echo: bool = True,
                 placement: dict[str, str] | None = None, agent_wait_s: float = AGENT_WAIT_S,
                 agent_timeout_s: float = AGENT_TIMEOUT_S) -> None:
        """``bus``: the supervisor's own session (it listens on the rendezvous endpoint); ``child_bus``: the
        config the services get through their environment (default: connect to ``bus.listen``);
        ``placement``: service -> host whose agent runs it (over the launch file's ``host`` fields)."""
        self.launch = launch
        self.run_dir = run_dir
        self.bus = bus
        self.child_bus = child_bus or self._child_bus(bus)
        self.values = {"python": sys.executable, "run_dir": str(run_dir), **values}
        self.liveliness_grace_s = liveliness_grace_s
        self.echo = echo
        placement = dict(placement or {})
        unknown = sorted(set(placement) - {s.name for s in launch.services})
        if unknown:
            raise LaunchError(f"--place names {', '.join(unknown)}, not a service of {launch.source}; services: "
                              f"{', '.join(s.name for s in launch.services)}")
        self.hosts = {s.name: placement.get(s.name, s.host) for s in launch.services}
        self.agent_wait_s = agent_wait_s
        self.agent_timeout_s = agent_timeout_s
        self.agents: AgentLink | None = None
        self.states = {s.name: ProcessState(s.name, impl=self._initial_impl(s), host=self.hosts[s.name] or MAIN_HOST)
                       for s in launch.services}
        for spec in launch.services:
            spec.argv(self._values_for(spec))  # every placeholder has a value: fail before anything starts
        self.children: dict[str, ChildProcess | RemoteProcess] = {}
        self.instances = InstanceRegistry()
        self.foreign_tokens = 0
        self._foreign_logged: dict[str, float] = {}
        self._lost_since: dict[str, float] = {}
        self._backoff: dict[str, float] = {}
        self._next_start: dict[str, float] = {}
        self._lock = threading.RLock()
        self._swap_lock = threading.Lock()
        self._swapping: dict[str, tuple[str, bool]] = {}  # service -> (the new instance, its token is up)
        self._write_failed: set[str] = set()
        self.recording: m.RecordingStatus | None = None
        self.router: RpcRouter | None = None
        self.done_reason = ""
        self.exit_code = 0
        self.t0 = time.monotonic()
        self.t_end: float | None = None  # when every child had stopped: the run's wall time is frozen there
        self._stop_event = threading.Event()

    def wall_time_s(self) -> float:
        """[s] of wall time since the supervisor started, up to the run's end once it ended: the one wall time
        of a run (status.json's ``uptime_s`` and ``wall_time_s``, metrics.json's ``wall_time_s``, and the
        ``wall_time_s`` of ``sapling explore --json``)."""
        return round((self.t_end or time.monotonic()) - self.t0, 3)

    def _initial_impl(self, spec: ServiceSpec) -> str:
        impl = spec.fill(spec.impl, self.values)
        if spec.impls and impl not in spec.impls:
            raise LaunchError(f"{self.launch.source}: service {spec.name}: impl {impl!r} is not one of its impls: "
                              f"{', '.join(spec.impls)}")
        return impl

    def _values_for(self, spec: ServiceSpec, impl: str | None = None) -> dict[str, str]:
        return {**self.values, "impl": impl if impl is not None else self.states[spec.name].impl}

    # -- output -----------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        if self.echo:
            print(f"[sapling] {text}", flush=True)

    # -- liveliness and heartbeats -----------------------------------------------------------------
    def _foreign(self, what: str, service: str, instance: str) -> None:
        with self._lock:
            self.foreign_tokens += 1
            now = time.monotonic()
            if now - self._foreign_logged.get(service, -1e9) < FOREIGN_LOG_PERIOD_S:
                return
            self._foreign_logged[service] = now
        self.say(f"ignored a {what} for {service} from instance {instance!r}, which this supervisor did not start "
                 f"({self.foreign_tokens} foreign so far)")

    def _on_alive(self, key: str, present: bool) -> None:
        parts = key.split("/")
        if len(parts) < 5 or parts[-3] != "alive":
            return
        service, instance = parts[-2], parts[-1]
        if service.startswith("agent-") and self.agents is not None:
            self.agents.on_alive(service.removeprefix("agent-"), instance, present)
            return
        with self._lock:
            if service not in self.states:
                return
            if not self.instances.token(service, instance, present):
                if present:
                    self._foreign("liveliness token", service, instance)
                return
            st = self.states[service]
            if present:
                swap = self._swapping.get(service)
                if swap is not None and swap[0] == instance:
                    self._swapping[service] = (instance, True)  # the swap routes to it when it is ready
                    return
                if instance != st.instance:
                    return  # an old instance's late token
                if st.state == "starting":
                    st.state, st.ready_at = "ready", time.monotonic()
                if self.router is not None:
                    self.router.set_current(service, instance)
                self._lost_since.pop(service, None)
            else:
                if self.router is not None:
                    others = self.instances.alive(service) - {instance}
                    self.router.drop_instance(service, instance, fallback=next(iter(sorted(others)), None))
                if instance == st.instance and st.state in ("ready", "stalled"):
                    self._lost_since[service] = time.monotonic()

    def _on_heartbeat(self, msg: m.Heartbeat) -> None:
        with self._lock:
            st = self.states.get(msg.service)
            if st is None:
                return
            if not self.instances.is_own(msg.service, msg.instance):
                self._foreign("heartbeat", msg.service, msg.instance)
                return
            if msg.instance != st.instance:
                return  # the old instance of a swap, still draining
            st.heartbeat_at = time.monotonic()
            st.health, st.health_reason = msg.state, msg.reason
            st.handled, st.rejected, st.handler_errors = msg.handled, msg.rejected, msg.handler_errors
            if st.state == "stalled":
                stalled = time.monotonic() - (st.stalled_since or time.monotonic())
                st.state, st.stalled_since = "ready", None
                self.say(f"{msg.service} is back: a heartbeat after {stalled:.1f} s stalled")

    def _on_stats(self, msg: m.ServiceStats) -> None:
        with self._lock:
            st = self.states.get(msg.service)
            if st is not None and msg.instance == st.instance and self.instances.is_own(msg.service, msg.instance):
                st.cpu_s = msg.cpu_s
                st.rate_out_hz = round(sum(msg.rate_out.values()), 2)

    def _on_recording(self, msg: m.RecordingStatus) -> None:
        with self._lock:
            before = self.recording.state if self.recording is not None else "recording"
            self.recording = msg
        if msg.state == "truncated" and before != "truncated":
            self.say(f"the recording stopped at sim time {msg.last_written_stamp_ns / 1e9:.1f} s: {msg.reason}; "
                     "the run goes on")

    # -- processes --------------------------------------------------------------------------------
    def _spawn(self, spec: ServiceSpec, impl: str | None = None) -> tuple[ChildProcess | RemoteProcess, str]:
        """Start a process of ``spec`` (here, or through the agent of its host); raises AgentUnavailable when
        that agent is not on the bus, RuntimeError when the process cannot start."""
        instance = self.instances.issue(spec.name)
        env = {**self.child_bus.env(), **spec.env, INSTANCE_ENV: instance}
        if spec.routes:
            env[ROUTED_RPC_ENV] = ",".join(spec.routes)
        argv, log = spec.argv(self._values_for(spec, impl)), self.run_dir / "logs" / f"{spec.name}.log"
        host = self.hosts[spec.name]
        child: ChildProcess | RemoteProcess
        if host:
            assert self.agents is not None
            child = RemoteProcess(self.agents, host, spec.name, argv, env, log, spec.grace_s)
        else:
            child = ChildProcess(spec.name, argv, env, log, spec.grace_s)
        try:
            child.start()
        except AgentUnavailable:
            self.instances.retire(instance)
            raise
        except (OSError, RuntimeError) as exc:
            self.instances.retire(instance)
            raise RuntimeError(f"could not start {spec.name}: {exc}") from exc
        return child, instance

    def _start(self, spec: ServiceSpec, *, first: bool = False) -> None:
        old = self.states[spec.name].instance
        self.instances.retire(old)
        try:
            child, instance = self._spawn(spec)
        except AgentUnavailable as exc:
            if first:
                with self._lock:
                    self.states[spec.name].state = "failed"
                    self.states[spec.name].last_reason = str(exc)
                return
            with self._lock:  # no backoff, no restart counted: it starts the moment its agent is back
                st = self.states[spec.name]
                st.state, st.last_reason, st.stalled_since = "waiting", f"waiting for its agent: {exc}", None
            self.say(f"{spec.name} waits for the agent on host {self.hosts[spec.name]}: {exc}")
            return
        except RuntimeError as exc:
            with self._lock:
                self.states[spec.name].state = "failed"
                self.states[spec.name].last_reason = str(exc)
            self.say(str(exc))
            return
        # a token lost by the previous process must not count against this one (it was killed 3 s into a
        # slow start when the old token's loss had been noted before its exit was)
        self._lost_since.pop(spec.name, None)
        with self._lock:
            self.children[spec.name] = child
            st = self.states[spec.name]
            st.state, st.pid, st.started_at = "starting", child.pid, time.monotonic()
            st.exit_code, st.ready_at = None, None
            st.instance, st.heartbeat_at, st.stalled_since = instance, None, None
            st.health, st.health_reason = "", ""
            if not spec.wait_ready:
                st.state = "ready"

    def _wait_ready(self, spec: ServiceSpec) -> bool:
        end = time.monotonic() + spec.ready_timeout_s
        while time.monotonic() < end:
            if self.states[spec.name].state == "ready":
                return True
            if self.states[spec.name].state == "failed":
                return False
            code = self.children[spec.name].poll()
            if code is not None:
                self.states[spec.name].last_reason = f"exited with code {code} before it was ready"
                return False
            time.sleep(0.05)
        self.states[spec.name].last_reason = f"no liveliness token within {spec.ready_timeout_s:g} s"
        return False

    def _restart_later(self, spec: ServiceSpec, reason: str) -> None:
        st = self.states[spec.name]
        delay = self._backoff.get(spec.name, BACKOFF_START_S)
        self._backoff[spec.name] = min(delay * 2, BACKOFF_MAX_S)
        self._next_start[spec.name] = time.monotonic() + delay
        st.state, st.last_reason, st.stalled_since = "backoff", reason, None
        self.instances.retire(st.instance)
        self.say(f"{spec.name} {reason}; restarting in {delay:.1f} s (restart {st.restarts + 1})")

    def _check(self, spec: ServiceSpec) -> None:
        st = self.states[spec.name]
        child = self.children.get(spec.name)
        now = time.monotonic()
        if st.state == "backoff":
            if now >= self._next_start[spec.name]:
                st.restarts += 1
                self._start(spec)
            return
        if st.state == "waiting":
            if self.agents is not None and self.agents.is_present(self.hosts[spec.name]):
                self._start(spec)
            return
        if child is None or st.state in ("stopped", "failed", "exited"):
            return
        code = child.poll()
        if code is not None:
            st.exit_code = code
            if spec.role == "scenario" and code == 0:
                self.done_reason = f"scenario {spec.name} finished"
                st.state = "exited"
                return
            why = getattr(child, "lost_reason", "") or f"exited with code {code}"
            if spec.restart == "always" or (spec.restart == "on-failure" and code != 0):
                self._restart_later(spec, why)
            else:
                st.state = "exited" if code == 0 else "failed"
                if spec.role == "scenario":
                    self.done_reason = f"scenario {spec.name} failed: it {why}"
                    self.exit_code = 1
            return
        lost = self._lost_since.get(spec.name)
        if lost is not None and now - lost > self.liveliness_grace_s and spec.wait_ready:
            self._lost_since.pop(spec.name, None)
            child.kill()
            why = f"lost its liveliness token for {now - lost:.1f} s"
            if st.state == "stalled":  # a frozen process: Zenoh drops its token when its lease (10 s) expires
                why = f"was stalled (no heartbeat for {st.heartbeat_age(now):.1f} s) and {why}"
            self._restart_later(spec, f"{why} (process killed)")
        elif st.state == "starting" and st.started_at and now - st.started_at > spec.ready_timeout_s:
            child.kill()
            self._restart_later(spec, f"was not ready within {spec.ready_timeout_s:g} s")
        elif spec.heartbeat and spec.wait_ready and st.state in ("ready", "stalled"):
            self._check_heartbeat(spec, st, child, now)

    def _check_heartbeat(self, spec: ServiceSpec, st: ProcessState, child: ChildProcess, now: float) -> None:
        age = st.heartbeat_age(now)
        if age <= STALL_AFTER_S:
            return
        if st.state == "ready":
            st.state, st.stalled_since = "stalled", now - age
            st.last_reason = (f"no heartbeat for {age:.1f} s while its process {st.pid} lives (frozen, or starved "
                              "of CPU)")
            self.say(f"{spec.name} is stalled: {st.last_reason}; it is restarted if that lasts "
                     f"{spec.stall_restart_s:g} s")
        elif age > spec.stall_restart_s:
            child.kill()
            self._restart_later(spec, f"sent no heartbeat for {age:.1f} s (stalled; process killed)")

    # -- requests ---------------------------------------------------------------------------------
    def status(self) -> m.StatusReply:
        """What ``sapling status`` shows."""
        now = time.monotonic()
        with self._lock:
            rows = [m.ServiceStatus(
                name=st.name, state=st.state, pid=st.pid or 0, restarts=st.restarts, swaps=st.swaps,
                uptime_s=round(st.uptime(now), 2), exit_code=st.exit_code, last_reason=st.last_reason, impl=st.impl,
                instance=st.instance or "", cpu_s=st.cpu_s, rejected=st.rejected, handler_errors=st.handler_errors,
                health=st.health + (f": {st.health_reason}" if st.health_reason else ""),
                heartbeat_age_s=round(st.heartbeat_age(now), 2) if st.state in ("ready", "stalled") else 0.0,
                host=st.host, rate_out_hz=st.rate_out_hz, handled=st.handled) for st in self.states.values()]
            rec = self._recording_text()
            foreign = self.foreign_tokens
        return m.StatusReply(run=self.launch.name, run_dir=str(self.run_dir), uptime_s=self.wall_time_s(),
                             services=rows, recording=rec, foreign_tokens=foreign)

    def _recording_text(self) -> str:
        rec = self.recording
        if rec is None:
            return ""
        if rec.state == "truncated":
            return (f"truncated at sim time {rec.last_written_stamp_ns / 1e9:.1f} s: {rec.reason} ({rec.written} "
                    f"messages written in {rec.segments} segment(s))")
        return f"{rec.state}: {rec.written} messages in {rec.segments} segment(s) in {rec.directory}"

    def _on_status(self, _req: m.StatusRequest) -> m.StatusReply:
        return self.status()

    def _on_swap(self, req: m.SwapRequest) -> m.SwapReply:
        """Replace the service's implementation (blocks until done)."""
        name, impl = req.service, req.impl
        spec = next((sp for sp in self.launch.services if sp.name == name), None)
        if spec is None:
            swappable = [sp.name for sp in self.launch.services if sp.swappable]
            raise ValueError(f"no service {name!r} in this run; swappable: {', '.join(swappable) or 'none'}")
        if not spec.swappable:
            raise ValueError(f"service {name!r} has no alternative implementations (no 'impls' in the launch file)")
        if impl not in spec.impls:
            raise ValueError(f"{name} has no implementation {impl!r}; choose one of: {', '.join(spec.impls)}")
        with self._swap_lock:
            return self._swap(spec, impl)

    def _swap(self, spec: ServiceSpec, impl: str) -> m.SwapReply:
        st = self.states[spec.name]
        old_impl = st.impl
        if st.state != "ready":
            raise ValueError(f"{spec.name} is {st.state}, not ready: try again when it is up")
        if impl == old_impl:
            return m.SwapReply(service=spec.name, impl=impl, previous=old_impl, changed=False, pid=st.pid or 0)
        t0 = time.monotonic()
        self.say(f"swapping {spec.name}: {old_impl} -> {impl}")
        new, new_instance = self._spawn(spec, impl)
        with self._lock:
            self._swapping[spec.name] = (new_instance, False)
        up = False
        end = time.monotonic() + spec.ready_timeout_s
        while time.monotonic() < end and not up:
            with self._lock:
                up = self._swapping[spec.name][1]
            if not up:
                if new.poll() is not None:
                    break
                time.sleep(0.02)
        if not up:
            with self._lock:
                self._swapping.pop(spec.name, None)
            code = new.poll()
            new.kill()
            self.instances.retire(new_instance)
            why = f"exited with code {code}" if code is not None else f"not ready within {spec.ready_timeout_s:g} s"
            raise RuntimeError(f"the new {spec.name} ({impl}) {why}; still using {old_impl}. Its log: "
                               f"{new.log_path}\n{new.tail()}")
        with self._lock:
            self._swapping.pop(spec.name, None)
            old_child, old_instance = self.children[spec.name], st.instance
            self.children[spec.name] = new
            st.impl, st.pid, st.instance, st.started_at, st.ready_at = impl, new.pid, new_instance, t0, time.monotonic()
            st.heartbeat_at = None
            if self.router is not None:
                self.router.set_current(spec.name, new_instance)
        drained = self.router.wait_idle(old_instance, SWAP_DRAIN_TIMEOUT_S) if (self.router and old_instance) else True
        old_child.stop()
        self.instances.retire(old_instance)
        with self._lock:
            st.swaps += 1
        took = time.monotonic() - t0
        self.say(f"{spec.name} now runs {impl} (pid {new.pid}); the old instance "
                 f"{'answered everything it had' if drained else 'was stopped with requests unanswered'}, "
                 f"swap took {took:.2f} s")
        return m.SwapReply(service=spec.name, impl=impl, previous=old_impl, changed=True, pid=new.pid or 0,
                           drained=drained, swap_s=round(took, 3))

    def _on_stop(self, req: m.StopRequest) -> m.StopReply:
        self.done_reason = "stopped by request (sapling stop)" + (f": {req.reason}" if req.reason else "")
        self._stop_event.set()
        return m.StopReply(stopping=True)

    # -- files ------------------------------------------------------------------------------------
    def _write(self, name: str, write: Any) -> None:
        """Run ``write()``; a write error is reported once per file and never ends the run."""
        try:
            write()
        except OSError as exc:
            if name not in self._write_failed:
                self._write_failed.add(name)
                self.say(f"cannot write {self.run_dir / name}: {exc.strerror or exc}; the run goes on without it")
        else:
            if name in self._write_failed:
                self._write_failed.discard(name)
                self.say(f"{self.run_dir / name} is written again")

    def _write_status(self) -> None:
        def write() -> None:
            status = self.status().to_dict()
            write_json(self.run_dir / "status.json", {**status, "wall_time_s": status["uptime_s"]})

        self._write("status.json", write)

    # -- the run ----------------------------------------------------------------------------------
    @staticmethod
    def _child_bus(bus: BusConfig) -> BusConfig:
        """What the services get: connect to where the supervisor listens (peers; gossip finds the rest) and to
        the routers the supervisor connects to (``--router``): a Zenoh router relays between a peer linked to
        it and its clients (the other hosts' agents and services), not between peers that cannot reach each
        other, so each local peer links to it."""
        return BusConfig(robot=bus.robot, listen=(free_listen(bus.listen[0]),), connect=(*bus.listen, *bus.connect),
                         config_file=bus.config_file, payload_limits=bus.payload_limits, keys=bus.keys)

    def run(self, max_wall_s: float | None = None) -> int:
        """Start everything, watch until done or stopped, stop everything; returns the exit code."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        with Node("supervisor", self.bus, impl="supervisor") as node:
            self._stop_event = node.stopping
            if self._placed_hosts():
                join = f"--router {self.bus.connect[0]}" if self.bus.connect else f"--endpoint {self.bus.listen[0]}"
                self.agents = AgentLink(node, node.instance, sys.executable, self.run_dir, join, self.say)
            node.subscribe_liveliness(f"{node.keys.prefix}/alive/**", self._on_alive)
            node.subscribe(node.keys.of("health", "**"), m.Heartbeat, self._on_heartbeat, count=False)
            node.subscribe(node.keys.of("stats", "**"), m.ServiceStats, self._on_stats, count=False)
            node.subscribe("recording", m.RecordingStatus, self._on_recording, count=False)
            node.serve("status", self._on_status)
            node.serve("stop", self._on_stop)
            node.serve("swap", self._on_swap, workers=1)
            self.router = RpcRouter(node, log=self.say)
            for spec in self.launch.services:
                for rpc in spec.routes:
                    self.router.add(rpc, spec.name)
            node.ready()
            try:
                if not self._meet_agents(node):
                    return 1  # (the finally block still runs)
                for spec in self.launch.services:
                    where = f" on host {self.hosts[spec.name]}" if self.hosts[spec.name] else ""
                    self.say(f"starting {spec.name}{where}: {' '.join(spec.argv(self._values_for(spec))[1:])}")
                    self._start(spec, first=True)
                    if spec.wait_ready and not self._wait_ready(spec):
                        child = self.children.get(spec.name)
                        self.done_reason = f"{spec.name} did not start: {self.states[spec.name].last_reason}"
                        tail = f"; last lines of {child.log_path}:\n{child.tail()}" if child is not None else ""
                        self.say(f"{self.done_reason}{tail}")
                        self.exit_code = 1
                        return 1  # (the finally block still runs)
                    self.say(f"{spec.name} is up (pid {self.states[spec.name].pid}{where})")
                self.say("every service is up: the run starts")
                last_status = 0.0
                while not node.stopping.is_set() and not self.done_reason:
                    with self._lock:
                        for spec in self.launch.services:
                            self._check(spec)
                    self._check_agents()
                    if time.monotonic() - last_status > 1.0:
                        self._write_status()
                        # repeated, so a restarted service hears it too
                        node.publish("run_state", m.RunState(state="running"))
                        last_status = time.monotonic()
                    if max_wall_s is not None and time.monotonic() - self.t0 > max_wall_s:
                        self.done_reason = f"wall-time limit of {max_wall_s:g} s reached"
                        self.exit_code = 1
                    node.stopping.wait(0.1)
                if not self.done_reason:
                    self.done_reason = "interrupted (SIGINT/SIGTERM)"
                    self.exit_code = 130
            finally:
                self.stop_all()
                self._collect()
                self._finish()
        return self.exit_code  # after _finish: a truncated recording sets it

    # -- agents -----------------------------------------------------------------------------------
    def _placed_hosts(self) -> set[str]:
        return {h for h in self.hosts.values() if h}

    def _meet_agents(self, node: Node) -> bool:
        """Follow the agents of the hosts services are placed on, and wait for them all; False (the run
        ends) when one does not come within ``agent_wait_s``."""
        hosts = self._placed_hosts()
        if self.agents is None:
            return True
        missing = self.agents.wait_for(hosts, self.agent_wait_s, node.stopping)
        if node.stopping.is_set():
            self.done_reason = "interrupted (SIGINT/SIGTERM) while waiting for the agents"
            self.exit_code = 130
            return False
        if missing:
            placed = {h: [n for n, host in self.hosts.items() if host == h] for h in sorted(missing)}
            self.done_reason = (f"no agent came within {self.agent_wait_s:g} s for "
                                + "; ".join(f"host {h} (services {', '.join(s)}): start it there with "
                                            f"{self.agents.hint(h)}" for h, s in placed.items()))
            self.say(self.done_reason)
            self.exit_code = 1
            return False
        self.say(f"every agent is here: {', '.join(sorted(hosts))}")
        return True

    def _check_agents(self) -> None:
        """End the run when an agent has been gone for ``agent_timeout_s``."""
        if self.agents is None:
            return
        for host in sorted(self._placed_hosts()):
            gone = self.agents.absent_for(host)
            if gone > self.agent_timeout_s and not self.done_reason:
                lost = [n for n, h in self.hosts.items() if h == host]
                self.done_reason = (f"the agent on host {host} has been gone for {gone:.0f} s, so "
                                    f"{', '.join(lost)} cannot run (restart it there: {self.agents.hint(host)})")
                self.exit_code = 1

    def _collect(self) -> None:
        """After the run: every agent stops what is left of it, and sends its metrics and logs here."""
        if self.agents is None:
            return
        for host in sorted(self._placed_hosts()):
            self.agents.stop(host, "", kill=False, timeout_s=30.0)
            got = self.agents.collect(host)
            if got:
                self.say(f"fetched {len(got)} file(s) from host {host}: {', '.join(sorted(got))}")

    def _finish(self) -> None:
        """After every child stopped: the files and the last words (never raises on a write error)."""
        self.t_end = time.monotonic()
        rec = self.recording
        if rec is not None and rec.state == "truncated" and self.exit_code == 0:
            self.exit_code = EXIT_RECORDING_TRUNCATED
        self._write_status()
        self._write("metrics.json", self._write_metrics)
        self.say(f"run ended: {self.done_reason or 'stopped'}")
        if rec is not None and rec.state == "truncated":
            self.say(f"the recording is truncated: it stopped at sim time {rec.last_written_stamp_ns / 1e9:.1f} s "
                     f"({rec.reason}); what it wrote before is readable (exit code {EXIT_RECORDING_TRUNCATED})")

    def _write_metrics(self) -> None:
        services = {st.name: {"host": st.host, "restarts": st.restarts, "swaps": st.swaps, "impl": st.impl,
                              "rejected": st.rejected, "handler_errors": st.handler_errors, "cpu_s": st.cpu_s,
                              "exit_code": st.exit_code, "state": st.state} for st in self.states.values()}
        doc: dict[str, Any] = {"run": self.launch.name, "done_reason": self.done_reason,
                               "wall_time_s": self.wall_time_s(), "services": services,
                               "foreign_tokens": self.foreign_tokens, "exit_code": self.exit_code}
        if self.recording is not None:
            rec = self.recording
            doc["recording"] = {"state": rec.state, "reason": rec.reason, "written": rec.written,
                                "rejected": rec.rejected, "dropped": rec.dropped, "write_errors": rec.write_errors,
                                "segments": rec.segments, "last_written_sim_s": rec.last_written_stamp_ns / 1e9}
        if self.router is not None:
            doc["router"] = {"forwarded": dict(self.router.forwarded), "failed": dict(self.router.failed)}
        merge_metrics(self.run_dir, doc)

    def stop_all(self) -> None:
        """Stop every child, the last started first (the recorder is usually first started, so it hears the
        end)."""
        for name in reversed(list(self.children)):
            child = self.children[name]
            code = child.stop()
            if child.killed:
                self.say(f"{name} did not stop within {child.grace_s:g} s of SIGTERM and was killed; whatever it "
                         f"had not written is lost (see {child.log_path})")
            st = self.states[name]
            if st.state not in ("failed", "exited"):
                st.state = "stopped"
            st.exit_code = code if st.exit_code is None else st.exit_code
