"""Collision avoidance as velocity dampers (``wbc.constraints.CollisionAvoidance``),
judged by MuJoCo's distances in the simulation."""

from __future__ import annotations

import pytest
from drives import LEFT, RIGHT, closest_approach

from wbc.constraints import CollisionAvoidance
from wbc.controller import QPController
from wbc.estimation import make_object_state
from wbc.exceptions import ConfigurationError
from wbc.model import RobotModel
from wbc.state import State
from wbc.tasks import Regularization
from wbc.world import MujocoWorld

SAFETY = 0.02  # [m]
#: The damper leaves out the curvature term J̇v of the distance and acts one
#: step late; the distance it keeps is d_s to about a millimetre.
TOLERANCE = 1e-3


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
    unconstrained = [(a, b) for a in LEFT for b in [*RIGHT, "table"]]
    assert closest_approach(robot, shift, unconstrained) < 0.0  # the same drive collides
    kept = closest_approach(
        robot, shift, pairs, constraints=[CollisionAvoidance(pairs, safety=SAFETY)]
    )
    assert kept >= SAFETY - TOLERANCE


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
