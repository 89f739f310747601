"""The compiled core: numba kernels for the planners' hot loops, and the switch between them and the
numpy reference.

- :mod:`.geometry`: exact point/segment checks against boxes and balls (the reference's formulas);
- :mod:`.kdtree`: an incremental k-d tree (nearest, k nearest, radius);
- :mod:`.rrt_connect`, :mod:`.rrt_star`: whole planner iterations fused into one compiled loop;
- :class:`~.checker.CompiledObstacleChecker`: an :class:`~rrtcore.collision.ObstacleChecker` whose
  queries run the compiled checks (what scenes build unless the reference is selected).

Which implementation runs is chosen per call by a planner's ``backend`` option (``"auto"``,
``"compiled"``, ``"reference"``) and for the whole process by the environment variable
``RRTCORE_BACKEND`` (``compiled``, the default, or ``reference``), which decides what ``"auto"`` means.
Kernels are compiled on first use and cached on disk (numba's ``cache=True``), so a machine pays the
compile time once.
"""

from .backend import BACKENDS, ENV_VAR, compiled_reason, default_backend, resolve_backend

__all__ = ["BACKENDS", "ENV_VAR", "compiled_reason", "default_backend", "resolve_backend"]
