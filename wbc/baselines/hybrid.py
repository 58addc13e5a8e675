r"""Hybrid force/position control of one pad (Raibert & Craig 1981; seeds 001, 002).

A selection splits the pad's six task directions into one force-controlled
axis, the pressing direction ``n`` (world frame), and five motion-controlled
ones (the two tangential translations and the three rotations). Following
Lynch & Park (eq. 11.61, seed 002) the split is done with the projection that
is consistent with the pad's operational-space inertia ``Λ``: with the
constraint row ``A = [nᵀ 0]`` (the surface forbids motion along ``n``),

.. math::

    P = I - A^T (A \Lambda^{-1} A^T)^{-1} A \Lambda^{-1}, \qquad
    \tau = J^T \big( P \Lambda (a - \dot J \dot q) + (I - P) F_f \big) + h + N^T \tau_0 .

``P Λ a`` produces no acceleration along ``n`` (``A Λ⁻¹ P = 0``), and for a
force along ``n``, ``(I − P) F_f = F_f``. The motion servo is

.. math::

    a = S (\ddot x_d + K_p e + D_p \dot e), \qquad
    e = \begin{pmatrix} p_d - p \\ \log(R_d R^T) \end{pmatrix},

with the motion selection ``S = diag(I − n nᵀ, I)``. Selecting ``a`` matters: ``P``
removes only a force along ``n``, so a servo acceleration along ``n`` would leak
into the other directions through the off-diagonal terms of ``Λ`` (the pad's
acceleration in contact is ``Λ⁻¹ P Λ a``, which equals ``a`` only if
``A a = 0``). The force servo along ``n``
is the explicit PI law with velocity damping and anti-windup of
:class:`wbc.baselines.ExplicitForce`:

.. math::

    F_f = n \big( F_d + K_{fp} (F_d - F) + K_{fi} I \big) - K_v\, n n^T \dot p ,

``F = nᵀ(−f_ext)`` the measured pressing force. Each loop inherits its own
analysis: the tangential pose error obeys ``ë + D_p ė + K_p e = 0``; along ``n``
(surface stiffness ``k_e``, apparent mass ``Λ_n``) the force loop is stable iff
``K_fi < K_v (1 + K_fp) / Λ_n`` (see :mod:`wbc.baselines.force`), with zero
steady force error. Friction between pad and surface acts on the motion
directions as a disturbance; the tangential error it causes is
``f_friction / (Λ_t K_p)`` at constant speed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from wbc.damping import damping_from_ratio
from wbc.gains import check_damping_ratio, check_gain, gain_matrix
from wbc.model import RobotModel
from wbc.state import State

from .force import ForceIntegrator, Sensor, _unit, check_sensed
from .operational_space import PadController


class HybridForcePosition(PadController):
    """Force control along ``n``, motion control in the other five directions (module doc).

    Args:
        robot: The setup.
        pad: Pad name.
        sensor: Wrench sensor (environment on pad, world-aligned).

    Keyword Args:
        normal: Pressing direction ``n`` ``(3,)`` (world), normalised; default
            ``(0, 0, −1)`` (pressing down).
        force: ``F_d`` [N], the pressing force along ``n``.
        stiffness: Motion gain ``K_p`` [1/s²] (unit inertia), scalar or ``(6,)``.
        damping_ratio: ``ζ`` of the motion loop [-].
        force_gain: ``K_fp`` [-].
        integral_gain: ``K_fi`` [1/s].
        damping: ``K_v`` [N·s/m] along ``n``.
        anti_windup, integral_limit, contact_threshold: See
            :class:`~wbc.baselines.force.ForceIntegrator`.
        dt: Control period [s].
        target: Pad pose reference (default: the pad pose at :meth:`reset`);
            its component along ``n`` is ignored.
        posture, posture_stiffness, posture_damping, fallback_damping: See
            :class:`~wbc.baselines.PadController`.

    Attributes:
        measured: Measured pressing force ``F`` of the last step [N].
        selection: ``S = diag(1 − n n^T, I_3)`` in world axes, the motion
            selection (the force selection is ``I − S``).
    """

    name = "hybrid_force_position"

    def __init__(
        self,
        robot: RobotModel,
        pad: str,
        sensor: Sensor,
        *,
        normal: ArrayLike | None = None,
        force: float = 10.0,
        stiffness: ArrayLike = 2500.0,
        damping_ratio: float = 1.0,
        force_gain: float = 0.0,
        integral_gain: float = 10.0,
        damping: float = 200.0,
        anti_windup: bool = True,
        integral_limit: float = 20.0,
        contact_threshold: float = 0.5,
        dt: float = 1e-3,
        target: pin.SE3 | None = None,
        posture: np.ndarray | None = None,
        posture_stiffness: float | np.ndarray = 10.0,
        posture_damping: float | np.ndarray = 2.0,
        fallback_damping: float = 5.0,
    ) -> None:
        super().__init__(
            robot,
            pad,
            target=target,
            posture=posture,
            posture_stiffness=posture_stiffness,
            posture_damping=posture_damping,
            fallback_damping=fallback_damping,
        )
        self.sensor, self.dt = check_sensed(sensor, dt)
        for name, value in (("force", force), ("force_gain", force_gain), ("damping", damping)):
            check_gain(name, value)
        check_damping_ratio(damping_ratio)
        self.normal = _unit(np.array([0.0, 0.0, -1.0]) if normal is None else normal, "normal")
        self.force = float(force)
        self.stiffness = gain_matrix(stiffness, 6, "stiffness", definite=False)
        self.motion_damping = damping_from_ratio(self.stiffness, np.eye(6), float(damping_ratio))
        self.force_gain = float(force_gain)
        self.damping = float(damping)
        self.integrator = ForceIntegrator(
            1,
            integral_gain,
            anti_windup=anti_windup,
            integral_limit=integral_limit,
            contact_threshold=contact_threshold,
        )
        self.measured = 0.0
        self.selection = np.eye(6)
        self.selection[:3, :3] -= np.outer(self.normal, self.normal)

    def set_force(self, force: float) -> None:
        """Change the pressing force ``F_d`` [N] (``≥ 0``)."""
        self.force = check_gain("force", force)

    def reset(self, state: State) -> None:
        super().reset(state)
        self.integrator.reset()

    def compute(self, state: State) -> np.ndarray:
        self._ensure_ready(state)
        pad = self.pad_terms(state)
        osc = self.operational_space_terms(state, pad.J)
        n = self.normal
        # motion servo in the motion directions only (S a): a component along n
        # would leak into the others through the off-diagonal terms of Λ
        a = self.selection @ (
            self.target_acceleration
            + self.stiffness @ self.error(pad.T_world_pad)
            + self.motion_damping @ (self.target_velocity - pad.velocity)
        )
        # force servo along n
        F = float(-np.asarray(self.sensor(), dtype=float)[:3] @ n)
        self.measured = F
        error = self.force - F
        integral = float(self.integrator.update(np.array([error]), F, self.dt)[0])
        magnitude = self.force + self.force_gain * error + integral
        F_f = np.zeros(6)
        F_f[:3] = n * magnitude - self.damping * n * float(n @ pad.velocity[:3])
        # Λ-consistent projection (Lynch & Park eq. 11.61) with A = [nᵀ 0]
        A = np.concatenate([n, np.zeros(3)])
        L_inv_A = np.linalg.solve(osc.Lambda, A)  # Λ⁻¹ Aᵀ
        P = np.eye(6) - np.outer(A, L_inv_A) / float(A @ L_inv_A)
        command = P @ (osc.Lambda @ (a - pad.drift)) + (np.eye(6) - P) @ F_f
        tau = pad.J.T @ command + state.h[self._act]
        if self.has_posture:
            tau += osc.N.T @ self.posture_torque(state)
        return tau
