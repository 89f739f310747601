"""People walking through a world: :func:`add_movers` puts one upright cylinder per person on a MuJoCo mocap body
into a world's spec; :class:`Movers` walks them (seeded) between random free points of the world, along shortest
paths on the ground-truth grid, and yields to robots.

A person is a cylinder ``MOVER_RADIUS`` wide and ``MOVER_HEIGHT`` tall standing on the floor, geom
``mover_<i>`` in ``WORLD_GEOM_GROUP`` (the lidar sees it). Its ``contype``/``conaffinity`` make contacts with the
robot only (not with walls, the floor, doors or other people: a mocap body goes where it is put, so such contacts
would only cost time): a robot touching a person is a contact :meth:`sim.simulation.Simulation.contacts` reports.

How a person walks (:meth:`Movers.step`):

* from where it stands to a destination drawn from the free space of the world's raster at least
  ``goal_clearance`` from every obstacle and reachable from the world's start; along a shortest 8-connected path
  on a ``cell`` [m] grid whose cells keep ``walk_clearance`` from every obstacle (a diagonal step only where
  both of its side cells are free, so the path never cuts a corner) and from every closed door;
* at a speed drawn per walk in ``speed`` [m/s]; it pauses ``pause_s`` [s] (drawn) at each destination;
* it yields: it does not step to within ``yield_distance`` (centre to centre) of a robot it is approaching, nor
  within ``PERSON_SPACING`` of another person it is approaching, nor into a closed door; it waits, and after
  ``give_up_s`` of waiting for a robot or a door (``PERSON_GIVE_UP_S`` for a person) it walks to a new
  destination instead, around the robots and people in its way.

Everything random comes from the Generator given to :class:`Movers`: the same seed, world, robot starts and
robot motion give the same walks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt, label
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from rrtcore.validate import check_integer, check_number

from ..errors import MovingObstacleError, check_range
from ..robot.constants import ROBOT_CONTYPE, WORLD_GEOM_GROUP
from .world import World

__all__ = [
    "MOVER_CONAFFINITY",
    "MOVER_CONTYPE",
    "MOVER_HEIGHT",
    "MOVER_NAME",
    "MOVER_RADIUS",
    "PERSON_GIVE_UP_S",
    "PERSON_SPACING",
    "YIELD_DISTANCE",
    "MoverOptions",
    "Movers",
    "add_movers",
]

MOVER_RADIUS = 0.25
"""[m] radius of a person's cylinder."""
MOVER_HEIGHT = 1.7
"""[m] height of a person's cylinder (standing on the floor)."""
YIELD_DISTANCE = 0.9
"""[m] a person does not step to within this distance (its centre to a robot base's centre) of a robot it is
approaching: the base's half diagonal (0.32 m) plus the person's radius (0.25 m) plus 0.33 m to spare."""
PERSON_SPACING = 0.7
"""[m] a person does not step to within this distance (centre to centre) of another person it is approaching: two
radii (0.5 m) and 0.2 m between them."""
PERSON_GIVE_UP_S = 1.0
"""[s] a person waiting for another person walks elsewhere after this long (two facing each other in a doorway
would otherwise both wait ``give_up_s``)."""
MOVER_NAME = "mover_{}"
"""Name of person i's mocap body and of its geom."""
MOVER_CONTYPE = 0
"""A person's ``contype``: with ``MOVER_CONAFFINITY = ROBOT_CONTYPE`` it touches robot geoms only."""
MOVER_CONAFFINITY = ROBOT_CONTYPE
_RGBA = (0.85, 0.35, 0.55, 1.0)
_PARKED = (0.0, 0.0, -10.0)  # [m] where a body waits until Movers.place puts it in the world


def add_movers(spec: mujoco.MjSpec, n: int) -> None:
    """Add ``n`` people (mocap bodies ``mover_<i>`` with a cylinder geom ``mover_<i>``) to ``spec``'s world body,
    parked below the floor until :meth:`Movers.place` (or :meth:`Movers.step`) puts them in the world."""
    n = check_integer(n, "add_movers: n", low=0, error=MovingObstacleError)
    for i in range(n):
        body = spec.worldbody.add_body(name=MOVER_NAME.format(i), mocap=True, pos=list(_PARKED))
        body.add_geom(name=MOVER_NAME.format(i), type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                      size=[MOVER_RADIUS, 0.5 * MOVER_HEIGHT, 0.0], pos=[0.0, 0.0, 0.5 * MOVER_HEIGHT],
                      group=WORLD_GEOM_GROUP, contype=MOVER_CONTYPE, conaffinity=MOVER_CONAFFINITY,
                      rgba=list(_RGBA))


@dataclass(frozen=True)
class MoverOptions:
    """How people walk (the module docstring). Lengths [m], times [s of sim time].

    Attributes:
        speed: (low, high) [m/s] walking speed, drawn per walk; low > 0.
        pause_s: (low, high) [s] pause at each destination, drawn; low >= 0.
        goal_clearance: [m] every destination (and start) is at least this far from every obstacle.
        walk_clearance: [m] paths keep at least this from every obstacle (>= MOVER_RADIUS) and closed door.
        yield_distance: [m] see ``YIELD_DISTANCE``.
        give_up_s: [s] a person that waited this long walks to a new destination.
        start_spacing: [m] people start at least this far from every robot start and from one another.
        cell: [m] edge of the planning grid's cells (a whole number of the world's cells, at least one).
    """

    speed: tuple[float, float] = (0.8, 1.2)
    pause_s: tuple[float, float] = (0.0, 3.0)
    goal_clearance: float = 0.5
    walk_clearance: float = 0.35
    yield_distance: float = YIELD_DISTANCE
    give_up_s: float = 5.0
    start_spacing: float = 1.5
    cell: float = 0.1

    def __post_init__(self) -> None:
        own = "MoverOptions"
        object.__setattr__(self, "speed", check_range(own, "speed", self.speed, 0.0))
        if self.speed[0] <= 0.0:
            raise MovingObstacleError(f"{own}: speed must be > 0 [m/s], got {self.speed!r}")
        object.__setattr__(self, "pause_s", check_range(own, "pause_s", self.pause_s, 0.0))
        for name in ("goal_clearance", "yield_distance", "give_up_s", "start_spacing", "cell"):
            check_number(getattr(self, name), f"{own}: {name}", low=0.0, strict=True, error=MovingObstacleError)
        check_number(self.walk_clearance, f"{own}: walk_clearance", low=MOVER_RADIUS, error=MovingObstacleError)


def _segment_distance(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n,) distance [m] of points p (n, 2) to the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _point_segments_distance(p: NDArray[np.float64], a: NDArray[np.float64],
                             b: NDArray[np.float64]) -> NDArray[np.float64]:
    """(d,) distance [m] of the point p (2,) to the segments a-b, a and b (d, 2)."""
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


class Movers:
    """``n`` people walking through ``world`` (the module docstring).

    Args:
        world: the ground truth they walk in.
        n: how many (>= 0); the model must have them (:func:`add_movers` with the same ``n``).
        rng: a seed or a ``numpy.random.Generator``.
        robot_starts: (k, 2) [m] where robots start; people start ``start_spacing`` away from them (default: the
            world's start).
        options: :class:`MoverOptions` (None: the defaults).

    Attributes:
        pos: (n, 2) [m] where the people are; writable (a test may put one somewhere, then :meth:`place`).
        speed: (n,) [m/s] each one's speed on its current walk.
        yields: steps a person waited for a robot, a person or a door (summed over people).
        give_ups: walks abandoned after waiting (``give_up_s``, ``PERSON_GIVE_UP_S``).

    Raises:
        MovingObstacleError: an invalid argument, or a world without room for ``n`` people (the message says how
            many fit).
    """

    def __init__(self, world: World, n: int, rng: int | np.random.Generator = 0, *,
                 robot_starts: ArrayLike | None = None, options: MoverOptions | None = None) -> None:
        self.n = check_integer(n, "Movers: n", low=0, error=MovingObstacleError)
        self.options = opt = options if options is not None else MoverOptions()
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self.world = world
        starts = np.asarray(world.start[:2] if robot_starts is None else robot_starts, dtype=float).reshape(-1, 2)
        res = world.resolution
        f = max(1, round(opt.cell / res))  # world cells per planning cell
        self._cell = f * res
        rows, cols = world.shape
        self._shape = (rows // f, cols // f)
        r, c = self._shape
        # distance [m] from each fine cell's centre to the nearest occupied cell's centre (the raster's edge counts)
        dist = distance_transform_edt(~np.pad(world.occupied, 1, constant_values=True), sampling=res)[1:-1, 1:-1]
        block = dist[:r * f, :c * f].reshape(r, f, c, f).min(axis=(1, 3))  # (r, c) over each coarse cell
        margin = res * math.sqrt(2.0)  # any point of a coarse cell is at least block - margin from an obstacle
        walk = block > opt.walk_clearance + margin
        labels, _ = label(walk)
        start_cell = self._nearest_cell(walk, np.asarray(world.start[:2]))
        if start_cell is None:
            raise MovingObstacleError(f"Movers: world {world.name!r} has no free space {opt.walk_clearance:g} m from "
                                      "every obstacle for people to walk in")
        self._walk = walk & (labels == labels[start_cell])  # (r, c) the part reachable from the start
        self._goal = self._walk & (block > opt.goal_clearance + margin)  # (r, c) destinations
        ii, jj = np.nonzero(self._walk)
        self._centres = np.stack([world.origin[0] + (jj + 0.5) * self._cell,
                                  world.origin[1] + (ii + 0.5) * self._cell], axis=1)  # (m, 2) walkable centres
        self._node = np.full(self._shape, -1, dtype=np.int64)
        self._node[ii, jj] = np.arange(ii.size)
        self._node_cells = (ii, jj)  # the (row, col) of each node
        self._graphs: dict[bytes, tuple[object, NDArray[np.bool_]]] = {}  # per set of closed doors
        self._door_key = b""
        self._doors = np.zeros((0, 2, 2))
        self.pos = self._starts(starts)  # (n, 2) [m]
        self._paths: list[NDArray[np.float64] | None] = [None] * self.n  # remaining waypoints (m, 2) each
        self.speed = np.zeros(self.n)  # [m/s] of the current walk
        self._pause = self.rng.uniform(*opt.pause_s, size=self.n)  # [s] left to stand still
        self._waited = np.zeros(self.n)  # [s] waiting for a robot or a door
        self.yields = 0  # steps a person waited (summed over people)
        self.give_ups = 0  # walks abandoned after give_up_s of waiting
        self._ids: tuple[int, NDArray[np.int64]] | None = None

    # -- set-up ---------------------------------------------------------------------------------------
    def _nearest_cell(self, mask: NDArray[np.bool_], xy: NDArray[np.float64]) -> tuple[int, int] | None:
        ii, jj = np.nonzero(mask)
        if ii.size == 0:
            return None
        cx = self.world.origin[0] + (jj + 0.5) * self._cell
        cy = self.world.origin[1] + (ii + 0.5) * self._cell
        k = int(np.argmin(np.hypot(cx - xy[0], cy - xy[1])))
        return int(ii[k]), int(jj[k])

    def _starts(self, robots: NDArray[np.float64]) -> NDArray[np.float64]:
        """(n, 2) start positions: destinations ``start_spacing`` from every robot start and from one another."""
        ii, jj = np.nonzero(self._goal)
        cand = np.stack([self.world.origin[0] + (jj + 0.5) * self._cell,
                         self.world.origin[1] + (ii + 0.5) * self._cell], axis=1)
        spacing = self.options.start_spacing
        if len(robots):
            cand = cand[np.min(np.linalg.norm(cand[:, None] - robots[None], axis=2), axis=1) >= spacing]
        out: list[NDArray[np.float64]] = []
        for _ in range(self.n):
            if len(cand) == 0:
                raise MovingObstacleError(f"Movers: world {self.world.name!r} has room for only {len(out)} of {self.n} "
                                          f"people {spacing:g} m from the robots' starts and from one another")
            p = cand[int(self.rng.integers(len(cand)))]
            out.append(p)
            cand = cand[np.linalg.norm(cand - p, axis=1) >= spacing]
        return np.array(out, dtype=float).reshape(-1, 2)

    def _graph(self) -> tuple[object, NDArray[np.bool_]]:
        """The walk graph avoiding the closed doors (cached per set of closed doors), and its mask."""
        got = self._graphs.get(self._door_key)
        if got is None:
            walk = self._walk.copy()
            for a, b in self._doors:
                near = _segment_distance(self._centres, a, b) < self.options.walk_clearance + 0.5 * self._cell
                walk[self._node_cells[0][near], self._node_cells[1][near]] = False
            got = self._graphs[self._door_key] = (self._build_graph(walk), walk)
        return got

    def _build_graph(self, walk: NDArray[np.bool_]) -> object:
        """The sparse graph (8-connected; a diagonal step only where both of its side cells are free, so no
        corner is cut) of the cells ``walk`` (r, c), edge weights [m]."""
        node, rows, cols, w = self._node, [], [], []
        r, c = walk.shape
        pad = np.pad(walk, 1, constant_values=False)
        for di, dj, cost in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0))):
            ok = walk & pad[1 + di:1 + di + r, 1 + dj:1 + dj + c]
            if di and dj:
                ok &= pad[1 + di:1 + di + r, 1:1 + c] & pad[1:1 + r, 1 + dj:1 + dj + c]
            ia, ja = np.nonzero(ok)
            rows.append(node[ia, ja])
            cols.append(node[ia + di, ja + dj])
            w.append(np.full(ia.size, cost * self._cell))
        m = len(self._centres)
        return coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m)).tocsr()

    def _cell_of(self, xy: NDArray[np.float64]) -> tuple[int, int]:
        j = int(np.clip(math.floor((xy[0] - self.world.origin[0]) / self._cell), 0, self._shape[1] - 1))
        i = int(np.clip(math.floor((xy[1] - self.world.origin[1]) / self._cell), 0, self._shape[0] - 1))
        return i, j

    def _new_walk(self, i: int, avoid: Sequence[tuple[float, float, float]] = ()) -> None:
        """Person i walks from where it stands to a new destination (stays put, pausing, when none is reachable),
        around the discs ``avoid`` (k, 3) x, y, radius [m] (the robots and people it gave up waiting for)."""
        graph, walk = self._graph()
        cell = self._cell_of(self.pos[i])
        if not walk[cell]:
            cell = self._nearest_cell(walk, self.pos[i]) or cell
        if len(avoid):  # no cell within those discs (grown by half a cell) but the one it stands in
            disc = np.asarray(avoid, dtype=float).reshape(-1, 3)
            near = np.any(np.linalg.norm(self._centres[:, None] - disc[None, :, :2], axis=2)
                          < disc[:, 2] + 0.5 * self._cell, axis=1)
            walk = walk.copy()
            walk[self._node_cells[0][near], self._node_cells[1][near]] = False
            walk[cell] = self._walk[cell]
            graph = self._build_graph(walk)
        src = int(self._node[cell])
        if src < 0 or not walk[cell]:
            self._paths[i], self._pause[i] = None, 1.0
            return
        dist, pred = dijkstra(graph, directed=False, indices=src, return_predecessors=True)
        goal_nodes = self._node[self._goal & walk]
        goal_nodes = goal_nodes[np.isfinite(dist[goal_nodes]) & (dist[goal_nodes] >= 1.0)]
        if goal_nodes.size == 0:
            self._paths[i], self._pause[i] = None, 1.0
            return
        k = int(goal_nodes[int(self.rng.integers(goal_nodes.size))])
        chain = [k]
        while chain[-1] != src:
            chain.append(int(pred[chain[-1]]))
        # from where it stands straight to the next cell (its own cell's centre may lie back towards what it avoids)
        self._paths[i] = self._centres[chain[::-1][1:]]
        self.speed[i] = self.rng.uniform(*self.options.speed)

    # -- stepping -------------------------------------------------------------------------------------
    def _blocked(self, i: int, new: NDArray[np.float64], robots: list[tuple[float, float]]) -> float:
        """0 when person i may step to ``new``; else how long [s] it waits before it walks elsewhere."""
        (nx, ny), (px, py) = new.tolist(), self.pos[i].tolist()
        for rx, ry in robots:
            d_new = math.hypot(rx - nx, ry - ny)
            if d_new < self.options.yield_distance and d_new < math.hypot(rx - px, ry - py):
                return self.options.give_up_s
        if len(self._doors):  # into a closed door (its half thickness is well below 0.1 m)
            a, b = self._doors[:, 0], self._doors[:, 1]
            d_new, d_now = _point_segments_distance(new, a, b), _point_segments_distance(self.pos[i], a, b)
            if np.any((d_new < MOVER_RADIUS + 0.1) & (d_new < d_now)):
                return self.options.give_up_s
        for j, (qx, qy) in enumerate(self.pos.tolist()):
            d_new = math.hypot(qx - nx, qy - ny)
            if j != i and d_new < PERSON_SPACING and d_new < math.hypot(qx - px, qy - py):
                return PERSON_GIVE_UP_S
        return 0.0

    def step(self, model: mujoco.MjModel, data: mujoco.MjData, dt: float, robot_xy: ArrayLike = (),
             closed_doors: ArrayLike | None = None) -> None:
        """Walk every person ``dt`` [s] on and put the bodies there (``data.mocap_pos``).

        Args:
            robot_xy: (k, 2) [m] the robots' base centres now (people yield to them).
            closed_doors: (d, 2, 2) [m] the closed doors (jamb to jamb, :meth:`sim.worlds.doors.Doors.closed_segments`):
                people neither walk into them nor plan through them.
        """
        robots = [(float(x), float(y)) for x, y in np.asarray(robot_xy, dtype=float).reshape(-1, 2)]
        doors = np.zeros((0, 2, 2)) if closed_doors is None else np.asarray(closed_doors, dtype=float).reshape(-1, 2, 2)
        if len(doors) or len(self._doors):
            key = doors.tobytes()
            if key != self._door_key:
                self._door_key, self._doors = key, doors
        opt = self.options
        for i in range(self.n):
            path = self._paths[i]
            if path is None:
                self._pause[i] -= dt
                if self._pause[i] <= 0.0:
                    self._new_walk(i)
                continue
            new, rest = self._advance(self.pos[i], path, self.speed[i] * dt)
            patience = self._blocked(i, new, robots)
            if patience > 0.0:
                self.yields += 1
                self._waited[i] += dt
                if self._waited[i] >= patience:
                    self.give_ups += 1
                    self._waited[i] = 0.0
                    discs = [(x, y, opt.yield_distance) for x, y in robots]
                    discs += [(x, y, PERSON_SPACING) for j, (x, y) in enumerate(self.pos.tolist()) if j != i]
                    self._new_walk(i, discs)
                continue
            self._waited[i] = 0.0
            self.pos[i] = new
            if len(rest) == 0:
                self._paths[i] = None
                self._pause[i] = self.rng.uniform(*opt.pause_s)
            else:
                self._paths[i] = rest
        self.place(model, data)

    @staticmethod
    def _advance(pos: NDArray[np.float64], path: NDArray[np.float64],
                 step: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Where a walker at ``pos`` is after ``step`` [m] along ``path`` (m, 2), and the waypoints left."""
        hx, hy = pos.tolist()
        for k, (wx, wy) in enumerate(path.tolist()):
            leg = math.hypot(wx - hx, wy - hy)
            if leg > step:
                f = step / leg
                return np.array([hx + (wx - hx) * f, hy + (wy - hy) * f]), path[k:]
            step -= leg
            hx, hy = wx, wy
        return np.array([hx, hy]), path[len(path):]

    def place(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Put the bodies where the people are (``data.mocap_pos``; kinematics follow at the next step or
        ``mj_forward``). Raises MovingObstacleError when the model lacks them (:func:`add_movers`)."""
        if self._ids is None or self._ids[0] != id(model):
            ids = []
            for i in range(self.n):
                body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, MOVER_NAME.format(i))
                if body < 0 or model.body_mocapid[body] < 0:
                    raise MovingObstacleError(f"the model has no mocap body {MOVER_NAME.format(i)!r} for person {i} "
                                              f"of {self.n}: build it with add_movers(spec, {self.n})")
                ids.append(int(model.body_mocapid[body]))
            self._ids = (id(model), np.array(ids, dtype=np.int64))
        mocap = self._ids[1]
        data.mocap_pos[mocap, :2] = self.pos
        data.mocap_pos[mocap, 2] = 0.0

    # -- what is published ----------------------------------------------------------------------------
    @property
    def positions(self) -> NDArray[np.float64]:
        """(n, 2) [m] the people's centres now (a copy)."""
        return self.pos.copy()

    @property
    def radii(self) -> NDArray[np.float64]:
        """(n,) [m] the people's radii."""
        return np.full(self.n, MOVER_RADIUS)

    def route(self, i: int) -> NDArray[np.float64]:
        """(m, 2) [m] the waypoints person i has still to walk through (empty while it pauses)."""
        path = self._paths[i]
        return np.zeros((0, 2)) if path is None else path.copy()

    def walking(self) -> NDArray[np.bool_]:
        """(n,) True for the people on their way (not pausing at a destination)."""
        return np.array([p is not None for p in self._paths], dtype=bool)
