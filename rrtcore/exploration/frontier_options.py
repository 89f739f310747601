"""The options of the RRT frontier detector (:class:`FrontierDetectorOptions`) and the modes it knows."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import OptionsError
from ..kernels.backend import check_backend
from ..validate import check_integer, check_number

__all__ = ["FRONTIER_MODES", "FRONTIER_POINTS", "FrontierDetectorOptions"]

#: Detector modes: one tree for the run, or a tree re-rooted at the robot after each detection.
FRONTIER_MODES = ("global", "local")
#: Which point of the first unknown cell is reported.
FRONTIER_POINTS = ("cell_center", "boundary")


def _choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in choices:
        raise OptionsError(f"FrontierDetectorOptions: unknown {name} {value!r}; choose one of: {', '.join(choices)}")


@dataclass(frozen=True)
class FrontierDetectorOptions:
    """Options of :class:`~rrtcore.exploration.frontier_detector.FrontierDetector`; validated on construction.

    Attributes:
        mode: ``"global"`` (one tree for the run, never reset) or ``"local"`` (re-rooted at the robot after
            each detection).
        step: eta, the longest tree edge [m], > 0. Umari uses a large eta for the global tree and a small
            one for the local tree.
        iterations: RRT iterations (samples) per ``FrontierDetector.update`` call, >= 1.
        frontier_point: ``"cell_center"`` (centre of the first unknown cell reached) or ``"boundary"`` (the
            point where the edge enters that cell).
        occupied_threshold: grid values >= this (1..100) are occupied; 0 <= value < threshold is free.
        dedupe: report each frontier cell at most once per update call.
        backend: ``"auto"`` (the process default, :data:`rrtcore.kernels.ENV_VAR`: compiled unless set to
            ``reference``), ``"compiled"`` (one compiled loop per update, :mod:`rrtcore.kernels.frontier`) or
            ``"reference"`` (the Python loop). Both give the same tree and points for the same seed.

    Raises:
        OptionsError: a field is invalid; the message names it, its value and the valid range.
    """

    mode: str = "global"
    step: float = 1.0
    iterations: int = 200
    frontier_point: str = "cell_center"
    occupied_threshold: int = 50
    dedupe: bool = True
    backend: str = "auto"

    def __post_init__(self) -> None:
        _choice("mode", self.mode, FRONTIER_MODES)
        _choice("frontier_point", self.frontier_point, FRONTIER_POINTS)
        check_number(self.step, "FrontierDetectorOptions: step", low=0.0, strict=True, unit=" [m]")
        check_integer(self.iterations, "FrontierDetectorOptions: iterations", low=1)
        check_integer(self.occupied_threshold, "FrontierDetectorOptions: occupied_threshold", low=1, high=100)
        if not isinstance(self.dedupe, bool):
            raise OptionsError(f"FrontierDetectorOptions: dedupe must be a bool, got {self.dedupe!r}")
        try:
            check_backend(self.backend)
        except OptionsError as exc:
            raise OptionsError(f"FrontierDetectorOptions: {exc}") from None
