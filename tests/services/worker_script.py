"""A minimal real service process for supervisor tests (a Node that behaves as told by its arguments).

    python worker_script.py NAME [--exit-after S] [--code N] [--crash-at-start] [--drop-token-after S]
                                 [--serve RPC --impl IMPL --delay S] [--client RPC --count N --out FILE]

``--serve plan`` answers ``rpc/plan`` with a PlanReply naming IMPL (``planner``) and the count so far (``length``)
after ``--delay`` seconds of "work"; ``--client plan`` sends ``--count`` requests back to back (or until the
``--until`` file exists), writes ``{"ok": [...impls], "failed": [...reasons]}`` to ``--out`` and exits 0 (a
scenario). ``--freeze-heartbeat-after S`` stops the heartbeat thread's sending after S s (a wedged node).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

import numpy as np

from services.bus import BusConfig, Node, RequestError
from services.bus import messages as m


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("name")
    p.add_argument("--exit-after", type=float, default=None)
    p.add_argument("--code", type=int, default=0)
    p.add_argument("--crash-at-start", action="store_true")
    p.add_argument("--drop-token-after", type=float, default=None)
    p.add_argument("--serve", default=None)
    p.add_argument("--impl", default="test-worker")
    p.add_argument("--delay", type=float, default=0.0)
    p.add_argument("--client", default=None)
    p.add_argument("--count", type=int, default=10)
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--until", type=Path, default=None, help="with --client: keep asking until this file exists")
    p.add_argument("--ignore-sigterm", action="store_true", help="a service that will not stop: needs SIGKILL")
    p.add_argument("--fail-handler", action="store_true",
                   help="publish odometry at 20 Hz and handle it with a handler that raises on every message")
    args = p.parse_args()
    if args.crash_at_start:
        print("crashing on purpose", file=sys.stderr)
        return 3
    with Node(args.name, BusConfig.from_env(), impl=args.impl) as node:
        if args.serve:
            answered = [0]

            def answer(_req: m.PlanRequest) -> m.PlanReply:
                time.sleep(args.delay)  # the "work"
                answered[0] += 1
                return m.PlanReply(planner=args.impl, length=float(answered[0]), path=np.zeros((1, 2)))

            node.serve(args.serve, answer, workers=1)
        if args.fail_handler:
            def broken(msg: m.Odometry) -> None:
                raise ValueError(f"cannot handle odometry {msg.seq}")

            def publish_odometry() -> None:
                while not node.stopping.wait(0.05):
                    node.publish("odom", m.Odometry())

            node.subscribe("odom", m.Odometry, broken)
            node.spawn("odom", publish_odometry)
        node.ready()
        if args.ignore_sigterm:
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            while True:
                time.sleep(0.05)
        if args.client:
            ok, failed = [], []
            n = 0
            while (n < args.count) if args.until is None else not args.until.exists():
                n += 1
                try:
                    ok.append(node.request(args.client, m.PlanRequest(), timeout_s=30).planner)
                except RequestError as exc:
                    failed.append(str(exc))
            args.out.write_text(json.dumps({"ok": ok, "failed": failed}))
            return 0
        t0 = time.monotonic()
        while not node.stopping.is_set():
            if args.exit_after is not None and time.monotonic() - t0 > args.exit_after:
                return args.code
            if args.drop_token_after is not None and time.monotonic() - t0 > args.drop_token_after:
                node._token.undeclare()  # alive process, dead token: the supervisor must notice
                args.drop_token_after = None
            node.stopping.wait(0.05)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
