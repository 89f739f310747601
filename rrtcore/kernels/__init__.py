"""The compiled core: numba kernels for the planners' hot loops, and the switch between them and the
numpy reference.

- :mod:`.geometry`: exact point/segment checks against boxes and balls (the reference's formulas);
- :mod:`.kdtree`: an incremental k-d tree (nearest, k nearest, radius);
- :mod:`.rrt_connect`, :mod:`.rrt_star`: whole planner iterations fused into one compiled loop;
- :class:`~.checker.CompiledObstacleChecker`: an :class:`~rrtcore.collision.ObstacleChecker` whose
  queries run the compiled checks (what scenes build unless the reference is selected);
- :mod:`.traversal`: the occupancy-grid segment walk (:func:`rrtcore.traversal.segment_cells`' cells, in order);
- :mod:`.frontier`: the RRT frontier detector's update as one loop;
- :mod:`.exploration`: the assigner's decision cycle (inflation masks, grid Dijkstra, visible gain, snapping).

Which implementation runs is chosen per call by a planner's (or the frontier detector's, the assigner's)
``backend`` option (``"auto"``, ``"compiled"``, ``"reference"``) and for the whole process by the environment variable
``RRTCORE_BACKEND`` (``compiled``, the default, or ``reference``), which decides what ``"auto"`` means.
Kernels are compiled on first use and cached on disk (numba's ``cache=True``), so a machine pays the
compile time once.
"""

from .backend import BACKENDS, ENV_VAR, compiled_reason, default_backend, resolve_backend

__all__ = ["BACKENDS", "ENV_VAR", "compiled_reason", "default_backend", "resolve_backend"]
