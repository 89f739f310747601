"""The assigner's options (:class:`AssignerOptions`) and the strategies, gain measures and costs it knows."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import OptionsError
from ..kernels.backend import check_backend
from ..validate import check_integer, check_number

__all__ = [
    "COST_MODES",
    "GAIN_MODES",
    "STRATEGIES",
    "AssignerOptions",
]

#: The scoring strategies :class:`AssignerOptions` accepts.
STRATEGIES = ("revenue", "umari", "nearest")


#: The gain measures :class:`AssignerOptions` accepts.
GAIN_MODES = ("area", "visible", "region")


#: The travel costs :class:`AssignerOptions` accepts for the revenue strategy.
COST_MODES = ("path", "tour")


@dataclass(frozen=True)
class AssignerOptions:
    """Every setting of :class:`Assigner`; validated on construction (:class:`~rrtcore.errors.OptionsError`).

    Attributes:
        strategy: "revenue" (lambda * h * gain - path cost), "umari" (same with straight-line distance, the
            original) or "nearest" (smallest path cost, explore_lite-like).
        gain_weight: lambda [m per m^2]: how many metres of travel one m^2 of unknown area is worth, > 0.
        hysteresis_gain: h >= 1, multiplies the gain of candidates within ``hysteresis_radius`` of the robot.
        hysteresis_radius: [m], >= 0.
        info_radius: [m], > 0: radius of the disk whose unknown area is a candidate's gain (for
            ``gain_mode="region"``: how far the rays that seed the region reach).
        gain_mode: "area" (unknown area in the disk), "visible" (unknown cells in the disk visible from
            the goal by ray casting, :func:`visible_gain`) or "region" (the unknown region those visible
            cells open, flood-filled out to ``region_radius``, :func:`region_gain`).
        region_radius: [m], > 0: how far the region of ``gain_mode="region"`` is filled.
        cost_mode: revenue's cost: "path" (the path cost to the goal) or "tour" (the path cost plus an open
            tour from the goal through the other candidates, :func:`open_tour_lengths`); "tour" needs
            ``strategy="revenue"``.
        visible_rays: rays per goal for ``gain_mode="visible"``, >= 8.
        robot_radius: [m], >= 0: the inflation of occupied cells; the robot's centre may only be on cells
            farther than this from every occupied cell.
        min_gain: [m^2], >= 0: candidates with less gain are dropped ("low gain").
        cluster_radius: [m], > 0: frontier points closer than this are one cluster (connected components).
        frontier_radius: [m], >= 0: a point with no unknown cell within this distance is explored.
        snap_radius: [m], > 0: how far a cluster centre may be moved to a cell where the robot fits.
        snap_margin: [m], >= 0: a goal cell is at least ``robot_radius + snap_margin`` from every obstacle, so
            the walls the next scans add near it do not put it inside the planner's inflation.
        blacklist_radius: [m], > 0: candidates within this distance of a failed goal are dropped.
        blacklist_window: [m], > 0: half-size of the square around a failed goal whose count of known cells
            is watched; the goal is released when the count changes by ``blacklist_min_change`` cells.
        blacklist_min_change: cells, >= 1.
        blacklist_timeout_s: [s] of sim time after which a blacklisted goal is released; None: never by time.
        max_visits: goals that ended this many times within ``blacklist_radius`` of one place (reached, seen
            on the way or failed) blacklist that place for good, whatever the map does near it; None: never.
            A frontier whose cells the lidar keeps seeing and losing again (a furniture edge, grazing beams)
            otherwise draws the robot back and forth between two such places until the run's time is up.
        goal_timeout_s: [s] a goal may stay current before it counts as failed; None: no time budget.
        switch_margin: [m] of revenue, >= 0: while the robot drives to a goal, :meth:`Assigner.reconsider`
            switches to a candidate whose revenue beats the goal's own (scored from where the robot is now)
            by more than this, as Umari's assigner re-assigns every cycle; None: a goal is kept until it ends.
        claim_radius: [m], > 0: the reach of another robot's goal (a fleet's coordination,
            :meth:`Assigner.set_claims`): a candidate at distance d from one is worth ``1 - d / claim_radius``
            less (Burgard et al. 2005's utility discount: what the other robot will see there, it need not), its
            revenue reduced by that fraction of its gain term (nearest: by that fraction of this radius, in
            metres of path). 4 m: about what a robot sees around a goal in a room before walls stop the lidar.
        done_cycles: K >= 1: exploration is done after K decisions in a row without a candidate (15: the
            frontier detectors' trees need a few seconds to reach a far corner of a large map; 5 ended one
            office run at 52%).
        max_pool_points: >= 1: the pool keeps at most this many frontier points (the newest).
        occupied_threshold: values >= this (1..100) are occupied.
        backend: ``"auto"`` (:data:`rrtcore.kernels.ENV_VAR`'s default: compiled), ``"compiled"`` (the decision
            cycle's loops compiled, :mod:`rrtcore.kernels.exploration`: the inflation, the travel costs, the
            visible gain and the goal snapping; the pool's explored test on the pool's cells only) or
            ``"reference"`` (numpy and scipy). The same decisions either way (a test replays maps through both).
    """

    strategy: str = "revenue"
    gain_weight: float = 3.0
    hysteresis_gain: float = 2.0
    hysteresis_radius: float = 3.0
    info_radius: float = 1.0
    gain_mode: str = "area"
    region_radius: float = 3.0
    cost_mode: str = "path"
    visible_rays: int = 180
    robot_radius: float = 0.3
    min_gain: float = 0.5
    cluster_radius: float = 0.5
    frontier_radius: float = 0.15
    snap_radius: float = 1.0
    snap_margin: float = 0.1
    blacklist_radius: float = 0.5
    blacklist_window: float = 1.0
    blacklist_min_change: int = 10
    blacklist_timeout_s: float | None = 120.0
    max_visits: int | None = 3
    goal_timeout_s: float | None = None
    switch_margin: float | None = None
    claim_radius: float = 4.0
    done_cycles: int = 15
    max_pool_points: int = 20000
    occupied_threshold: int = 50
    backend: str = "auto"

    @property
    def gain_radius(self) -> float:
        """How far from a goal its gain counts [m]: ``region_radius`` for ``gain_mode="region"``, else
        ``info_radius``."""
        return self.region_radius if self.gain_mode == "region" else self.info_radius

    @property
    def max_gain(self) -> float:
        """The most unknown area [m^2] a goal's gain can count: the disc of :attr:`gain_radius`. A frontier
        has known space on one side, so its gain rarely reaches half of this, and a ``min_gain`` near it
        drops nearly every frontier."""
        return math.pi * self.gain_radius ** 2

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise OptionsError(f"AssignerOptions: unknown strategy {self.strategy!r}; choose one of: "
                               f"{', '.join(STRATEGIES)}")
        if self.gain_mode not in GAIN_MODES:
            raise OptionsError(f"AssignerOptions: unknown gain_mode {self.gain_mode!r}; choose one of: "
                               f"{', '.join(GAIN_MODES)}")
        if self.cost_mode not in COST_MODES:
            raise OptionsError(f"AssignerOptions: unknown cost_mode {self.cost_mode!r}; choose one of: "
                               f"{', '.join(COST_MODES)}")
        if self.cost_mode == "tour" and self.strategy != "revenue":
            raise OptionsError(f"AssignerOptions: cost_mode 'tour' is revenue's; strategy {self.strategy!r} "
                               "scores by its own cost")
        def number(name: str, **rule: Any) -> None:
            check_number(getattr(self, name), f"AssignerOptions: {name}", **rule)

        number("gain_weight", low=0.0, strict=True, unit=" [m/m^2]")
        number("hysteresis_gain", low=1.0)
        for name in ("hysteresis_radius", "robot_radius", "frontier_radius", "snap_margin"):
            number(name, low=0.0, unit=" [m]")
        for name in ("info_radius", "region_radius", "cluster_radius", "snap_radius", "blacklist_radius",
                     "blacklist_window", "claim_radius"):
            number(name, low=0.0, strict=True, unit=" [m]")
        number("min_gain", low=0.0, unit=" [m^2]")
        for name in ("blacklist_timeout_s", "goal_timeout_s"):
            number(name, low=0.0, strict=True, unit=" [s]", none_ok=True)
        number("switch_margin", low=0.0, unit=" [m]", none_ok=True)
        for name, low in (("visible_rays", 8), ("blacklist_min_change", 1), ("done_cycles", 1),
                          ("max_pool_points", 1)):
            check_integer(getattr(self, name), f"AssignerOptions: {name}", low=low)
        check_integer(self.max_visits, "AssignerOptions: max_visits", low=1, none_ok=True)
        check_integer(self.occupied_threshold, "AssignerOptions: occupied_threshold", low=1, high=100)
        try:
            check_backend(self.backend)
        except OptionsError as exc:
            raise OptionsError(f"AssignerOptions: {exc}") from None
