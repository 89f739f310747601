"""`sapling router`: a Zenoh router for a run whose hosts cannot reach each other directly.

    sapling router --listen tls/0.0.0.0:7448 --keys run-keys
    sapling explore ... --router tls/ROUTER:7448 --keys run-keys      (on the robot)
    sapling agent --name ws --router tls/ROUTER:7448 --keys run-keys      (on the workstation)

It is Zenoh's own router (zenoh-python's session in router mode), with the run's TLS and access control when
given ``--keys`` (it shows the ``router`` identity). A Zenoh router relays between a peer linked to it and its
clients, but not between peers that cannot reach each other (measured with Zenoh 1.10 on network namespaces:
two peers on either side of a router got none of each other's messages; two clients, or a client and a peer,
got all). So through a router the supervisor's host keeps its local mesh of peers, each of them linked to the
router too, and the other hosts' agents and their services are the router's clients: their traffic passes
through it, and it enforces the access control on their ingress, by the identity of their certificate.
"""

from __future__ import annotations

import argparse
import signal
import threading

from ..bus.session import BusConfig, open_session
from .commands import check_endpoint, handle, trust_for

__all__ = ["add_arguments", "handle", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The `sapling router` options."""
    p.add_argument("--listen", required=True, metavar="ENDPOINT",
                   help="where the router listens, e.g. tls/0.0.0.0:7448 (every interface) or tls/10.0.0.3:7448")
    p.add_argument("--keys", default=None, metavar="DIR",
                   help="the run's keys (sapling keys init): needed for any endpoint that is not loopback")
    p.add_argument("--connect", default=None, metavar="ENDPOINTS",
                   help="other routers to connect to (comma separated)")


def run(args: argparse.Namespace) -> int:
    """Run the router until SIGINT/SIGTERM."""
    keys = trust_for(args.listen, args.keys, "--listen")
    connect = tuple(e.strip() for e in (args.connect or "").split(",") if e.strip())
    for e in connect:
        check_endpoint(e, "--connect")
    cfg = BusConfig(listen=(args.listen,), connect=connect, keys=keys, identity="router", mode="router")
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    with open_session(cfg) as session:
        print(f"[router] Zenoh router {session.zid()} listening on {args.listen}"
              f"{' (TLS, mutual authentication, the run access control)' if keys else ''}; Ctrl-C stops it",
              flush=True)
        done.wait()
    print("[router] stopped", flush=True)
    return 0
