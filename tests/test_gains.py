"""Gain and count validation shared by the tasks, the baselines and the settings
(``wbc.gains``, :func:`wbc.exceptions.check_count`)."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.exceptions import ConfigurationError, check_count
from wbc.gains import check_damping_ratio, check_period, check_rate, spatial_stiffness


def test_spatial_stiffness_is_block_diagonal() -> None:
    K = spatial_stiffness(np.array([1.0, 2.0, 3.0]), 4.0)
    np.testing.assert_array_equal(K, np.diag([1.0, 2.0, 3.0, 4.0, 4.0, 4.0]))
    full = np.array([[2.0, 0.5, 0.0], [0.5, 2.0, 0.0], [0.0, 0.0, 1.0]])
    K = spatial_stiffness(10.0, full)
    np.testing.assert_array_equal(K[3:, 3:], full)
    np.testing.assert_array_equal(K[:3, 3:], 0.0)


def test_spatial_stiffness_in_place_keeps_a_block_given_as_none() -> None:
    K = spatial_stiffness(1.0, 2.0)
    spatial_stiffness(None, 5.0, out=K)
    np.testing.assert_array_equal(np.diag(K), [1.0, 1.0, 1.0, 5.0, 5.0, 5.0])


@pytest.mark.parametrize(
    ("translational", "rotational", "name"),
    [(-1.0, 1.0, "translational_stiffness"), (5.0, 0.0, "rotational_stiffness")],
)
def test_rejected_stiffness_changes_nothing(
    translational: float, rotational: float, name: str
) -> None:
    K = spatial_stiffness(1.0, 2.0)
    before = K.copy()
    with pytest.raises(ConfigurationError, match=name):
        spatial_stiffness(translational, rotational, out=K)
    np.testing.assert_array_equal(K, before)  # the valid block was not written either


@pytest.mark.parametrize("value", [-0.1, np.nan, np.inf, "1", np.ones(2)])
def test_check_damping_ratio_names_the_bad_value(value: object) -> None:
    with pytest.raises(ConfigurationError, match=r"zeta_n must be finite and >= 0, got"):
        check_damping_ratio(value, "zeta_n")  # type: ignore[call-overload]


def test_check_damping_ratio_passes_none_and_floats() -> None:
    assert check_damping_ratio(None) is None
    assert check_damping_ratio(np.float64(0.7)) == 0.7
    assert type(check_damping_ratio(1)) is float


@pytest.mark.parametrize("value", [0.0, -1.0, np.nan, "fast"])
def test_check_rate_rejects_non_positive(value: object) -> None:
    with pytest.raises(ConfigurationError, match="stiffness_rate must be > 0"):
        check_rate(value, "stiffness_rate")  # type: ignore[arg-type]


def test_check_rate_accepts_inf() -> None:
    assert check_rate(np.inf, "rate") == np.inf


@pytest.mark.parametrize("dt", [0.0, -1e-3, np.nan, np.inf])
def test_check_period_refuses_a_period_that_is_not_finite_and_positive(dt: float) -> None:
    with pytest.raises(ConfigurationError, match=rf"^dt must be > 0, got {dt!r}$"):
        check_period(dt)


def test_check_period_gives_a_float() -> None:
    assert check_period(np.float64(1e-3)) == 1e-3 and type(check_period(1)) is float


@pytest.mark.parametrize("value", [3, np.int64(3), 3.0, np.float64(3.0)])
def test_a_count_is_any_whole_number_and_comes_back_an_int(value: object) -> None:
    count = check_count("cycles", value, 1)
    assert count == 3 and type(count) is int


@pytest.mark.parametrize("value", [0, 2.5, True, np.nan, np.inf, "3", None])
def test_a_count_that_is_not_a_whole_number_at_least_low_is_refused(value: object) -> None:
    with pytest.raises(
        ConfigurationError, match=rf"^n = {value!r} must be an integer >= 1 \(cycles\)$"
    ):
        check_count("n", value, 1, "cycles")
