"""The explorer's assigner options: each assigner's gain and lambda, and the command line's overrides."""

from __future__ import annotations

import pytest

from rrtcore.errors import OptionsError
from services.explorer import ASSIGNER_GAIN, assigner_options


@pytest.mark.parametrize(("assigner", "mode", "radius", "weight"), [
    ("revenue", "visible", 3.0, 1.0),  # what a goal sees out to 3 m, up to about 28 m^2: 1 m of travel per m^2
    ("umari", "area", 1.0, 3.0),  # the original's gain and lambda
    ("nearest", "visible", 1.0, 3.0),  # nearest does not weigh its gain (it only filters with it)
])
def test_each_assigner_has_its_gain(assigner: str, mode: str, radius: float, weight: float) -> None:
    o = assigner_options(assigner, 0.45, 0.5, 15)
    assert (o.strategy, o.gain_mode, o.info_radius, o.gain_weight) == (assigner, mode, radius, weight)
    assert (o.robot_radius, o.min_gain, o.done_cycles) == (0.45, 0.5, 15)


def test_the_command_line_overrides_the_gain_and_lambda() -> None:
    o = assigner_options("revenue", 0.45, 0.5, 15, gain_mode="region", gain_weight=3.0)
    assert (o.gain_mode, o.gain_weight) == ("region", 3.0)
    assert ASSIGNER_GAIN["revenue"]["gain_mode"] == "visible"  # the table itself is not changed


def test_a_bad_override_names_the_option() -> None:
    with pytest.raises(OptionsError, match="gain_weight must be a finite number > 0"):
        assigner_options("revenue", 0.45, 0.5, 15, gain_weight=-1.0)


def test_the_switch_margin_comes_from_the_table_or_the_command_line() -> None:
    assert assigner_options("revenue", 0.45, 0.5, 15).switch_margin == ASSIGNER_GAIN["revenue"].get("switch_margin")
    assert assigner_options("nearest", 0.45, 0.5, 15, switch_margin="2.5").switch_margin == 2.5
    assert assigner_options("revenue", 0.45, 0.5, 15, switch_margin="none").switch_margin is None
    with pytest.raises(OptionsError, match="--switch-margin must be a number of metres or 'none', got 'far'"):
        assigner_options("revenue", 0.45, 0.5, 15, switch_margin="far")
    with pytest.raises(OptionsError, match="switch_margin must be a finite number >= 0"):
        assigner_options("revenue", 0.45, 0.5, 15, switch_margin="-1")
