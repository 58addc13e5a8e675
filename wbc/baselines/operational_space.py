r"""Operational space control of one pad (Khatib 1987; seeds 000 and 002).

With the world-aligned pad Jacobian ``J`` (conventions of
:mod:`wbc.tasks.frame_pose`), the joint-space dynamics
``M q̈ + h = τ`` seen at the pad are

.. math::

    \Lambda \ddot x + \mu + p = F, \qquad
    \Lambda = (J M^{-1} J^T)^{-1}, \qquad
    \mu + p = \bar J^T h - \Lambda \dot J \dot q, \qquad
    \bar J = M^{-1} J^T \Lambda,

for ``τ = Jᵀ F`` (``μ`` Coriolis/centrifugal, ``p`` gravity). The law

.. math::

    \tau = J^T F + N^T \tau_0, \qquad
    F = \Lambda (a_{des} - \dot J \dot q) + \bar J^T h, \qquad
    N = I - \bar J J,

    a_{des} = \ddot x_d + K e + D \dot e, \qquad
    e = \begin{pmatrix} p_d - p \\ \log(R_d R^T) \end{pmatrix}, \quad
    \dot e = \dot x_d - \dot x,

gives ``ẍ = a_des`` exactly: ``J M⁻¹ Nᵀ = 0`` (``N`` is the dynamically
consistent null-space projector, ``J J̄ = I``), so the null-space torque
``τ₀`` cannot accelerate the pad. Since ``Jᵀ J̄ᵀ h + Nᵀ h = h``, the law is
implemented as ``τ = Jᵀ Λ (a_des − J̇q̇) + h + Nᵀ τ₀``, which also
compensates ``h`` in the null space. The gains are unit-inertia
(acceleration per unit error, ``K`` [1/s²], ``D`` [1/s]): the closed loop is
``ë + D ė + K e = 0`` in every configuration, ``D`` designed for damping
ratio ``ζ`` (``D = 2 ζ √K`` for a diagonal ``K``).

This module also holds what the pad controllers of :mod:`wbc.baselines`
share: the world-aligned pad terms from the state, the operational-space
terms, and :class:`PadController` (pad lookup, target, null-space posture).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from wbc.controller import Controller
from wbc.damping import damping_from_ratio
from wbc.exceptions import ConfigurationError
from wbc.gains import check_vector, damping_choice, gain_matrix
from wbc.linalg import spd_inverse
from wbc.model import RobotModel
from wbc.state import State
from wbc.task import pose_error

__all__ = [
    "OperationalSpace",
    "OperationalSpaceTerms",
    "PadController",
    "PadTerms",
    "operational_space_terms",
    "pad_terms",
]


class PadTerms(NamedTuple):
    """World-aligned kinematics of one pad site, from the state (no Pinocchio call).

    Attributes:
        T_world_pad: Pose of the pad site.
        J: Jacobian of ``(ṗ, ω)`` in the world frame, actuated columns ``(6, na)``.
        velocity: ``ẋ = (ṗ, ω)`` ``(6,)`` [m/s, rad/s].
        drift: ``J̇ q̇ = (R (a_v + ω_l × v_l), R a_ω)`` ``(6,)`` [m/s², rad/s²].
    """

    T_world_pad: pin.SE3
    J: np.ndarray
    velocity: np.ndarray
    drift: np.ndarray


class OperationalSpaceTerms(NamedTuple):
    """Operational-space terms of one task Jacobian.

    Attributes:
        Lambda: ``Λ = (J M⁻¹ Jᵀ)⁻¹`` ``(6, 6)`` [kg, kg·m²].
        J_bar: Dynamically consistent inverse ``J̄ = M⁻¹ Jᵀ Λ`` ``(na, 6)``.
        N: Null-space projector ``N = I − J̄ J`` ``(na, na)``; torques
            ``Nᵀ τ₀`` produce no task acceleration.
    """

    Lambda: np.ndarray
    J_bar: np.ndarray
    N: np.ndarray


def pad_terms(state: State, k: int, actuated: np.ndarray) -> PadTerms:
    """World-aligned Jacobian, twist and drift of pad ``k`` (as :class:`wbc.tasks.PadPose`).

    Args:
        state: The tick's state.
        k: Pad index in ``state.robot.pads``.
        actuated: Velocity indices of the columns to keep ``(na,)``.
    """
    kin = state.pad_kinematics(k)
    return PadTerms(kin.T_world_pad, kin.J[:, actuated], kin.velocity, kin.drift)


def operational_space_terms(J: np.ndarray, M_inv: np.ndarray) -> OperationalSpaceTerms:
    """``Λ``, ``J̄`` and ``N`` of a full-row-rank ``J`` ``(m, n)`` with ``M⁻¹`` ``(n, n)``.

    Raises:
        numpy.linalg.LinAlgError: If ``J M⁻¹ Jᵀ`` is singular (``J`` loses rank).
    """
    MJt = M_inv @ J.T
    G = J @ MJt
    Lambda = spd_inverse(0.5 * (G + G.T))
    Lambda = 0.5 * (Lambda + Lambda.T)
    J_bar = MJt @ Lambda
    N = np.eye(J.shape[1]) - J_bar @ J
    return OperationalSpaceTerms(Lambda, J_bar, N)


def _actuated_block(state: State, actuated: np.ndarray, full: bool) -> np.ndarray:
    """``M⁻¹`` restricted to the actuated joints (the robot's block: M is block diagonal)."""
    M_inv = state.M_inv
    return M_inv if full else M_inv[np.ix_(actuated, actuated)]


class PadController(Controller):
    r"""Base of the pad controllers: pad lookup, pose target and null-space posture.

    The null-space posture torque is the joint PD

    .. math::

        \tau_0 = K_n (q_n - q) - D_n \dot q + \tau_{0,c}

    (``τ_{0,c}`` a constant torque, :attr:`null_space_torque`), applied through
    the dynamically consistent projector, ``Nᵀ τ₀``: it moves the arm in its
    self-motion and never accelerates the pad. At rest it cannot balance a
    pad force either: ``Jᵀ F + Nᵀ τ₀ = 0`` implies ``F = 0`` and ``Nᵀ τ₀ = 0``
    (multiply by ``J̄ᵀ``), so the pad stiffness is rendered exactly.

    Args:
        robot: The setup.
        pad: Pad name (:attr:`wbc.model.Pad.name`).

    Keyword Args:
        target: Desired pad pose (default: the pose at :meth:`reset`).
        posture: ``q_n`` ``(na,)`` [rad] (default: the configuration at :meth:`reset`).
        posture_stiffness: ``K_n`` [N·m/rad], scalar, ``(na,)`` or ``(na, na)``, PSD.
        posture_damping: ``D_n`` [N·m·s/rad], scalar, ``(na,)`` or ``(na, na)``, PSD.
        null_space_torque: ``τ_{0,c}`` ``(na,)`` [N·m] (default 0).
        fallback_damping: See :class:`~wbc.controller.Controller`.
        clip_tolerance: See :class:`~wbc.controller.Controller`.

    Raises:
        ConfigurationError: If the pad is unknown or a gain or target is invalid.
    """

    def __init__(
        self,
        robot: RobotModel,
        pad: str,
        *,
        target: pin.SE3 | None = None,
        posture: ArrayLike | None = None,
        posture_stiffness: ArrayLike = 10.0,
        posture_damping: ArrayLike = 2.0,
        null_space_torque: ArrayLike | None = None,
        fallback_damping: float = 5.0,
        clip_tolerance: float = 1e-3,
    ) -> None:
        super().__init__(robot, fallback_damping=fallback_damping, clip_tolerance=clip_tolerance)
        if not isinstance(pad, str):
            raise ConfigurationError(f"pad must be a pad name, got {pad!r}")
        self.pad = robot.pad(pad)  # raises ConfigurationError naming the pad
        self._k = robot.pads.index(self.pad)
        na = robot.na
        self._act = robot.actuated_v
        self._full = bool(np.array_equal(self._act, np.arange(robot.nv)))
        self._q_idx = robot.actuated_q
        self.posture_stiffness = gain_matrix(
            posture_stiffness, na, "posture_stiffness", definite=False
        )
        self.posture_damping = gain_matrix(posture_damping, na, "posture_damping", definite=False)
        self.null_space_torque = (
            np.zeros(na)
            if null_space_torque is None
            else check_vector(null_space_torque, na, "null_space_torque")
        )
        self.posture = None if posture is None else check_vector(posture, na, "posture")
        self.target: pin.SE3 | None = None
        self.target_velocity = np.zeros(6)
        self.target_acceleration = np.zeros(6)
        if target is not None:
            self.set_target(target)
        self._ready = False

    # ------------------------------------------------------------ reference

    def set_target(
        self,
        T_world_target: pin.SE3,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        """Set the desired pad pose, twist ``ẋ_d`` and its derivative ``ẍ_d`` (world frame).

        Args:
            T_world_target: Desired pose of the pad site.
            velocity: ``(ṗ_d, ω_d)`` ``(6,)`` [m/s, rad/s] (default 0).
            acceleration: ``(p̈_d, ω̇_d)`` ``(6,)`` [m/s², rad/s²] (default 0;
                unused by laws without inertia shaping).
        """
        if not isinstance(T_world_target, pin.SE3):
            raise ConfigurationError(
                f"target must be a pinocchio.SE3, got {type(T_world_target).__name__}"
            )
        if not (
            np.all(np.isfinite(T_world_target.translation))
            and np.all(np.isfinite(T_world_target.rotation))
        ):
            raise ConfigurationError(f"target pose must be finite, got {T_world_target}")
        v_d = np.zeros(6) if velocity is None else check_vector(velocity, 6, "target velocity")
        a_d = (
            np.zeros(6)
            if acceleration is None
            else check_vector(acceleration, 6, "target acceleration")
        )
        self.target = T_world_target.copy()
        self.target_velocity, self.target_acceleration = v_d, a_d

    def reset(self, state: State) -> None:
        """Latch the unset target and posture at the current state; design the gains."""
        if self.target is None:
            self.set_target(state.T_world_pad[self._k])
        if self.posture is None:
            self.posture = state.q[self._q_idx].copy()
        self._design(state)
        self._ready = True

    def _design(self, state: State) -> None:  # noqa: B027 - optional hook
        """Gain design at the start configuration (called by :meth:`reset`)."""

    # -------------------------------------------------------------- terms

    def pad_terms(self, state: State) -> PadTerms:
        """World-aligned kinematics of the pad."""
        return pad_terms(state, self._k, self._act)

    def M_inv(self, state: State) -> np.ndarray:
        """``M⁻¹`` of the actuated joints ``(na, na)`` (from the state's cache)."""
        return _actuated_block(state, self._act, self._full)

    def operational_space_terms(
        self, state: State, J: np.ndarray | None = None
    ) -> OperationalSpaceTerms:
        """``Λ``, ``J̄``, ``N`` of the pad at this state."""
        if J is None:
            J = self.pad_terms(state).J
        return operational_space_terms(J, self.M_inv(state))

    def error(self, T_world_pad: pin.SE3) -> np.ndarray:
        """``e = (p_d − p, log(R_d Rᵀ))`` ``(6,)`` [m, rad], world frame."""
        assert self.target is not None
        return -pose_error(T_world_pad, self.target)

    def posture_torque(self, state: State) -> np.ndarray:
        """``τ₀ = K_n (q_n − q) − D_n q̇ + τ_{0,c}`` ``(na,)`` [N·m] (before projection)."""
        assert self.posture is not None
        return (
            self.posture_stiffness @ (self.posture - state.q[self._q_idx])
            - self.posture_damping @ state.v[self._act]
            + self.null_space_torque
        )

    @property
    def has_posture(self) -> bool:
        """Whether the null-space torque can be non-zero."""
        return bool(
            np.any(self.posture_stiffness)
            or np.any(self.posture_damping)
            or np.any(self.null_space_torque)
        )

    def _ensure_ready(self, state: State) -> None:
        if not self._ready:
            self.reset(state)


class OperationalSpace(PadController):
    r"""Khatib's operational space controller of one pad (seeds 000, 002).

    .. math::

        \tau = J^T \Lambda (\ddot x_d + K e + D \dot e - \dot J \dot q) + h + N^T \tau_0

    (see the module docstring for the derivation and ``N``). Closed loop:
    ``ë + D ė + K e = 0`` in every configuration away from singularities.

    Args:
        robot: The setup.
        pad: Pad name.

    Keyword Args:
        stiffness: ``K`` [1/s²] (unit-inertia: acceleration per unit error),
            scalar, ``(6,)`` or ``(6, 6)``, symmetric positive semi-definite,
            ordered ``(x, y, z, rx, ry, rz)``.
        damping_ratio: ``ζ ≥ 0`` [-]; ``D`` by double diagonalisation of ``K``
            and the unit inertia (``D = 2 ζ √K`` for diagonal ``K``). Default 1.
        damping: ``D`` [1/s], PSD, instead of ``damping_ratio``.
        target: Desired pad pose (default: the pose at :meth:`reset`).
        posture, posture_stiffness, posture_damping, null_space_torque,
        fallback_damping, clip_tolerance: See :class:`PadController`.

    Raises:
        ConfigurationError: If the pad is unknown or a gain or target is invalid.
    """

    name = "operational_space"

    def __init__(
        self,
        robot: RobotModel,
        pad: str,
        *,
        stiffness: ArrayLike,
        damping_ratio: float | None = None,
        damping: ArrayLike | None = None,
        target: pin.SE3 | None = None,
        posture: ArrayLike | None = None,
        posture_stiffness: ArrayLike = 10.0,
        posture_damping: ArrayLike = 2.0,
        null_space_torque: ArrayLike | None = None,
        fallback_damping: float = 5.0,
        clip_tolerance: float = 1e-3,
    ) -> None:
        super().__init__(
            robot,
            pad,
            target=target,
            posture=posture,
            posture_stiffness=posture_stiffness,
            posture_damping=posture_damping,
            null_space_torque=null_space_torque,
            fallback_damping=fallback_damping,
            clip_tolerance=clip_tolerance,
        )
        self.stiffness = gain_matrix(stiffness, 6, "stiffness", definite=False)
        fixed, self.damping_ratio = damping_choice(damping, damping_ratio, 6)
        if fixed is None:
            assert self.damping_ratio is not None
            fixed = damping_from_ratio(self.stiffness, np.eye(6), self.damping_ratio)
        self.damping = fixed

    def desired_acceleration(self, pad: PadTerms) -> np.ndarray:
        """``a_des = ẍ_d + K e + D (ẋ_d − ẋ)`` ``(6,)`` [m/s², rad/s²]."""
        return (
            self.target_acceleration
            + self.stiffness @ self.error(pad.T_world_pad)
            + self.damping @ (self.target_velocity - pad.velocity)
        )

    def compute(self, state: State) -> np.ndarray:
        self._ensure_ready(state)
        pad = self.pad_terms(state)
        osc = self.operational_space_terms(state, pad.J)
        a_des = self.desired_acceleration(pad)
        tau = pad.J.T @ (osc.Lambda @ (a_des - pad.drift)) + state.h[self._act]
        if self.has_posture:
            tau += osc.N.T @ self.posture_torque(state)
        return tau
