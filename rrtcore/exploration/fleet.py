"""A fleet's exploration: one goal lifecycle per robot on one shared map, their goals assigned together.

Every :meth:`Fleet.cycle` runs each robot's :class:`~rrtcore.exploration.explorer.Explorer` cycle in turn. With
``coordinated`` (the fleet assigner), each robot's assigner is first told where the others are headed
(:meth:`~rrtcore.exploration.assigner.Assigner.set_claims`: their goals, or the goals of the plans they wait
for), so a frontier another robot will see is worth less to it (Burgard et al. 2005's utility discount), and
the robots spread out instead of racing to the same frontier. Without it, each robot runs the assigner alone
(the uncoordinated baseline): the same frontiers, the same rule, no knowledge of the others' goals.

Exploration is over when every robot's lifecycle says so in the same cycle (a robot with nothing to do waits
while the others still open up the map: new frontiers may appear for it).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .explorer import Explorer

__all__ = ["Fleet"]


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

    def claims_for(self, i: int) -> np.ndarray:
        """(k, 2) [m] where the robots other than ``i`` are headed."""
        goals = [m.target for j, m in enumerate(self.members) if j != i and m.target is not None]
        return np.array(goals, dtype=float).reshape(-1, 2)

    def cycle(self, now_s: float) -> str | None:
        """One decision cycle of every robot at sim time ``now_s`` [s]; why exploration is over, or None."""
        for i, member in enumerate(self.members):
            if self.coordinated and len(self.members) > 1:
                member.assigner.set_claims(self.claims_for(i))
            reason = member.cycle(now_s)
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
        return out

    @property
    def distance(self) -> float:
        """[m] the fleet's distance driven, all robots."""
        return float(sum(m.distance for m in self.members))
