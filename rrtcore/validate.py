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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import OptionsError

__all__ = ["check_integer", "check_number", "is_number", "number_rule"]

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
