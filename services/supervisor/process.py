"""One child OS process of a run: started in its own process group, logged to its own file."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ChildProcess", "ProcessState"]

_PR_SET_PDEATHSIG = 1


def _pdeathsig_setter():
    """A function for the child, before exec, that asks Linux (``prctl``) for SIGTERM when the supervisor dies,
    even by SIGKILL, so a killed supervisor leaves no services behind; None where that is not available.
    Resolved here, in the parent: between fork and exec the child may only call into C (no imports, no locks)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    term = int(signal.SIGTERM)
    return lambda: prctl(_PR_SET_PDEATHSIG, term, 0, 0, 0)


_DIE_WITH_PARENT = _pdeathsig_setter()


@dataclass
class ProcessState:
    """What the supervisor knows of one service."""

    name: str
    state: str = "pending"  # pending | starting | ready | stalled | exited | backoff | waiting (its agent) |
    #                         stopped | failed
    pid: int | None = None
    restarts: int = 0
    swaps: int = 0
    started_at: float | None = None
    ready_at: float | None = None
    exit_code: int | None = None
    last_reason: str = ""
    impl: str = ""
    instance: str | None = None  # the instance id this supervisor gave the running process
    cpu_s: float = 0.0
    rejected: int = 0
    handler_errors: int = 0
    handled: int = 0
    health: str = ""  # the service's own word: ok | failing | unhealthy (with health_reason)
    health_reason: str = ""
    heartbeat_at: float | None = None  # monotonic time of the current instance's latest heartbeat
    stalled_since: float | None = None
    rate_out_hz: float = 0.0
    host: str = "local"

    def uptime(self, now: float | None = None) -> float:
        return 0.0 if self.started_at is None else (now or time.monotonic()) - self.started_at

    def heartbeat_age(self, now: float | None = None) -> float:
        """[s] since the latest heartbeat (or since it became ready, before the first one)."""
        last = self.heartbeat_at if self.heartbeat_at is not None else self.ready_at
        return 0.0 if last is None else (now or time.monotonic()) - last


class ChildProcess:
    """A service process: ``start`` with stdout/stderr appended to ``log_path``; ``stop`` sends SIGTERM to
    its process group, then SIGKILL after ``grace_s``; nothing is left behind."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], log_path: Path, grace_s: float = 5.0) -> None:
        self.name = name
        self.argv = argv
        self.env = env
        self.log_path = log_path
        self.grace_s = grace_s
        self.proc: subprocess.Popen[bytes] | None = None
        self.killed = False  # the last stop had to SIGKILL it after grace_s

    def start(self) -> int:
        """Start the process, its output appended to the log file (to nowhere when the log cannot be opened:
        a full or read-only disk must not keep a service from starting)."""
        try:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            log = self.log_path.open("ab")
        except OSError:
            log = open(os.devnull, "ab")  # noqa: SIM115 - closed below
        with log:
            with contextlib.suppress(OSError):  # the header is a courtesy; a full disk refuses it
                log.write(f"\n==== {time.strftime('%Y-%m-%d %H:%M:%S')} start: {' '.join(self.argv)}\n".encode())
                log.flush()
            self.proc = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                         env={**os.environ, **self.env}, start_new_session=True,
                                         preexec_fn=_DIE_WITH_PARENT)  # noqa: PLW1509 (a C call only)
        return self.proc.pid

    @property
    def pid(self) -> int | None:
        return None if self.proc is None else self.proc.pid

    def poll(self) -> int | None:
        """Exit code if the process has ended, else None."""
        return None if self.proc is None else self.proc.poll()

    def _signal_group(self, sig: int) -> None:
        if self.proc is None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, sig)

    def kill(self) -> None:
        """SIGKILL the whole process group at once."""
        self._signal_group(signal.SIGKILL)
        if self.proc is not None:
            self.proc.wait()

    def stop(self) -> int | None:
        """SIGTERM, wait up to ``grace_s``, then SIGKILL; returns the exit code."""
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self._signal_group(signal.SIGTERM)
            try:
                self.proc.wait(self.grace_s)
            except subprocess.TimeoutExpired:
                self.killed = True
                self._signal_group(signal.SIGKILL)
                self.proc.wait()
        # the group may still hold grandchildren
        self._signal_group(signal.SIGKILL)
        return self.proc.returncode

    def tail(self, lines: int = 15) -> str:
        """The last lines of the log file (for error messages)."""
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""
