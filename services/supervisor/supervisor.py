"""The supervisor: starts every service of a launch file, watches them, restarts, stops them all.

It is itself a bus node listening on the run's rendezvous endpoint, which every service connects to.
A service counts as up once its liveliness token ``alive/<service>/<instance>`` appears. A service
whose process exits, or whose token vanishes for longer than ``liveliness_grace_s`` while its process
lives on, is restarted per its policy with exponential backoff (0.5 s doubling to 8 s). When the
service with ``role = "scenario"`` exits with code 0, the run is complete: everything is stopped
(SIGTERM, then SIGKILL after the service's grace period) and ``run`` returns 0.

Requests it answers: ``rpc/status`` (JSON of every service), ``rpc/stop`` and ``rpc/swap``. It also
routes the rpc endpoints a service lists under ``routes`` to that service's current instance
(:class:`~services.supervisor.router.RpcRouter`), which is what lets ``sapling swap SERVICE IMPL`` replace
a running planner without a dropped request: start the new implementation, wait until it is ready,
route new requests to it, let the old instance finish what it is answering, then stop it.
"""

from __future__ import annotations

import contextlib
import json
import sys
import threading
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import zenoh

from ..bus import BusConfig, Node
from ..bus import messages as m
from ..bus.node import ROUTED_RPC_ENV
from ..runinfo import merge_metrics
from .launch import LaunchError, LaunchFile, ServiceSpec
from .process import ChildProcess, ProcessState
from .router import RpcRouter

__all__ = ["Supervisor"]

BACKOFF_START_S = 0.5
BACKOFF_MAX_S = 8.0
SWAP_DRAIN_TIMEOUT_S = 120.0
"""[s] how long a swap waits for the old instance to answer the requests it already has."""


def _instance_pid(instance: str) -> int | None:
    """The pid inside an instance id ``<pid>-<hex>`` (None for another form)."""
    head = instance.split("-", 1)[0]
    return int(head) if head.isdigit() else None


class Supervisor:
    """Runs one launch file to completion (or until told to stop)."""

    def __init__(self, launch: LaunchFile, run_dir: Path, bus: BusConfig, values: dict[str, str], *,
                 child_bus: BusConfig | None = None, liveliness_grace_s: float = 3.0, echo: bool = True) -> None:
        """``bus``: the supervisor's own session (it listens on the rendezvous endpoint); ``child_bus``: the
        config the services get through their environment (default: connect to ``bus.listen``)."""
        self.launch = launch
        self.run_dir = run_dir
        self.bus = bus
        self.child_bus = child_bus or BusConfig(robot=bus.robot, listen=("tcp/127.0.0.1:0",), connect=bus.listen,
                                                config_file=bus.config_file)
        self.values = {"python": sys.executable, "run_dir": str(run_dir), **values}
        self.liveliness_grace_s = liveliness_grace_s
        self.echo = echo
        self.states = {s.name: ProcessState(s.name, impl=self._initial_impl(s)) for s in launch.services}
        for spec in launch.services:
            spec.argv(self._values_for(spec))  # every placeholder has a value: fail before anything starts
        self.children: dict[str, ChildProcess] = {}
        self._alive: dict[str, set[str]] = {s.name: set() for s in launch.services}
        self._lost_since: dict[str, float] = {}
        self._backoff: dict[str, float] = {}
        self._next_start: dict[str, float] = {}
        self._lock = threading.RLock()
        self._swap_lock = threading.Lock()
        self._swapping: dict[str, tuple[int, str | None]] = {}  # service -> (new pid, its instance once ready)
        self.router: RpcRouter | None = None
        self.done_reason = ""
        self.exit_code = 0
        self.t0 = time.monotonic()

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

    # -- liveliness -------------------------------------------------------------------------------
    def _on_alive(self, sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")
        if len(parts) < 5 or parts[-3] != "alive":
            return
        service, instance = parts[-2], parts[-1]
        with self._lock:
            if service not in self._alive:
                return
            st = self.states[service]
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive[service].add(instance)
                swap = self._swapping.get(service)
                if swap is not None and _instance_pid(instance) == swap[0]:
                    self._swapping[service] = (swap[0], instance)  # the swap routes to it when it is ready
                    return
                st.instance = instance
                if st.state == "starting":
                    st.state, st.ready_at = "ready", time.monotonic()
                if self.router is not None:
                    self.router.set_current(service, instance)
                self._lost_since.pop(service, None)
            else:
                self._alive[service].discard(instance)
                if self.router is not None:
                    self.router.drop_instance(service, instance)
                if not self._alive[service] and st.state == "ready":
                    self._lost_since[service] = time.monotonic()

    def _on_stats(self, msg: m.ServiceStats) -> None:
        with self._lock:
            st = self.states.get(msg.service)
            if st is not None and st.pid == msg.pid:
                st.cpu_s, st.decode_errors = msg.cpu_s, msg.decode_errors
                with contextlib.suppress(ValueError):
                    st.rates = json.loads(msg.rates_json)

    # -- processes --------------------------------------------------------------------------------
    def _spawn(self, spec: ServiceSpec, impl: str | None = None) -> ChildProcess:
        env = {**self.child_bus.env(), **spec.env}
        if spec.routes:
            env[ROUTED_RPC_ENV] = ",".join(spec.routes)
        child = ChildProcess(spec.name, spec.argv(self._values_for(spec, impl)), env,
                             self.run_dir / "logs" / f"{spec.name}.log", spec.grace_s)
        child.start()
        return child

    def _start(self, spec: ServiceSpec) -> None:
        child = self._spawn(spec)
        pid = child.pid
        # a token lost by the previous process must not count against this one (it was killed 3 s into a
        # slow start when the old token's loss had been noted before its exit was)
        self._lost_since.pop(spec.name, None)
        with self._lock:
            self.children[spec.name] = child
            st = self.states[spec.name]
            st.state, st.pid, st.started_at, st.exit_code, st.ready_at = "starting", pid, time.monotonic(), None, None
            if not spec.wait_ready:
                st.state = "ready"

    def _wait_ready(self, spec: ServiceSpec) -> bool:
        end = time.monotonic() + spec.ready_timeout_s
        while time.monotonic() < end:
            if self.states[spec.name].state == "ready":
                return True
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
        st.state, st.last_reason = "backoff", reason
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
        if child is None or st.state in ("stopped", "failed"):
            return
        code = child.poll()
        if code is not None:
            st.exit_code = code
            if spec.role == "scenario" and code == 0:
                self.done_reason = f"scenario {spec.name} finished"
                st.state = "exited"
                return
            if spec.restart == "always" or (spec.restart == "on-failure" and code != 0):
                self._restart_later(spec, f"exited with code {code}")
            else:
                st.state = "exited" if code == 0 else "failed"
                if spec.role == "scenario":
                    self.done_reason = f"scenario {spec.name} failed with code {code}"
                    self.exit_code = 1
            return
        lost = self._lost_since.get(spec.name)
        if lost is not None and now - lost > self.liveliness_grace_s and spec.wait_ready:
            self._lost_since.pop(spec.name, None)
            child.kill()
            self._restart_later(spec, f"lost its liveliness token for {now - lost:.1f} s (process killed)")
        elif st.state == "starting" and st.started_at and now - st.started_at > spec.ready_timeout_s:
            child.kill()
            self._restart_later(spec, f"was not ready within {spec.ready_timeout_s:g} s")

    # -- requests ---------------------------------------------------------------------------------
    def status(self) -> dict[str, Any]:
        """The status document of ``sapling status --json``."""
        now = time.monotonic()
        with self._lock:
            services = []
            for st in self.states.values():
                d = asdict(st)
                d["uptime_s"] = round(st.uptime(now), 2)
                d.pop("started_at")
                d.pop("ready_at")
                services.append(d)
        return {"run": self.launch.name, "run_dir": str(self.run_dir), "uptime_s": round(now - self.t0, 2),
                "services": services}

    def _on_status(self, _req: m.JsonText) -> m.JsonText:
        return m.JsonText(text=json.dumps(self.status()))

    def _on_swap(self, req: m.JsonText) -> m.JsonText:
        """``{"service": NAME, "impl": IMPL}``: replace the service's implementation (blocks until done)."""
        data = req.data()
        name, impl = data.get("service"), data.get("impl")
        spec = next((sp for sp in self.launch.services if sp.name == name), None)
        if spec is None:
            swappable = [sp.name for sp in self.launch.services if sp.swappable]
            raise ValueError(f"no service {name!r} in this run; swappable: {', '.join(swappable) or 'none'}")
        if not spec.swappable:
            raise ValueError(f"service {name!r} has no alternative implementations (no 'impls' in the launch file)")
        if impl not in spec.impls:
            raise ValueError(f"{name} has no implementation {impl!r}; choose one of: {', '.join(spec.impls)}")
        with self._swap_lock:
            return m.JsonText(text=json.dumps(self._swap(spec, impl)))

    def _swap(self, spec: ServiceSpec, impl: str) -> dict[str, Any]:
        st = self.states[spec.name]
        old_impl = st.impl
        if st.state != "ready":
            raise ValueError(f"{spec.name} is {st.state}, not ready: try again when it is up")
        if impl == old_impl:
            return {"service": spec.name, "impl": impl, "changed": False, "pid": st.pid}
        t0 = time.monotonic()
        self.say(f"swapping {spec.name}: {old_impl} -> {impl}")
        new = self._spawn(spec, impl)
        with self._lock:
            self._swapping[spec.name] = (new.pid or -1, None)
        instance = None
        end = time.monotonic() + spec.ready_timeout_s
        while time.monotonic() < end and instance is None:
            with self._lock:
                instance = self._swapping[spec.name][1]
            if instance is None:
                if new.poll() is not None:
                    break
                time.sleep(0.02)
        if instance is None:
            with self._lock:
                self._swapping.pop(spec.name, None)
            code = new.poll()
            new.kill()
            why = f"exited with code {code}" if code is not None else f"not ready within {spec.ready_timeout_s:g} s"
            raise RuntimeError(f"the new {spec.name} ({impl}) {why}; still using {old_impl}. Its log: "
                               f"{new.log_path}\n{new.tail()}")
        with self._lock:
            self._swapping.pop(spec.name, None)
            old_child, old_instance = self.children[spec.name], st.instance
            self.children[spec.name] = new
            st.impl, st.pid, st.instance, st.started_at, st.ready_at = impl, new.pid, instance, t0, time.monotonic()
            if self.router is not None:
                self.router.set_current(spec.name, instance)
        drained = self.router.wait_idle(old_instance, SWAP_DRAIN_TIMEOUT_S) if (self.router and old_instance) else True
        old_child.stop()
        with self._lock:
            st.swaps += 1
        took = time.monotonic() - t0
        self.say(f"{spec.name} now runs {impl} (pid {new.pid}); the old instance "
                 f"{'answered everything it had' if drained else 'was stopped with requests unanswered'}, "
                 f"swap took {took:.2f} s")
        return {"service": spec.name, "impl": impl, "previous": old_impl, "changed": True, "pid": new.pid,
                "drained": drained, "swap_s": round(took, 3)}

    def _on_stop(self, _req: m.JsonText) -> m.JsonText:
        self.done_reason = "stopped by request (sapling stop)"
        self._stop_event.set()
        return m.JsonText(text=json.dumps({"stopping": True}))

    def _write_status(self) -> None:
        path = self.run_dir / "status.json"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.status(), indent=1))
        tmp.replace(path)

    # -- the run ----------------------------------------------------------------------------------
    def run(self, max_wall_s: float | None = None) -> int:
        """Start everything, watch until done or stopped, stop everything; returns the exit code."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        with Node("supervisor", self.bus, impl="supervisor") as node:
            self._stop_event = node.stopping
            node._keep.append(node.session.liveliness().declare_subscriber(
                f"{node.keys.prefix}/alive/**", self._on_alive, history=True))
            node.subscribe(f"{node.keys.prefix}/stats/**", m.ServiceStats, self._on_stats, count=False)
            node.serve("status", m.JsonText, self._on_status)
            node.serve("stop", m.JsonText, self._on_stop)
            node.serve("swap", m.JsonText, self._on_swap, workers=1)
            self.router = RpcRouter(node, log=self.say)
            for spec in self.launch.services:
                for rpc in spec.routes:
                    self.router.add(rpc, spec.name)
            node.ready()
            try:
                for spec in self.launch.services:
                    self.say(f"starting {spec.name}: {' '.join(spec.argv(self._values_for(spec))[1:])}")
                    self._start(spec)
                    if spec.wait_ready and not self._wait_ready(spec):
                        child = self.children[spec.name]
                        self.done_reason = f"{spec.name} did not start: {self.states[spec.name].last_reason}"
                        self.say(f"{self.done_reason}; last lines of {child.log_path}:\n{child.tail()}")
                        self.exit_code = 1
                        return 1
                    self.say(f"{spec.name} is up (pid {self.states[spec.name].pid})")
                self.say("every service is up: the run starts")
                last_status = 0.0
                while not node.stopping.is_set() and not self.done_reason:
                    with self._lock:
                        for spec in self.launch.services:
                            self._check(spec)
                    if time.monotonic() - last_status > 1.0:
                        self._write_status()
                        # repeated, so a restarted service hears it too
                        node.publish("run_state", m.JsonText(text='{"state": "running"}'))
                        last_status = time.monotonic()
                    if max_wall_s is not None and time.monotonic() - self.t0 > max_wall_s:
                        self.done_reason = f"wall-time limit of {max_wall_s:g} s reached"
                        self.exit_code = 1
                    node.stopping.wait(0.1)
                if not self.done_reason:
                    self.done_reason = "interrupted (SIGINT/SIGTERM)"
                    self.exit_code = 130
                return self.exit_code
            finally:
                self.stop_all()
                self._write_status()
                self._write_metrics()
                self.say(f"run ended: {self.done_reason or 'stopped'}")

    def _write_metrics(self) -> None:
        services = {st.name: {"restarts": st.restarts, "swaps": st.swaps, "impl": st.impl,
                              "decode_errors": st.decode_errors, "cpu_s": st.cpu_s, "exit_code": st.exit_code,
                              "state": st.state} for st in self.states.values()}
        doc: dict[str, Any] = {"run": self.launch.name, "done_reason": self.done_reason,
                               "wall_time_s": round(time.monotonic() - self.t0, 3), "services": services}
        if self.router is not None:
            doc["router"] = {"forwarded": dict(self.router.forwarded), "failed": dict(self.router.failed)}
        merge_metrics(self.run_dir, doc)

    def stop_all(self) -> None:
        """Stop every child, the last started first (the recorder is usually last, so it hears the end)."""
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
