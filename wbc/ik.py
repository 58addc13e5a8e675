"""Inverse kinematics for initial configurations (pads on given poses)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError
from .model import RobotModel


def solve_pad_poses(
    robot: RobotModel,
    targets: Mapping[str, pin.SE3],
    q0: np.ndarray,
    *,
    posture_weight: float = 1e-3,
    damping: float = 1e-6,
    max_iterations: int = 500,
    tolerance: float = 1e-9,
) -> np.ndarray:
    """Configuration that puts each pad site on its target pose.

    Damped least squares on the LOCAL pose errors, with a small pull toward
    ``q0`` that picks a solution in the redundancy, and joint limits enforced
    by clamping. Only the robot joints move; the object stays where ``q0``
    has it.

    Args:
        robot: The setup.
        targets: Pad name → target pose of its site in the world.
        q0: Initial Pinocchio configuration ``(nq,)``.

    Keyword Args:
        posture_weight: Weight of the pull toward ``q0``.
        damping: Levenberg–Marquardt damping.
        max_iterations: Iteration cap.
        tolerance: Stop when the stacked error norm is below this [m, rad].

    Returns:
        The configuration ``(nq,)``.

    Raises:
        ConfigurationError: If a pad is unknown or the targets are not reached
            to 1e-6 (out of reach or beyond the joint limits).
    """
    model = robot.model
    data = model.createData()
    pads = [robot.pad(name) for name in targets]
    q = np.array(q0, dtype=float)
    q_ref = q.copy()
    cm = robot.coordinates
    joints_v = cm.joint_v_pin
    joints_q = cm.joint_q_pin
    lower = model.lowerPositionLimit[joints_q]
    upper = model.upperPositionLimit[joints_q]
    err_norm = np.inf
    for _ in range(max_iterations):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        errors, jacobians = [], []
        for pad in pads:
            T_err = data.oMf[pad.frame_id].actInv(targets[pad.name])
            errors.append(pin.log6(T_err).vector)
            J = pin.computeFrameJacobian(model, data, q, pad.frame_id, pin.LOCAL)
            jacobians.append(J[:, joints_v])
        e = np.concatenate(errors)
        J = np.vstack(jacobians)
        err_norm = float(np.linalg.norm(e))
        if err_norm < tolerance:
            break
        n = J.shape[1]
        H = J.T @ J + (damping + posture_weight * min(1.0, err_norm)) * np.eye(n)
        rhs = J.T @ e + posture_weight * min(1.0, err_norm) * (q_ref[joints_q] - q[joints_q])
        dq = np.linalg.solve(H, rhs)
        q[joints_q] = np.clip(q[joints_q] + dq, lower, upper)
    if err_norm > 1e-6:
        raise ConfigurationError(
            f"IK did not reach the pad targets {list(targets)}: residual {err_norm:.3g} "
            "(out of reach or beyond the joint limits)"
        )
    return q
