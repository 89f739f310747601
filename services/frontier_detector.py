"""A frontier detector process (run twice: ``--mode global`` and ``--mode local``).

    python -m services.frontier_detector --mode global|local [--step M] [--iterations N] [--period S]

Every ``--period`` seconds of sim time it grows its RRT on the current map (mirrored from the mapper's
full grids and region updates) from the robot's pose, and publishes the new frontier points on
``explore/frontiers/<mode>``; its tree goes out on ``explore/tree/<mode>`` at most every
``--tree-period`` seconds, for the recording to animate, and less often as it grows beyond
``--tree-edges`` edges (the global tree lives for the whole run: unthrottled, a 900 s run's trees made
most of a 500 MB recording and the recorder fell behind).
"""

from __future__ import annotations

import argparse

import numpy as np

from rrtcore.exploration import FRONTIER_MODES, FrontierDetector, FrontierDetectorOptions

from .bus import BusConfig, Node, add_bus_arguments
from .bus import messages as m
from .grid_mirror import LiveMap

__all__ = ["TREE_EDGES_PER_PERIOD", "FrontierService", "main"]

TREE_EDGES_PER_PERIOD = 5000
"""A tree of n edges goes out every max(1, n / this) tree periods: about 160 kB of edges per period at most."""


class FrontierService:
    """Wires a :class:`FrontierDetector` to the bus; periods are in sim time."""

    def __init__(self, node: Node, detector: FrontierDetector, mode: str, period_s: float,
                 tree_period_s: float, tree_edges_per_period: int = TREE_EDGES_PER_PERIOD) -> None:
        self.node = node
        self.detector = detector
        self.mode = mode
        self.period_ns = int(period_s * 1e9)
        self.tree_period_ns = int(tree_period_s * 1e9)
        self.tree_edges_per_period = tree_edges_per_period
        self.map = LiveMap()
        self.pose: tuple[float, float] | None = None
        self._next = 0
        self._next_tree = 0
        self.found = 0

    def on_odom(self, msg: m.Odometry) -> None:
        self.pose = (msg.x, msg.y)
        if msg.stamp_ns < self._next:
            return
        self._next = msg.stamp_ns + self.period_ns
        snap = self.map.snapshot()
        if snap is None:
            return
        grid, res, origin = snap
        result = self.detector.grow(grid, res, origin, self.pose)
        self.node.timing("grow", result.elapsed_s)
        if result.points.shape[0]:
            self.found += result.points.shape[0]
            self.node.publish(self.node.keys.of("frontiers", self.mode),
                              m.Points(stamp_ns=msg.stamp_ns, points=result.points))
        if msg.stamp_ns >= self._next_tree:
            edges = self.detector.tree_edges()
            periods = max(1.0, len(edges) / self.tree_edges_per_period)
            self._next_tree = msg.stamp_ns + int(self.tree_period_ns * periods)
            self.node.publish(self.node.keys.of("trees", self.mode),
                              m.TreeEdges(stamp_ns=msg.stamp_ns, segments=edges))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.frontier_detector", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mode", required=True, choices=list(FRONTIER_MODES), help="global or local tree")
    p.add_argument("--step", type=float, default=None, help="tree edge length [m] (default 3 global, 1 local)")
    p.add_argument("--iterations", type=int, default=200, help="RRT iterations per update (default 200)")
    p.add_argument("--period", type=float, default=0.5, help="sim seconds between updates (default 0.5)")
    p.add_argument("--tree-period", type=float, default=2.0,
                   help="sim seconds between tree messages (default 2), times n / N for a tree of n > N edges")
    p.add_argument("--tree-edges", type=int, default=TREE_EDGES_PER_PERIOD, metavar="N",
                   help=f"tree size [edges] beyond which tree messages thin out (default {TREE_EDGES_PER_PERIOD})")
    p.add_argument("--seed", type=int, default=0, help="seed of the detector's random stream")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    if args.tree_edges < 1:
        p.error(f"--tree-edges must be >= 1, got {args.tree_edges}")
    step = args.step if args.step is not None else (3.0 if args.mode == "global" else 1.0)
    detector = FrontierDetector(FrontierDetectorOptions(mode=args.mode, step=step, iterations=args.iterations),
                                np.random.default_rng(args.seed + (0 if args.mode == "global" else 1)))
    with Node(f"frontier_{args.mode}", BusConfig.from_args(args), impl=f"rrt-{args.mode}") as node:
        service = FrontierService(node, detector, args.mode, args.period, args.tree_period, args.tree_edges)
        service.map.attach(node)
        node.subscribe("odom", m.Odometry, service.on_odom)
        node.ready()
        node.spin()
        node.info(f"found {service.found} frontier points")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
