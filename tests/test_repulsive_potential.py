"""Repulsive potentials (``wbc.tasks.JointLimitPotential``, ``CollisionPotential``),
judged from MuJoCo: where a posture drives a joint past its limit or the arms
into each other, the potential holds them off, at the rest the least-squares
balance of the two tasks predicts."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from wbc.constraints import TorqueLimits
from wbc.controller import QPController
from wbc.estimation import make_object_state
from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel
from wbc.scenario import simulate
from wbc.state import State
from wbc.tasks import CollisionPotential, JointLimitPotential, Posture, Regularization
from wbc.tasks.repulsive_potential import repulsion
from wbc.world import MujocoWorld

ASSETS = Path(__file__).resolve().parents[1] / "scenarios" / "assets"
LEFT = ["left_link5", "left_link6", "left_link7", "left_hand"]
RIGHT = ["right_link5", "right_link6", "right_link7", "right_hand"]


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


def drive_joint_past_its_limit(arm: RobotModel, potential: JointLimitPotential | None):
    """A posture (100 /s², weight 1) asks joint 4 for 0.5 rad beyond its upper limit;
    MuJoCo's positions of that joint per cycle, and the posture's target."""
    world = MujocoWorld(arm)
    world.reset_keyframe("home")
    state = State(arm)
    state.update(*make_object_state("estimated", world).estimate(world.read()))
    upper = arm.model.upperPositionLimit[arm.actuated_q]
    target = state.q[arm.actuated_q].copy()
    target[3] = upper[3] + 0.5
    tasks = [Posture(100.0, target=target, weight=1.0), Regularization()]
    if potential is not None:
        tasks.append(potential)
    controller = QPController(arm, tasks, [TorqueLimits()])
    joint = arm.model.joints[arm.model.idx_qs.tolist().index(arm.actuated_q[3])]
    address = arm.mj_model.joint(joint.id - 1).qposadr[0]
    q4: list[float] = []
    simulate(
        world,
        state,
        controller,
        duration=2.0,
        observer=lambda t, w: q4.append(float(w.data.qpos[address])),
    )
    assert not np.any(controller.info.fallback)
    return np.array(q4), target[3]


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
    held, target = drive_joint_past_its_limit(arm, JointLimitPotential(k, influence=rho, weight=w))
    free, _ = drive_joint_past_its_limit(arm, None)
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


def closest_approach(robot: RobotModel, potential: CollisionPotential | None) -> float:
    """Drive the arms into each other from the grasp pose (box moved away) with a
    stiff posture; the smallest MuJoCo distance over 1.5 s between LEFT and RIGHT."""
    world = MujocoWorld(robot)
    world.reset_keyframe("grasp")
    m, d = world.model, world.data
    box = m.body("box")
    d.qpos[m.jnt_qposadr[box.jntadr[0]] :][:3] = (1.5, 0.0, 0.075)  # out of the way
    mujoco.mj_forward(m, d)
    state = State(robot)
    state.update(*make_object_state("estimated", world).estimate(world.read()))
    target = state.q[robot.actuated_q].copy()
    target[0] -= 0.8
    target[7] += 0.8
    tasks = [Posture(50.0, target=target, weight=1.0), Regularization()]
    if potential is not None:
        tasks.append(potential)
    controller = QPController(robot, tasks, [TorqueLimits()])
    geoms = [
        (int(i), int(j))
        for a in LEFT
        for b in RIGHT
        for i in np.flatnonzero(m.geom_bodyid == m.body(a).id)
        for j in np.flatnonzero(m.geom_bodyid == m.body(b).id)
    ]
    closest = [np.inf]

    def watch(t: float, w: MujocoWorld) -> None:
        closest[0] = min(
            closest[0], *(mujoco.mj_geomDistance(m, d, i, j, 1.0, None) for i, j in geoms)
        )

    log = simulate(world, state, controller, duration=1.5, observer=watch)
    assert not np.any(log["fallback"])
    return closest[0]


def test_a_collision_potential_keeps_the_arms_apart_where_the_posture_collides(
    robot: RobotModel,
) -> None:
    pairs = [(a, b) for a in LEFT for b in RIGHT]
    assert closest_approach(robot, None) < 0.0  # the same drive collides without it
    potential = CollisionPotential(pairs, 2000.0, influence=0.1, weight=10.0)
    closest = closest_approach(robot, potential)
    assert closest > 0.0
    # the potential acted: some pair came within its influence
    assert closest < 0.1
    assert np.all(potential.distances <= 0.1)
