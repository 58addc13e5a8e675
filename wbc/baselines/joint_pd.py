r"""Joint PD control with gravity compensation (seed 003, "Joint Position Control").

.. math::

    \tau = K_P (q_d - q) + K_D (\dot q_d - \dot q) + \hat g(q)

With ``q̇_d = 0`` and an exact gravity model the closed loop is
``M q̈ + C q̇ + K_D q̇ + K_P (q − q_d) = 0``: ``q_d`` is asymptotically
stable for any symmetric positive definite ``K_P`` and ``K_D`` (seed 003).
With a gravity model error ``Δg = g − ĝ`` the robot settles where
``K_P (q_d − q) = Δg(q)``, a steady error ``K_P⁻¹ Δg``.

``K_D`` is either given, or designed from a damping ratio ``ζ`` by double
diagonalisation of ``K_P`` and the joint-space inertia at the target,
``M(q_d)`` (seed 003, "Double Diagonalization Damping Design";
:func:`wbc.damping.damping_from_ratio`): in the modal coordinates
``η = V⁻¹ (q − q_d)`` (``Vᵀ M V = I``, ``Vᵀ K_P V = diag(ω²)``) the
linearised error dynamics decouple into ``η̈_i + 2 ζ ω_i η̇_i + ω_i² η_i = 0``.
``M`` depends on ``q``; the design holds about ``q_d`` (the quasi-static
assumption of seed 003) and ``K_D`` is constant between target changes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from wbc.controller import Controller
from wbc.damping import damping_from_ratio
from wbc.exceptions import ConfigurationError
from wbc.gains import check_vector, damping_choice, gain_matrix
from wbc.model import RobotModel
from wbc.state import State

__all__ = ["JointPD", "scaled_mass_model"]


# ----------------------------------------------------------------- validation
# Shared by the modules of wbc.baselines.


def scaled_mass_model(
    robot: RobotModel, scale: float, *, joints: Sequence[str] | None = None
) -> pin.Model:
    """A copy of the robot's Pinocchio model with link masses scaled, to inject a model error.

    The mass and rotational inertia of the bodies moved by ``joints`` are
    multiplied by ``scale`` (centres of mass unchanged), so their gravity
    torques scale by ``scale``: ``scale=0.9`` on all joints is a controller
    that believes the arm 10 % lighter than it is, ``ĝ = 0.9 g``; on the last
    joint only, a 10 % error in the hand (payload) mass.

    Args:
        robot: The setup.
        scale: Mass factor ``> 0`` [-].
        joints: Names of the joints whose body inertias are scaled (default: every
            robot joint; the object, if any, is left alone).

    Raises:
        ConfigurationError: If ``scale`` is not a finite positive number or a
            joint is unknown.
    """
    if not np.isfinite(scale) or scale <= 0:
        raise ConfigurationError(f"scale must be finite and > 0, got {scale!r}")
    model = pin.Model(robot.model)
    names = list(model.names)
    if joints is None:
        ids = [i for i in range(1, model.njoints) if names[i] != robot.object_body]
    else:
        unknown = [j for j in joints if j not in names[1:] or j == robot.object_body]
        if unknown:
            raise ConfigurationError(f"unknown robot joints {unknown}; joints are {names[1:]}")
        ids = [names.index(j) for j in joints]
    for i in ids:
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(
            scale * inertia.mass, inertia.lever.copy(), scale * inertia.inertia
        )
    return model


# ------------------------------------------------------------------ controller


class JointPD(Controller):
    r"""Joint PD with gravity compensation (seed 003).

    .. math::

        \tau = K_P (q_d - q) + K_D (\dot q_d - \dot q) + \hat g(q)

    Args:
        robot: The setup; the law acts on its actuated joints (actuator order).

    Keyword Args:
        stiffness: ``K_P`` [N·m/rad], symmetric positive definite: a scalar,
            ``(na,)`` (diagonal) or ``(na, na)``.
        damping: ``K_D`` [N·m·s/rad], symmetric positive semi-definite:
            scalar, ``(na,)`` or ``(na, na)``. Exclusive with ``damping_ratio``.
        damping_ratio: Modal damping ratio ``ζ ≥ 0`` [-]; ``K_D`` is designed by
            double diagonalisation of ``K_P`` and ``M(q_d)``, once per target
            (default when neither is given: ``ζ = 1``).
        target: ``q_d`` of the actuated joints ``(na,)`` [rad] (default: the
            configuration at :meth:`reset`, where ``M(q_d)`` is the state's
            ``M``; a given target costs one ``pinocchio.crba`` for the design).
        gravity_model: Pinocchio model for ``ĝ`` with the robot's joints, e.g.
            from :func:`scaled_mass_model` to inject a mass or payload error
            (one ``computeGeneralizedGravity`` per tick, which the state does
            not have). Default: the robot's model, ``ĝ = g`` from the state.
        fallback_damping: See :class:`~wbc.controller.Controller`.
        clip_tolerance: See :class:`~wbc.controller.Controller`.

    Raises:
        ConfigurationError: On a bad gain, damping ratio, target or gravity model.
    """

    name = "joint_pd"

    def __init__(
        self,
        robot: RobotModel,
        *,
        stiffness: ArrayLike,
        damping: ArrayLike | None = None,
        damping_ratio: float | None = None,
        target: ArrayLike | None = None,
        gravity_model: pin.Model | None = None,
        fallback_damping: float = 5.0,
        clip_tolerance: float = 1e-3,
    ) -> None:
        super().__init__(robot, fallback_damping=fallback_damping, clip_tolerance=clip_tolerance)
        na = robot.na
        self.stiffness = gain_matrix(stiffness, na, "stiffness", definite=True)
        self._fixed_damping, self.damping_ratio = damping_choice(damping, damping_ratio, na)
        self.damping = np.zeros((na, na)) if self._fixed_damping is None else self._fixed_damping
        if gravity_model is not None:
            if not isinstance(gravity_model, pin.Model):
                raise ConfigurationError(
                    f"gravity_model must be a pinocchio.Model, got {type(gravity_model).__name__}"
                )
            if (gravity_model.nq, gravity_model.nv) != (robot.model.nq, robot.model.nv):
                raise ConfigurationError(
                    f"gravity_model has nq={gravity_model.nq}, nv={gravity_model.nv}; "
                    f"the robot has nq={robot.model.nq}, nv={robot.model.nv}"
                )
        self.gravity_model = gravity_model
        self._gravity_data = None if gravity_model is None else gravity_model.createData()
        self._act = robot.actuated_v
        self._q_idx = robot.actuated_q
        self.target: np.ndarray | None = None
        self.target_velocity = np.zeros(na)
        if target is not None:
            self.set_target(target)

    # ------------------------------------------------------------ reference

    def set_target(
        self,
        target: ArrayLike,
        velocity: ArrayLike | None = None,
        *,
        inertia: np.ndarray | None = None,
    ) -> None:
        """Set ``q_d`` (and ``q̇_d``); redesign ``K_D`` at ``q_d`` if it comes from a ratio.

        Args:
            target: ``q_d`` ``(na,)`` [rad].
            velocity: ``q̇_d`` ``(na,)`` [rad/s] (default 0).
            inertia: ``M(q_d)`` of the actuated joints ``(na, na)`` if the
                caller has it; otherwise computed with ``pinocchio.crba``.
        """
        na = self.robot.na
        q_d = check_vector(target, na, "target")
        v_d = np.zeros(na) if velocity is None else check_vector(velocity, na, "target velocity")
        if self.damping_ratio is not None:
            if inertia is None:
                q = self.robot.neutral()
                q[self._q_idx] = q_d
                M = pin.crba(self.robot.model, self.robot.model.createData(), q)
                M = np.triu(M) + np.triu(M, 1).T
                inertia = M[np.ix_(self._act, self._act)]
            self.damping = damping_from_ratio(self.stiffness, inertia, self.damping_ratio)
        self.target, self.target_velocity = q_d, v_d

    def reset(self, state: State) -> None:
        """Latch the current configuration as ``q_d`` if no target was given."""
        if self.target is None:
            self.set_target(state.q[self._q_idx], inertia=state.M[np.ix_(self._act, self._act)])

    # ------------------------------------------------------------------ law

    def gravity(self, state: State) -> np.ndarray:
        """``ĝ(q)`` of the actuated joints ``(na,)`` [N·m]."""
        if self.gravity_model is None:
            return state.g[self._act]
        g = pin.computeGeneralizedGravity(self.gravity_model, self._gravity_data, state.q)
        return g[self._act]

    def compute(self, state: State) -> np.ndarray:
        if self.target is None:
            self.reset(state)
        assert self.target is not None
        e = self.target - state.q[self._q_idx]
        e_dot = self.target_velocity - state.v[self._act]
        return self.stiffness @ e + self.damping @ e_dot + self.gravity(state)
