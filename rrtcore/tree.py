"""A search tree over R^d with parents, costs-to-come, children and a nearest-neighbour index."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .events import OnTreeEvent, TreeEvent
from .nearest import NearestIndex

__all__ = ["Tree"]


class Tree:
    """Nodes stored in insertion order; node 0 is the root.

    ``cost[i]`` is the length of the tree path root -> i, kept exact on rewiring by propagating the
    change to all descendants. ``alive[i]`` is False for nodes removed by pruning or invalidation
    (they keep their ids and array rows; the nearest-neighbour index drops them).
    """

    def __init__(self, root: NDArray[np.float64], *, tree_id: int = 0, capacity: int = 1024,
                 on_event: OnTreeEvent | None = None) -> None:
        d = int(root.shape[0])
        self.dim = d
        self.index = NearestIndex(d, capacity)
        self.parent = np.full(capacity, -1, dtype=np.intp)
        self.cost = np.zeros(capacity)
        self.alive = np.zeros(capacity, dtype=bool)
        self.children: list[list[int]] = []
        self.tree_id = tree_id
        self.on_event = on_event
        self.iteration = 0  # set by the planner, for events
        self._add(root, -1, 0.0)

    @property
    def n(self) -> int:
        """Number of nodes ever added (dead ones included)."""
        return self.index.n

    @property
    def points(self) -> NDArray[np.float64]:
        """(n, d) node positions."""
        return self.index.points

    def _add(self, p: NDArray[np.float64], parent: int, cost: float) -> int:
        i = self.index.add(p)
        if i >= self.parent.shape[0]:  # grow like a fresh tree: no parent, no cost, not alive
            cap = 2 * self.parent.shape[0]
            parents = np.full(cap, -1, dtype=np.intp)
            parents[:i] = self.parent[:i]
            costs = np.zeros(cap)
            costs[:i] = self.cost[:i]
            alive = np.zeros(cap, dtype=bool)
            alive[:i] = self.alive[:i]
            self.parent, self.cost, self.alive = parents, costs, alive
        self.parent[i] = parent
        self.cost[i] = cost
        self.alive[i] = True
        self.children.append([])
        if parent >= 0:
            self.children[parent].append(i)
        return i

    def add(self, p: NDArray[np.float64], parent: int, edge_cost: float) -> int:
        """Add node p under ``parent`` with the given edge length; returns the new index."""
        i = self._add(p, parent, float(self.cost[parent]) + edge_cost)
        if self.on_event is not None:
            self.on_event(TreeEvent("add", self.tree_id, i, parent, self.points[i].copy(),
                                    self.points[parent].copy(), self.iteration))
        return i

    def rewire(self, i: int, new_parent: int, edge_cost: float) -> None:
        """Move node i under ``new_parent``; the cost change reaches every descendant."""
        old = int(self.parent[i])
        self.children[old].remove(i)
        self.children[new_parent].append(i)
        self.parent[i] = new_parent
        delta = float(self.cost[new_parent]) + edge_cost - float(self.cost[i])
        stack = [i]
        cost = self.cost
        while stack:
            j = stack.pop()
            cost[j] += delta
            stack.extend(self.children[j])
        if self.on_event is not None:
            self.on_event(TreeEvent("rewire", self.tree_id, i, new_parent, self.points[i].copy(),
                                    self.points[new_parent].copy(), self.iteration))

    def subtree(self, i: int) -> list[int]:
        """Node i and all its descendants."""
        out, stack = [], [i]
        while stack:
            j = stack.pop()
            out.append(j)
            stack.extend(self.children[j])
        return out

    def remove_subtree(self, i: int) -> list[int]:
        """Detach node i from its parent and mark it and its descendants dead; returns them."""
        gone = self.subtree(i)
        p = int(self.parent[i])
        if p >= 0:
            self.children[p].remove(i)
        idx = np.asarray(gone, dtype=np.intp)
        self.index.remove(idx)
        self.alive[idx] = False
        self.parent[idx] = -1
        children = self.children
        for j in gone:
            children[j] = []
        if self.on_event is not None:
            for j in gone:
                self.on_event(TreeEvent("remove", self.tree_id, j, -1, self.points[j].copy(), None,
                                        self.iteration))
        return gone

    def path_to(self, i: int) -> NDArray[np.float64]:
        """(k, d) positions from the root to node i."""
        chain = []
        while i >= 0:
            chain.append(i)
            i = int(self.parent[i])
        return self.points[chain[::-1]].copy()

    def nearest_alive(self, q: NDArray[np.float64]) -> tuple[int, float]:
        """Nearest living node to q, and its distance (the index holds living nodes only)."""
        i, dist = self.index.nearest(q)
        if i < 0:
            raise ValueError("the tree has no living node")
        return i, dist
