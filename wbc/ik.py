"""Inverse kinematics for initial configurations (pads on given poses)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError, check_count, check_interval
from .model import RobotModel

#: Stacked pose error [m, rad] below which the targets count as reached.
_REACHED = 1e-6


def solve_pad_poses(
    robot: RobotModel,
    targets: Mapping[str, pin.SE3],
    q0: np.ndarray,
    *,
    posture_weight: float = 1e-3,
    damping: float = 1e-6,
    max_iterations: int = 500,
    tolerance: float = 1e-9,
    limit_gain: float = 0.0,
    limit_influence: float = 0.3,
) -> np.ndarray:
    """Configuration that puts each pad site on its target pose.

    Damped least squares on the LOCAL pose errors, with a small pull toward
    ``q0`` that picks a solution in the redundancy, and joint limits enforced
    by clamping. Only the robot joints move; the object stays where ``q0``
    has it.

    With ``limit_gain > 0`` the redundancy (the elbows) also moves each joint
    away from a limit it is nearer than ``limit_influence`` ``ρ``: the step
    adds ``k_l (I − J⁺J) g`` with ``g_i = ±(ρ − d_i)/ρ`` toward the interior
    (``d_i`` the distance to the nearer limit), until that null-space step
    is below 1e-6 rad.

    Args:
        robot: The setup.
        targets: Pad name → target pose of its site in the world.
        q0: Initial Pinocchio configuration ``(nq,)``.

    Keyword Args:
        posture_weight: Weight of the pull toward ``q0``.
        damping: Levenberg–Marquardt damping.
        max_iterations: Iteration cap.
        tolerance: Stop when the stacked error norm is below this [m, rad].
        limit_gain: ``k_l`` [-] of the null-space push away from the limits (0: none).
        limit_influence: ``ρ`` [rad] within which a limit pushes.

    Returns:
        The configuration ``(nq,)``.

    Raises:
        ConfigurationError: If a pad is unknown, the targets are not reached
            to 1e-6 (out of reach or beyond the joint limits), or a keyword
            argument is out of its range: ``posture_weight``, ``damping`` and
            ``limit_gain`` ≥ 0, ``max_iterations`` an integer ≥ 1,
            ``tolerance`` in (0, 1e-6], ``limit_influence`` > 0.
    """
    posture_weight = check_interval("posture_weight", posture_weight, 0.0, np.inf, "", "[)")
    damping = check_interval("damping", damping, 0.0, np.inf, "", "[)")
    max_iterations = check_count("max_iterations", max_iterations, 1)
    tolerance = check_interval("tolerance", tolerance, 0.0, _REACHED, "", "(]")
    limit_gain = check_interval("limit_gain", limit_gain, 0.0, np.inf, "", "[)")
    limit_influence = check_interval("limit_influence", limit_influence, 0.0, np.inf, "rad", "()")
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
    centre = 0.5 * (lower + upper)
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
        n = J.shape[1]
        push = np.zeros(n)
        if limit_gain > 0.0:
            qa = q[joints_q]
            d = np.minimum(qa - lower, upper - qa)
            g = np.sign(centre - qa) * np.clip(limit_influence - d, 0.0, None) / limit_influence
            push = limit_gain * (g - np.linalg.pinv(J, rcond=1e-6) @ (J @ g))
        if err_norm < tolerance and float(np.linalg.norm(push)) < 1e-6:
            break
        H = J.T @ J + (damping + posture_weight * min(1.0, err_norm)) * np.eye(n)
        rhs = J.T @ e + posture_weight * min(1.0, err_norm) * (q_ref[joints_q] - q[joints_q])
        dq = np.linalg.solve(H, rhs) + push
        q[joints_q] = np.clip(q[joints_q] + dq, lower, upper)
    if err_norm > _REACHED:
        raise ConfigurationError(
            f"IK did not reach the pad targets {list(targets)}: residual {err_norm:.3g} "
            "(out of reach or beyond the joint limits)"
        )
    return q
