"""Requests a grasp can or cannot meet: refused before the run with the reason,
resolved (``squeeze=auto``), or reported while running (monitor events).

Runs are judged from MuJoCo (box and pad poses, contact forces); the pre-run
checks are judged against what the controller and MuJoCo do with the same
request.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import _requests
from wbc.exceptions import ConfigurationError
from wbc.feasibility import required_squeeze, static_torques
from wbc.grasp import grasp_matrix, minimum_squeeze
from wbc.scenario import load_scenario
from wbc.tools.cli import main
from wbc.wrench_cone import friction_pyramid, inner_friction_coefficient

Lift = load_scenario("lift")


def failing(result) -> list[str]:
    return [f"{m.name}={m.value:.4g}" for m in result.metrics if m.failed]


def metric(result, name: str):
    return next(m for m in result.metrics if m.name == name)


# ------------------------------------------------------------- the model alone


def test_required_squeeze_of_a_static_box_is_m_g_over_2_mu() -> None:
    """Two opposed pads, friction pyramid rows only: the least squeeze that holds
    a box of mass m still is m g / (2 μ), the closed form of wbc.grasp."""
    R_left = np.column_stack([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    R_right = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    G = grasp_matrix([(R_left, np.array([0.0, 0.1, 0.0])), (R_right, np.array([0.0, -0.1, 0.0]))])
    mass, mu = 2.5, 0.4
    weight = np.array([[0.0, 0.0, mass * 9.81, 0.0, 0.0, 0.0]])  # the pads carry it up
    need = required_squeeze(G, weight, [friction_pyramid(mu)] * 2)
    assert need.force == pytest.approx(minimum_squeeze(mass, mu), rel=1e-12)


def test_static_torques_are_the_torques_that_hold_the_box_in_mujoco() -> None:
    """At rest after the lift, gravity plus the MuJoCo-measured pad wrenches
    through Jᵀ give the torques the controller sends, to the impedance's and
    posture's small corrections; with the wrench's sign flipped they do not."""
    scenario = Lift()
    log = scenario.run(duration=2.25).log  # the lift ends at 2.0 s, the circle starts at 2.3 s
    robot = scenario.build_robot()
    frames = [pad.frame_id for pad in robot.pads]
    q, wrenches, tau = log["q"][-1], log["wrench_measured"][-1], log["tau"][-1]
    held = static_torques(robot, q, frames, wrenches)
    # 0.2 N·m: under 2 % of the smallest limit (12 N·m), the check's margin is 10 %
    np.testing.assert_allclose(held, tau, atol=0.2)
    assert np.max(np.abs(static_torques(robot, q, frames, -wrenches) - tau)) > 5.0


# ------------------------------------------------------------- refused


def test_a_6_kg_box_is_refused_before_the_run_with_the_joint_and_its_limit() -> None:
    with pytest.raises(
        ConfigurationError,
        match=r"object_mass = 6 kg with squeeze 90.1 N needs 13.\d N·m at actuator "
        r"'left_joint6' at t = 0 s of the plan .* over 0.9 x its 12 N·m limit",
    ):
        Lift(object_mass=6.0, squeeze="auto")
    assert main(["run", "lift", "--set", "object_mass=6", "--duration", "0.01"]) == 2


def test_a_squeeze_that_cannot_carry_the_lift_is_refused() -> None:
    """1 kg, full friction pyramid μ cos(π/4), lift peak acceleration 5.77 h/T²."""
    needed = 1.0 * (9.81 + 5.7735 * 0.15 / 1.5**2) / (2 * 0.8 * math.cos(math.pi / 4))
    with pytest.raises(ConfigurationError, match=r"squeeze = 8 N cannot hold the box") as info:
        Lift(squeeze=8.0)
    assert f"at least {needed:.3g} N per pad at t = 0.8" in str(info.value)


@pytest.mark.parametrize("yaw", [120.0, -90.0])
def test_a_yaw_out_of_reach_is_refused(yaw: float) -> None:
    with pytest.raises(ConfigurationError, match=rf"yaw = {yaw:g} deg is out of reach: at t = "):
        Lift(yaw=yaw)
    Lift(yaw=30.0)  # within reach: accepted


def test_a_yaw_out_of_reach_run_anyway_is_reported_while_running() -> None:
    """The refused 120° turn, run with preflight=false: the arms stop short; the
    monitor says so during the circle, with its time and cause."""
    scenario = Lift(yaw=120.0, preflight=False)
    result = scenario.run(duration=4.0)
    circle = scenario.phases["circle"]
    raised = {e.kind: e for e in result.events if e.severity != "info"}
    assert "target" in raised, [e.line() for e in result.events]
    assert raised["target"].time > circle
    assert "from the requested target" in raised["target"].message
    R = result.log["object_rotation"]
    turned = abs(math.degrees(pin.log3(R[-1] @ R[0].T)[2]))
    asked = abs(math.degrees(pin.log3(result.log["target_rotation"][-1] @ R[0].T)[2]))
    assert turned < asked - 5.0  # it did fall behind (MuJoCo's box)


# ------------------------------------------------------------- squeeze=auto


def test_auto_squeeze_carries_a_3_kg_box_through_lift() -> None:
    # the resolved setpoint alone (no grip reflex, which would raise the squeeze while
    # the pads take the box's weight in the ramp and keep them from rocking)
    scenario = Lift(object_mass=3.0, squeeze="auto", grip_reflex=False)
    mu = inner_friction_coefficient(0.8, safety=0.9)
    # the plan binds at the lift's peak upward acceleration, 5.77 h / T²
    expected = 3.0 * (9.81 + 5.7735 * 0.15 / 1.5**2) / (2 * mu)
    assert scenario.request.needed == pytest.approx(expected, rel=1e-3)
    assert scenario.params["squeeze"] == pytest.approx(
        _requests.AUTO_SQUEEZE_MARGIN * scenario.request.needed
    )
    assert (
        "auto" in scenario.notes()[0]
        and f"{scenario.params['squeeze']:.3g} N" in (scenario.notes()[0])
    )
    result = scenario.run()
    assert result.ok, failing(result)
    # MuJoCo's normal forces hold the resolved setpoint
    measured = result.log["squeeze_measured"][result.log["t"] >= 1.0]
    assert np.allclose(measured, scenario.params["squeeze"], rtol=0.1)
    # the pads rock on the box while it still rests on the table (not counted),
    # and keep under the bound once it is held
    rocking = 1e3 * result.log["rotation_slip"][result.log["t"] < scenario.squeeze_time].max()
    assert rocking > metric(result, "rotation_slip_max").value
    assert metric(result, "rotation_slip_max").value <= 5.0
