"""Collision avoidance as velocity dampers (``wbc.constraints.CollisionAvoidance``),
judged by MuJoCo's distances in the simulation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from wbc.constraints import CollisionAvoidance, JointLimits, TorqueLimits
from wbc.controller import QPController
from wbc.estimation import make_object_state
from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel
from wbc.scenario import simulate
from wbc.state import State
from wbc.tasks import Posture, Regularization
from wbc.world import MujocoWorld

LEFT = ["left_link5", "left_link6", "left_link7", "left_hand"]
RIGHT = ["right_link5", "right_link6", "right_link7", "right_hand"]
SAFETY = 0.02  # [m]
#: The damper leaves out the curvature term J̇v of the distance and acts one
#: step late; the distance it keeps is d_s to about a millimetre.
TOLERANCE = 1e-3


def closest_approach(
    robot: RobotModel,
    shift: dict[int, float],
    pairs: list[tuple[str, str]] | None,
) -> float:
    """Drive the arms from the grasp pose (box moved away) with a stiff posture
    whose target shifts some joints by ``shift`` [rad]; the smallest MuJoCo
    distance over 1.5 s between the bodies of ``pairs`` (or of LEFT × RIGHT and
    LEFT × table when unconstrained, for the comparison)."""
    world = MujocoWorld(robot)
    world.reset_keyframe("grasp")
    m, d = world.model, world.data
    box = m.body("box")
    d.qpos[m.jnt_qposadr[box.jntadr[0]] :][:3] = (1.5, 0.0, 0.075)  # out of the way
    mujoco.mj_forward(m, d)
    state = State(robot)
    state.update(*make_object_state("estimated", world).estimate(world.read()))
    target = state.q[robot.actuated_q].copy()
    for joint, delta in shift.items():
        target[joint] += delta
    constraints = [TorqueLimits(), JointLimits()]
    if pairs is not None:
        constraints.append(CollisionAvoidance(pairs, safety=SAFETY))
    controller = QPController(
        robot, [Posture(50.0, target=target, weight=1.0), Regularization()], constraints
    )
    watched = pairs or [(a, b) for a in LEFT for b in [*RIGHT, "table"]]
    geoms = [
        (int(i), int(j))
        for a, b in watched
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


@pytest.mark.parametrize(
    ("shift", "pairs"),
    [
        ({0: -0.8, 7: 0.8}, [(a, b) for a in LEFT for b in RIGHT]),  # the arms into each other
        ({1: 0.8}, [(a, "table") for a in LEFT]),  # the left arm down into the table
    ],
    ids=["arm-arm", "arm-table"],
)
def test_the_safety_distance_holds_where_the_posture_would_collide(
    robot: RobotModel, shift: dict[int, float], pairs: list[tuple[str, str]]
) -> None:
    assert closest_approach(robot, shift, None) < 0.0  # the same drive collides without it
    assert closest_approach(robot, shift, pairs) >= SAFETY - TOLERANCE


def test_unknown_bodies_and_bad_distances_are_refused(robot: RobotModel) -> None:
    with pytest.raises(ConfigurationError, match=r"influence = 0.01 m is outside \(0.02, 1\]"):
        CollisionAvoidance([("left_hand", "table")], influence=0.01)
    with pytest.raises(ConfigurationError, match="at least one"):
        CollisionAvoidance([])
    world = MujocoWorld(robot)
    world.reset_keyframe("grasp")
    state = State(robot)
    state.update(*make_object_state("estimated", world).estimate(world.read()))
    controller = QPController(
        robot, [Regularization()], [CollisionAvoidance([("left_hand", "nowhere")])]
    )
    with pytest.raises(ConfigurationError, match="unknown body 'nowhere'"):
        controller.reset(state)
