"""The pad-pose IK (wbc.ik): its null-space push off the joint limits.

On the capsule Pandas' grasp of a box turned 45° on the table and lifted
0.15 m (pick_place's start), where a wrist's fifth joint comes to its limit,
the push moves only the elbows: the pads stay on their targets and every
joint ends farther from its limits than without it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import ConfigurationError
from wbc.ik import solve_pad_poses
from wbc.model import RobotModel
from wbc.scenario import load_scenario


def _margin(robot: RobotModel, q: np.ndarray) -> float:
    """Smallest distance [rad] of an arm joint to its nearer limit."""
    index = robot.coordinates.joint_q_pin
    lower, upper = robot.model.lowerPositionLimit[index], robot.model.upperPositionLimit[index]
    return float(np.min(np.minimum(q[index] - lower, upper - q[index])))


def _lift(robot: RobotModel, q: np.ndarray, height: float, **settings: float) -> np.ndarray:
    """The IK followed as the pads rise by ``height`` [m] in 1 cm steps."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    grasp = {pad.name: data.oMf[pad.frame_id].copy() for pad in robot.pads}
    steps = round(height / 0.01)
    for k in range(1, steps + 1):
        up = pin.SE3(np.eye(3), np.array([0.0, 0.0, height * k / steps]))
        q = solve_pad_poses(robot, {n: up * T for n, T in grasp.items()}, q, **settings)
    return q


class TurnedBox(load_scenario("lift")):  # type: ignore[misc]
    """pick_place's start: the box turned 45° on the table, 0.1 m toward the left arm."""

    def initial_box_pose(self, T_world_box: pin.SE3) -> pin.SE3:
        turn = pin.exp3(np.array([0.0, 0.0, np.pi / 4]))
        return pin.SE3(turn @ T_world_box.rotation, T_world_box.translation + (0.0, 0.1, 0.0))


@pytest.fixture(scope="module")
def lifted() -> tuple[RobotModel, np.ndarray, dict[str, pin.SE3]]:
    """The grasp of the turned box, and its pads' poses 0.15 m higher."""
    scenario = TurnedBox(object_half_width=0.075, preflight=False)
    robot = scenario.build_robot()
    q0 = scenario.initial_configuration(robot)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q0)
    up = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.15]))
    return robot, q0, {pad.name: up * data.oMf[pad.frame_id] for pad in robot.pads}


def test_the_limit_push_keeps_the_pads_on_target_and_the_joints_off_their_limits(
    lifted: tuple[RobotModel, np.ndarray, dict[str, pin.SE3]],
) -> None:
    """Followed up 0.15 m, the plain IK drives ``left_joint5`` to its limit and
    fails; with the push the pads get there and every joint stays clear."""
    robot, q0, targets = lifted
    with pytest.raises(ConfigurationError, match="IK did not reach"):
        _lift(robot, q0, 0.15)
    pushed = _lift(robot, q0, 0.15, limit_gain=0.3)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, pushed)
    for pad in robot.pads:
        error = pin.log6(data.oMf[pad.frame_id].actInv(targets[pad.name])).vector
        assert np.linalg.norm(error) < 1e-6
    assert _margin(robot, q0) < 0.2  # the grasp: a wrist near its limit ...
    assert _margin(robot, pushed) > 0.15  # ... kept off it all the way up


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"limit_gain": -1.0}, r"limit_gain = -1.0 is outside \[0, inf\)"),
        ({"limit_influence": 0.0}, r"limit_influence = 0.0 rad is outside \(0, inf\) rad"),
        ({"posture_weight": np.nan}, r"posture_weight = nan is outside \[0, inf\)"),
        ({"damping": -1e-6}, r"damping = -1e-06 is outside \[0, inf\)"),
        ({"max_iterations": 0}, "max_iterations = 0 must be an integer >= 1"),
        ({"max_iterations": 2.5}, "max_iterations = 2.5 must be an integer >= 1"),
        ({"tolerance": 1e-3}, r"tolerance = 0.001 is outside \(0, 1e-06\]"),
    ],
)
def test_bad_settings_are_refused_by_name(
    lifted: tuple[RobotModel, np.ndarray, dict[str, pin.SE3]], settings: dict, match: str
) -> None:
    robot, q0, targets = lifted
    with pytest.raises(ConfigurationError, match=match):
        solve_pad_poses(robot, targets, q0, **settings)
