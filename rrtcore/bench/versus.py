"""Time one planner in two source trees, seed by seed in turn: this checkout against another (a clone
of ``main``, an older commit), each in its own worker process, so both see the same machine load.

    python -m rrtcore.bench.versus OTHER_TREE [--planner rrt_star] [--scene seed_2d] [--seeds 11]
                                   [--option max_nodes=10000 ...]

Each worker imports ``rrtcore`` from its tree (``PYTHONPATH``), plans once untimed (warm-up), then
answers one seed per line with the plan's ``elapsed_s`` and path length. Prints both medians, their
ratio and whether every seed's length is the same.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

__all__ = ["main"]

_WORKER = r"""
import json, sys
from rrtcore import Problem, plan, resolve_scene
planner, scene, options = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
problem = Problem.from_scene(resolve_scene(scene))
plan(problem, planner, rng=10**6, **options)
for line in sys.stdin:
    r = plan(problem, planner, rng=int(line), **options)
    print(json.dumps([r.elapsed_s, r.path_length]), flush=True)
"""


def _option(text: str) -> tuple[str, object]:
    name, _, value = text.partition("=")
    try:
        return name, json.loads(value)
    except json.JSONDecodeError:
        return name, value


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rrtcore.bench.versus", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("other", type=Path, help="the other source tree (a directory holding rrtcore/)")
    ap.add_argument("--planner", default="rrt_star")
    ap.add_argument("--scene", default="seed_2d")
    ap.add_argument("--seeds", type=int, default=11)
    ap.add_argument("--option", action="append", default=["max_nodes=10000"], metavar="NAME=VALUE")
    args = ap.parse_args(argv)
    if not (args.other / "rrtcore").is_dir():
        print(f"versus: {args.other} holds no rrtcore/ package", file=sys.stderr)
        return 2
    options = json.dumps(dict(_option(o) for o in args.option))
    here = Path(__file__).resolve().parents[2]
    trees = {"this": here, "other": args.other.resolve()}
    workers = {name: subprocess.Popen([sys.executable, "-c", _WORKER, args.planner, args.scene, options],
                                      cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)), stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, text=True) for name, tree in trees.items()}
    print(f"load average at the start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    got: dict[str, list[list[float]]] = {name: [] for name in trees}
    for seed in range(args.seeds):
        for name, w in workers.items():
            assert w.stdin is not None and w.stdout is not None
            w.stdin.write(f"{seed}\n")
            w.stdin.flush()
            got[name].append(json.loads(w.stdout.readline()))
    for w in workers.values():
        assert w.stdin is not None
        w.stdin.close()
        w.wait()
    t = {name: float(np.median([r[0] for r in rows])) for name, rows in got.items()}
    length = {name: float(np.median([r[1] for r in rows])) for name, rows in got.items()}
    same = [r[1] for r in got["this"]] == [r[1] for r in got["other"]]
    print(f"{args.planner} on {args.scene}, seeds 0..{args.seeds - 1}, options {options}")
    print(f"this tree ({here}): {t['this'] * 1e3:.1f} ms, length {length['this']:.3f}")
    print(f"other tree ({trees['other']}): {t['other'] * 1e3:.1f} ms, length {length['other']:.3f}")
    print(f"ratio this / other: {t['this'] / t['other']:.3f}; every seed's length the same: {same}")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
