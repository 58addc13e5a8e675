"""Scenario parameters: ranges, refusals before the run, and what ``wbc list`` shows."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.exceptions import ConfigurationError
from wbc.scenario import Parameter, available_scenarios, load_scenario


def test_a_number_outside_its_range_is_refused_with_one_line() -> None:
    p = Parameter("squeeze", 30.0, "N", "squeeze", minimum=0.0, maximum=200.0)
    assert p.parse("200") == 200.0 and p.parse(0.0) == 0.0  # both bounds inclusive
    for value, shown in (
        ("1e12", "1e+12"),
        (-1.0, "-1"),
        ("200.0000001", "200.0000001"),  # not rounded onto the bound
        ("nan", "nan"),
        ("inf", "inf"),
        (float("-inf"), "-inf"),
    ):
        with pytest.raises(ConfigurationError) as caught:
            p.parse(value)
        assert str(caught.value) == f"squeeze = {shown} N is outside [0, 200] N"


def test_a_unitless_range_has_no_unit_and_an_open_side_shows_inf() -> None:
    p = Parameter("ratio", 1.0, "-", "ratio", minimum=0.0)
    assert p.range_text() == "[0, inf]"
    with pytest.raises(ConfigurationError, match=r"^ratio = -0.5 is outside \[0, inf\]$"):
        p.parse("-0.5")
    assert Parameter("tank", True, "-", "on").range_text() == "true|false"
    assert Parameter("cone", "a", "-", "c", choices=("a", "b")).range_text() == "a|b"


def test_a_default_outside_its_own_range_is_a_script_error() -> None:
    with pytest.raises(ConfigurationError, match="default 5.0 is outside its range"):
        Parameter("x", 5.0, "N", "x", minimum=0.0, maximum=1.0)
    with pytest.raises(ConfigurationError, match="minimum 2.0 is above maximum 1.0"):
        Parameter("x", 1.5, "N", "x", minimum=2.0, maximum=1.0)


@pytest.mark.parametrize("name", available_scenarios())
def test_every_numeric_parameter_of_a_scenario_has_a_physical_range(name: str) -> None:
    open_ended = [
        p.name
        for p in load_scenario(name).parameters
        if p.numeric
        and not (p.minimum is not None and p.maximum is not None)
        or p.numeric
        and not (np.isfinite(p.minimum) and np.isfinite(p.maximum))
    ]
    assert open_ended == []


def test_wbc_list_shows_each_parameters_range(capsys: pytest.CaptureFixture[str]) -> None:
    from wbc.tools.cli import main

    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    squeeze = next(line for line in lines if line.split()[:1] == ["squeeze"])
    assert "[0, 200]" in squeeze
    cone = next(line for line in lines if line.split()[:1] == ["cone_model"])
    assert "wrench_cone|friction_pyramid" in cone.split()


def test_a_huge_squeeze_is_refused_before_the_run() -> None:
    from wbc.tools.cli import main

    assert main(["run", "lift", "--set", "squeeze=1e12", "--duration", "0.01"]) == 2
