"""A fleet's exploration: one goal lifecycle per robot on one shared map, their goals assigned together.

Every :meth:`Fleet.cycle` runs each robot's :class:`~rrtcore.exploration.explorer.Explorer` cycle in turn. With
``coordinated`` (the fleet assigner), each robot's assigner is first told where the others are headed
(:meth:`~rrtcore.exploration.assigner.Assigner.set_claims`: their goals, or the goals of the plans they wait
for), so a frontier another robot will see is worth less to it (Burgard et al. 2005's utility discount), and
the robots spread out instead of racing to the same frontier. Without it, each robot runs the assigner alone
(the uncoordinated baseline): the same frontiers, the same rule, no knowledge of the others' goals.

Robots yield to each other. A robot whose controller stops it for an obstacle that is another robot (the
obstacle is within ``ROBOT_BLOCK_RADIUS`` of that robot) does not re-plan (the shared map does not hold the
robots: a new plan would run into it again) but waits, up to ``YIELD_S``, for the other to move on, then follows
the rest of its path. When two robots block each other, the one of lower priority (the later in the fleet)
backs off ``BACK_OFF_M`` along the way it came and waits until the other has passed. A robot that yielded
``MAX_YIELDS`` times for one goal handles the block as any other (re-plan, then give the goal up), so no two
robots wait for each other for ever.

Exploration is over when every robot's lifecycle says so in the same cycle (a robot with nothing to do waits
while the others still open up the map: new frontiers may appear for it).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np

from .explorer import Explorer

__all__ = ["BACK_OFF_M", "MAX_YIELDS", "ROBOT_BLOCK_RADIUS", "YIELD_S", "Fleet"]

ROBOT_BLOCK_RADIUS = 0.8
"""[m] an obstacle the controller stops for this close to another robot's centre is that robot (the base's half
diagonal is 0.32 m; the controller reports the nearest scan point in its way)."""
YIELD_S = 8.0
"""[s of sim time] the longest a robot waits for another to get out of its way before it waits again (or, after
``MAX_YIELDS``, re-plans)."""
BACK_OFF_M = 1.5
"""[m] how far the robot of lower priority backs off when two robots block each other."""
MAX_YIELDS = 4
"""Waits for one goal before a block by a robot is handled as any other (re-plan, then give up)."""
CLEAR_M = 1.2
"""[m] a robot waited for is out of the way once it is this far from where it blocked the path."""
_OBSTACLE = re.compile(r"obstacle at \((-?[0-9.]+), (-?[0-9.]+)\)")


class Fleet:
    """The robots' goal lifecycles, cycled together.

    Args:
        members: one :class:`Explorer` per robot, sharing the map (and the frontier points: give every member
            every point).
        names: the robots' names, for the reasons.
        coordinated: tell each robot's assigner the others' goals (the fleet assigner), or not (the baseline).
    """

    def __init__(self, members: Sequence[Explorer], names: Sequence[str], coordinated: bool = True) -> None:
        if len(members) != len(names) or not members:
            raise ValueError(f"a fleet needs one name per member and at least one: {len(members)} members, "
                             f"{len(names)} names")
        self.members = list(members)
        self.names = list(names)
        self.coordinated = coordinated
        self.done: dict[int, str] = {}  # member -> why it has nothing left to do (this cycle)
        self.waiting: dict[int, tuple[int, tuple[float, float]]] = {}  # member -> (robot it waits for, where)
        self.yields: dict[int, tuple[tuple[float, float] | None, int]] = {}  # member -> (goal, waits for it)
        self.stats_yield = {"yields": 0, "back_offs": 0}

    def claims_for(self, i: int) -> np.ndarray:
        """(k, 2) [m] where the robots other than ``i`` are headed."""
        goals = [m.target for j, m in enumerate(self.members) if j != i and m.target is not None]
        return np.array(goals, dtype=float).reshape(-1, 2)

    def blocker(self, i: int) -> tuple[int, tuple[float, float]] | None:
        """(the robot, where) when robot ``i``'s controller stops it for another robot, else None."""
        member = self.members[i]
        if member.nav_state() != "blocked" or member.paused:
            return None
        found = _OBSTACLE.search(member.nav_reason())
        if found is None:
            return None
        q = (float(found.group(1)), float(found.group(2)))
        best, best_d = None, ROBOT_BLOCK_RADIUS
        for j, other in enumerate(self.members):
            if j != i and other.pose is not None and (d := math.dist(q, other.pose[:2])) <= best_d:
                best, best_d = j, d
        return None if best is None else (best, q)

    def _yield(self, now_s: float) -> None:
        """Robots stopped by robots wait (or back off) instead of re-planning; waiting robots go on once the
        other is out of the way (see the module docstring)."""
        for i, (j, q) in list(self.waiting.items()):
            member, other = self.members[i], self.members[j]
            if not member.paused:
                del self.waiting[i]
            elif other.pose is not None and math.dist(other.pose[:2], q) >= CLEAR_M:
                del self.waiting[i]
                member.resume(f"{self.names[j]} is out of the way")
        blocked = {i: b for i in range(len(self.members)) if (b := self.blocker(i)) is not None}
        for i, (j, q) in blocked.items():
            member = self.members[i]
            goal, count = self.yields.get(i, (None, 0))
            if goal != member.goal:
                goal, count = member.goal, 0
            if count >= MAX_YIELDS:
                continue  # handled as any block: the lifecycle re-plans, then gives the goal up
            self.yields[i] = (goal, count + 1)
            self.waiting[i] = (j, q)
            self.stats_yield["yields"] += 1
            mutual = blocked.get(j, (None,))[0] == i
            why = f"{self.names[j]} is in the way at ({q[0]:.2f}, {q[1]:.2f})"
            if mutual and i > j and member.back_off(BACK_OFF_M, now_s, now_s + YIELD_S,
                                                    f"{why}, and {self.names[j]} waits for it"):
                self.stats_yield["back_offs"] += 1
                continue
            member.pause(now_s, now_s + YIELD_S, why)

    def cycle(self, now_s: float) -> str | None:
        """One decision cycle of every robot at sim time ``now_s`` [s]; why exploration is over, or None."""
        if len(self.members) > 1:
            self._yield(now_s)
        coverage = None  # the one map's, measured by the first robot's cycle for all
        for i, member in enumerate(self.members):
            if self.coordinated and len(self.members) > 1:
                member.assigner.set_claims(self.claims_for(i))
            reason = member.cycle(now_s, coverage)
            if coverage is None and member.curve:
                coverage = member.curve[-1][1]
            if reason is None:
                self.done.pop(i, None)
            else:
                self.done[i] = reason
        if len(self.done) < len(self.members):
            return None
        if len(self.members) == 1:
            return self.done[0]
        reasons = sorted(set(self.done.values()))
        return reasons[0] if len(reasons) == 1 else "; ".join(f"{self.names[i]}: {r}" for i, r in self.done.items())

    @property
    def curve(self) -> list[list[float]]:
        """The fleet's coverage curve (one shared map: the first robot's measure of it)."""
        return self.members[0].curve

    @property
    def stats(self) -> dict[str, int]:
        """The robots' goal and plan counts, summed."""
        out: dict[str, int] = {}
        for member in self.members:
            for k, v in member.stats.items():
                out[k] = out.get(k, 0) + v
        if len(self.members) > 1:
            out.update(self.stats_yield)
        return out

    @property
    def distance(self) -> float:
        """[m] the fleet's distance driven, all robots."""
        return float(sum(m.distance for m in self.members))
