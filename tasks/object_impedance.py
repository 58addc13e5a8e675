r"""Impedance of the grasped object's pose (seed 000, "controller without inertia shaping").

The task asks for the object acceleration

.. math::

    \dot\nu_{des} = \dot\nu_d - \Lambda_c^{-1} (K e + D \dot e),
    \qquad e = \begin{pmatrix} p - p_d \\ \log(R R_d^T) \end{pmatrix},
    \quad \dot e = \nu - \nu_d,

with ``ν`` the object twist (linear velocity of its origin and angular
velocity, world frame) and ``Λ_c`` the closed-chain apparent inertia of the
object (:attr:`wbc.state.State.object_inertia`). With an external wrench
``F_ext`` at the object, the closed loop is

.. math::

    \Lambda_c \ddot e + D \dot e + K e = F_{ext},

a passive mass-spring-damper that needs no force sensor, because the desired
inertia is the apparent one. ``D`` follows from a damping ratio by double
diagonalisation of ``K`` and ``Λ_c`` (seed 003).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc.exceptions import ConfigurationError
from wbc.gains import gain_matrix
from wbc.kernels import impedance_terms
from wbc.layout import Context
from wbc.task import AccelerationTask, check_pose_reference, pose_error


class ObjectImpedance(AccelerationTask):
    """Cartesian impedance of the object held by the hands.

    Args:
        translational_stiffness: ``K_t`` [N/m], scalar, ``(3,)`` or ``(3, 3)`` SPD.
        rotational_stiffness: ``K_r`` [N·m/rad], scalar, ``(3,)`` or ``(3, 3)`` SPD.

    Keyword Args:
        damping_ratio: Modal damping ratio ``ζ ≥ 0`` [-].
        weight: Task weight.
        stiffness_rate: Largest rate at which :meth:`set_stiffness` moves the
            stiffness toward a new value [N/m/s and N·m/rad/s, applied per
            entry]; ``inf`` jumps at once.
    """

    name = "object_impedance"

    def __init__(
        self,
        translational_stiffness: float | np.ndarray = 1000.0,
        rotational_stiffness: float | np.ndarray = 30.0,
        *,
        damping_ratio: float = 1.0,
        weight: float = 1.0,
        stiffness_rate: float = np.inf,
    ) -> None:
        super().__init__(weight=weight)
        if not np.isfinite(damping_ratio) or damping_ratio < 0:
            raise ConfigurationError(
                f"damping_ratio must be finite and >= 0, got {damping_ratio!r}"
            )
        if not stiffness_rate > 0:
            raise ConfigurationError(f"stiffness_rate must be > 0, got {stiffness_rate!r}")
        self.damping_ratio = float(damping_ratio)
        self.stiffness_rate = float(stiffness_rate)
        self.K = np.zeros((6, 6))
        self.K[:3, :3] = gain_matrix(
            translational_stiffness, 3, "translational_stiffness", definite=True
        )
        self.K[3:, 3:] = gain_matrix(rotational_stiffness, 3, "rotational_stiffness", definite=True)
        self.K_target = self.K.copy()
        self._stiffness_reached = True  # K == K_target (skips the check every tick)
        self.target: pin.SE3 | None = None  # reference in force (after tank gating)
        self.requested_target: pin.SE3 | None = None  # reference asked for by set_target
        self.target_velocity = np.zeros(6)
        self.target_acceleration = np.zeros(6)
        self.reference_rate = 1.0  # share of the requested reference motion granted by the tank
        self.energy_gate = None  # set by wbc.constraints.EnergyTank
        self.D = np.zeros((6, 6))
        self._error_cache: tuple = (None, -1, None, None)  # (state, tick, target, error)

    # ------------------------------------------------------------ reference

    def set_target(
        self,
        T_world_target: pin.SE3,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        """Set the desired pose, twist ``(6,)`` and twist derivative ``(6,)`` (world frame)."""
        self.requested_target, self.target_velocity, self.target_acceleration = (
            check_pose_reference(T_world_target, velocity, acceleration)
        )
        if self.target is None or self.energy_gate is None:
            self.target = self.requested_target.copy()

    def set_stiffness(
        self,
        translational: float | np.ndarray | None = None,
        rotational: float | np.ndarray | None = None,
    ) -> None:
        """Request a new stiffness; it is reached at :attr:`stiffness_rate`, gated by the tank."""
        if translational is not None:
            self.K_target[:3, :3] = gain_matrix(
                translational, 3, "translational_stiffness", definite=True
            )
        if rotational is not None:
            self.K_target[3:, 3:] = gain_matrix(
                rotational, 3, "rotational_stiffness", definite=True
            )
        self._stiffness_reached = False

    def reset(self, ctx: Context) -> None:
        if self.target is None:
            T = ctx.state.T_world_object
            if T is None:
                raise ConfigurationError("ObjectImpedance needs a model with an object")
            self.set_target(T)

    # ------------------------------------------------------------ energy

    def error(self, ctx: Context) -> np.ndarray:
        """Pose error ``e`` ``(6,)`` [m, rad]."""
        if self.target is None:
            self.reset(ctx)
        state = ctx.state
        assert self.target is not None and state.T_world_object is not None
        cached_state, tick, target, e = self._error_cache
        if cached_state is state and tick == state.tick and target is self.target:
            return e
        e = pose_error(state.T_world_object, self.target)
        self._error_cache = (state, state.tick, self.target, e)
        return e

    def error_rate(self, ctx: Context) -> np.ndarray:
        """``ė = ν − ν_d`` ``(6,)`` (``ν_d`` scaled by :attr:`reference_rate`)."""
        return ctx.state.v_object - self.reference_rate * self.target_velocity

    def potential_energy(self, ctx: Context) -> float:
        """Energy of the virtual spring ``½ eᵀ K e`` [J]."""
        e = self.error(ctx)
        return 0.5 * float(e @ self.K @ e)

    def _advance_target(self, ctx: Context) -> None:
        """Move the reference to the requested one, as far as the tank pays for it.

        The granted share also scales the reference velocity and acceleration
        (:attr:`reference_rate`), so a reference held back by an empty tank
        does not keep dragging the object through the feedforward terms.
        """
        self.reference_rate = 1.0
        if self.energy_gate is None or self.requested_target is None or self.target is None:
            return
        if self.requested_target.isApprox(self.target, 1e-12):
            return
        state = ctx.state
        assert state.T_world_object is not None
        e_old = self.error(ctx)
        e_new = pose_error(state.T_world_object, self.requested_target)
        dV = 0.5 * float(e_new @ self.K @ e_new - e_old @ self.K @ e_old)
        fraction = self.energy_gate(dV)
        if fraction == 1.0:  # the whole step is paid for
            self.target = self.requested_target.copy()
            self._error_cache = (state, state.tick, self.target, e_new)
        else:
            step = pin.log6(self.target.actInv(self.requested_target))
            self.target = self.target * pin.exp6(fraction * step)
        self.reference_rate = fraction

    def _advance_stiffness(self, ctx: Context) -> None:
        if self._stiffness_reached:
            return
        if np.array_equal(self.K, self.K_target):
            self._stiffness_reached = True
            return
        step = self.stiffness_rate * ctx.dt
        K_new = self.K + np.clip(self.K_target - self.K, -step, step)
        if self.energy_gate is not None:
            e = self.error(ctx)
            dV = 0.5 * float(e @ (K_new - self.K) @ e)
            fraction = self.energy_gate(dV)
            K_new = self.K + fraction * (K_new - self.K)
        self.K = 0.5 * (K_new + K_new.T)

    # ------------------------------------------------------------ task

    def jacobian(self, ctx: Context) -> np.ndarray:
        return ctx.state.J_object

    def drift(self, ctx: Context) -> np.ndarray:
        return ctx.state.a_object_drift

    def desired_acceleration(self, ctx: Context) -> np.ndarray:
        self._advance_target(ctx)
        self._advance_stiffness(ctx)
        # D of the damping ratio and Λ_c⁻¹ (K e + D ė), in one compiled call
        self.D, acceleration = impedance_terms(
            self.K,
            ctx.state.object_inertia,
            self.damping_ratio,
            self.error(ctx),
            self.error_rate(ctx),
        )
        return self.reference_rate * self.target_acceleration - acceleration
