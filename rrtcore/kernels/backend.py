"""Choosing between the compiled kernels and the numpy reference (no numba import here)."""

from __future__ import annotations

import os
from typing import Any

from ..errors import OptionsError, PlannerError

__all__ = ["BACKENDS", "ENV_VAR", "check_backend", "compiled_reason", "default_backend", "resolve_backend",
           "use_compiled"]

#: A planner's ``backend`` option: ``auto`` follows :data:`ENV_VAR` (compiled where the problem allows it).
BACKENDS = ("auto", "compiled", "reference")
#: Environment variable that selects the process-wide default: ``compiled`` (default) or ``reference``.
ENV_VAR = "RRTCORE_BACKEND"
_ENV_CHOICES = ("compiled", "reference")


def default_backend() -> str:
    """``"compiled"`` or ``"reference"``, from :data:`ENV_VAR` (unset or empty: compiled)."""
    value = os.environ.get(ENV_VAR, "").strip().lower() or "compiled"
    if value not in _ENV_CHOICES:
        raise OptionsError(f"{ENV_VAR}={value!r} is not a backend; choose one of: {', '.join(_ENV_CHOICES)}")
    return value


def check_backend(value: str) -> None:
    """Options check for a ``backend`` field."""
    if value not in BACKENDS:
        raise OptionsError(f"unknown backend {value!r}; choose one of: {', '.join(BACKENDS)}")


def use_compiled(backend: str) -> bool:
    """True when a ``backend`` option (auto, compiled, reference) of a kernel with no preconditions (the
    exploration kernels) selects the compiled code: ``compiled``, or ``auto`` where :data:`ENV_VAR` says so."""
    check_backend(backend)
    return backend == "compiled" or (backend == "auto" and default_backend() == "compiled")


def compiled_reason(problem: Any, on_event: Any = None) -> str | None:
    """Why the compiled loop cannot run this problem (None when it can)."""
    from ..collision import ObstacleChecker

    if not isinstance(problem.checker, ObstacleChecker):
        return (f"the compiled planners need an ObstacleChecker (boxes and balls), not a "
                f"{type(problem.checker).__name__}")
    if on_event is not None:
        return "tree events (on_event) are emitted by the reference planners only"
    if problem.sampling_guide is not None:
        return "a sampling guide is drawn by the reference planners only"
    return None


def resolve_backend(backend: str, problem: Any, on_event: Any = None) -> bool:
    """True when the compiled loop should run: ``compiled`` (PlannerError when the problem does not allow
    it), ``reference``, or ``auto`` (the environment's default, where the problem allows it)."""
    check_backend(backend)
    if backend == "reference" or (backend == "auto" and default_backend() == "reference"):
        return False
    reason = compiled_reason(problem, on_event)
    if reason is not None and backend == "compiled":
        raise PlannerError(f"backend 'compiled' cannot run this problem: {reason}; use backend='auto' or "
                           "'reference'")
    return reason is None
