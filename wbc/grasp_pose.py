r"""The grasp configuration of assembled arms, and the bodies to keep apart.

For arms of any make (:mod:`wbc.setup`) holding a box between two pads, the
grasp is a configuration whose pads sit on the box's faces: an inverse
kinematics problem with many solutions (the pads' rotation about their
normals is free, and each arm has redundancy). :func:`best_grasp` tries a few
starts and pad orientations and keeps the solution farthest from
singularities and joint limits; :func:`arm_reach` measures an arm's reach to
space the bases; :func:`arm_collision_pairs` lists the links of different
arms that the collision dampers or potentials should keep apart.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError
from .ik import solve_pad_poses
from .model import RobotModel
from .robots import home_posture
from .setup import Arm

#: Pad x axes (world) the grasp IK tries for arms without a known grasp; the
#: pad z axis faces the box, its rotation about it is free.
PAD_X_CANDIDATES = (
    np.array([0.0, 0.0, -1.0]),
    np.array([1.0, 0.0, 0.0]),
    np.array([0.0, 0.0, 1.0]),
    np.array([-1.0, 0.0, 0.0]),
)


def pad_axis_choices() -> list[dict[str, np.ndarray]]:
    """Every pairing of :data:`PAD_X_CANDIDATES` for the ``left`` and ``right`` pads."""
    return [{"left": a, "right": b} for a in PAD_X_CANDIDATES for b in PAD_X_CANDIDATES]


def arm_reach(robot: RobotModel, samples: int = 2000) -> float:
    """Reach [m] of the first arm: the largest distance from its first joint's
    origin to its first pad's site over ``samples`` configurations drawn
    uniformly in the joint limits (within ±π; seed 0, so repeatable)."""
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(0)
    lower = np.maximum(model.lowerPositionLimit, -np.pi)
    upper = np.minimum(model.upperPositionLimit, np.pi)
    pad = robot.pads[0].frame_id
    reach = 0.0
    for _ in range(samples):
        pin.framesForwardKinematics(model, data, rng.uniform(lower, upper))
        reach = max(
            reach, float(np.linalg.norm(data.oMf[pad].translation - data.oMi[1].translation))
        )
    return reach


def best_grasp(
    robot: RobotModel,
    target_sets: list[dict[str, pin.SE3]],
    arms: list[Arm],
    box: np.ndarray,
) -> np.ndarray:
    """The grasp configuration: the best IK solution over starts and pad targets.

    Args:
        robot: The assembled setup.
        target_sets: Candidate pad poses, each ``{pad name: world pose}``.
        arms: The setup's arms (their prefixes, descriptions and bases).
        box: The box centre [m] ``(3,)`` in the world.

    Each arm starts from its home posture (:func:`wbc.robots.home_posture`),
    and again with its first joint turned toward the box; each start is
    solved for every target set (:func:`wbc.ik.solve_pad_poses`), and the
    solution with the largest score wins: the pads' smallest Jacobian
    singular value times the joint-limit margin (capped at 0.3 rad).

    Raises:
        ConfigurationError: If no start reaches any target set.
    """
    model = robot.model
    cm = robot.coordinates
    names = [model.names[j] for j in range(1, model.njoints)]
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    starts = []
    for turn in (False, True):
        q0 = robot.neutral()
        for arm in arms:
            idx = [cm.joint_q_pin[i] for i, n in enumerate(names) if n.startswith(arm.prefix)]
            home = home_posture(str(arm.description), lower[idx], upper[idx])
            if turn:  # the box's azimuth in the base frame
                toward = arm.base_pose.actInv(box)
                home[0] += math.atan2(toward[1], toward[0])
            q0[idx] = np.clip(home, lower[idx], upper[idx])
        starts.append(q0)
    data = model.createData()
    best, best_score = None, -np.inf
    for q0 in starts:
        for targets in target_sets:
            try:
                q = solve_pad_poses(robot, targets, q0)
            except ConfigurationError:
                continue
            qa = q[cm.joint_q_pin]
            margin = float(
                np.min(np.minimum(qa - lower[cm.joint_q_pin], upper[cm.joint_q_pin] - qa))
            )
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            sv = min(
                np.linalg.svd(
                    pin.getFrameJacobian(model, data, p.frame_id, pin.LOCAL)[:, cm.joint_v_pin],
                    compute_uv=False,
                )[5]
                for p in robot.pads
            )
            score = sv * min(margin, 0.3)
            if score > best_score:
                best, best_score = q, score
    if best is None:
        raise ConfigurationError(
            f"no grasp found: the pads cannot reach the box faces at {box.round(3).tolist()} m "
            "(box out of the arms' reach)"
        )
    return best


def arm_collision_pairs(robot: RobotModel, arms: list[Arm]) -> list[tuple[str, str]]:
    """Body pairs to keep apart for assembled arms (empty without): the bodies of each
    arm's last three joints (those with geoms) and its pad bodies against the
    other arms'. Not against the table: a wrist of an arm that is not a Panda
    may start within the dampers' range of it where the box rests."""
    m = robot.mj_model
    per_arm = []
    for arm in arms:
        joints = [j for j in range(m.njnt) if m.joint(j).name.startswith(arm.prefix)]
        bodies = [m.body(m.jnt_bodyid[j]).name for j in joints[-3:]]
        bodies = [b for b in bodies if m.body_geomnum[m.body(b).id] > 0]
        root = m.body_rootid[m.jnt_bodyid[joints[0]]]
        pads = [
            f"{p.name}_pad_body"
            for p in robot.pads
            if m.body_rootid[m.body(f"{p.name}_pad_body").id] == root
        ]
        per_arm.append((bodies, pads))
    pairs = [
        (a, b)
        for i, (links_i, pads_i) in enumerate(per_arm)
        for links_j, pads_j in per_arm[i + 1 :]
        for a in links_i + pads_i
        for b in links_j + pads_j
    ]
    return pairs
