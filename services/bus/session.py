"""One way to open a Zenoh session, shared by every process.

Peer mode, multicast scouting off, gossip on. By default every process listens on a free loopback
port and connects to the run's rendezvous endpoint (``tcp/127.0.0.1:7447``, where the supervisor
listens); gossip then lets the peers find each other directly. ``--connect`` / ``--listen`` (or
``SAPLING_ZENOH_CONNECT`` / ``SAPLING_ZENOH_LISTEN``, comma separated, or a JSON5 file in
``SAPLING_ZENOH_CONFIG``) join a router or processes on other hosts.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
from dataclasses import dataclass, field, replace
from pathlib import Path

import zenoh

__all__ = ["DEFAULT_ENDPOINT", "BusConfig", "add_bus_arguments", "free_tcp_endpoint", "open_session"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def _split(text: str | None) -> tuple[str, ...]:
    return tuple(p.strip() for p in (text or "").split(",") if p.strip())


@dataclass(frozen=True)
class BusConfig:
    """Where a process meets the others. ``listen``/``connect`` are Zenoh endpoints."""

    robot: str = "robot0"
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    connect: tuple[str, ...] = (DEFAULT_ENDPOINT,)
    config_file: Path | None = None
    extra: dict[str, str] = field(default_factory=dict)  # JSON5 key -> value, for anything else

    @classmethod
    def from_env(cls, env: dict[str, str] | None = None) -> BusConfig:
        """Defaults overridden by SAPLING_ROBOT, SAPLING_ZENOH_LISTEN, SAPLING_ZENOH_CONNECT, SAPLING_ZENOH_CONFIG."""
        env = dict(os.environ if env is None else env)
        cfg = cls()
        if env.get("SAPLING_ROBOT"):
            cfg = replace(cfg, robot=env["SAPLING_ROBOT"])
        if env.get("SAPLING_ZENOH_LISTEN"):
            cfg = replace(cfg, listen=_split(env["SAPLING_ZENOH_LISTEN"]))
        if env.get("SAPLING_ZENOH_CONNECT"):
            cfg = replace(cfg, connect=_split(env["SAPLING_ZENOH_CONNECT"]))
        if env.get("SAPLING_ZENOH_CONFIG"):
            cfg = replace(cfg, config_file=Path(env["SAPLING_ZENOH_CONFIG"]))
        return cfg

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> BusConfig:
        """The environment's config, then the command line's --robot/--listen/--connect/--zenoh-config."""
        cfg = cls.from_env()
        if getattr(args, "robot", None):
            cfg = replace(cfg, robot=args.robot)
        if getattr(args, "listen", None):
            cfg = replace(cfg, listen=_split(args.listen))
        if getattr(args, "connect", None):
            cfg = replace(cfg, connect=_split(args.connect))
        if getattr(args, "zenoh_config", None):
            cfg = replace(cfg, config_file=Path(args.zenoh_config))
        return cfg

    def env(self) -> dict[str, str]:
        """Environment variables that give a child process this same config."""
        out = {"SAPLING_ROBOT": self.robot, "SAPLING_ZENOH_LISTEN": ",".join(self.listen),
               "SAPLING_ZENOH_CONNECT": ",".join(self.connect)}
        if self.config_file:
            out["SAPLING_ZENOH_CONFIG"] = str(self.config_file)
        return out

    def zenoh_config(self) -> zenoh.Config:
        """The Zenoh configuration: the file (if any), then peer mode, no multicast, gossip, endpoints."""
        if self.config_file is not None:
            if not self.config_file.is_file():
                raise FileNotFoundError(f"Zenoh config file {self.config_file} does not exist")
            conf = zenoh.Config.from_file(str(self.config_file))
        else:
            conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("scouting/gossip/enabled", "true")
        conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        for key, value in self.extra.items():
            conf.insert_json5(key, value)
        return conf


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """The bus options every process takes."""
    g = parser.add_argument_group("bus (Zenoh)")
    g.add_argument("--robot", default=None, help="robot namespace: keys live under sapling/ROBOT/ (default robot0)")
    g.add_argument("--connect", default=None, metavar="ENDPOINTS",
                   help=f"comma-separated endpoints to connect to (default {DEFAULT_ENDPOINT})")
    g.add_argument("--listen", default=None, metavar="ENDPOINTS",
                   help="comma-separated endpoints to listen on (default a free loopback port)")
    g.add_argument("--zenoh-config", default=None, metavar="FILE", help="a Zenoh JSON5 config file to start from")


def open_session(cfg: BusConfig) -> zenoh.Session:
    """Open a Zenoh session with ``cfg`` (use as a context manager: ``with open_session(cfg) as s``)."""
    return zenoh.open(cfg.zenoh_config())


def free_tcp_endpoint(host: str = "127.0.0.1") -> str:
    """A ``tcp/host:port`` endpoint on a port that is free right now (for tests and the supervisor)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return f"tcp/{host}:{s.getsockname()[1]}"
