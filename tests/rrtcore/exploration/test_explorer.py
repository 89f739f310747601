"""The explorer's goal lifecycle without any process: a fake port (map, planner, controller, log) drives it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rrtcore.errors import OptionsError
from rrtcore.exploration import Assigner, AssignerOptions
from rrtcore.exploration.coverage import CoverageMeter, first_time_at
from rrtcore.exploration.explorer import Explorer, ExplorerOptions
from rrtcore.exploration.explorer_io import NavStatus, PlanReply, PlanRequest

RES = 0.1
ORIGIN = (0.0, 0.0)
INFLATION = 0.3
OPTIONS = ExplorerOptions(inflation=INFLATION, goal_snap=1.0, escape_inflation=0.25)


def centre(row: int, col: int) -> tuple[float, float]:
    return ORIGIN[0] + (col + 0.5) * RES, ORIGIN[1] + (row + 0.5) * RES


def corridor() -> np.ndarray:
    """A 4 x 10 m corridor with walls around it; the left 6 m are known free, the rest unknown."""
    g = np.full((40, 100), -1, dtype=np.int8)
    g[:, :60] = 0
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 100
    return g


def frontier() -> np.ndarray:
    return np.array([centre(r, 59) for r in range(10, 30, 2)])


class World:
    """Ground truth for the coverage meter: the corridor all free."""

    def __init__(self) -> None:
        truth = corridor()
        self.occupied = truth == 100
        self.unknown = np.zeros((0, 0), dtype=bool)
        self.resolution = RES
        self.origin = ORIGIN


class FakePort:
    """The map is ``grid``; the planner draws a straight line (or refuses, or answers later); paths are kept."""

    def __init__(self, grid: np.ndarray, *, refuse: bool = False, later: bool = False) -> None:
        self.grid, self.stamp, self.refuse, self.later = grid, 1, refuse, later
        self.requests: list[PlanRequest] = []
        self.paths: list[np.ndarray] = []
        self.goals: list[tuple[float, float]] = []
        self.clusters: list[np.ndarray] = []
        self.log: list[str] = []

    def latest_map(self):
        return (self.grid, RES, ORIGIN), self.stamp

    def reply(self, request: PlanRequest) -> PlanReply:
        if self.refuse:
            return PlanReply(request.id, error="goal is inside an obstacle")
        path = np.array([request.start, request.goal])
        return PlanReply(request.id, path, float(np.linalg.norm(path[1] - path[0])))

    def request_plan(self, request: PlanRequest) -> PlanReply | None:
        self.requests.append(request)
        return None if self.later else self.reply(request)

    def send_path(self, points: np.ndarray) -> int:
        self.paths.append(np.asarray(points))
        return len(self.paths)

    def publish_goal(self, goal: tuple[float, float]) -> None:
        self.goals.append(goal)

    def publish_clusters(self, centres: np.ndarray, gains: np.ndarray) -> None:
        self.clusters.append(centres)

    def info(self, text: str) -> None:
        self.log.append(text)

    def warn(self, text: str) -> None:
        self.log.append("WARN " + text)


def explorer(port: FakePort, **assigner: object) -> Explorer:
    options = AssignerOptions(robot_radius=INFLATION, min_gain=0.05, done_cycles=2, **assigner)  # type: ignore[arg-type]
    ex = Explorer(Assigner(options), CoverageMeter(World(), (1.0, 2.0), INFLATION), port, OPTIONS)
    ex.set_pose(1.0, 2.0, 0.0)
    return ex


def test_a_goal_is_planned_followed_and_reached_then_the_next_is_decided() -> None:
    port = FakePort(corridor())
    ex = explorer(port)
    ex.add_points(frontier())
    assert ex.cycle(1.0) is None
    assert ex.goal is not None and ex.goal[0] == pytest.approx(5.85, abs=0.5), port.log
    assert len(port.requests) == 1 and port.requests[0].start == (1.0, 2.0) and port.requests[0].inflation == 0.0
    assert port.goals == [ex.goal] and len(port.paths) == 1 and len(port.clusters) == 1
    assert ex.stats["goals_assigned"] == 1 and ex.stats["plan_requests"] == 1
    assert any(line.startswith(f"goal ({ex.goal[0]:.2f}, {ex.goal[1]:.2f}): goal") for line in port.log), port.log
    # the controller speaks of another path: still following
    ex.set_nav(NavStatus("reached", 99))
    assert ex.nav_state() == "following"
    goal = ex.goal
    ex.set_pose(*goal, 0.0)
    ex.set_nav(NavStatus("reached", ex.path_seq))
    ex.cycle(2.0)
    assert ex.stats["goals_reached"] == 1 and f"goal ({goal[0]:.2f}, {goal[1]:.2f}) reached" in port.log[-2]
    # its frontier is still unknown, so it stays out: the next decision has no candidate near it
    assert ex.goal is None and any(math.dist(goal, g) < 0.5 for g, _ in ex.assigner.blacklist)


def test_a_blocked_goal_is_planned_once_more_then_given_up() -> None:
    port = FakePort(corridor())
    ex = explorer(port)
    ex.add_points(frontier())
    ex.cycle(1.0)
    goal = ex.goal
    ex.set_pose(3.0, 2.0, 0.0)
    ex.set_nav(NavStatus("blocked", ex.path_seq, "obstacle 0.3 m ahead"))
    assert ex.cycle(2.0) is None
    assert ex.goal == goal and ex.replanned and port.requests[-1].start == (3.0, 2.0)
    assert port.requests[-1].repair and not port.requests[0].repair  # the blocked path's plan may be repaired
    assert port.log[-1] == "replanned around a new obstacle: obstacle 0.3 m ahead"
    ex.set_nav(NavStatus("blocked", ex.path_seq, "still there"))
    ex.cycle(3.0)
    assert any(f"goal ({goal[0]:.2f}, {goal[1]:.2f}) given up: blocked (still there)" == line for line in port.log)
    assert ex.stats["goals_failed"] == 1 and len(port.requests) == 2
    assert ex.assigner.blacklist[0][1] == "blocked"


def test_a_refused_plan_is_a_failed_goal() -> None:
    port = FakePort(corridor(), refuse=True)
    ex = explorer(port)
    ex.add_points(frontier())
    ex.cycle(1.0)
    assert ex.goal is None and ex.stats["goals_failed"] == 1 and ex.stats["plan_failures"] == 1
    assert port.paths == [] and port.goals == []
    assert any(line.startswith("WARN no plan to (") and line.endswith(": goal is inside an obstacle")
               for line in port.log)
    assert ex.assigner.blacklist[0][1] == "no plan"


def test_a_goal_out_of_time_is_stopped_and_given_up() -> None:
    port = FakePort(corridor())
    ex = explorer(port)
    ex.add_points(frontier())
    ex.cycle(1.0)
    goal, budget = ex.goal, ex.goal_deadline_s
    assert budget == pytest.approx(1.0 + 20.0 + 6.0 * math.dist((1.0, 2.0), goal))
    ex.set_pose(2.0, 2.0, 0.0)
    ex.cycle(budget + 0.5)
    assert any(line.startswith("WARN goal") and "its time budget ran out" in line for line in port.log)
    assert any(np.allclose(p, [[2.0, 2.0]]) for p in port.paths), "a one-point path stops the robot"
    assert ex.stats["goals_failed"] == 1


def test_a_frontier_seen_on_the_way_ends_the_goal_early() -> None:
    port = FakePort(corridor())
    ex = explorer(port)
    ex.add_points(frontier())
    ex.cycle(1.0)
    port.grid = np.where(port.grid == -1, 0, port.grid).astype(np.int8)  # the scans saw it all
    ex.cycle(2.0)
    assert ex.stats["goals_seen_early"] == 1 and ex.stats["goals_reached"] == 1
    assert any("seen on the way" in line for line in port.log)


def test_exploration_is_done_after_cycles_without_a_candidate() -> None:
    port = FakePort(np.where(corridor() == -1, 0, corridor()).astype(np.int8))
    ex = explorer(port)
    assert ex.cycle(1.0) is None
    assert ex.cycle(2.0) == "no reachable frontier of useful gain for 2 cycles"
    assert port.log[-1].startswith("last decision: no candidate")


def test_a_reply_that_comes_later_takes_effect_on_the_next_cycle() -> None:
    now = FakePort(corridor())
    later = FakePort(corridor(), later=True)
    a, b = explorer(now), explorer(later)
    for ex in (a, b):
        ex.add_points(frontier())
        ex.cycle(1.0)
    assert b.planning and b.goal is None and later.paths == []
    b.cycle(2.0)  # nothing was handed in: it waits, and decides nothing new
    assert b.planning and len(later.requests) == 1 and len(b.curve) == 2
    b.plan_replied(PlanReply(999, error="a stale reply"))  # not the pending request's: ignored
    b.plan_replied(later.reply(later.requests[0]))
    b.cycle(3.0)
    assert not b.planning and b.goal == a.goal and b.stats == a.stats
    goals_logged = [[line for line in port.log if line.startswith("goal")] for port in (later, now)]
    assert goals_logged[0] == goals_logged[1] != []


def test_a_path_that_comes_after_the_robot_moved_is_joined_from_where_it_is() -> None:
    port = FakePort(corridor(), later=True)
    ex = explorer(port)
    ex._send_path(np.array([[1.0, 2.0], [4.0, 2.0]]))  # following an earlier path
    ex.add_points(frontier())
    ex.cycle(1.0)
    ex.set_pose(2.0, 2.0, 0.0)  # it drove on meanwhile
    ex.plan_replied(port.reply(port.requests[0]))
    ex.cycle(2.0)
    joined = port.paths[-1]
    assert np.allclose(joined[0], [2.0, 2.0]) and ex.stats["rejoins"] == 1
    assert np.allclose(joined[-1], port.requests[0].goal)


def test_a_trapped_robot_escapes_at_the_smaller_inflation() -> None:
    g = corridor()
    g[:, 15] = 100
    g[18:23, 15] = 0  # a 0.5 m gap out of a 1.5 m pocket: shut at the 0.3 m inflation, open at 0.25 m
    port = FakePort(g)
    ex = explorer(port)
    ex.add_points(frontier())
    ex.cycle(1.0)
    assert ex.escaping and ex.stats["escapes"] == 1 and ex.goal is not None and ex.goal[0] > 1.5, port.log
    assert port.requests[-1].inflation == 0.25 and any(line.startswith("WARN trapped:") for line in port.log)
    ex.set_pose(*ex.goal, 0.0)
    ex.set_nav(NavStatus("reached", ex.path_seq))
    ex.cycle(2.0)
    assert any(line.startswith("escape to (") and line.endswith(") done") for line in port.log)
    assert ex.assigner.blacklist == [] and ex.stats["goals_reached"] == 0  # an escape is not the assigner's goal
    assert ex.goal is not None and not ex.escaping  # out of the pocket, the assigner's next goal


def test_options_are_validated() -> None:
    with pytest.raises(OptionsError, match="ExplorerOptions: inflation must be a finite number > 0, got -1"):
        ExplorerOptions(inflation=-1, goal_snap=1.0, escape_inflation=0.2)
    with pytest.raises(OptionsError, match=r"escape_attempts must be an integer >= 0, got 1\.5"):
        ExplorerOptions(inflation=0.3, goal_snap=1.0, escape_inflation=0.2, escape_attempts=1.5)  # type: ignore[arg-type]


def test_coverage_counts_the_free_cells_the_robot_can_see() -> None:
    meter = CoverageMeter(World(), (1.0, 2.0), INFLATION)
    known = corridor()
    cov = meter.coverage(known, RES, ORIGIN)
    assert 0.55 < cov < 0.65  # the left 6 m of 10
    assert meter.coverage(np.where(known == -1, 0, known).astype(np.int8), RES, ORIGIN) == pytest.approx(1.0)
    assert meter.coverage(np.zeros((0, 0), np.int8), RES, ORIGIN) == 0.0
    assert first_time_at([[1.0, 0.5], [2.0, 0.96], [3.0, 0.99]], 0.95) == 2.0
    assert first_time_at([[1.0, 0.5]], 0.95) is None
