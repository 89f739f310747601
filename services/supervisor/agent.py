"""`sapling agent`: the supervisor's process manager on another host.

    sapling agent --name ws --endpoint tls/192.168.1.10:7447 --keys run-keys

The agent joins the run's bus (Zenoh stays the one transport; with ``--keys`` it shows the ``agent-<name>``
certificate, and the access control lets only the supervisor drive it) and waits. The supervisor places
services on it (``--place explorer=ws`` or ``host = "ws"`` in a launch file) and drives it over the bus:

* ``rpc/agent/start/<name>/<instance>``: start a service process (a :class:`ChildProcess`, as the
  supervisor's own are: its own process group, its log in the run folder, SIGTERM when the agent dies);
* ``rpc/agent/stop/<name>/<instance>``: stop one (SIGTERM, SIGKILL after its grace period) or kill it;
* ``rpc/agent/files/<name>/<instance>``: the end of one log, or the run folder's metrics and logs (the
  supervisor fetches them into its own run folder when the run ends);
* ``agent/procs/<name>``: the agent's process table, twice a second and at once when a process ends.

Requests name the agent's instance too, so a second agent started with the same name by mistake never
answers (the supervisor warns of it and keeps the first).

The restart policy is the supervisor's (the same code decides for local and placed services: it sees an exit
in the table and starts the service again through the agent). The agent's own rules: only ``PYTHON -m
services.*`` commands unless ``--allow-commands``; a new run (another supervisor) stops what the previous one
left; and when no supervisor has been on the bus for ``SUPERVISOR_LOST_S``, every process is stopped, so a
run whose supervisor died leaves nothing behind on this host.
"""

from __future__ import annotations

import argparse
import re
import socket
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

from ..bus import BusConfig, Node
from ..bus import messages as m
from . import commands
from .commands import CommandError, trust_for
from .process import ChildProcess
from .supervisor import free_listen

__all__ = ["SUPERVISOR_LOST_S", "Agent", "add_arguments", "handle", "local_address", "run"]

handle = commands.handle

SUPERVISOR_LOST_S = 15.0
"""[s] with no supervisor on the bus this long, the agent stops every process it runs."""
STATUS_PERIOD_S = 0.5
BUS_ENV = ("SAPLING_ZENOH_LISTEN", "SAPLING_ZENOH_CONNECT", "SAPLING_KEYS", "SAPLING_ZENOH_CONFIG",
           "SAPLING_ZENOH_MODE", "SAPLING_ZENOH_WAIT")
"""The child environment's bus settings, which are the agent's own, never the supervisor's."""
_SAFE_DIR = re.compile(r"[^A-Za-z0-9_.\-]")


def local_address(endpoint: str) -> str:
    """The address of this host's interface towards ``endpoint``'s host (where peers on the other hosts can
    reach this one); loopback for a loopback endpoint."""
    rest = endpoint.partition("/")[2]
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_DGRAM) as s:
        s.connect((host, int(port or 7447)))  # UDP: no packet is sent, the kernel only picks the route
        return s.getsockname()[0]


class Agent:
    """The process table of one host and the answers to the supervisor's requests."""

    def __init__(self, node: Node, name: str, work: Path, child_bus: BusConfig, *, allow_commands: bool = False,
                 echo: bool = True) -> None:
        self.node = node
        self.name = name
        self.work = work
        self.child_bus = child_bus
        self.allow_commands = allow_commands
        self.echo = echo
        self.run_id = ""
        self.run_dir: Path | None = None
        self.procs: dict[str, tuple[str, ChildProcess]] = {}  # handle -> (service, process)
        self.exits: dict[str, int] = {}  # handle -> exit code already reported
        self._lock = threading.RLock()
        self._supervisors: set[str] = set()
        self._supervisor_seen = time.monotonic()

    def say(self, text: str) -> None:
        if self.echo:
            print(f"[agent {self.name}] {text}", flush=True)

    # -- requests ---------------------------------------------------------------------------------
    def _argv(self, req: m.AgentStart) -> list[str]:
        """The command with the supervisor's Python and run folder replaced by this host's."""
        out = []
        for arg in req.argv:
            if req.python and arg == req.python:
                arg = sys.executable
            elif req.run_dir and self.run_dir is not None and (arg == req.run_dir or arg.startswith(req.run_dir + "/")):
                arg = str(self.run_dir) + arg[len(req.run_dir):]
            out.append(arg)
        if not self.allow_commands and not (out[0] == sys.executable and len(out) > 2 and out[1] == "-m"
                                            and out[2].startswith("services.")):
            raise ValueError(f"agent {self.name} runs only '{sys.executable} -m services.*' commands (start it with "
                             f"--allow-commands for others); refused: {' '.join(req.argv[:3])}")
        return out

    def _new_run(self, req: m.AgentStart) -> None:
        if self.procs:
            self.say(f"a new run ({req.run_id}) starts: stopping {len(self.procs)} process(es) of the previous one")
            self._stop_all()
        self.run_id = req.run_id
        folder = _SAFE_DIR.sub("_", Path(req.run_dir).name) or "run"
        self.run_dir = self.work / folder
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.say(f"run {req.run_id}: its folder here is {self.run_dir}")

    def on_start(self, req: m.AgentStart) -> m.AgentStarted:
        with self._lock:
            if req.run_id != self.run_id:
                self._new_run(req)
            old = self.procs.get(req.handle)
            if old is not None and old[1].poll() is None:
                raise ValueError(f"{req.handle} is already running (pid {old[1].pid})")
            argv = self._argv(req)
            env = {k: v for k, v in req.env.items() if k not in BUS_ENV}
            env.update({k: v for k, v in self.child_bus.env().items() if k in BUS_ENV})
            assert self.run_dir is not None
            child = ChildProcess(req.service, argv, env, self.run_dir / "logs" / f"{req.service}.log", req.grace_s)
            pid = child.start()
            self.procs[req.handle] = (req.service, child)
        self.say(f"started {req.service} (pid {pid})")
        self._publish_table()
        return m.AgentStarted(handle=req.handle, pid=pid, host=self.name)

    def on_stop(self, req: m.AgentStop) -> m.AgentStopped:
        if not req.handle:
            with self._lock:
                self._stop_all()
            return m.AgentStopped(handle="", known=True)
        with self._lock:
            entry = self.procs.get(req.handle)
        if entry is None:
            return m.AgentStopped(handle=req.handle, known=False)
        child = entry[1]
        if req.kill:
            child.kill()
            code = child.poll()
        else:
            code = child.stop()
        self._publish_table()
        return m.AgentStopped(handle=req.handle, exit_code=int(code if code is not None else -9), known=True,
                              killed=child.killed)

    def on_files(self, req: m.AgentFilesRequest) -> m.AgentFiles:
        if req.handle:
            with self._lock:
                entry = self.procs.get(req.handle)
            return m.AgentFiles(tail=entry[1].tail(req.tail_lines) if entry is not None else "")
        files: dict[str, bytes] = {}
        if self.run_dir is not None:
            for sub, pattern in (("metrics", "*.json"), ("logs", "*.log"), ("", "*.yaml"), ("", "*.pgm")):
                for path in sorted((self.run_dir / sub).glob(pattern)):
                    try:
                        with path.open("rb") as f:
                            size = f.seek(0, 2)
                            f.seek(max(0, size - m.MAX_FILE_BYTES))  # a log's end is what is read
                            files[f"{sub}/{path.name}" if sub else path.name] = f.read(m.MAX_FILE_BYTES)
                    except OSError as exc:
                        self.say(f"cannot read {path}: {exc.strerror or exc}")
        return m.AgentFiles(files=files)

    # -- watching ---------------------------------------------------------------------------------
    def _stop_all(self) -> None:
        for handle, (service, child) in list(self.procs.items()):
            if child.poll() is None:
                child.stop()
                self.say(f"stopped {service} ({handle})")
        self.procs.clear()
        self.exits.clear()

    def _publish_table(self) -> None:
        with self._lock:
            rows = [m.AgentProcess(handle=h, service=s, pid=c.pid or 0, exit_code=c.poll())
                    for h, (s, c) in self.procs.items()]
            run_id = self.run_id
        self.node.publish(self.node.keys.of("agent_status", self.name),
                          m.AgentStatus(host=self.name, run_id=run_id, processes=rows, instance=self.node.instance))

    def on_supervisor(self, key: str, present: bool) -> None:
        with self._lock:
            instance = key.rsplit("/", 1)[-1]
            if present:
                self._supervisors.add(instance)
            else:
                self._supervisors.discard(instance)
            self._supervisor_seen = time.monotonic()

    def step(self) -> None:
        """Report processes that ended; stop everything when no supervisor is left."""
        changed = False
        with self._lock:
            for handle, (service, child) in self.procs.items():
                code = child.poll()
                if code is not None and handle not in self.exits:
                    self.exits[handle] = code
                    changed = True
                    self.say(f"{service} exited with code {code}")
            gone = time.monotonic() - self._supervisor_seen
            if self.procs and not self._supervisors and gone > SUPERVISOR_LOST_S:
                self.say(f"no supervisor on the bus for {gone:.0f} s: stopping this run's processes")
                self._stop_all()
                self.run_id, changed = "", True
        if changed:
            self._publish_table()

    def loop(self) -> None:
        last = 0.0
        while not self.node.stopping.is_set():
            self.step()
            if time.monotonic() - last >= STATUS_PERIOD_S:
                self._publish_table()
                last = time.monotonic()
            self.node.stopping.wait(0.1)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The `sapling agent` options."""
    p.add_argument("--name", required=True, metavar="HOST",
                   help="this host's name in the run (the HOST of --place ROLE=HOST; with --keys, the keys must "
                        "have an agent-HOST identity: sapling keys init DIR --hosts HOST,...)")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--endpoint", metavar="ENDPOINT",
                       help="where the supervisor listens (tls/HOST:PORT with --keys), e.g. tls/10.0.0.2:7447")
    where.add_argument("--router", metavar="ENDPOINT",
                       help="join through this Zenoh router instead (sapling router; the supervisor runs with the "
                            "same --router): this agent and its services become the router's clients")
    p.add_argument("--work", type=Path, default=None, metavar="DIR",
                   help="where the runs' folders go on this host (default recordings/agent-HOST)")
    p.add_argument("--allow-commands", action="store_true",
                   help="also run launch-file commands that are not 'python -m services.*'")
    p.add_argument("--keys", default=None, metavar="DIR",
                   help="the run's keys (sapling keys init): needed for any endpoint that is not loopback")
    p.add_argument("--listen", default=None, metavar="ENDPOINT",
                   help="where this host's processes listen (default: this host's address towards --endpoint, any "
                        "free port)")
    p.add_argument("--robot", default="robot0", help="robot namespace (default robot0)")


def run(args: argparse.Namespace) -> int:
    """Run the agent until SIGINT/SIGTERM."""
    from ..bus.keys import valid_robot_name

    if not valid_robot_name(args.name):
        raise CommandError(f"--name {args.name!r} must be letters, digits, '_' or '-'")
    option, endpoint = ("--router", args.router) if args.router else ("--endpoint", args.endpoint)
    keys = trust_for(endpoint, args.keys, option)
    identity = f"agent-{args.name}"
    if keys is not None:
        from ..bus.trust import KeysError, TrustDir

        try:
            TrustDir(keys).cert(identity)
        except KeysError as exc:
            raise CommandError(f"--keys {keys}: {exc}. Make keys with this host: sapling keys init DIR --hosts "
                               f"{args.name},... --force") from None
    try:
        here = local_address(endpoint)
    except OSError as exc:
        raise CommandError(f"{option} {endpoint}: no route to it from this host ({exc.strerror or exc})") from None
    if args.router:  # a router relays between its clients, not between peers: everything here is its client
        if args.listen:
            raise CommandError(f"--listen {args.listen}: with --router this host's processes listen nowhere")
        listen: tuple[str, ...] = ()
        bus = BusConfig(robot=args.robot, listen=(), connect=(endpoint,), keys=keys, identity=identity, mode="client",
                        wait_for_link=True)
        child_bus = replace(bus, identity="")
    else:
        proto = endpoint.split("/", 1)[0]
        listen = tuple(p.strip() for p in args.listen.split(",")) if args.listen else (f"{proto}/{here}:0",)
        bus = BusConfig(robot=args.robot, listen=listen, connect=(endpoint,), keys=keys, identity=identity)
        child_bus = BusConfig(robot=args.robot, listen=(free_listen(listen[0]),), connect=(endpoint,), keys=keys)
    work = (args.work or Path("recordings") / f"agent-{args.name}").resolve()
    work.mkdir(parents=True, exist_ok=True)
    print(f"[agent {args.name}] joining {endpoint} ", flush=True)
    with Node(identity, bus, impl="agent") as node:
        agent = Agent(node, args.name, work, child_bus, allow_commands=args.allow_commands)
        node.subscribe_liveliness(node.keys.alive("supervisor"), agent.on_supervisor)
        at = f"{args.name}/{node.instance}"  # two agents started with one name must not both answer
        node.serve("agent/start", agent.on_start, workers=2, at=at)
        node.serve("agent/stop", agent.on_stop, workers=4, at=at)
        node.serve("agent/files", agent.on_files, workers=1, at=at)
        node.ready()
        where = f"listening on {', '.join(listen)}" if listen else "the router's client"
        agent.say(f"joined {endpoint} as {identity}{' (TLS, access control)' if keys else ''}, {where}; runs go to "
                  f"{work}. Waiting for a supervisor to place services here")
        try:
            agent.loop()
        finally:
            with agent._lock:
                agent._stop_all()
    agent.say("stopped")
    return 0
