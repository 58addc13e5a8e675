r"""Hogan's impedance control without inertia shaping (Hogan 1985; seed 000).

Joint space, the PD law of :class:`~wbc.baselines.joint_pd.JointPD`:

.. math::

    \tau = K_d (q_d - q) + D_d (\dot q_d - \dot q) + g(q)

Task space, at one pad, with the world-aligned pad Jacobian ``J``
(:mod:`wbc.tasks.frame_pose` conventions):

.. math::

    \tau = J^T \big(K e + D (\dot x_d - \dot x)\big) + g(q) + N^T \tau_0, \qquad
    e = \begin{pmatrix} p_d - p \\ \log(R_d R^T) \end{pmatrix}.

Both are passive, need only positions and velocities (no force sensor) and do
not invert the Jacobian. At rest under an external wrench ``F_ext`` at the
pad the robot settles where ``K e = F_ext`` (``F_ext`` acting on the robot
pulls the pad by ``−e = K⁻¹ F_ext``): the commanded stiffness is rendered
exactly, whatever the arm's inertia. Near the target the closed loop is
``Λ(q) ë + (D + μ) ė + K e = F_ext`` with the pad's operational-space inertia
``Λ = (J M⁻¹ Jᵀ)⁻¹``; ``D`` is designed from a damping ratio by double
diagonalisation of ``K`` and ``Λ`` at the start configuration (seed 003).

``N^T τ_0`` is the null-space posture term of
:class:`~wbc.baselines.operational_space.PadController` (a joint PD through
the dynamically consistent projector): it damps and holds the self-motion of a
redundant arm without disturbing the pad. It needs ``Λ`` at every tick; with
``posture_stiffness=0`` and ``posture_damping=0`` it is skipped and the law
inverts nothing.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from wbc.damping import damping_from_ratio
from wbc.gains import damping_choice, gain_matrix
from wbc.model import RobotModel
from wbc.state import State

from .joint_pd import JointPD
from .operational_space import PadController

__all__ = ["CartesianImpedance", "JointImpedance"]


class JointImpedance(JointPD):
    r"""Hogan's joint-space impedance (seed 000): the law of :class:`JointPD`.

    .. math::

        \tau = K_d (q_d - q) + D_d (\dot q_d - \dot q) + g(q)

    Same arguments as :class:`JointPD` (``stiffness`` is ``K_d``, ``damping``
    ``D_d``); a separate name for logs and comparisons.
    """

    name = "joint_impedance"


class CartesianImpedance(PadController):
    r"""Hogan's Cartesian impedance of one pad, without inertia shaping (seed 000).

    .. math::

        \tau = J^T \big(K e + D (\dot x_d - \dot x)\big) + g(q) + N^T \tau_0

    Args:
        robot: The setup.
        pad: Pad name.

    Keyword Args:
        stiffness: ``K`` [N/m, N·m/rad], scalar, ``(6,)`` or ``(6, 6)``,
            symmetric positive semi-definite, ordered ``(x, y, z, rx, ry, rz)``
            in the world frame.
        damping_ratio: Modal damping ratio ``ζ ≥ 0`` [-]: ``D`` by double
            diagonalisation of ``K`` and ``Λ`` at the configuration of
            :meth:`reset` (default 1). Directions without stiffness get no
            damping that way; give ``damping`` for them.
        damping: ``D`` [N·s/m, N·m·s/rad], ``(6,)`` or ``(6, 6)``, PSD,
            instead of ``damping_ratio``.
        target: Desired pad pose (default: the pose at :meth:`reset`).
        posture, posture_stiffness, posture_damping, null_space_torque,
        fallback_damping, clip_tolerance: See
            :class:`~wbc.baselines.operational_space.PadController`.

    Raises:
        ConfigurationError: If the pad is unknown or a gain or target is invalid.
    """

    name = "cartesian_impedance"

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
        self.damping = np.zeros((6, 6)) if fixed is None else fixed
        self.start_inertia: np.ndarray | None = None  # Λ used by the damping design

    def _design(self, state: State) -> None:
        """``D`` from ``ζ`` with the pad's ``Λ`` at the start configuration."""
        if self.damping_ratio is None:
            return
        self.start_inertia = self.operational_space_terms(state).Lambda
        self.damping = damping_from_ratio(self.stiffness, self.start_inertia, self.damping_ratio)

    def wrench(self, state: State) -> np.ndarray:
        """The commanded pad wrench ``K e + D (ẋ_d − ẋ)`` ``(6,)`` [N, N·m], world frame."""
        pad = self.pad_terms(state)
        return self._wrench(pad.T_world_pad, pad.velocity)

    def _wrench(self, T_world_pad: pin.SE3, velocity: np.ndarray) -> np.ndarray:
        return self.stiffness @ self.error(T_world_pad) + self.damping @ (
            self.target_velocity - velocity
        )

    def compute(self, state: State) -> np.ndarray:
        self._ensure_ready(state)
        pad = self.pad_terms(state)
        tau = pad.J.T @ self._wrench(pad.T_world_pad, pad.velocity) + state.g[self._act]
        if self.has_posture:
            N = self.operational_space_terms(state, pad.J).N
            tau += N.T @ self.posture_torque(state)
        return tau
