"""The exploration goal assigner (Umari & Mukhopadhyay, IROS 2017, done better): a plain object, fed maps and
frontier points, asked for goals.

The assigner keeps the frontier points the RRT frontier detectors report in a pool and on every
:meth:`Assigner.decide` re-filters the whole pool against the *current* map, clusters the survivors, snaps each
cluster to a cell where the robot fits, scores the candidates and picks a goal:

1. the pool is filtered point by point (:mod:`~rrtcore.exploration.pool`): outside the map, occupied, explored;
2. the survivors are clustered (:func:`~rrtcore.exploration.clustering.cluster_points`, connected components of
   the ``cluster_radius`` graph); each cluster is represented by its member nearest the cluster's mean (a mean
   can lie off a curved frontier);
3. each centre is snapped (:mod:`~rrtcore.exploration.snapping`) to the nearest cell whose inflated footprint is
   free, that is reachable from the robot (finite path cost, :mod:`~rrtcore.exploration.travel`) and that sees
   the centre, within ``snap_radius``; a centre with no such cell is dropped as ``inflated`` (the robot fits
   nowhere near it) or ``unreachable`` (it fits, but not where the robot can drive to);
4. goals near a blacklisted goal are dropped (``blacklisted``, :mod:`~rrtcore.exploration.blacklist`), then goals
   whose information gain [m^2] (:mod:`~rrtcore.exploration.gain`, by ``gain_mode``) is below ``min_gain``
   (``low gain``);
5. the rest are scored by the strategy (:mod:`~rrtcore.exploration.scoring`): ``revenue``, ``umari`` or
   ``nearest``; with ``cost_mode="tour"`` revenue's cost is the travel of the whole round that starts with the
   goal (:mod:`~rrtcore.exploration.tour`).

In a fleet, each robot has its own assigner and is told the other robots' goals (:meth:`Assigner.set_claims`):
a candidate near one of them is discounted (``claim_radius``, Burgard et al. 2005), so that two robots are not
sent to the same frontier while another of similar value is left.

A failed goal (:meth:`Assigner.report_result`) is blacklisted until the map around it changes or
``blacklist_timeout_s`` passes. Exploration is *done* when ``done_cycles`` decisions in a row found no
candidate. Every decision says why (:class:`~rrtcore.exploration.decision.Decision`). Grid conventions are
:mod:`rrtcore.grid`'s (ROS, :mod:`~rrtcore.exploration.cells`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ..grid import OccupancyGridChecker
from ..kernels.backend import use_compiled
from .blacklist import Blacklist, MapView
from .cells import UNKNOWN, as_grid, cells_inside, fmt_xy, point_cells
from .clustering import cluster_labels, cluster_points
from .decision import DROP_BLACKLISTED, DROP_INFLATED, DROP_LOW_GAIN, DROP_UNREACHABLE, Candidate, Decision, Dropped
from .gain import information_gain, region_gain, visible_gain
from .options import AssignerOptions
from .pool import filter_pool, pooled
from .scoring import score, score_terms
from .snapping import snap_many
from .tour import TOUR_MAX_CANDIDATES, nn_tour_length, open_tour_lengths
from .travel import clear_masks, pairwise_travel, travel_from_mask

__all__ = ["Assigner"]


@dataclass
class _State:
    pool: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 2)))
    cycles_without_goal: int = 0
    goal: NDArray[np.float64] | None = None
    goal_since_s: float = 0.0
    view: MapView | None = None  # the map of the latest decision: (grid, resolution, origin)


@dataclass
class _Evaluation:
    """One pass of the filter and the scores (:meth:`Assigner._evaluate`)."""

    candidates: tuple[Candidate, ...]  # best first
    dropped: list[Dropped]
    notes: list[str]
    robot: NDArray[np.float64]  # (2,) [m]
    dist: NDArray[np.float64]  # path cost [m] from the robot to every cell (inf: unreachable)
    reachable: bool  # the robot reaches some cell
    pool_size: int
    t0: float  # perf_counter at the start
    free: NDArray[np.bool_]  # the traversable cells
    tour: tuple[NDArray[np.float64], NDArray[np.float64]] | None  # cost_mode "tour": the toured goals, their path costs


class Assigner:
    """Frontier filter and goal assigner: a plain object, fed maps and frontier points, asked for goals.

    Args:
        options: the settings; None for the defaults.
    """

    def __init__(self, options: AssignerOptions | None = None) -> None:
        self.options = o = options if options is not None else AssignerOptions()
        self._s = _State()
        self._blacklist = Blacklist(o.blacklist_radius, o.blacklist_window, o.blacklist_min_change,
                                    o.blacklist_timeout_s, o.max_visits)
        self._claims = np.empty((0, 2))

    def set_claims(self, goals: ArrayLike) -> None:
        """The goals (k, 2) [m] the fleet's other robots are headed for (empty: none, a robot alone); the next
        decisions discount candidates near them (see ``claim_radius``)."""
        self._claims = np.asarray(goals, dtype=float).reshape(-1, 2)

    def claim_discount(self, goals: ArrayLike) -> NDArray[np.float64]:
        """(k,) in [0, 1]: how much of each goal (k, 2) [m] another robot's goal already claims (the nearest
        claim's ``1 - d / claim_radius``, 0 beyond it)."""
        pts = np.asarray(goals, dtype=float).reshape(-1, 2)
        if self._claims.shape[0] == 0 or pts.shape[0] == 0:
            return np.zeros(pts.shape[0])
        d = np.linalg.norm(pts[:, None, :] - self._claims[None, :, :], axis=2).min(axis=1)
        return np.clip(1.0 - d / self.options.claim_radius, 0.0, 1.0)

    def _claimed_score(self, gain: NDArray[np.float64], path: NDArray[np.float64], goals: NDArray[np.float64],
                       robot: NDArray[np.float64], toured: NDArray[np.float64] | None
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """:func:`score`, with the other robots' claims taken off the revenue."""
        o = self.options
        cost, h, revenue = score(o, gain, path, goals, robot, toured)
        discount = self.claim_discount(goals)
        if discount.any():
            worth = o.claim_radius if o.strategy == "nearest" else o.gain_weight * h * gain
            revenue = revenue - discount * worth
        return cost, h, revenue

    @property
    def pool(self) -> NDArray[np.float64]:
        """(m, 2) the frontier points kept [m] (a copy)."""
        return self._s.pool.copy()

    @property
    def blacklist(self) -> list[tuple[tuple[float, float], str]]:
        """The blacklisted goals [m] and why."""
        return [((float(b.goal[0]), float(b.goal[1])), b.why) for b in self._blacklist.entries]

    @property
    def current_goal(self) -> tuple[float, float] | None:
        """The last goal assigned and not yet reported, [m]."""
        g = self._s.goal
        return None if g is None else (float(g[0]), float(g[1]))

    def report_result(self, goal: ArrayLike, reached: bool, now_s: float, why: str = "") -> None:
        """Tell the assigner how a goal ended; a failed goal is blacklisted.

        Args:
            goal: (2,) the goal [m] (as given in a :class:`Decision`).
            reached: True when the robot got there.
            now_s: sim time [s].
            why: optional reason for a failure, kept with the blacklist entry.
        """
        g = np.asarray(goal, dtype=float).reshape(2)
        s = self._s
        if s.goal is not None and np.linalg.norm(s.goal - g) <= self.options.blacklist_radius:
            s.goal = None
        self._blacklist.goal_ended(g, reached, now_s, why, s.view)

    def gain_at(self, grid: ArrayLike, resolution: float, origin: ArrayLike, point: ArrayLike) -> float:
        """The information gain [m^2] of one goal on this map, as :meth:`decide` scores its candidates (the
        explorer asks it for the goal it is driving to: a frontier seen on the way leaves nothing to go for)."""
        g, org = as_grid(grid), np.asarray(origin, dtype=float).reshape(2)
        pt = np.asarray(point, dtype=float).reshape(1, 2)
        return float(self._gains(g, float(resolution), org, pt)[0])

    def _gains(self, g: NDArray[np.integer], res: float, org: NDArray[np.float64],
               points: NDArray[np.float64]) -> NDArray[np.float64]:
        """(k,) the information gain [m^2] of each point by ``gain_mode``."""
        o = self.options
        if o.gain_mode == "visible":
            return visible_gain(g, res, org, points, o.info_radius, o.visible_rays, o.occupied_threshold, o.backend)
        if o.gain_mode == "region":
            return region_gain(g, res, org, points, o.region_radius, o.info_radius, o.visible_rays,
                               o.occupied_threshold)
        return information_gain(g, res, org, points, o.info_radius)

    def _masks(self, g: NDArray[np.integer], res: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """(free, roomy) (rows, cols): where the robot's centre may be (known free, farther than ``robot_radius``
        from every occupied cell) and the free cells also ``snap_margin`` clear of that (free without a margin)."""
        o = self.options
        if not use_compiled(o.backend):
            inflated = OccupancyGridChecker(g, res, (0.0, 0.0), inflation_radius=o.robot_radius,
                                            occupied_threshold=o.occupied_threshold)
            free = ~inflated.blocked  # traversable_mask's, with the distance field kept for the roomy cells
            return free, (free & inflated.clear_of(o.robot_radius + o.snap_margin) if o.snap_margin else free)
        radii = (o.robot_radius, o.robot_radius + o.snap_margin) if o.snap_margin else (o.robot_radius,)
        clear = clear_masks(g, res, radii, o.occupied_threshold, o.backend)
        free = clear[0] & (g != UNKNOWN)
        return free, (free & clear[1] if o.snap_margin else free)

    def _evaluate(self, grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                  frontier_points: ArrayLike, now_s: float) -> _Evaluation:
        """The filter and the scores: adds the points to the pool, updates the blacklist, returns the candidates."""
        t0 = time.perf_counter()
        o, s = self.options, self._s
        g = as_grid(grid)
        res = float(resolution)
        org = np.asarray(origin, dtype=float).reshape(2)
        robot = np.asarray(robot_xy, dtype=float).reshape(2)
        s.view = (g, res, org)
        notes = self._blacklist.release(now_s, s.view)
        if s.goal is not None and o.goal_timeout_s is not None and now_s - s.goal_since_s > o.goal_timeout_s:
            notes.append(f"goal {fmt_xy(s.goal)} timed out after {now_s - s.goal_since_s:.1f} s; blacklisted")
            self.report_result(s.goal, False, now_s, why=f"not reached within {o.goal_timeout_s:g} s")

        # 1. per point: outside, occupied, explored (removed from the pool)
        pool, dropped = filter_pool(pooled(s.pool, frontier_points, o.max_pool_points), g, res, org,
                                    o.frontier_radius, o.occupied_threshold, o.backend)
        s.pool = pool

        # 2. cluster; 3. snap to a reachable cell where the robot fits and that sees the centre
        los = OccupancyGridChecker(g, res, org, unknown_is_free=True, occupied_threshold=o.occupied_threshold)
        free, roomy = self._masks(g, res)
        dist = travel_from_mask(free, res, org, robot, o.robot_radius + 2.0 * res, o.backend)
        reachable = np.isfinite(dist)
        centres = cluster_points(pool, o.cluster_radius, "member") if pool.shape[0] else np.empty((0, 2))
        sizes = np.bincount(cluster_labels(pool, o.cluster_radius)[1]) if pool.shape[0] else np.zeros(0, int)
        # (sizes: frontier points per cluster, for the log)
        goals = snap_many(roomy & reachable, los, res, org, centres, o.snap_radius, o.backend)
        late = np.isnan(goals).any(axis=1)
        if late.any() and o.snap_margin:  # no roomy cell near: a cell where the robot just fits will do
            goals[late] = snap_many(free & reachable, los, res, org, centres[late], o.snap_radius, o.backend)
        failed = np.isnan(goals).any(axis=1)
        fits = np.zeros(centres.shape[0], dtype=bool)
        if failed.any():
            fits[failed] = ~np.isnan(snap_many(free, los, res, org, centres[failed], o.snap_radius,
                                               o.backend)).any(axis=1)
        for i in np.flatnonzero(failed):
            c = centres[i]
            if fits[i]:
                dropped.append(Dropped((float(c[0]), float(c[1])), DROP_UNREACHABLE,
                                       f"cluster {fmt_xy(c)}: the robot fits within {o.snap_radius:g} m but no such "
                                       f"place is reachable from {fmt_xy(robot)}"))
            else:
                dropped.append(Dropped((float(c[0]), float(c[1])), DROP_INFLATED,
                                       f"cluster {fmt_xy(c)}: no free cell within {o.snap_radius:g} m where the robot "
                                       f"(radius {o.robot_radius:g} m) fits"))
        keep = np.flatnonzero(~failed)

        # 4. blacklist, gain
        entries = self._blacklist.entries
        if entries and keep.size:
            bl = np.stack([b.goal for b in entries])
            d_bl, j_bl = cKDTree(bl).query(goals[keep])
            hit = d_bl <= o.blacklist_radius
            for i, j in zip(keep[hit], j_bl[hit], strict=True):
                dropped.append(Dropped((float(centres[i, 0]), float(centres[i, 1])), DROP_BLACKLISTED,
                                       f"cluster {fmt_xy(centres[i])}: goal {fmt_xy(goals[i])} is within "
                                       f"{o.blacklist_radius:g} m of failed goal {fmt_xy(bl[j])} "
                                       f"({entries[j].why})"))
            keep = keep[~hit]
        gain = self._gains(g, res, org, goals[keep])
        low = gain < o.min_gain
        for i, gi in zip(keep[low], gain[low], strict=True):
            dropped.append(Dropped((float(centres[i, 0]), float(centres[i, 1])), DROP_LOW_GAIN,
                                   f"cluster {fmt_xy(centres[i])}: gain {gi:.3f} m^2 at goal {fmt_xy(goals[i])} is "
                                   f"below {o.min_gain:g} m^2"))
        keep, gain = keep[~low], gain[~low]

        # 5. score
        gk = goals[keep]
        gc = point_cells(gk, res, org)
        path = dist[gc[:, 0], gc[:, 1]] if keep.size else np.zeros(0)
        tour = None
        if o.cost_mode == "tour" and keep.size:
            near = np.argsort(path, kind="stable")[:TOUR_MAX_CANDIDATES]
            tour = (gk[near], pairwise_travel(free, res, org, gk[near]))
            toured = np.full(path.shape, np.inf)
            toured[near] = open_tour_lengths(path[near], tour[1])
        cost, h, revenue = self._claimed_score(gain, path, gk, robot, toured if tour is not None else None)
        order = np.lexsort((cost, -revenue))  # best revenue first; ties: the cheaper
        cands = tuple(Candidate((float(centres[i, 0]), float(centres[i, 1])), (float(goals[i, 0]), float(goals[i, 1])),
                                int(sizes[i]), float(gain[j]), float(cost[j]), float(path[j]), float(h[j]),
                                float(revenue[j])) for j, i in ((j, keep[j]) for j in order))
        return _Evaluation(cands, dropped, notes, robot, dist, bool(reachable.any()), pool.shape[0], t0, free, tour)

    def decide(self, grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
               frontier_points: ArrayLike, now_s: float) -> Decision:
        """Add the new frontier points to the pool, re-filter the pool on this map, and choose a goal.

        Args:
            grid: (rows, cols) ROS occupancy (-1 unknown, 0..100); not copied, not modified.
            resolution: [m/cell], > 0.
            origin: (x, y) [m] of cell (0, 0)'s lower-left corner.
            robot_xy: (2,) the robot's position [m].
            frontier_points: (n, 2) new frontier points [m] (may be empty).
            now_s: sim time [s].

        Returns:
            The :class:`Decision`.
        """
        ev = self._evaluate(grid, resolution, origin, robot_xy, frontier_points, now_s)
        o, s = self.options, self._s
        cands, dropped, notes = ev.candidates, ev.dropped, ev.notes
        if not cands:
            s.cycles_without_goal += 1
            s.goal = None
            counts = {}
            for d in dropped:
                counts[d.reason] = counts.get(d.reason, 0) + 1
            why = ", ".join(f"{n} {r}" for r, n in sorted(counts.items())) or "no frontier points"
            done = s.cycles_without_goal >= o.done_cycles
            reason = f"no candidate ({why}); {s.cycles_without_goal} cycle(s) without a goal"
            if not ev.reachable:
                reason += f"; the robot at {fmt_xy(ev.robot)} is on no traversable cell"
            return Decision(None, reason, o.strategy, candidates=(), dropped=tuple(dropped), done=done,
                            done_reason=(f"no reachable frontier of useful gain for {o.done_cycles} cycles"
                                         if done else None),
                            cycles_without_goal=s.cycles_without_goal, notes=tuple(notes), pool_size=ev.pool_size,
                            elapsed_s=time.perf_counter() - ev.t0)

        best = cands[0]
        s.cycles_without_goal = 0
        goal_arr = np.array(best.goal)
        if s.goal is None or np.linalg.norm(s.goal - goal_arr) > o.blacklist_radius:
            s.goal_since_s = float(now_s)
        s.goal = goal_arr
        terms = score_terms(o, best)
        reason = (f"goal {fmt_xy(best.goal)} (cluster {fmt_xy(best.centre)}, {best.points} point(s)): {terms}; best of "
                  f"{len(cands)} candidate(s), {len(dropped)} dropped")
        return Decision(best.goal, reason, o.strategy, gain=best.gain, cost=best.cost, revenue=best.revenue,
                        candidates=cands, dropped=tuple(dropped), cycles_without_goal=0, notes=tuple(notes),
                        pool_size=ev.pool_size, elapsed_s=time.perf_counter() - ev.t0)

    def reconsider(self, grid: ArrayLike, resolution: float, origin: ArrayLike, robot_xy: ArrayLike,
                   frontier_points: ArrayLike, now_s: float, current: ArrayLike) -> Decision | None:
        """While the robot drives to ``current``: switch to a better goal, or keep going (None).

        The candidates are scored as :meth:`decide` scores them, and so is ``current``, from where the robot
        is now (its path cost shrinks on the way, its gain as the scans see it), or as its frontier's
        candidate if that scores better. The best candidate takes over when its revenue beats the current
        goal's by more than ``switch_margin``; a current goal this map cuts off is kept (None); with
        ``switch_margin=None`` nothing is switched. The pool takes ``frontier_points`` either way, and a
        cycle without a candidate is not counted towards the end (the robot is on its way somewhere).

        Args:
            grid, resolution, origin, robot_xy, frontier_points, now_s: as for :meth:`decide`.
            current: (2,) the goal being driven to [m].

        Returns:
            The :class:`Decision` for the new goal (its reason names the one it replaces), or None.
        """
        o, s = self.options, self._s
        if o.switch_margin is None:
            s.pool = pooled(s.pool, frontier_points, o.max_pool_points)
            return None
        ev = self._evaluate(grid, resolution, origin, robot_xy, frontier_points, now_s)
        if not ev.candidates:
            return None
        best, cur = ev.candidates[0], np.asarray(current, dtype=float).reshape(1, 2)
        if np.linalg.norm(cur[0] - np.asarray(best.goal)) <= o.blacklist_radius:
            return None  # the best is the current goal
        g, res, org = s.view  # type: ignore[misc]
        cell = point_cells(cur, res, org)
        path = (ev.dist[cell[:, 0], cell[:, 1]] if cells_inside(cell, g.shape).all()
                else np.full(1, np.inf))
        gain = self._gains(g, res, org, cur)
        toured = None
        if ev.tour is not None:  # its round: the path there, then the tour from it through the candidates
            field = travel_from_mask(ev.free, res, org, cur[0], o.robot_radius + 2.0 * res, o.backend)
            tc = point_cells(ev.tour[0], res, org)
            seen = np.linalg.norm(ev.tour[0] - cur[0], axis=1) <= o.blacklist_radius  # its own cluster: there
            toured = path + nn_tour_length(field[tc[:, 0], tc[:, 1]], ev.tour[1], seen)
        cost, h, revenue = self._claimed_score(gain, path, cur, ev.robot, toured)
        was = Candidate((float(cur[0, 0]), float(cur[0, 1])), (float(cur[0, 0]), float(cur[0, 1])), 0,
                        float(gain[0]), float(cost[0]), float(path[0]), float(h[0]), float(revenue[0]))
        # its frontier's candidate this cycle, if any: the goal cell itself can fall inside the newest inflation
        # (an infinite path cost) while the frontier, snapped afresh, is as good as ever; switching away from
        # it and back made an office run thrash between two goals every cycle
        same = [c for c in ev.candidates[1:] if math.dist(c.goal, was.goal) <= o.blacklist_radius]
        if same and same[0].revenue > was.revenue:
            was = same[0]
        if not math.isfinite(was.revenue):
            # cut off on this map, and its frontier has no candidate: keep going. A reachable set that flickers
            # at a narrow passage made another office run switch away and back every cycle; a goal that really
            # is cut off ends by the explorer's own rules (blocked, no longer reachable, out of time)
            return None
        if not best.revenue > was.revenue + o.switch_margin:
            return None
        s.goal, s.goal_since_s = np.array(best.goal), float(now_s)
        reason = (f"goal {fmt_xy(best.goal)} (cluster {fmt_xy(best.centre)}, {best.points} point(s)) replaces "
                  f"{fmt_xy(cur[0])}: {score_terms(o, best)} beats its {score_terms(o, was)} by more than "
                  f"{o.switch_margin:g}; best of {len(ev.candidates)} candidate(s), {len(ev.dropped)} dropped")
        return Decision(best.goal, reason, o.strategy, gain=best.gain, cost=best.cost, revenue=best.revenue,
                        candidates=ev.candidates, dropped=tuple(ev.dropped), notes=tuple(ev.notes),
                        pool_size=ev.pool_size, elapsed_s=time.perf_counter() - ev.t0)
