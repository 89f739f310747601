"""A minimal real service process for supervisor tests (a Node that behaves as told by its arguments).

    python worker_script.py NAME [--exit-after S] [--code N] [--crash-at-start] [--drop-token-after S]
"""

from __future__ import annotations

import argparse
import sys
import time

from services.bus import BusConfig, Node


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("name")
    p.add_argument("--exit-after", type=float, default=None)
    p.add_argument("--code", type=int, default=0)
    p.add_argument("--crash-at-start", action="store_true")
    p.add_argument("--drop-token-after", type=float, default=None)
    args = p.parse_args()
    if args.crash_at_start:
        print("crashing on purpose", file=sys.stderr)
        return 3
    with Node(args.name, BusConfig.from_env(), impl="test-worker") as node:
        node.ready()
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
