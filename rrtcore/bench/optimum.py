"""The shortest collision-free path of a 2D scene, by a visibility graph (a reference for the benchmarks).

Nodes: start, goal, the corners of every inflated rectangle, and the vertices of a polygon with
``samples`` sides circumscribing every inflated circle (so the graph's paths are valid, and the result
is an upper bound within about r (1 - cos(pi / samples)) per circle wrap of the true optimum).
Edges: every pair joined by a free segment (exact checker), in batches. Dijkstra gives the length.
The goal is the ball of ``goal_tolerance`` around the goal point (the planners' and OMPL's goal
region): every node whose straight leg into the ball is free joins a virtual goal node by that leg
(``region=False``: the goal point itself).

    python -m rrtcore.bench.optimum seed_2d
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ..errors import SceneError
from ..scene import Scene, resolve_scene

__all__ = ["visibility_optimum"]


def visibility_optimum(scene: Scene, samples: int = 360, batch: int = 200_000, region: bool = True) -> float:
    """Length of the shortest free path from the start into the goal ball (``region=False``: to the
    goal point); an upper bound tight to ~1e-3 m; ``inf`` if there is none."""
    if scene.dim != 2:
        raise SceneError("the visibility-graph optimum is for 2D scenes", source=scene.source, field="dim")
    checker = scene.checker()
    eps = 1e-7
    pts = [scene.start, scene.goal]
    for lo, hi in zip(checker.box_lo, checker.box_hi, strict=True):
        pts += [np.array([x, y]) for x in (lo[0] - eps, hi[0] + eps) for y in (lo[1] - eps, hi[1] + eps)]
    angles = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (samples, 2)
    for centre, r in zip(checker.ball_centers, checker.ball_radii, strict=True):
        pts += list(centre + (r + eps) / np.cos(np.pi / samples) * ring)
    p = np.array(pts)
    keep = checker.points_free(p)
    keep[:2] = True
    p = p[keep]
    n = len(p)
    i, j = np.triu_indices(n, 1)
    free = np.concatenate([checker.segments_free(p[i[s : s + batch]], p[j[s : s + batch]])
                           for s in range(0, len(i), batch)])
    w = np.linalg.norm(p[i[free]] - p[j[free]], axis=1)
    rows, cols = [i[free]], [j[free]]
    target = 1
    if region:
        gap = np.linalg.norm(p - scene.goal, axis=1)
        tol = scene.goal_tolerance
        inside = gap <= tol
        entry = scene.goal + (p - scene.goal) * (tol / np.maximum(gap, 1e-300))[:, None]
        joins = inside.copy()
        joins[~inside] = checker.segments_free(p[~inside], entry[~inside])
        target = n
        rows.append(np.flatnonzero(joins))
        cols.append(np.full(int(joins.sum()), n))
        w = np.concatenate([w, np.maximum(gap[joins] - tol, 0.0) + 1e-12])
        n += 1
    graph = csr_matrix((w, (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return float(dijkstra(graph, directed=False, indices=0)[target])


if __name__ == "__main__":
    for name in sys.argv[1:] or ["seed_2d"]:
        scene = resolve_scene(name)
        print(f"{name}: shortest free path into the goal ball (r = {scene.goal_tolerance:g}) "
              f"{visibility_optimum(scene):.4f} m; to the goal point {visibility_optimum(scene, region=False):.4f} m")
