"""What the assigner decides: scored candidates, dropped ones with the reason, and the decision itself."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "DROP_BLACKLISTED",
    "DROP_EXPLORED",
    "DROP_INFLATED",
    "DROP_LOW_GAIN",
    "DROP_OCCUPIED",
    "DROP_OUTSIDE",
    "DROP_UNREACHABLE",
    "Candidate",
    "Decision",
    "Dropped",
]

#: Reasons a candidate is dropped (``Dropped.reason``).
DROP_OUTSIDE = "outside map"
DROP_OCCUPIED = "occupied"
DROP_EXPLORED = "explored"
DROP_INFLATED = "inflated"
DROP_UNREACHABLE = "unreachable"
DROP_BLACKLISTED = "blacklisted"
DROP_LOW_GAIN = "low gain"


@dataclass(frozen=True)
class Candidate:
    """One scored goal candidate (a snapped cluster centre)."""

    centre: tuple[float, float]  # cluster centre [m]
    goal: tuple[float, float]  # snapped goal [m]
    points: int  # frontier points in the cluster
    gain: float  # information gain [m^2]
    cost: float  # the strategy's cost [m]: path cost (revenue, nearest) or straight-line distance (umari)
    path_cost: float  # path cost [m] from the distance field
    hysteresis: float  # h factor applied (1 or hysteresis_gain)
    revenue: float  # lambda * h * gain - cost; for "nearest", -cost


@dataclass(frozen=True)
class Dropped:
    """A candidate (a pool point or a cluster) the filter dropped, and why."""

    point: tuple[float, float]  # [m]
    reason: str  # one of the DROP_* constants
    detail: str  # a sentence a person can read


@dataclass(frozen=True)
class Decision:
    """What :meth:`Assigner.decide` chose and why."""

    goal: tuple[float, float] | None  # [m]
    reason: str
    strategy: str
    gain: float | None = None  # [m^2] of the chosen goal
    cost: float | None = None  # [m]
    revenue: float | None = None
    candidates: tuple[Candidate, ...] = ()  # the valid ones, best first
    dropped: tuple[Dropped, ...] = ()
    done: bool = False
    done_reason: str | None = None
    cycles_without_goal: int = 0
    notes: tuple[str, ...] = ()  # events of this cycle: goals released from the blacklist, goal timeouts
    pool_size: int = 0  # frontier points kept after this decision
    elapsed_s: float = 0.0  # wall time of the decision [s]
