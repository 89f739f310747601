"""BIT*, Batch Informed Trees (Gammell, Srinivasa & Barfoot 2015; the report's outlook).

Batches of ``batch_size`` valid samples (uniform until the first solution, then drawn directly from the
informed ellipsoid of the best cost) form an implicit random geometric graph of radius
r = f 2 (1 + 1/d)^(1/d) (lambda(X_f) / zeta_d)^(1/d) (log q / q)^(1/d) (q living states, lambda(X_f) the
measure of the informed set, f = ``rewire_factor``). The graph is searched in order of the estimated
solution cost through each edge, g(v) + c^(v, x) + h^(x), with exact collision checks only for the
edges that could still improve the solution; a batch ends when none can. Between batches, states that
cannot improve the solution are pruned. Like OMPL's BITstar, the goal is a state: the path ends at the
goal point and its cost is the length to it (not into the goal ball as for ``rrt_star``).

The search runs in the compiled core (:mod:`rrtcore.kernels.bit_star`); there is no numpy twin. It
needs an :class:`~rrtcore.collision.ObstacleChecker` problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import OptionsError, PlannerError
from ..events import OnTreeEvent
from ..problem import Problem
from ..result import PlanResult
from ..sampling import InformedSampler, unit_ball_volume
from .base import Budget, as_rng, check_positive

__all__ = ["BITStarOptions", "plan_bit_star"]

#: Edge pops and vertex expansions per kernel call: the clock is read between calls (time limit,
#: cost-curve times); at 2048 a 1 s run overshot by 6-18 ms, at 512 by about 1 ms.
CHUNK = 512
#: The grid of one batch has at most this many cells (its cell grows beyond r when r is tiny).
MAX_CELLS = 1 << 21


@dataclass(frozen=True)
class BITStarOptions:
    """Options of :func:`plan_bit_star`.

    batch_size: valid samples added per batch (OMPL's default: 100).
    rewire_factor: multiplier f >= 1 on the radius constant (OMPL's default: 1.1).
    time_limit: wall-time budget [s] (2 s, as ``informed_rrt_star``); None = only ``max_batches``.
    max_batches: batch budget (None: none); one of the two budgets must be set.
    """

    batch_size: int = 100
    rewire_factor: float = 1.1
    time_limit: float | None = 2.0
    max_batches: int | None = None

    def __post_init__(self) -> None:
        if isinstance(self.batch_size, bool) or not isinstance(self.batch_size, int) or self.batch_size < 1:
            raise OptionsError(f"batch_size must be a positive integer, got {self.batch_size!r}")
        if not self.rewire_factor >= 1.0:
            raise OptionsError(f"rewire_factor must be >= 1, got {self.rewire_factor!r}")
        check_positive("time_limit", self.time_limit)
        check_positive("max_batches", self.max_batches)
        if self.time_limit is None and self.max_batches is None:
            raise OptionsError("bit_star needs a budget: set time_limit or max_batches")


class _States:
    """Every state of the search (vertices and samples) and the queues, in arrays the kernel fills."""

    def __init__(self, start: np.ndarray, goal: np.ndarray, cap: int = 4096) -> None:
        d = start.shape[0]
        self.pts = np.empty((cap, d))
        self.links = np.full((4, cap), -1, dtype=np.int64)
        self.g = np.full(cap, np.inf)
        self.gh = np.empty(cap)
        self.hh = np.empty(cap)
        self.alive = np.zeros(cap, dtype=np.bool_)
        self.in_tree = np.zeros(cap, dtype=np.bool_)
        self.in_old = np.zeros(cap, dtype=np.bool_)
        self.expanded = np.full(cap, -1, dtype=np.int64)
        self.n = 0
        self.start, self.goal = start, goal
        self.add(start[None])
        self.add(goal[None])
        self.g[0] = 0.0
        self.in_tree[0] = True

    def add(self, pts: np.ndarray) -> None:
        """Append samples (not in the tree)."""
        k = pts.shape[0]
        while self.n + k > self.pts.shape[0]:
            self._grow()
        i, j = self.n, self.n + k
        self.pts[i:j] = pts
        self.gh[i:j] = np.sqrt(((pts - self.start) ** 2).sum(axis=1))
        self.hh[i:j] = np.sqrt(((pts - self.goal) ** 2).sum(axis=1))
        self.alive[i:j] = True
        self.n = j

    def _grow(self) -> None:
        cap = self.pts.shape[0]
        for name, fill in (("pts", 0.0), ("g", np.inf), ("gh", 0.0), ("hh", 0.0), ("alive", False),
                           ("in_tree", False), ("in_old", False), ("expanded", -1)):
            a = getattr(self, name)
            b = np.full((2 * cap, *a.shape[1:]), fill, dtype=a.dtype)
            b[:cap] = a
            setattr(self, name, b)
        links = np.full((4, 2 * cap), -1, dtype=np.int64)
        links[:, :cap] = self.links
        self.links = links

    def path_to(self, i: int) -> np.ndarray:
        chain = []
        while i >= 0:
            chain.append(i)
            i = int(self.links[0, i])
        return self.pts[chain[::-1]].copy()


def _radius(q: int, d: int, f: float, measure: float) -> float:
    return f * 2.0 * (1 + 1 / d) ** (1 / d) * (measure / unit_ball_volume(d)) ** (1 / d) * (
        math.log(q) / q) ** (1 / d)


def plan_bit_star(problem: Problem, options: BITStarOptions | None = None,
                  rng: np.random.Generator | int | None = None,
                  on_event: OnTreeEvent | None = None) -> PlanResult:
    """Plan with BIT*; runs to the time or batch budget and returns the best path (start -> goal point)."""
    from ..kernels.backend import compiled_reason
    from ..kernels.bit_star import BATCH_DONE, CHUNK_END, NEED_ROOM, batch_loop, build_grid, prune_states
    from ..kernels.checker import world_arrays
    from ..kernels.geometry import points_free

    options = options or BITStarOptions()
    reason = compiled_reason(problem, on_event)
    if reason is not None:
        raise PlannerError(f"bit_star cannot run this problem: {reason}")
    rng = as_rng(rng)
    budget = Budget(0, options.time_limit).start()
    d = problem.dim
    b_lo, b_hi, box_lo, box_hi, centres, r2 = world_arrays(problem.checker)
    lo = problem.bounds[:, 0].astype(float)
    span = problem.bounds[:, 1] - lo
    start, goal = problem.start.astype(float), problem.goal.astype(float)
    c_min = float(np.linalg.norm(goal - start))
    space = float(np.prod(span))
    st = _States(start, goal)
    informed = InformedSampler(start, goal, problem.bounds, rng)
    state = np.zeros(8, dtype=np.int64)
    state[7] = 1  # the goal's state id
    qv = [np.empty(1024), np.empty(1024, dtype=np.int64), np.empty(1024, dtype=np.int64)]
    qe = [np.empty(1 << 15), np.empty(1 << 15, dtype=np.int64), np.empty(1 << 15, dtype=np.int64)]
    near = np.empty(1024, dtype=np.int64)
    curve_pops, curve_c = np.empty(256, dtype=np.int64), np.empty(256)
    stamps = [(0, 0.0)]
    batches = 0
    stop = ""
    while True:
        if options.max_batches is not None and batches >= options.max_batches:
            stop = f"batch budget of {options.max_batches} used up"
            break
        if budget.out_of_time():
            stop = f"time limit of {options.time_limit:g} s reached"
            break
        c_best = float(st.g[1])
        n = st.n
        if batches and math.isfinite(c_best):
            stack = np.empty(n + 1, dtype=np.int64)
            prune_states(st.links, st.g, st.gh, st.hh, st.alive, st.in_tree, n, c_best, stack,
                         np.empty(n, dtype=np.bool_))
        # the batch's samples: valid, uniform or informed
        new: list[np.ndarray] = []
        count = 0
        while count < options.batch_size:
            if math.isfinite(c_best):
                informed.set_cost(c_best)
                pts = informed.take_block()
            else:
                pts = lo + span * rng.random((options.batch_size, d))
            pts = np.ascontiguousarray(pts[points_free(np.ascontiguousarray(pts), b_lo, b_hi, box_lo, box_hi,
                                                       centres, r2)][: options.batch_size - count])
            new.append(pts)
            count += pts.shape[0]
        st.add(np.vstack(new))
        n = st.n
        alive = st.alive[:n]
        q = int(alive.sum())
        measure = space
        if math.isfinite(c_best):
            measure = min(space, unit_ball_volume(d) * (c_best / 2) * (math.sqrt(max(c_best**2 - c_min**2, 0.0))
                                                                       / 2) ** (d - 1))
        r = _radius(max(q, 2), d, options.rewire_factor, measure)
        cell = r
        dims = np.maximum(np.ceil(span / cell), 1).astype(np.int64)
        while int(np.prod(dims)) > MAX_CELLS:
            cell *= 1.5
            dims = np.maximum(np.ceil(span / cell), 1).astype(np.int64)
        cell_start = np.empty(int(np.prod(dims)) + 1, dtype=np.int64)
        cell_items = np.empty(n, dtype=np.int64)
        build_grid(st.pts, st.alive, n, lo, cell, dims, cell_start, cell_items)
        # Q_V: every vertex (a sorted array is a heap); V_old: the vertices now
        verts = np.flatnonzero(st.in_tree[:n] & alive)
        keys = st.g[verts] + st.hh[verts]
        order = np.argsort(keys, kind="stable")
        if verts.size + n > qv[0].shape[0]:
            size = 2 * (verts.size + n)
            qv = [np.empty(size), np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)]
        qv[0][: verts.size], qv[1][: verts.size] = keys[order], verts[order]
        st.in_old[:n] = st.in_tree[:n]
        state[2], state[3] = verts.size, 0
        batches += 1
        state[4] = batches
        stack = np.empty(n + 1, dtype=np.int64)
        out_of_time = False
        while True:
            state[6] = 0
            batch_loop(st.pts, st.links, st.g, st.gh, st.hh, st.alive, st.in_tree, st.in_old, st.expanded,
                       qv[0], qv[1], qv[2], qe[0], qe[1], qe[2], state, r, lo, cell, dims, cell_start, cell_items,
                       box_lo, box_hi, centres, r2, near, stack, curve_pops, curve_c, CHUNK)
            stamps.append((int(state[0]), budget.elapsed()))
            code = int(state[6])
            if code == BATCH_DONE:
                break
            if code == NEED_ROOM:
                near = np.empty(max(2 * near.shape[0], n), dtype=np.int64)
                if int(state[3]) + n > qe[0].shape[0]:
                    size = 2 * qe[0].shape[0] + n
                    grown = [np.empty(size), np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)]
                    for a, b in zip(grown, qe, strict=True):
                        a[: int(state[3])] = b[: int(state[3])]
                    qe = grown
                if int(state[5]) + 1 > curve_c.shape[0]:
                    curve_pops = np.concatenate([curve_pops, np.empty_like(curve_pops)])
                    curve_c = np.concatenate([curve_c, np.empty_like(curve_c)])
            elif code == CHUNK_END and budget.out_of_time():
                out_of_time = True
                break
        if out_of_time:
            stop = f"time limit of {options.time_limit:g} s reached"
            break
    elapsed = budget.elapsed()
    k = int(state[5])
    its = np.array([s[0] for s in stamps], dtype=float)
    times = np.array([s[1] for s in stamps])
    when = np.interp(curve_pops[:k].astype(float), its, times) if k else np.empty(0)
    curve = tuple((float(t), float(c)) for t, c in zip(when, curve_c[:k], strict=True))
    nodes = int((st.in_tree[: st.n] & st.alive[: st.n]).sum())
    extra = {"batches": float(batches), "states": float(st.alive[: st.n].sum())}
    if not math.isfinite(st.g[1]):
        return PlanResult("bit_star", False, f"no solution: {stop}", np.empty((0, d)), None, elapsed,
                          int(state[0]), nodes, extra=extra)
    return PlanResult("bit_star", True, f"solved; {stop}", st.path_to(1), curve[0][0] if curve else elapsed,
                      elapsed, int(state[0]), nodes, curve, extra=extra)
