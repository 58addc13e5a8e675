"""The shipped MJCF files are found by name, wherever wbc is installed."""

from __future__ import annotations

import pytest

from wbc import RobotModel, assets
from wbc.exceptions import ConfigurationError


def test_a_shipped_model_is_found_by_name_and_loads() -> None:
    assert "dual_panda.xml" in assets.names()
    robot = RobotModel.from_mjcf(assets.path("dual_panda.xml"))
    assert [p.name for p in robot.pads] == ["left", "right"] and robot.has_object


@pytest.mark.parametrize("name", ["nowhere.xml", "../assets/dual_panda.xml"])
def test_an_unknown_model_is_refused_with_the_list(name: str) -> None:
    with pytest.raises(ConfigurationError, match=r"no shipped model .*'dual_panda.xml'"):
        assets.path(name)
