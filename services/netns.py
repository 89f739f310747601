"""Hosts for tests and benchmarks: Linux network namespaces made here, joined by veth pairs.

    with Hosts() as net:
        robot, ws = net.lan("robot", "ws")          # one LAN: 10.77.0.1, 10.77.0.2 (a bridge in its own namespace)
        proc = net.popen(robot, [sys.executable, "-m", "services.cli", ...])

Every address is inside the namespaces made here (10.77.x.y, never routed anywhere else); the namespaces and
every process started in them are removed on exit. Needs root (``ip netns``); :func:`netns_unavailable` says
why not when the machine does not allow it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import uuid
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Host", "Hosts", "netns_unavailable"]


def _ip(*args: str) -> None:
    out = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {out.stderr.strip()}")


def netns_unavailable() -> str | None:
    """Why network namespaces cannot be made here (None: they can)."""
    if shutil.which("ip") is None:
        return "network namespaces: the 'ip' command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root"
    name = f"saptest-{uuid.uuid4().hex[:6]}"
    try:
        _ip("netns", "add", name)
    except RuntimeError as exc:
        return f"network namespaces are not permitted here: {exc}"
    _ip("netns", "del", name)
    return None


@dataclass(frozen=True)
class Host:
    """One namespace: its name and its address on the LAN."""

    ns: str
    address: str
    name: str


class Hosts:
    """Namespaces and the processes in them, all removed on exit."""

    def __init__(self) -> None:
        self.tag = uuid.uuid4().hex[:5]
        self.namespaces: list[str] = []
        self.procs: list[subprocess.Popen] = []
        self._folders: list[Path] = []

    def __enter__(self) -> Hosts:
        return self

    def _add(self, name: str) -> str:
        ns = f"sap{self.tag}-{name}"[:15]
        _ip("netns", "add", ns)
        self.namespaces.append(ns)
        _ip("-n", ns, "link", "set", "lo", "up")
        return ns

    def lan(self, *names: str, subnet: int = 0) -> list[Host]:
        """Hosts on one LAN (a bridge in a namespace of its own): 10.77.<subnet>.1, .2, ... in ``names`` order."""
        switch = self._add(f"sw{subnet}")
        _ip("-n", switch, "link", "add", "br0", "type", "bridge")
        _ip("-n", switch, "link", "set", "br0", "up")
        hosts = []
        for i, name in enumerate(names, start=1):
            ns = self._add(name)
            port = f"p{i}"
            _ip("-n", switch, "link", "add", port, "type", "veth", "peer", "name", "eth0", "netns", ns)
            _ip("-n", switch, "link", "set", port, "master", "br0", "up")
            address = f"10.77.{subnet}.{i}"
            _ip("-n", ns, "addr", "add", f"{address}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            hosts.append(Host(ns, address, name))
        return hosts

    def join(self, host: Host, other: Host, subnet: int) -> tuple[str, str]:
        """A direct link between two hosts (no forwarding between links): (host's, other's) address on it."""
        a, b = f"10.77.{subnet}.1", f"10.77.{subnet}.2"
        _ip("-n", host.ns, "link", "add", f"l{subnet}", "type", "veth", "peer", "name", f"l{subnet}", "netns",
            other.ns)
        for ns, addr in ((host.ns, a), (other.ns, b)):
            _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", f"l{subnet}")
            _ip("-n", ns, "link", "set", f"l{subnet}", "up")
        return a, b

    def host(self, name: str) -> Host:
        """A host with no link yet (see :meth:`join`)."""
        return Host(self._add(name), "", name)

    def names(self, host: Host, names: dict[str, str]) -> None:
        """Host names ``host`` resolves (name -> address): its own ``/etc/hosts``, which ``ip netns exec``
        mounts over the machine's for processes started in it."""
        folder = Path("/etc/netns") / host.ns
        folder.mkdir(parents=True, exist_ok=True)
        self._folders.append(folder)
        lines = ["127.0.0.1 localhost", *(f"{addr} {name}" for name, addr in names.items())]
        (folder / "hosts").write_text("\n".join(lines) + "\n")

    def popen(self, host: Host, argv: list[str], **kwargs) -> subprocess.Popen:
        """Start ``argv`` inside ``host``'s namespace (stdout and stderr to a pipe unless given)."""
        kwargs.setdefault("stdout", subprocess.PIPE)
        kwargs.setdefault("stderr", subprocess.STDOUT)
        kwargs.setdefault("text", True)
        proc = subprocess.Popen(["ip", "netns", "exec", host.ns, *argv], start_new_session=True, **kwargs)
        self.procs.append(proc)
        return proc

    def run(self, host: Host, argv: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess:
        """Run ``argv`` inside ``host``'s namespace to completion."""
        return subprocess.run(["ip", "netns", "exec", host.ns, *argv], capture_output=True, text=True,
                              timeout=timeout, check=False)

    def __exit__(self, *exc: object) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(10)
        for ns in self.namespaces:  # anything still inside (a grandchild that left the group) goes too
            out = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True, check=False)
            for pid in out.stdout.split():
                with contextlib.suppress(ProcessLookupError, ValueError):
                    os.kill(int(pid), signal.SIGKILL)
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, check=False)
        for folder in self._folders:
            shutil.rmtree(folder, ignore_errors=True)
