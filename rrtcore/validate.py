"""The checks of numbers given to rrtcore (options, scene fields, arguments): one rule, one wording.

A number is a real scalar (int, float or a numpy one; a bool is not a number). :func:`check_number` wants it
finite and, when bounds are given, within them; :func:`check_integer` wants an integer. Every message says
what was wrong with which value in the same words::

    AssignerOptions: gain_weight must be a finite number > 0 [m/m^2], got -1
    occupied_threshold must be an integer in [1, 100], got 101
    scene.json: start[0]: must be a finite number, got NaN       (a SceneError with source and field)

``what`` names the value (and its owner), empty when the error carries the field itself; ``error`` is the
exception raised (a message, or with ``source``/``field`` keywords through a lambda); ``got`` joins the rule
and the value (the arm's messages use ``"; got"``); ``show`` renders the value (``repr``; scene files show JSON).

A length or coordinate in a scene file is at most :data:`LARGEST_LENGTH_M` in magnitude: beyond it the value is
a typo (1e300 overflows the grid and sampling arithmetic into NaN). :func:`check_output_file` refuses an output
path (``--json``, ``--plot``) that cannot be written, before any work is done.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OptionsError

__all__ = ["LARGEST_LENGTH_M", "check_integer", "check_length", "check_number", "check_output_file", "check_plot_file",
           "is_number", "number_rule"]

LARGEST_LENGTH_M = 1e6
"""[m] the largest magnitude of a coordinate or a size in a scene or world file (1000 km)."""

_REAL = (int, float, np.integer, np.floating)


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real scalar (int, float, numpy integer or floating), not a bool."""
    return isinstance(value, _REAL) and not isinstance(value, bool | np.bool_)


def number_rule(kind: str = "a finite number", low: float | None = None, high: float | None = None, *,
                strict: bool = False, strict_high: bool = False, unit: str = "", none_ok: bool = False) -> str:
    """The rule in words: ``a finite number > 0 [m]``, ``an integer in [1, 100]``, ``... or None``."""
    if low is not None and high is not None:
        bounds = f" in {'(' if strict else '['}{low:g}, {high:g}{')' if strict_high else ']'}"
    elif low is not None:
        bounds = f" {'>' if strict else '>='} {low:g}"
    elif high is not None:
        bounds = f" {'<' if strict_high else '<='} {high:g}"
    else:
        bounds = ""
    return f"{kind}{bounds}{unit}" + (" or None" if none_ok else "")


def _within(v: float, low: float | None, high: float | None, strict: bool, strict_high: bool) -> bool:
    if low is not None and not (v > low if strict else v >= low):
        return False
    return high is None or (v < high if strict_high else v <= high)


def _fail(what: str, rule: str, value: Any, error: Callable[[str], Exception], got: str,
          show: Callable[[Any], str]) -> Exception:
    return error(f"{what} must be {rule}{got} {show(value)}" if what else f"must be {rule}{got} {show(value)}")


def check_number(value: Any, what: str = "", *, low: float | None = None, high: float | None = None,
                 strict: bool = False, strict_high: bool = False, unit: str = "", none_ok: bool = False,
                 error: Callable[[str], Exception] = OptionsError, got: str = ", got",
                 show: Callable[[Any], str] = repr) -> Any:
    """``value`` as a float when it is a finite number within the bounds (``low``, exclusive when ``strict``;
    ``high``, exclusive when ``strict_high``); None when it is None and ``none_ok``; else ``error`` (the
    module docstring). ``unit`` is shown after the bounds, e.g. ``" [m]"``."""
    if value is None and none_ok:
        return None
    rule = number_rule("a finite number", low, high, strict=strict, strict_high=strict_high, unit=unit,
                       none_ok=none_ok)
    if not is_number(value):
        raise _fail(what, rule, value, error, got, show)
    try:
        v = float(value)
    except OverflowError:  # an integer too large for a float
        raise _fail(what, rule, value, error, got, show) from None
    if not math.isfinite(v) or not _within(v, low, high, strict, strict_high):
        raise _fail(what, rule, value, error, got, show)
    return v


def check_integer(value: Any, what: str = "", *, low: int | None = None, high: int | None = None,
                  none_ok: bool = False, error: Callable[[str], Exception] = OptionsError, got: str = ", got",
                  show: Callable[[Any], str] = repr) -> Any:
    """``value`` as an int when it is an integer (a Python or numpy one, not a bool) within [low, high]; None
    when it is None and ``none_ok``; else ``error``."""
    if value is None and none_ok:
        return None
    if not (isinstance(value, int | np.integer) and not isinstance(value, bool)) or not _within(
            int(value), low, high, False, False):
        raise _fail(what, number_rule("an integer", low, high, none_ok=none_ok), value, error, got, show)
    return int(value)


def check_length(value: Any, what: str = "", *, positive: bool = False, nonnegative: bool = False,
                 error: Callable[[str], Exception] = OptionsError, got: str = ", got",
                 show: Callable[[Any], str] = repr) -> float:
    """``value`` [m] as a float when it is a finite number of magnitude at most :data:`LARGEST_LENGTH_M` (and
    > 0 when ``positive``, >= 0 when ``nonnegative``); else ``error`` as :func:`check_number` raises it."""
    if positive or nonnegative:
        return check_number(value, what, low=0.0, high=LARGEST_LENGTH_M, strict=positive, unit=" [m]",
                            error=error, got=got, show=show)
    return check_number(value, what, low=-LARGEST_LENGTH_M, high=LARGEST_LENGTH_M, unit=" [m]", error=error,
                        got=got, show=show)


def check_output_file(path: Path | None, option: str, suffixes: Iterable[str] | None = None) -> Path | None:
    """``path`` when a file can be written there: its folder exists and is writable, it is not a folder, and
    (with ``suffixes``, lower-case without the dot) its extension is one of them. None passes through.

    Raises:
        OptionsError: naming the option, the path and what is wrong (the valid extensions when that is it).
    """
    if path is None:
        return None
    path = Path(path)
    if path.is_dir():
        example = path / f"out.{_first(suffixes, 'json')}"
        raise OptionsError(f"{option} {path} is a folder; give a file name, e.g. {example}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OptionsError(f"{option} {path}: the folder {folder} does not exist (create it first)")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OptionsError(f"{option} {path}: the folder {folder} is not writable")
    if suffixes is not None:
        allowed = sorted(suffixes)
        ext = path.suffix.lower().lstrip(".")
        if ext not in allowed:
            got = f"'.{ext}'" if ext else "none"
            raise OptionsError(f"{option} {path}: the extension must be one of {', '.join(allowed)}; got {got}")
    return path


def check_plot_file(path: Path | None, option: str = "--plot") -> Path | None:
    """:func:`check_output_file` with the extensions matplotlib can write (png, pdf, svg, ...)."""
    if path is None:
        return None
    from matplotlib.backend_bases import FigureCanvasBase  # only now: matplotlib costs a second to import

    return check_output_file(path, option, FigureCanvasBase.get_supported_filetypes())


def _first(suffixes: Iterable[str] | None, default: str) -> str:
    """``png`` when it is allowed, else the first allowed extension, else ``default``."""
    if suffixes is None:
        return default
    allowed = sorted(suffixes)
    return "png" if "png" in allowed else (allowed[0] if allowed else default)
