"""Closed-loop drives the limit and collision tests share: a stiff posture pushes
a joint past its limit or the arms into each other, and MuJoCo measures what
happened. Each test adds the constraint or task it judges."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from wbc.constraint import Constraint
from wbc.constraints import JointLimits, TorqueLimits
from wbc.controller import QPController
from wbc.estimation import make_object_state
from wbc.loop import simulate
from wbc.model import RobotModel
from wbc.state import State
from wbc.task import Task
from wbc.tasks import Posture, Regularization
from wbc.world import MujocoWorld

LEFT = ["left_link5", "left_link6", "left_link7", "left_hand"]
RIGHT = ["right_link5", "right_link6", "right_link7", "right_hand"]


def drive_joint_past_its_limit(
    arm: RobotModel,
    *,
    constraints: Sequence[Constraint] = (),
    tasks: Sequence[Task] = (),
    duration: float = 1.5,
) -> tuple[np.ndarray, float]:
    """A posture (100 /s², weight 1) asks joint 4 of ``arm`` for 0.5 rad beyond its
    upper limit, with torque limits and ``constraints``, beside ``tasks``:
    MuJoCo's positions of that joint per cycle [rad], and the posture's target."""
    world = MujocoWorld(arm)
    world.reset_keyframe("home")
    state = State(arm)
    state.update(*make_object_state("estimated", world).estimate(world.read()))
    upper = arm.model.upperPositionLimit[arm.actuated_q]
    target = state.q[arm.actuated_q].copy()
    target[3] = upper[3] + 0.5
    controller = QPController(
        arm,
        [Posture(100.0, target=target, weight=1.0), Regularization(), *tasks],
        [TorqueLimits(), *constraints],
    )
    joint = arm.model.joints[arm.model.idx_qs.tolist().index(arm.actuated_q[3])]
    address = arm.mj_model.joint(joint.id - 1).qposadr[0]
    q4: list[float] = []
    simulate(
        world,
        state,
        controller,
        duration=duration,
        observer=lambda t, w: q4.append(float(w.data.qpos[address])),
    )
    assert not np.any(controller.info.fallback)
    return np.array(q4), float(target[3])


def closest_approach(
    robot: RobotModel,
    shift: dict[int, float],
    watched: Sequence[tuple[str, str]],
    *,
    constraints: Sequence[Constraint] = (),
    tasks: Sequence[Task] = (),
) -> float:
    """Drive the arms from the grasp pose (box moved away) with a stiff posture
    whose target shifts some joints by ``shift`` [rad], with torque and joint
    limits and ``constraints``, beside ``tasks``; the smallest MuJoCo distance
    [m] over 1.5 s between the bodies of the ``watched`` pairs."""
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
    controller = QPController(
        robot,
        [Posture(50.0, target=target, weight=1.0), Regularization(), *tasks],
        [TorqueLimits(), JointLimits(), *constraints],
    )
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
