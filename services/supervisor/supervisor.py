"""The supervisor: starts every service of a launch file, watches them, restarts, stops them all.

It is itself a bus node listening on the run's rendezvous endpoint, which every service connects to.
A service counts as up once its liveliness token ``alive/<service>/<instance>`` appears. A service
whose process exits, or whose token vanishes for longer than ``liveliness_grace_s`` while its process
lives on, is restarted per its policy with exponential backoff (0.5 s doubling to 8 s). When the
service with ``role = "scenario"`` exits with code 0, the run is complete: everything is stopped
(SIGTERM, then SIGKILL after the service's grace period) and ``run`` returns 0.

Requests it answers: ``rpc/status`` (JSON of every service) and ``rpc/stop``.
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
from ..runinfo import merge_metrics
from .launch import LaunchFile, ServiceSpec
from .process import ChildProcess, ProcessState

__all__ = ["Supervisor"]

BACKOFF_START_S = 0.5
BACKOFF_MAX_S = 8.0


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
        self.states = {s.name: ProcessState(s.name, impl=s.impl) for s in launch.services}
        self.children: dict[str, ChildProcess] = {}
        self._alive: dict[str, set[str]] = {s.name: set() for s in launch.services}
        self._lost_since: dict[str, float] = {}
        self._backoff: dict[str, float] = {}
        self._next_start: dict[str, float] = {}
        self._lock = threading.RLock()
        self.done_reason = ""
        self.exit_code = 0
        self.t0 = time.monotonic()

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
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive[service].add(instance)
                st = self.states[service]
                st.instance = instance
                if st.state == "starting":
                    st.state, st.ready_at = "ready", time.monotonic()
                self._lost_since.pop(service, None)
            else:
                self._alive[service].discard(instance)
                if not self._alive[service] and self.states[service].state == "ready":
                    self._lost_since[service] = time.monotonic()

    def _on_stats(self, msg: m.ServiceStats) -> None:
        with self._lock:
            st = self.states.get(msg.service)
            if st is not None and st.pid == msg.pid:
                st.cpu_s, st.decode_errors = msg.cpu_s, msg.decode_errors
                with contextlib.suppress(ValueError):
                    st.rates = json.loads(msg.rates_json)

    # -- processes --------------------------------------------------------------------------------
    def _start(self, spec: ServiceSpec) -> None:
        child = ChildProcess(spec.name, spec.argv(self.values), {**self.child_bus.env(), **spec.env},
                             self.run_dir / "logs" / f"{spec.name}.log", spec.grace_s)
        pid = child.start()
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
            node.ready()
            try:
                for spec in self.launch.services:
                    self.say(f"starting {spec.name}: {' '.join(spec.argv(self.values)[1:])}")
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
        services = {st.name: {"restarts": st.restarts, "decode_errors": st.decode_errors, "cpu_s": st.cpu_s,
                              "exit_code": st.exit_code, "state": st.state} for st in self.states.values()}
        merge_metrics(self.run_dir, {"run": self.launch.name, "done_reason": self.done_reason,
                                     "wall_time_s": round(time.monotonic() - self.t0, 3), "services": services})

    def stop_all(self) -> None:
        """Stop every child, the last started first (the recorder is usually last, so it hears the end)."""
        for name in reversed(list(self.children)):
            child = self.children[name]
            code = child.stop()
            st = self.states[name]
            if st.state not in ("failed", "exited"):
                st.state = "stopped"
            st.exit_code = code if st.exit_code is None else st.exit_code
