"""Repulsive potentials (``wbc.tasks.JointLimitPotential``, ``CollisionPotential``),
judged from MuJoCo: where a posture drives a joint past its limit or the arms
into each other, the potential holds them off, at the rest the least-squares
balance of the two tasks predicts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from drives import LEFT, RIGHT, closest_approach, drive_joint_past_its_limit

from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel
from wbc.tasks import CollisionPotential, JointLimitPotential
from wbc.tasks.repulsive_potential import repulsion

ASSETS = Path(__file__).resolve().parents[1] / "scenarios" / "assets"


def test_the_law_is_zero_beyond_the_influence_and_fades_in() -> None:
    d = np.array([0.3, 0.2, 0.1, 0.0, -0.05])
    accel, activation = repulsion(d, np.zeros(5), 100.0, 0.2, 1.0)
    np.testing.assert_allclose(accel, [0.0, 0.0, 10.0, 20.0, 25.0])
    np.testing.assert_allclose(activation, [0.0, 0.0, 0.25, 1.0, 1.0])
    # the damping opposes the approach (ḋ < 0 pushes apart), c = 2 ζ √k = 20 /s
    accel, _ = repulsion(np.array([0.1]), np.array([-0.5]), 100.0, 0.2, 1.0)
    assert accel[0] == pytest.approx(10.0 + 10.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"stiffness": 0.0}, r"stiffness = 0.0 1/s² is outside \(0, 100000\]"),
        ({"influence": -0.1}, r"influence = -0.1 rad is outside \(0, 1\]"),
        ({"damping_ratio": 20.0}, r"damping_ratio = 20.0 is outside \[0, 10\]"),
    ],
)
def test_bad_settings_are_refused_with_their_range(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        JointLimitPotential(**kwargs)


def test_a_collision_potential_needs_pairs() -> None:
    with pytest.raises(ConfigurationError, match="at least one"):
        CollisionPotential([])


@pytest.fixture(scope="module")
def arm() -> RobotModel:
    return RobotModel.from_mjcf(ASSETS / "panda.xml", pads=("hand",), object_body=None)


def test_a_joint_limit_potential_holds_the_joint_where_the_two_tasks_balance(
    arm: RobotModel,
) -> None:
    """At rest the cost's q̈-gradient vanishes: w_p a_p = w σ² a_U with the posture's
    a_p = k_p (q_d − q) and the potential's a_U = k (ρ − d), σ = (ρ − d)/ρ, d = q_hi − q.
    MuJoCo's final joint position is that balance's root, to the integration and
    regularisation error (1e-3 rad); without the potential the joint runs into
    MuJoCo's own limit."""
    upper = arm.model.upperPositionLimit[arm.actuated_q][3]
    k, rho, w = 2000.0, 0.3, 10.0
    held, target = drive_joint_past_its_limit(
        arm, tasks=[JointLimitPotential(k, influence=rho, weight=w)], duration=2.0
    )
    free, _ = drive_joint_past_its_limit(arm)
    assert free.max() > upper - 0.01

    # 100 (q_d − q_hi + d) = (w k / ρ²) (ρ − d)³, a cubic in d with one root in (0, ρ)
    c = w * k / rho**2
    roots = np.roots(
        [c, -3 * c * rho - 0.0, 3 * c * rho**2 + 100.0, 100.0 * (target - upper) - c * rho**3]
    )
    real = roots[np.abs(roots.imag) < 1e-12].real
    (d_rest,) = real[(real > 0.0) & (real < rho)]
    assert upper - held[-1] == pytest.approx(d_rest, abs=1e-3)
    assert held.max() < upper  # never at MuJoCo's limit


def test_a_collision_potential_keeps_the_arms_apart_where_the_posture_collides(
    robot: RobotModel,
) -> None:
    pairs = [(a, b) for a in LEFT for b in RIGHT]
    shift = {0: -0.8, 7: 0.8}  # the arms into each other
    assert closest_approach(robot, shift, pairs) < 0.0  # the same drive collides without it
    potential = CollisionPotential(pairs, 2000.0, influence=0.1, weight=10.0)
    closest = closest_approach(robot, shift, pairs, tasks=[potential])
    assert closest > 0.0
    # the potential acted: some pair came within its influence
    assert closest < 0.1
    assert np.all(potential.distances <= 0.1)
