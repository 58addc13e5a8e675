"""Joint position and velocity limits as q̈ bounds (``wbc.constraints.JointLimits``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from drives import drive_joint_past_its_limit

from wbc.constraints import JointLimits
from wbc.constraints.joint_limits import joint_limit_rows
from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel

ASSETS = Path(__file__).resolve().parents[1] / "scenarios" / "assets"
DT = 1e-3


def bounds(q: float, v: float, *, low=-1.0, high=1.0, v_max=np.inf, braking=10.0):
    """``(lower, upper)`` of one joint's q̈ from the kernel."""
    C, lo, up = np.zeros((1, 1)), np.zeros(1), np.zeros(1)
    index = np.zeros(1, dtype=np.int64)
    joint_limit_rows(
        np.array([q]),
        np.array([v]),
        index,
        index,
        0,
        np.array([low]),
        np.array([high]),
        np.array([v_max]),
        braking,
        DT,
        C,
        lo,
        up,
    )
    assert C[0, 0] == 1.0
    return lo[0], up[0]


@pytest.mark.parametrize("v0", [0.5, 3.0, 8.0])
def test_pushing_at_the_upper_bound_stops_before_the_limit(v0: float) -> None:
    # the worst a controller can do: accelerate as hard as the row allows, every step
    q, v, highest = 0.0, v0, -np.inf
    for _ in range(4000):
        lo, up = bounds(q, v)
        assert lo <= up
        v += DT * up
        q += DT * v  # semi-implicit Euler, as MuJoCo
        highest = max(highest, q)
    # viable from the start only if v0² ≤ 2 a_b (1 − 0) (about): 8 rad/s needs
    # more room, and overshoots by what braking at a_b cannot avoid; the
    # discrete braking sum is exact to one step's rounding, a_b Δt²
    overshoot = max(0.0, v0**2 / (2 * 10.0) - 1.0)
    assert highest <= 1.0 + overshoot + 10.0 * DT**2
    assert q == pytest.approx(1.0, abs=1e-3)  # and it comes to rest at the limit
    assert abs(v) < 1e-2


def test_the_velocity_limit_holds() -> None:
    q, v = -0.9, 0.0
    for _ in range(1000):
        lo, up = bounds(q, v, v_max=0.5)
        v += DT * up
        q += DT * v
        assert v <= 0.5 + 1e-12


def test_a_joint_past_its_limit_gets_feasible_bounds_that_brake() -> None:
    lo, up = bounds(1.2, 2.0)  # beyond the upper limit, still moving away from it
    assert np.isfinite(lo) and np.isfinite(up) and lo <= up
    assert lo <= -10.0  # it may brake at a_b


def test_bad_settings_are_refused_with_their_range() -> None:
    with pytest.raises(ConfigurationError, match=r"margin = -1 rad is outside \[0, 0.5\]"):
        JointLimits(margin=-1)
    with pytest.raises(ConfigurationError, match=r"braking = 0 rad/s² is outside"):
        JointLimits(braking=0)


@pytest.fixture(scope="module")
def arm() -> RobotModel:
    return RobotModel.from_mjcf(ASSETS / "panda.xml", pads=("hand",), object_body=None)


def test_a_posture_beyond_a_joint_limit_stops_at_the_margin_in_mujoco(arm: RobotModel) -> None:
    upper = arm.model.upperPositionLimit[arm.actuated_q][3]
    held, _ = drive_joint_past_its_limit(arm, constraints=[JointLimits(margin=0.05, braking=20.0)])
    free, _ = drive_joint_past_its_limit(arm)
    # without the rows the joint runs into MuJoCo's own limit; with them it stops
    # short by the margin (to the simulation's integration error)
    assert free.max() > upper - 0.01
    assert held.max() <= upper - 0.05 + 1e-3
    assert held[-1] == pytest.approx(upper - 0.05, abs=5e-3)
