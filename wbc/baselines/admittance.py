r"""Admittance control of one pad (seeds 001 §II.3, 002, 003): force in, motion out.

A virtual mass–spring–damper driven by the measured force ``f_ext`` (what the
environment applies to the pad, :data:`wbc.baselines.force.Sensor`) produces
the reference ``x_r`` of an inner position loop (seed 001, §II.3):

.. math::

    M_a (\ddot x_r - \ddot x_0) + D_a (\dot x_r - \dot x_0) + K_a (x_r - x_0)
      = f_{ext} + F_d ,

with ``x_0`` the rest trajectory (the target), ``F_d`` an optional force the
pad should apply to the environment (with ``K_a = 0`` the pad then presses
until ``f_ext = −F_d``) and diagonal ``M_a, D_a, K_a`` per world axis (the
pad's translation; its orientation is held at the target's). The filter is
discretised exactly for a force held over each control period (zero-order
hold, ``Φ = exp(A Δt)`` of ``e = x_r − x_0``), so its response is the
continuous one at the sampling instants; ``M_a = 0`` gives the first-order
filter ``D_a ė + K_a e = f`` (whose velocity jumps with the force, so no
reference acceleration is fed forward on that axis).

Inner loop: operational-space position control of the pad (Khatib, seed 002)
with the measured force compensated (seed 001: ``τ = M a + C + V − Jᵀ f_ext``),

.. math::

    \tau = J^T \big(\Lambda (a - \dot J \dot q) - w_{ext}\big) + h + N^T \tau_0 ,\qquad
    a = \begin{pmatrix} \ddot x_r + K_p (x_r - x) + D_p (\dot x_r - \dot x) \\
        K_p\, e_R - D_p\, \omega \end{pmatrix},

so with an exact model the pad tracks ``x_r`` whatever the external force.

Predictions (free space, constant applied force ``f``, ideal inner loop):
steady offset ``x − x_0 = f / K_a``; for ``M_a = 0`` a first-order response
with time constant ``D_a / K_a``; otherwise a second-order response with
``ω_n = √(K_a / M_a)``, ``ζ = D_a / (2 √(K_a M_a))`` (overshoot
``exp(−ζπ/√(1−ζ²))`` at ``t_p = π / (ω_n √(1−ζ²))``).

Against a stiff surface (``f_ext = −k_e d``) the loop closes around the
environment stiffness: the filter asks for the natural frequency
``√(k_e / M_a)``. When that approaches the inner loop's bandwidth (or the
sampling rate) the measured force lags the reference and the contact
oscillates with growing amplitude until it is lost: the well-known
instability of admittance control on stiff environments at low virtual mass
(seed 002, "prone to instability at low admittance ... small M"); a large
``M_a`` keeps the requested frequency low and the contact stable.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from wbc.damping import damping_from_ratio
from wbc.exceptions import ConfigurationError
from wbc.gains import check_vector, gain_matrix
from wbc.model import RobotModel
from wbc.state import State

from .force import Sensor, check_sensed
from .operational_space import PadController


def _diagonal(value: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    arr = np.full(3, float(arr)) if arr.ndim == 0 else arr
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigurationError(
            f"{name} must be a finite scalar or (3,) vector >= 0, got {np.asarray(value).tolist()}"
        )
    return arr.copy()


class Admittance(PadController):
    """Admittance filter on the pad position plus an inner position loop (module doc).

    Args:
        robot: The setup.
        pad: Pad name.
        sensor: Wrench sensor (environment on pad, world-aligned).

    Keyword Args:
        mass: ``M_a`` [kg], scalar or ``(3,)`` per world axis, ``≥ 0``.
        damping: ``D_a`` [N·s/m], scalar or ``(3,)``, ``≥ 0``.
        stiffness: ``K_a`` [N/m], scalar or ``(3,)``, ``≥ 0``. Every axis needs
            ``M_a > 0`` or ``D_a > 0``.
        force: ``F_d`` ``(3,)`` [N], force the pad should apply to the
            environment (default 0).
        inner_stiffness: ``K_p`` of the inner loop [1/s²].
        inner_damping_ratio: ``ζ_p`` of the inner loop [-].
        force_feedforward: Compensate the measured force in the inner loop.
        dt: Control period [s].
        target: Rest pose ``x_0`` (default: the pad pose at :meth:`reset`).
        posture, posture_stiffness, posture_damping, fallback_damping: See
            :class:`~wbc.baselines.PadController`.

    Attributes:
        reference_position: ``x_r`` ``(3,)`` [m].
        reference_velocity: ``ẋ_r`` ``(3,)`` [m/s].
        reference_acceleration: ``ẍ_r`` ``(3,)`` [m/s²].
        measured: ``f_ext`` of the last step ``(3,)`` [N].
    """

    name = "admittance"

    def __init__(
        self,
        robot: RobotModel,
        pad: str,
        sensor: Sensor,
        *,
        mass: ArrayLike = 1.0,
        damping: ArrayLike = 50.0,
        stiffness: ArrayLike = 500.0,
        force: ArrayLike | None = None,
        inner_stiffness: float = 2500.0,
        inner_damping_ratio: float = 1.0,
        force_feedforward: bool = True,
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
        self.mass = _diagonal(mass, "mass")
        self.virtual_damping = _diagonal(damping, "damping")
        self.virtual_stiffness = _diagonal(stiffness, "stiffness")
        if np.any((self.mass == 0) & (self.virtual_damping == 0)):
            raise ConfigurationError(
                "every axis needs mass > 0 or damping > 0, got "
                f"mass={self.mass.tolist()}, damping={self.virtual_damping.tolist()}, "
                f"stiffness={self.virtual_stiffness.tolist()}"
            )
        self.force = np.zeros(3) if force is None else check_vector(force, 3, "force")
        K = gain_matrix(inner_stiffness, 6, "inner_stiffness", definite=True)
        if not np.isfinite(inner_damping_ratio) or inner_damping_ratio < 0:
            raise ConfigurationError(
                f"inner_damping_ratio must be finite and >= 0, got {inner_damping_ratio!r}"
            )
        self.inner_stiffness = K
        self.inner_damping = damping_from_ratio(K, np.eye(6), float(inner_damping_ratio))
        self.force_feedforward = bool(force_feedforward)
        self.reference_position = np.zeros(3)
        self.reference_velocity = np.zeros(3)
        self.reference_acceleration = np.zeros(3)
        self.measured = np.zeros(3)
        self._discretise()

    def reset(self, state: State) -> None:
        super().reset(state)
        assert self.target is not None
        self.reference_position = self.target.translation.copy()
        self.reference_velocity = self.target_velocity[:3].copy()
        self.reference_acceleration = np.zeros(3)

    def set_admittance(
        self,
        *,
        mass: ArrayLike | None = None,
        damping: ArrayLike | None = None,
        stiffness: ArrayLike | None = None,
    ) -> None:
        """Change ``M_a``, ``D_a`` or ``K_a`` (the filter state carries over)."""
        M = self.mass if mass is None else _diagonal(mass, "mass")
        D = self.virtual_damping if damping is None else _diagonal(damping, "damping")
        K = self.virtual_stiffness if stiffness is None else _diagonal(stiffness, "stiffness")
        if np.any((M == 0) & (D == 0)):
            raise ConfigurationError(
                "every axis needs mass > 0 or damping > 0, got "
                f"mass={M.tolist()}, damping={D.tolist()}"
            )
        self.mass, self.virtual_damping, self.virtual_stiffness = M, D, K
        self._discretise()

    def _discretise(self) -> None:
        """Per-axis ZOH transition ``(e, ė)_{k+1} = Φ (e, ė)_k + Γ f_k`` of the filter."""
        dt = self.dt
        import scipy.linalg  # here, not at import: importing wbc need not pay for SciPy

        self._Phi = np.zeros((3, 2, 2))
        self._Gamma = np.zeros((3, 2))
        for i in range(3):
            M, D, K = self.mass[i], self.virtual_damping[i], self.virtual_stiffness[i]
            if M > 0:
                A = np.zeros((3, 3))
                A[0, 1] = 1.0
                A[1, :2] = (-K / M, -D / M)
                A[1, 2] = 1.0 / M
                E = scipy.linalg.expm(A * dt)
                self._Phi[i], self._Gamma[i] = E[:2, :2], E[:2, 2]
            else:  # first order, D ė + K e = f; ė is algebraic (stored for the output)
                a = np.exp(-K * dt / D)
                b = (1.0 - a) / K if K > 0 else dt / D
                self._Phi[i] = [[a, 0.0], [-K * a / D, 0.0]]
                self._Gamma[i] = [b, (1.0 - K * b) / D]

    def advance_filter(self, f_ext: np.ndarray) -> None:
        """One control period of the virtual mass–spring–damper under ``f_ext`` [N] (ZOH)."""
        assert self.target is not None
        f = f_ext + self.force
        x0, v0 = self.target.translation, self.target_velocity[:3]
        a0 = self.target_acceleration[:3]
        e = self.reference_position - x0
        e_dot = self.reference_velocity - v0
        state = np.einsum("ijk,ki->ji", self._Phi, np.vstack([e, e_dot])) + self._Gamma.T * f
        e_new, e_dot_new = state
        M, D, K = self.mass, self.virtual_damping, self.virtual_stiffness
        # a first-order axis (M_a = 0) has a velocity that jumps with the force:
        # no acceleration to feed forward
        e_ddot = np.where(M > 0, (f - D * e_dot_new - K * e_new) / np.where(M > 0, M, 1.0), 0.0)
        self.reference_position = x0 + e_new
        self.reference_velocity = v0 + e_dot_new
        self.reference_acceleration = a0 + e_ddot

    def compute(self, state: State) -> np.ndarray:
        self._ensure_ready(state)
        wrench = np.asarray(self.sensor(), dtype=float)
        self.measured = wrench[:3].copy()
        self.advance_filter(wrench[:3])
        pad = self.pad_terms(state)
        error = self.error(pad.T_world_pad)  # (p_d − p, log(R_d Rᵀ)); position part unused
        e = np.concatenate([self.reference_position - pad.T_world_pad.translation, error[3:]])
        e_dot = np.concatenate([self.reference_velocity, np.zeros(3)]) - pad.velocity
        a = self.inner_stiffness @ e + self.inner_damping @ e_dot
        a[:3] += self.reference_acceleration
        osc = self.operational_space_terms(state, pad.J)
        command = osc.Lambda @ (a - pad.drift)
        if self.force_feedforward:
            command -= wrench
        tau = pad.J.T @ command + state.h[self._act]
        if self.has_posture:
            tau += osc.N.T @ self.posture_torque(state)
        return tau


def second_order_response(
    mass: float, damping: float, stiffness: float
) -> tuple[float, float, float]:
    """``(ω_n [rad/s], ζ [-], overshoot [-])`` of ``M ẍ + D ẋ + K x = f`` (``M, K > 0``, ``ζ < 1``
    for a finite overshoot)."""
    if not (mass > 0 and stiffness > 0 and damping >= 0):
        raise ConfigurationError(
            f"need mass > 0, stiffness > 0, damping >= 0, got {mass!r}, {stiffness!r}, {damping!r}"
        )
    omega = float(np.sqrt(stiffness / mass))
    zeta = float(damping / (2.0 * np.sqrt(stiffness * mass)))
    overshoot = float(np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))) if zeta < 1 else 0.0
    return omega, zeta, overshoot
