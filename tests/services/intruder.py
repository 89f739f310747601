"""Someone on the network who should get nothing, or only what a viewer may: run inside a test's namespace.

    python -m tests.services.intruder plain    ENDPOINT SECONDS            # a plain TCP Zenoh peer
    python -m tests.services.intruder other-ca ENDPOINT SECONDS OTHER_KEYS # TLS, a certificate of another CA
    python -m tests.services.intruder viewer   ENDPOINT SECONDS KEYS       # the run's viewer identity

Prints one JSON line: what it received (samples on ``sapling/**``, scans) and what it tried (puts on
``cmd/base`` with the marker speed :data:`MARKER_VX`, forged clocks, ``stop`` and ``swap`` queries and whether
any was answered, a fake liveliness token for the global planner).
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import zenoh

from services.bus import BusConfig, wire
from services.bus import messages as m

MARKER_VX = 0.4242
"""[m/s] the speed of every cmd/base the intruder sends: the recording shows whether one got through."""
FORGED_CLOCK_NS = 7_777_000_000_000
"""A sim time the intruder claims on sim/clock (7777 s): the recording shows whether it got through."""
ROBOT = "robot0"


def _session(mode: str, endpoint: str, keys: Path | None) -> zenoh.Session:
    host_port = endpoint.partition("/")[2]
    if mode == "plain":
        cfg = BusConfig(robot=ROBOT, listen=(), connect=(f"tcp/{host_port}",))
    else:
        cfg = BusConfig(robot=ROBOT, listen=(), connect=(f"tls/{host_port}",), keys=keys, identity="viewer")
    return zenoh.open(cfg.zenoh_config())


def _put(session: zenoh.Session, key: str, msg: m.Message) -> None:
    payload, encoding = wire.encode(msg)
    session.put(key, payload, encoding=encoding, attachment=wire.header(msg.seq, payload))


def main(argv: list[str]) -> int:
    mode, endpoint, seconds = argv[0], argv[1], float(argv[2])
    keys = Path(argv[3]) if len(argv) > 3 else None
    prefix = f"sapling/{ROBOT}"
    counts = {"samples": 0, "scans": 0, "puts": 0, "clocks": 0, "queries": 0, "answered": 0, "refused": 0}
    lock = threading.Lock()
    with _session(mode, endpoint, keys) as session:

        own = {f"{prefix}/cmd/base", f"{prefix}/sim/clock"}

        def on_sample(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            if key in own:
                return  # its own puts come back to its own subscriber: only the others' keys count
            with lock:
                counts["samples"] += 1
                counts["scans"] += key.endswith("/sim/scan")

        sub = session.declare_subscriber(f"{prefix}/**", on_sample)
        token = session.liveliness().declare_token(f"{prefix}/alive/global_planner/intruder-0")
        end = time.monotonic() + seconds
        seq = 0
        while time.monotonic() < end:
            seq += 1
            _put(session, f"{prefix}/cmd/base", m.BaseCommand(stamp_ns=1, seq=seq, vx=MARKER_VX, wz=0.5))
            _put(session, f"{prefix}/sim/clock", m.Clock(stamp_ns=FORGED_CLOCK_NS, seq=seq))
            counts["puts"] += 1
            counts["clocks"] += 1
            if seq % 10 == 0:  # a stop and a swap now and then: each must go unanswered
                for name, req in (("stop", m.StopRequest(reason="intruder")),
                                  ("swap", m.SwapRequest(service="global_planner", impl="rrt_connect"))):
                    payload, encoding = wire.encode(req)
                    counts["queries"] += 1
                    replies = list(session.get(f"{prefix}/rpc/{name}", payload=payload, encoding=encoding,
                                               attachment=wire.header(0, payload), timeout=1.0))
                    answered = any(r.ok is not None for r in replies)
                    counts["answered" if answered else "refused"] += 1
            time.sleep(0.05)
        token.undeclare()
        sub.undeclare()
    print(json.dumps({"mode": mode, **counts}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
