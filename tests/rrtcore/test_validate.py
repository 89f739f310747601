"""The one number check of rrtcore: what is a number, the bounds, and one wording for every message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rrtcore.errors import OptionsError, SceneError
from rrtcore.validate import check_integer, check_number, is_number, number_rule


def test_what_is_a_number() -> None:
    assert all(is_number(v) for v in (0, 1.5, np.float32(2.0), np.int64(3), math.inf))
    assert not any(is_number(v) for v in (True, np.bool_(False), "1", None, [1.0], 1j))


@pytest.mark.parametrize(("rule", "text"), [
    ({}, "a finite number"),
    ({"low": 0.0, "strict": True, "unit": " [m]"}, "a finite number > 0 [m]"),
    ({"low": 1.0}, "a finite number >= 1"),
    ({"high": 2.5}, "a finite number <= 2.5"),
    ({"low": 0.0, "high": 1.0, "strict_high": True}, "a finite number in [0, 1)"),
    ({"low": 0.0, "none_ok": True, "unit": " [s]"}, "a finite number >= 0 [s] or None"),
])
def test_the_rule_in_words(rule: dict, text: str) -> None:
    assert number_rule(**rule) == text


def test_check_number_accepts_and_converts() -> None:
    assert check_number(np.int32(3), "x", low=0) == 3.0 and isinstance(check_number(2, "x"), float)
    assert check_number(None, "x", none_ok=True) is None
    assert check_number(1.0, "x", low=0.0, high=1.0) == 1.0
    assert check_number(0.0, "x", low=0.0) == 0.0


@pytest.mark.parametrize(("value", "rule", "message"), [
    (0.0, {"low": 0.0, "strict": True, "unit": " [m]"}, "AssignerOptions: x must be a finite number > 0 [m], got 0.0"),
    (math.nan, {}, "AssignerOptions: x must be a finite number, got nan"),
    ("a", {"low": 1.0}, "AssignerOptions: x must be a finite number >= 1, got 'a'"),
    (True, {}, "AssignerOptions: x must be a finite number, got True"),
    (None, {}, "AssignerOptions: x must be a finite number, got None"),
    (1.0, {"low": 0.0, "high": 1.0, "strict_high": True},
     "AssignerOptions: x must be a finite number in [0, 1), got 1.0"),
    (10**400, {}, "AssignerOptions: x must be a finite number, got " + str(10**400)),
])
def test_check_number_says_what_is_wrong(value: object, rule: dict, message: str) -> None:
    with pytest.raises(OptionsError) as info:
        check_number(value, "AssignerOptions: x", **rule)
    assert str(info.value) == message


def test_the_error_the_separator_and_the_display_are_the_callers() -> None:
    with pytest.raises(SceneError) as info:
        check_number(math.inf, error=lambda m: SceneError(m, source="s.json", field="goal[1]"),
                     show=lambda v: "Infinity")
    assert str(info.value) == "s.json: goal[1]: must be a finite number, got Infinity"
    with pytest.raises(ValueError, match=r"^clearance must be a finite number >= 0 \[m\]; got -1$"):
        check_number(-1, "clearance", low=0.0, unit=" [m]", got="; got", error=ValueError)


def test_check_integer() -> None:
    assert check_integer(np.int64(5), "n", low=1) == 5 and check_integer(None, "n", none_ok=True) is None
    for bad in (0, 2.0, True, "3", 101):
        with pytest.raises(OptionsError, match=r"^n must be an integer in \[1, 100\], got "):
            check_integer(bad, "n", low=1, high=100)
    with pytest.raises(OptionsError, match=r"^n must be an integer >= 1 or None, got 0$"):
        check_integer(0, "n", low=1, none_ok=True)
