"""The supervisor's side of the agents (``sapling agent``): services placed on other hosts.

:class:`AgentLink` follows the agents of a run (their liveliness tokens and process tables) and sends them
requests; :class:`RemoteProcess` is a service process on an agent's host with the same face as a local
:class:`~services.supervisor.process.ChildProcess`, so the supervisor's watching, restart policy and
swapping are the same code for both.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable
from pathlib import Path

from ..bus import Node, RequestError
from ..bus import messages as m

__all__ = ["AGENT_LOST_EXIT", "AgentLink", "AgentUnavailable", "RemoteProcess"]

AGENT_LOST_EXIT = -9
"""The exit code a placed service gets when its agent vanished with it (it died with the agent)."""
START_TIMEOUT_S = 30.0
_handles = itertools.count(1)


class AgentUnavailable(RuntimeError):
    """No agent of that host is on the bus (not started yet, killed, or its host is down)."""


class AgentLink:
    """The agents of one run: which are present (their tokens), their process tables, requests to them."""

    def __init__(self, node: Node, run_id: str, python: str, run_dir: Path, join: str,
                 say: Callable[[str], None]) -> None:
        """``join``: how an agent joins this run (``--endpoint E`` or ``--router R``), for the hints."""
        self.node = node
        self.run_id = run_id
        self.python = python
        self.run_dir = run_dir
        self.join = join
        self.say = say
        self.present: dict[str, str] = {}  # host -> the instance of the agent that serves it
        self.extra: dict[str, list[str]] = {}  # host -> other agents started with its name (unused, warned of)
        self.gone_since: dict[str, float] = {}  # host -> when its agent's token vanished
        self.tables: dict[str, dict[str, m.AgentProcess]] = {}
        self._cond = threading.Condition()
        node.subscribe(node.keys.of("agent_status", "*"), m.AgentStatus, self._on_status, count=False)

    def hint(self, host: str) -> str:
        keys = f" --keys {self.node.bus.keys}" if self.node.bus.keys else ""
        return f"sapling agent --name {host} {self.join}{keys}"

    # -- what the bus says ------------------------------------------------------------------------
    def on_alive(self, host: str, instance: str, present: bool) -> None:
        """An ``alive/agent-<host>/<instance>`` token appeared or vanished."""
        with self._cond:
            current, extra = self.present.get(host), self.extra.setdefault(host, [])
            if present:
                if current is not None and current != instance:
                    if instance not in extra:
                        extra.append(instance)
                    said = (f"a second agent named {host} joined (instance {instance}); this run keeps using "
                            f"{current}. Stop the one you did not mean to start")
                else:
                    back = host in self.gone_since
                    self.present[host] = instance
                    self.gone_since.pop(host, None)
                    self.tables[host] = {}
                    said = f"the agent on host {host} {'is back' if back else 'joined'} (instance {instance})"
            elif current == instance:
                del self.present[host]
                if extra:
                    self.present[host] = extra.pop(0)
                    said = (f"lost the agent on host {host} (instance {instance}); its services are lost with it. "
                            f"Using the other agent named {host} (instance {self.present[host]})")
                else:
                    self.gone_since[host] = time.monotonic()
                    said = (f"lost the agent on host {host} (its host is down, unreachable, or the agent was "
                            f"killed); its services are lost with it. Restart it there: {self.hint(host)}")
                self.tables[host] = {}
            elif instance in extra:
                extra.remove(instance)
                return
            else:
                return
            self._cond.notify_all()
        self.say(said)

    def _on_status(self, msg: m.AgentStatus) -> None:
        if msg.run_id != self.run_id:
            return  # an agent's table from before our first start, or of another run
        with self._cond:
            if self.present.get(msg.host) == msg.instance:
                self.tables[msg.host] = {row.handle: row for row in msg.processes}
                self._cond.notify_all()

    # -- questions --------------------------------------------------------------------------------
    def instance(self, host: str) -> str | None:
        with self._cond:
            return self.present.get(host)

    def absent_for(self, host: str) -> float:
        """[s] since the host's agent vanished (0 while present, or if it never came)."""
        with self._cond:
            since = self.gone_since.get(host)
        return 0.0 if since is None else time.monotonic() - since

    def is_present(self, host: str) -> bool:
        """Whether ``host``'s agent is on the bus."""
        with self._cond:
            return host in self.present

    def wait_for(self, hosts: set[str], timeout_s: float, stopping: threading.Event) -> set[str]:
        """Wait until every host's agent is present; the hosts still missing after ``timeout_s``."""
        end = time.monotonic() + timeout_s
        last_said = 0.0
        while True:
            with self._cond:
                missing = {h for h in hosts if h not in self.present}
            if not missing or time.monotonic() > end or stopping.is_set():
                return missing
            if time.monotonic() - last_said > 10.0 and time.monotonic() > end - timeout_s + 2.0:
                for h in sorted(missing):
                    self.say(f"waiting for the agent on host {h} ({end - time.monotonic():.0f} s left); start it "
                             f"there: {self.hint(h)}")
                last_said = time.monotonic()
            with self._cond:
                self._cond.wait(0.2)

    def exit_code(self, host: str, handle: str, agent_instance: str) -> int | None:
        """The process's exit code; None while it runs; :data:`AGENT_LOST_EXIT` when its agent is gone."""
        with self._cond:
            if self.present.get(host) != agent_instance:
                return AGENT_LOST_EXIT
            row = self.tables.get(host, {}).get(handle)
        return None if row is None else row.exit_code

    # -- requests ---------------------------------------------------------------------------------
    def start(self, host: str, req: m.AgentStart) -> tuple[int, str]:
        """Start a process on ``host``: (its pid, the agent instance that runs it)."""
        instance = self.instance(host)
        if instance is None:
            raise AgentUnavailable(f"no agent on host {host}; start it there: {self.hint(host)}")
        req.run_id, req.python, req.run_dir = self.run_id, self.python, str(self.run_dir)
        try:
            reply = self.node.request("agent/start", req, timeout_s=START_TIMEOUT_S, at=f"{host}/{instance}")
        except RequestError as exc:
            if "no reply" in str(exc):
                raise AgentUnavailable(f"the agent on host {host} did not answer: {exc}") from None
            raise RuntimeError(f"the agent on host {host} refused to start {req.service}: "
                               f"{str(exc).split(': ', 1)[-1]}") from None
        return reply.pid, instance

    def stop(self, host: str, handle: str, *, kill: bool, timeout_s: float) -> m.AgentStopped | None:
        """Stop or kill a process of ``host`` (``handle`` "": all of this run's); None when the agent cannot
        be reached."""
        instance = self.instance(host)
        if instance is None:
            return None
        try:
            return self.node.request("agent/stop", m.AgentStop(handle=handle, kill=kill), timeout_s=timeout_s,
                                     at=f"{host}/{instance}")
        except RequestError as exc:
            self.say(f"could not stop {handle or 'the processes'} on host {host}: {exc}")
            return None

    def tail(self, host: str, handle: str, lines: int) -> str:
        instance = self.instance(host)
        if instance is None:
            return f"(the agent on host {host} is gone: its log stays there)"
        try:
            return self.node.request("agent/files", m.AgentFilesRequest(handle=handle, tail_lines=lines),
                                     timeout_s=5.0, at=f"{host}/{instance}").tail
        except RequestError as exc:
            return f"(could not read the log on host {host}: {exc})"

    def collect(self, host: str) -> list[str]:
        """Fetch the host's metrics and logs of this run into the run folder; the paths written."""
        instance = self.instance(host)
        if instance is None:
            self.say(f"the agent on host {host} is gone: its services' metrics and logs stay on that host")
            return []
        try:
            files = self.node.request("agent/files", m.AgentFilesRequest(), timeout_s=30.0,
                                      at=f"{host}/{instance}").files
        except RequestError as exc:
            self.say(f"could not fetch the metrics and logs of host {host}: {exc}")
            return []
        written = []
        for name, data in files.items():  # names are checked: NAME, metrics/NAME or logs/NAME, nothing else
            path = self.run_dir / name
            if "/" not in name and path.exists():
                self.say(f"kept this host's {path}; host {host}'s {name} was not fetched")
                continue
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
                written.append(name)
            except OSError as exc:
                self.say(f"cannot write {path}: {exc.strerror or exc}")
        return written


class RemoteProcess:
    """A service process on an agent's host, with :class:`ChildProcess`'s face."""

    def __init__(self, link: AgentLink, host: str, name: str, argv: list[str], env: dict[str, str],
                 log_path: Path, grace_s: float = 5.0) -> None:
        self.link = link
        self.host = host
        self.name = name
        self.argv = argv
        self.env = env
        self.log_path = log_path  # where it lands when the run ends (fetched from the agent)
        self.grace_s = grace_s
        self.handle = f"{name}#{next(_handles)}"
        self.killed = False
        self._pid: int | None = None
        self._agent: str | None = None
        self._code: int | None = None

    def start(self) -> int:
        """Start it through the agent; raises :class:`AgentUnavailable` (try again later) or RuntimeError."""
        self._pid, self._agent = self.link.start(self.host, m.AgentStart(
            handle=self.handle, service=self.name, argv=list(self.argv), env=dict(self.env), grace_s=self.grace_s))
        return self._pid

    @property
    def pid(self) -> int | None:
        return self._pid

    @property
    def lost_reason(self) -> str:
        """Why it ended, when it ended with its agent ("" otherwise)."""
        if self._code == AGENT_LOST_EXIT and self.link.instance(self.host) != self._agent:
            return f"was lost with the agent on host {self.host}"
        return ""

    def poll(self) -> int | None:
        if self._code is None and self._agent is not None:
            self._code = self.link.exit_code(self.host, self.handle, self._agent)
        return self._code

    def kill(self) -> None:
        if self.poll() is None:
            self.link.stop(self.host, self.handle, kill=True, timeout_s=10.0)
            self._code = AGENT_LOST_EXIT

    def stop(self) -> int | None:
        if self.poll() is not None:
            return self._code
        out = self.link.stop(self.host, self.handle, kill=False, timeout_s=self.grace_s + 10.0)
        if out is None or not out.known:
            self._code = AGENT_LOST_EXIT
        else:
            self._code, self.killed = out.exit_code, out.killed
        return self._code

    def tail(self, lines: int = 15) -> str:
        return self.link.tail(self.host, self.handle, lines)
