"""Autonomous exploration: RRT frontier detection, the frontier filter and goal assigner, and their parts.

One concept per module: :mod:`~.frontier_detector` (the multi-tree RRT frontier detector, Umari &
Mukhopadhyay 2017) and its :mod:`~.frontier_options`; the assigner (:mod:`~.assigner`) with its
:mod:`~.options`, the frontier :mod:`~.pool`, :mod:`~.clustering`, information :mod:`~.gain` (and
:mod:`~.visibility`), :mod:`~.travel` cost, :mod:`~.snapping`, :mod:`~.tour` costs, :mod:`~.scoring`, the
:mod:`~.blacklist`, :mod:`~.escape` from a pocket of the map, and what it :mod:`~.decision` returns; the
goal lifecycle around them (:mod:`~.explorer`: plan, follow, replan, give up, escape) behind a small interface
(:mod:`~.explorer_io`), and :mod:`~.coverage`. Grid conventions: :mod:`~.cells`.

Quick start::

    from rrtcore.exploration import Assigner, AssignerOptions, FrontierDetector, FrontierDetectorOptions

    detector = FrontierDetector(FrontierDetectorOptions(mode="local", step=0.5), rng=0)
    assigner = Assigner(AssignerOptions(strategy="revenue"))
    points = detector.update(grid, resolution, origin, robot_xy)
    decision = assigner.decide(grid, resolution, origin, robot_xy, points, now_s)
"""

from .assigner import Assigner
from .clustering import cluster_points
from .coverage import CoverageMeter
from .decision import (
    DROP_BLACKLISTED,
    DROP_EXPLORED,
    DROP_INFLATED,
    DROP_LOW_GAIN,
    DROP_OCCUPIED,
    DROP_OUTSIDE,
    DROP_UNREACHABLE,
    Candidate,
    Decision,
    Dropped,
)
from .escape import escape_target
from .explorer import Explorer, ExplorerOptions
from .explorer_io import ExplorerPort, PlanReply, PlanRequest
from .frontier_detector import FrontierDetector, FrontierUpdate
from .frontier_options import FRONTIER_MODES, FRONTIER_POINTS, FrontierDetectorOptions
from .gain import REGION_GAP_RADIUS, information_gain, region_gain, visible_gain
from .options import COST_MODES, GAIN_MODES, STRATEGIES, AssignerOptions
from .snapping import snap_to_free
from .tour import TOUR_MAX_CANDIDATES, open_tour_lengths
from .travel import reachable_within, travel_cost, traversable_mask

__all__ = [
    "COST_MODES",
    "DROP_BLACKLISTED",
    "DROP_EXPLORED",
    "DROP_INFLATED",
    "DROP_LOW_GAIN",
    "DROP_OCCUPIED",
    "DROP_OUTSIDE",
    "DROP_UNREACHABLE",
    "FRONTIER_MODES",
    "FRONTIER_POINTS",
    "GAIN_MODES",
    "REGION_GAP_RADIUS",
    "STRATEGIES",
    "TOUR_MAX_CANDIDATES",
    "Assigner",
    "AssignerOptions",
    "Candidate",
    "CoverageMeter",
    "Decision",
    "Dropped",
    "Explorer",
    "ExplorerOptions",
    "ExplorerPort",
    "FrontierDetector",
    "FrontierDetectorOptions",
    "FrontierUpdate",
    "PlanReply",
    "PlanRequest",
    "cluster_points",
    "escape_target",
    "information_gain",
    "open_tour_lengths",
    "reachable_within",
    "region_gain",
    "snap_to_free",
    "travel_cost",
    "traversable_mask",
    "visible_gain",
]
