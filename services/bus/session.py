"""One way to open a Zenoh session, shared by every process.

Peer mode, multicast scouting off, gossip on. By default every process listens on a free loopback
port and connects to the run's rendezvous endpoint (``tcp/127.0.0.1:7447``, where the supervisor
listens); gossip then lets the peers find each other directly. ``--connect`` / ``--listen`` (or
``SAPLING_ZENOH_CONNECT`` / ``SAPLING_ZENOH_LISTEN``, comma separated, or a JSON5 file in
``SAPLING_ZENOH_CONFIG``) join a router or processes on other hosts.

Size limits: a receiver drops, unread, any payload over its key's limit (``KeySpec.max_bytes``; override
per key with ``SAPLING_MAX_PAYLOAD="map=32MiB,scan=1MiB"``), and Zenoh itself drops any message larger than
the largest key limit plus a little (``transport/link/rx/max_message_size``), before it is reassembled.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
from dataclasses import dataclass, field, replace
from pathlib import Path

import zenoh

from .keys import KEYS

__all__ = ["DEFAULT_ENDPOINT", "MESSAGE_SLACK_BYTES", "BusConfig", "add_bus_arguments", "free_tcp_endpoint",
           "open_session", "parse_payload_limits"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
MESSAGE_SLACK_BYTES = 64 * 1024
"""[bytes] Zenoh's message limit is the largest payload limit plus this (header, key, encoding)."""
_UNITS = {"": 1, "b": 1, "kib": 1 << 10, "kb": 1000, "mib": 1 << 20, "mb": 1000**2, "gib": 1 << 30, "gb": 1000**3}


def _split(text: str | None) -> tuple[str, ...]:
    return tuple(p.strip() for p in (text or "").split(",") if p.strip())


def parse_payload_limits(text: str) -> dict[str, int]:
    """``"map=32MiB,scan=1MiB"`` -> ``{"map": 33554432, "scan": 1048576}`` (key names of the registry, or
    ``*`` for unregistered keys). Raises ValueError naming the bad item."""
    out: dict[str, int] = {}
    for item in _split(text):
        name, sep, size = item.partition("=")
        name, size = name.strip(), size.strip().lower().replace(" ", "")
        if not sep or (name not in KEYS and name != "*"):
            raise ValueError(f"payload limit {item!r}: expected KEY=SIZE with KEY one of {', '.join(KEYS)} or *")
        digits = size.rstrip("abcdefghijklmnopqrstuvwxyz")
        unit = size[len(digits):]
        try:
            value = int(float(digits) * _UNITS[unit])
        except (ValueError, KeyError):
            raise ValueError(f"payload limit {item!r}: size must be a number with an optional unit "
                             f"(B, KiB, MiB, GiB, kB, MB, GB)") from None
        if value < 1:
            raise ValueError(f"payload limit {item!r}: size must be at least 1 byte")
        out[name] = value
    return out


@dataclass(frozen=True)
class BusConfig:
    """Where a process meets the others. ``listen``/``connect`` are Zenoh endpoints."""

    robot: str = "robot0"
    member: str = ""  # the fleet robot a per-robot process serves ("" the run's own; SAPLING_MEMBER)
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    connect: tuple[str, ...] = (DEFAULT_ENDPOINT,)
    config_file: Path | None = None
    extra: dict[str, str] = field(default_factory=dict)  # JSON5 key -> value, for anything else
    payload_limits: dict[str, int] = field(default_factory=dict)  # key name -> bytes (overrides the registry)
    mode: str = "peer"  # "client" for a short-lived tool (status, stop, replay): one link, to the endpoint;
    #                     "router" for `sapling router`
    wait_for_link: bool = False  # client mode: keep trying to connect (a router not up yet) instead of failing
    keys: Path | None = None  # a run's keys (sapling keys init): TLS with mutual authentication, access control
    identity: str = ""  # whose certificate this process shows (a service's name; Node fills it in)

    @property
    def max_message_bytes(self) -> int:
        """Zenoh's limit: the largest payload any key accepts, plus :data:`MESSAGE_SLACK_BYTES`."""
        largest = max([spec.max_bytes for spec in KEYS.values()] + list(self.payload_limits.values()))
        return largest + MESSAGE_SLACK_BYTES

    @classmethod
    def from_env(cls, env: dict[str, str] | None = None) -> BusConfig:
        """Defaults overridden by SAPLING_ROBOT, SAPLING_MEMBER, SAPLING_ZENOH_LISTEN, SAPLING_ZENOH_CONNECT,
        SAPLING_ZENOH_CONFIG, SAPLING_MAX_PAYLOAD, SAPLING_KEYS, SAPLING_IDENTITY, SAPLING_ZENOH_MODE,
        SAPLING_ZENOH_WAIT."""
        env = dict(os.environ if env is None else env)
        cfg = cls()
        if env.get("SAPLING_ROBOT"):
            cfg = replace(cfg, robot=env["SAPLING_ROBOT"])
        if env.get("SAPLING_MEMBER"):
            cfg = replace(cfg, member=env["SAPLING_MEMBER"])
        if env.get("SAPLING_ZENOH_LISTEN"):
            cfg = replace(cfg, listen=_split(env["SAPLING_ZENOH_LISTEN"]))
        if env.get("SAPLING_ZENOH_CONNECT"):
            cfg = replace(cfg, connect=_split(env["SAPLING_ZENOH_CONNECT"]))
        if env.get("SAPLING_ZENOH_CONFIG"):
            cfg = replace(cfg, config_file=Path(env["SAPLING_ZENOH_CONFIG"]))
        if env.get("SAPLING_MAX_PAYLOAD"):
            cfg = replace(cfg, payload_limits=parse_payload_limits(env["SAPLING_MAX_PAYLOAD"]))
        if env.get("SAPLING_KEYS"):
            cfg = replace(cfg, keys=Path(env["SAPLING_KEYS"]))
        if env.get("SAPLING_IDENTITY"):
            cfg = replace(cfg, identity=env["SAPLING_IDENTITY"])
        if env.get("SAPLING_ZENOH_MODE"):
            cfg = replace(cfg, mode=env["SAPLING_ZENOH_MODE"])
        if env.get("SAPLING_ZENOH_WAIT") == "1":
            cfg = replace(cfg, wait_for_link=True)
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
        if getattr(args, "keys", None):
            cfg = replace(cfg, keys=Path(args.keys))
        return cfg

    def env(self) -> dict[str, str]:
        """Environment variables that give a child process this same config."""
        out = {"SAPLING_ROBOT": self.robot, "SAPLING_ZENOH_LISTEN": ",".join(self.listen),
               "SAPLING_ZENOH_CONNECT": ",".join(self.connect)}
        if self.member:
            out["SAPLING_MEMBER"] = self.member
        if self.config_file:
            out["SAPLING_ZENOH_CONFIG"] = str(self.config_file)
        if self.payload_limits:
            out["SAPLING_MAX_PAYLOAD"] = ",".join(f"{k}={v}" for k, v in self.payload_limits.items())
        if self.keys is not None:
            out["SAPLING_KEYS"] = str(self.keys)
        if self.mode != "peer":
            out["SAPLING_ZENOH_MODE"] = self.mode
        if self.wait_for_link:
            out["SAPLING_ZENOH_WAIT"] = "1"
        return out

    def zenoh_config(self) -> zenoh.Config:
        """The Zenoh configuration: the file (if any), then peer mode, no multicast, gossip, endpoints."""
        if self.config_file is not None:
            if not self.config_file.is_file():
                raise FileNotFoundError(f"Zenoh config file {self.config_file} does not exist")
            conf = zenoh.Config.from_file(str(self.config_file))
        else:
            conf = zenoh.Config()
        if self.mode not in ("peer", "client", "router"):
            raise ValueError(f"bus mode must be 'peer', 'client' or 'router', got {self.mode!r}")
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("scouting/gossip/enabled", "true")
        # a client has one link, to the endpoint, whose peer routes for it: it never dials the other peers
        # (a frozen peer then cannot stall a `sapling status`: its handshake would have taken the lease, 10 s)
        conf.insert_json5("listen/endpoints", json.dumps(list(self.listen) if self.mode != "client" else []))
        conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        if self.mode == "client" and self.wait_for_link:  # a service or agent through a router: wait for it
            conf.insert_json5("connect/timeout_ms", "-1")
            conf.insert_json5("connect/exit_on_failure", "false")
        conf.insert_json5("transport/link/rx/max_message_size", str(self.max_message_bytes))
        if self.keys is not None:
            self._secure(conf)
        for key, value in self.extra.items():
            conf.insert_json5(key, value)
        return conf


    def _secure(self, conf: zenoh.Config) -> None:
        """TLS links only, mutual authentication with the run's CA, this identity's certificate, the run's access
        control (services/bus/trust.py)."""
        from .trust import KeysError, TrustDir

        if not self.identity:
            raise KeysError("a secured bus session needs an identity (whose certificate it shows)")
        listen = self.listen if self.mode != "client" else ()  # a client listens nowhere
        plain = [e for e in (*listen, *self.connect) if not e.startswith("tls/")]
        if plain:
            raise KeysError(f"with run keys every endpoint is tls/HOST:PORT; got {', '.join(plain)}")
        trust = TrustDir(self.keys)  # type: ignore[arg-type]
        pem, key = trust.cert(self.identity)
        conf.insert_json5("transport/link/protocols", '["tls"]')
        conf.insert_json5("transport/link/tls", json.dumps({
            "root_ca_certificate": str(trust.ca), "enable_mtls": True, "verify_name_on_connect": False,
            "listen_certificate": str(pem), "listen_private_key": str(key),
            "connect_certificate": str(pem), "connect_private_key": str(key)}))
        if self.mode != "client":
            # a client's one link is to a peer of the run that routes for it and has judged each sender on its
            # own ingress; what it relays arrives under its identity, which the rules would refuse
            conf.insert_json5("access_control", trust.acl.read_text())


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """The bus options every process takes."""
    g = parser.add_argument_group("bus (Zenoh)")
    g.add_argument("--robot", default=None, help="robot namespace: keys live under sapling/ROBOT/ (default robot0)")
    g.add_argument("--connect", default=None, metavar="ENDPOINTS",
                   help=f"comma-separated endpoints to connect to (default {DEFAULT_ENDPOINT})")
    g.add_argument("--listen", default=None, metavar="ENDPOINTS",
                   help="comma-separated endpoints to listen on (default a free loopback port)")
    g.add_argument("--zenoh-config", default=None, metavar="FILE", help="a Zenoh JSON5 config file to start from")
    g.add_argument("--keys", default=None, metavar="DIR",
                   help="the run's keys (sapling keys init): TLS links with mutual authentication and access control")


class BusUnreachable(ConnectionError):
    """No link to any of the endpoints a client (or a peer told to) connects to."""


def open_session(cfg: BusConfig) -> zenoh.Session:
    """Open a Zenoh session with ``cfg`` (use as a context manager: ``with open_session(cfg) as s``);
    :class:`BusUnreachable` when a client finds nobody at its endpoint."""
    try:
        return zenoh.open(cfg.zenoh_config())
    except zenoh.ZError as exc:
        if "Unable to connect" not in str(exc):
            raise
        raise BusUnreachable(f"nobody answers at {', '.join(cfg.connect)} (is the run, or its router, up there? "
                             "with --keys: are they the run's keys?)") from None


def free_tcp_endpoint(host: str = "127.0.0.1") -> str:
    """A ``tcp/host:port`` endpoint on a port that is free right now (for tests and the supervisor)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return f"tcp/{host}:{s.getsockname()[1]}"
