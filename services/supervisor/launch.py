"""Launch files: which services a run starts, how, and what to do when one dies (TOML).

    [run]
    name = "tour"                      # what the run is
    [[service]]
    name = "sim"                       # one key chunk: letters, digits, _ and -
    module = "services.sim_service"    # run as `python -m MODULE ARGS...` (or `command = [...]`)
    args = ["--world", "{world}"]      # {world} {start} {speed} {max_sim_time} {run_dir} {seed} are filled in
    restart = "on-failure"             # always | on-failure | never
    ready_timeout_s = 60               # wait this long for the service's liveliness token
    env = { MUJOCO_GL = "egl" }
    impl = "mujoco"                    # the implementation, shown by `sapling status` (placeholders allowed)
    role = "scenario"                  # optional: when this service exits 0, the run is complete
    routes = ["plan"]                  # optional: rpc endpoints the supervisor routes to this service's
                                       #   current instance (so it can be restarted or swapped without a
                                       #   dropped request)
    impls = ["rrt_star", "rrt_connect"]  # optional: implementations `sapling swap` may switch to; the
                                       #   {impl} placeholder in args is the one in use
    heartbeat = true                   # it is a bus node that sends heartbeats (false for other programs)
    stall_restart_s = 20               # no heartbeat for this long while the process lives: killed, restarted
                                       #   (it shows as "stalled" after STALL_AFTER_S, 3 s)
    host = "ws"                        # optional: run it on the host whose agent is `sapling agent --name ws`
                                       #   (default: the supervisor's own; `--place ROLE=HOST` overrides)
    per_robot = true                   # optional: in a fleet run (`--robots N`) one copy per robot, named
                                       #   `<name>-<robot>`, serving that robot's keys (SAPLING_MEMBER); its
                                       #   args may use {member} (the robot's name) and {member_start}

Placeholders every run fills: {world} {start} {speed} {max_sim_time} {run_dir} {seed} {robot} (the run's
namespace) {robots} (the fleet's robot names, comma-separated; the run's robot alone in a one-robot run)
{starts} (``X,Y,YAW;...``: the fleet's start poses, empty for the default), and the run command's own.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["LaunchError", "LaunchFile", "ServiceSpec", "load_launch", "shipped_launch"]

RESTART_POLICIES = ("always", "on-failure", "never")
ROLES = ("", "scenario")
_PLACEHOLDER = re.compile(r"\{([a-z_]+)\}")
_SERVICE_KEYS = {"name", "module", "command", "args", "restart", "ready_timeout_s", "env", "impl", "role",
                 "grace_s", "wait_ready", "routes", "impls", "heartbeat", "stall_restart_s", "host", "per_robot"}
STALL_AFTER_S = 3.0
"""[s of wall time] a ready service whose heartbeat is this late shows as ``stalled`` (it beats every 0.5 s)."""


class LaunchError(ValueError):
    """A launch file that cannot be used; the message names the file, field and value."""


@dataclass(frozen=True)
class ServiceSpec:
    """One service of a run."""

    name: str
    command: tuple[str, ...]  # argv with placeholders unresolved
    restart: str = "on-failure"
    ready_timeout_s: float = 60.0
    env: dict[str, str] = field(default_factory=dict)
    impl: str = ""
    role: str = ""
    grace_s: float = 5.0
    wait_ready: bool = True
    routes: tuple[str, ...] = ()
    impls: tuple[str, ...] = ()
    heartbeat: bool = True
    stall_restart_s: float = 20.0
    host: str = ""  # "" the supervisor's host, else the name of the agent that runs it
    per_robot: bool = False  # one copy per robot of a fleet (see LaunchFile.for_fleet)
    values: dict[str, str] = field(default_factory=dict)  # placeholder values of this copy ({member}, ...)

    def fill(self, text: str, values: dict[str, str]) -> str:
        """``text`` with its ``{placeholders}`` filled from ``values`` (this copy's own first)."""
        values = {**values, **self.values}
        missing = [k for k in _PLACEHOLDER.findall(text) if k not in values]
        if missing:
            raise LaunchError(f"service {self.name}: no value for {{{missing[0]}}} in {text!r}; "
                              f"known: {', '.join(sorted(values))}")
        return _PLACEHOLDER.sub(lambda mt: values[mt.group(1)], text)

    def argv(self, values: dict[str, str]) -> list[str]:
        """The command with ``{placeholders}`` filled from ``values``."""
        return [self.fill(part, values) for part in self.command]

    @property
    def swappable(self) -> bool:
        """Whether `sapling swap` can switch this service's implementation."""
        return bool(self.impls)


@dataclass(frozen=True)
class LaunchFile:
    """A parsed launch file."""

    name: str
    services: tuple[ServiceSpec, ...]
    source: str

    def for_fleet(self, robots: list[str], starts: list[str] | None = None) -> LaunchFile:
        """The launch file of a fleet of ``robots`` (their names; ``starts``: each one's ``X,Y,YAW`` or ""):
        every ``per_robot`` service becomes one copy per robot, ``<name>-<robot>``, whose processes serve that
        robot's keys (``SAPLING_MEMBER``); a one-robot fleet is the launch file as it is."""
        if len(robots) <= 1:
            return self
        starts = starts or [""] * len(robots)
        out: list[ServiceSpec] = []
        for spec in self.services:
            if not spec.per_robot:
                out.append(spec)
                continue
            for robot, start in zip(robots, starts, strict=True):
                out.append(replace(spec, name=f"{spec.name}-{robot}", env={**spec.env, "SAPLING_MEMBER": robot},
                                   values={**spec.values, "member": robot, "member_start": start}))
        return LaunchFile(self.name, tuple(out), self.source)

    def service(self, name: str) -> ServiceSpec:
        for s in self.services:
            if s.name == name:
                return s
        raise LaunchError(f"{self.source}: no service {name!r}; services: {', '.join(s.name for s in self.services)}")


def _err(src: str, where: str, text: str) -> LaunchError:
    return LaunchError(f"{src}: {where}: {text}")


def _names(source: str, where: str, value: object) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise _err(source, where, f"must be a list of non-empty strings, got {value!r}")
    return tuple(value)


def parse_launch(data: dict[str, Any], source: str = "<memory>") -> LaunchFile:
    """Validate a decoded launch document."""
    run = data.get("run", {})
    if not isinstance(run, dict):
        raise _err(source, "run", f"must be a table, got {run!r}")
    raw = data.get("service")
    if not isinstance(raw, list) or not raw:
        raise _err(source, "service", "needs at least one [[service]] table")
    services, seen = [], set()
    for i, item in enumerate(raw):
        where = f"service[{i}]"
        if not isinstance(item, dict):
            raise _err(source, where, f"must be a table, got {item!r}")
        unknown = sorted(set(item) - _SERVICE_KEYS)
        if unknown:
            raise _err(source, where,
                       f"unknown field(s) {', '.join(unknown)}; known: {', '.join(sorted(_SERVICE_KEYS))}")
        name = item.get("name")
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_\-]+", name):
            raise _err(source, f"{where}.name", f"must be letters, digits, '_' or '-', got {name!r}")
        if name in seen:
            raise _err(source, f"{where}.name", f"{name!r} appears twice")
        seen.add(name)
        where = f"service {name}"
        if ("module" in item) == ("command" in item):
            raise _err(source, where, "needs exactly one of 'module' or 'command'")
        args = item.get("args", [])
        if not isinstance(args, list) or not all(isinstance(a, str | int | float) for a in args):
            raise _err(source, f"{where}.args", f"must be a list of strings, got {args!r}")
        if "module" in item:
            if not isinstance(item["module"], str) or not item["module"]:
                raise _err(source, f"{where}.module", f"must be a module name, got {item['module']!r}")
            command = ("{python}", "-m", item["module"], *map(str, args))
        else:
            cmd = item["command"]
            if not isinstance(cmd, list) or not cmd or not all(isinstance(c, str) for c in cmd):
                raise _err(source, f"{where}.command", f"must be a non-empty list of strings, got {cmd!r}")
            command = (*cmd, *map(str, args))
        restart = item.get("restart", "on-failure")
        if restart not in RESTART_POLICIES:
            raise _err(source, f"{where}.restart", f"must be one of {', '.join(RESTART_POLICIES)}, got {restart!r}")
        timeout = item.get("ready_timeout_s", 60.0)
        if not isinstance(timeout, int | float) or isinstance(timeout, bool) or timeout <= 0:
            raise _err(source, f"{where}.ready_timeout_s", f"must be a positive number, got {timeout!r}")
        env = item.get("env", {})
        if not isinstance(env, dict) or not all(isinstance(v, str | int | float) for v in env.values()):
            raise _err(source, f"{where}.env", f"must be a table of strings, got {env!r}")
        role = item.get("role", "")
        if role not in ROLES:
            raise _err(source, f"{where}.role",
                       f"must be one of {', '.join(r or '(none)' for r in ROLES)}, got {role!r}")
        grace = item.get("grace_s", 5.0)
        if not isinstance(grace, int | float) or grace < 0:
            raise _err(source, f"{where}.grace_s", f"must be a number >= 0, got {grace!r}")
        routes = _names(source, f"{where}.routes", item.get("routes", []))
        from ..bus.keys import QUERIES

        for r in routes:
            if r not in QUERIES:
                raise _err(source, f"{where}.routes", f"{r!r} is not a registered rpc endpoint; known: "
                                                        f"{', '.join(QUERIES)}")
        impls = _names(source, f"{where}.impls", item.get("impls", []))
        heartbeat = item.get("heartbeat", True)
        if not isinstance(heartbeat, bool):
            raise _err(source, f"{where}.heartbeat", f"must be true or false, got {heartbeat!r}")
        stall = item.get("stall_restart_s", 20.0)
        if not isinstance(stall, int | float) or isinstance(stall, bool) or not stall > STALL_AFTER_S:
            raise _err(source, f"{where}.stall_restart_s", f"must be a number of seconds > {STALL_AFTER_S:g} (a "
                                                           f"service shows as stalled after that), got {stall!r}")
        per_robot = item.get("per_robot", False)
        if not isinstance(per_robot, bool):
            raise _err(source, f"{where}.per_robot", f"must be true or false, got {per_robot!r}")
        host = item.get("host", "")
        if not isinstance(host, str) or (host and not re.fullmatch(r"[A-Za-z0-9_\-]+", host)):
            raise _err(source, f"{where}.host", f"must be a host name (letters, digits, '_' or '-'), got {host!r}")
        services.append(ServiceSpec(name, command, restart, float(timeout), {k: str(v) for k, v in env.items()},
                                    str(item.get("impl", "")), role, float(grace), bool(item.get("wait_ready", True)),
                                    routes, impls, heartbeat, float(stall), host, per_robot))
    return LaunchFile(str(run.get("name", Path(source).stem)), tuple(services), source)


def load_launch(path: str | Path) -> LaunchFile:
    """Read and validate a launch TOML file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise LaunchError(f"{path}: cannot read the launch file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise LaunchError(f"{path}: bad TOML: {exc}") from None
    return parse_launch(data, str(path))


def shipped_launch(name: str) -> Path:
    """Path of a launch file shipped in ``services/launch/`` (e.g. ``tour``)."""
    folder = resources.files("services") / "launch"
    candidate = folder / f"{name}.toml"
    if not candidate.is_file():
        names = sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))
        raise LaunchError(f"no shipped launch file {name!r}; shipped: {', '.join(names)}")
    return Path(str(candidate))
