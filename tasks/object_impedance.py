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
from wbc.gains import check_damping_ratio, check_rate, spatial_stiffness
from wbc.kernels import object_impedance, quadratic_form, spring_energy
from wbc.kernels import pose_error as pose_error_kernel
from wbc.layout import Context
from wbc.state import State
from wbc.tank import EnergyGate
from wbc.task import AccelerationTask, check_pose_reference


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
        self.damping_ratio = check_damping_ratio(damping_ratio)
        self.stiffness_rate = check_rate(stiffness_rate, "stiffness_rate")
        self.K = spatial_stiffness(translational_stiffness, rotational_stiffness)
        self.K_target = self.K.copy()
        self._target: np.ndarray | None = None  # homogeneous reference in force
        self._requested: np.ndarray | None = None  # homogeneous reference asked for
        self.target_velocity = np.zeros(6)
        self.target_acceleration = np.zeros(6)
        self.energy_gate: EnergyGate | None = None  # set by wbc.constraints.EnergyTank
        self.D = np.zeros((6, 6))  # of the last tick, written in place
        # eigenvectors of the last damping design, its next one's starting guess
        self._basis = np.eye(6)
        self._acceleration = np.empty(6)  # ν̇_des − J̇_o v of the last tick, written in place
        self._e = np.zeros(6)  # pose error to the target in force ...
        self._error_key: tuple | None = None  # ... for this (state, tick)
        #: the last tick's reference rate, stiffness flag (1: K reached K_target, which the
        #: next tick need not check; 0: not, or a new one was asked for), ½eᵀKe and eᵀKė,
        #: written by its kernel (``(4,)``)
        self._terms = np.array([1.0, 1.0, 0.0, 0.0])
        self._computed: tuple = (None, -1)  # (state, tick) the terms were computed at

    # ------------------------------------------------------------ reference

    @property
    def reference_rate(self) -> float:
        """Share of the requested reference motion the tank granted at the last tick."""
        return float(self._terms[0])

    @property
    def target(self) -> pin.SE3 | None:
        """Reference in force, after tank gating (a copy; ``None`` before the first)."""
        return None if self._target is None else pin.SE3(self._target)

    @property
    def requested_target(self) -> pin.SE3 | None:
        """Reference last asked for with :meth:`set_target` (a copy)."""
        return None if self._requested is None else pin.SE3(self._requested)

    def set_target(
        self,
        T_world_target: pin.SE3,
        velocity: np.ndarray | None = None,
        acceleration: np.ndarray | None = None,
    ) -> None:
        """Set the desired pose, twist ``(6,)`` and twist derivative ``(6,)`` (world frame).

        With an energy tank the reference in force moves toward it only as far
        as the tank pays, at the next tick (:attr:`reference_rate`).
        """
        T, twist, rate = check_pose_reference(T_world_target, velocity, acceleration)
        if self._requested is None:
            self._requested = T.homogeneous
        else:
            self._requested[:] = T.homogeneous
        self.target_velocity[:] = twist
        self.target_acceleration[:] = rate
        if self._target is None:
            self._target = self._requested.copy()
        elif self.energy_gate is None:
            self._target[:] = self._requested
        self._error_key = None

    def set_stiffness(
        self,
        translational: float | np.ndarray | None = None,
        rotational: float | np.ndarray | None = None,
    ) -> None:
        """Request a new stiffness; it is reached at :attr:`stiffness_rate`, gated by the tank."""
        spatial_stiffness(translational, rotational, out=self.K_target)
        self._terms[1] = 0.0  # not reached: the next tick compares and ramps

    def reset(self, ctx: Context) -> None:
        if self._target is None:
            T = ctx.state.T_world_object
            if T is None:
                raise ConfigurationError("ObjectImpedance needs a model with an object")
            self.set_target(T)

    # ------------------------------------------------------------ energy

    def error(self, ctx: Context) -> np.ndarray:
        """Pose error ``e`` ``(6,)`` [m, rad] to the reference in force."""
        if self._target is None:
            self.reset(ctx)
        state = ctx.state
        key = self._error_key
        if key is None or key[0] is not state or key[1] != state.tick:
            assert self._target is not None
            _check_object(state)
            pose_error_kernel(state.T_world_object_homogeneous, self._target, self._e)
            self._error_key = (state, state.tick)
        return self._e

    def error_rate(self, ctx: Context) -> np.ndarray:
        """``ė = ν − ν_d`` ``(6,)`` (``ν_d`` scaled by :attr:`reference_rate`)."""
        return ctx.state.v_object - self.reference_rate * self.target_velocity

    def potential_energy(self, ctx: Context) -> float:
        """Energy of the virtual spring ``½ eᵀ K e`` [J]."""
        state = ctx.state
        if self._computed == (state, state.tick):  # this tick's add_to wrote it
            return float(self._terms[2])
        if self._target is None:
            self.reset(ctx)
        assert self._target is not None
        _check_object(ctx.state)
        return spring_energy(ctx.state.T_world_object_homogeneous, self._target, self.K)

    def power(self, ctx: Context) -> float:
        """Power of the virtual spring ``eᵀ K ė`` [W] at the current velocity."""
        state = ctx.state
        if self._computed == (state, state.tick):
            return float(self._terms[3])
        return quadratic_form(self.K, self.error(ctx), self.error_rate(ctx))

    # ------------------------------------------------------------ task

    def jacobian(self, ctx: Context) -> np.ndarray:
        return ctx.state.J_object

    def drift(self, ctx: Context) -> np.ndarray:
        return ctx.state.a_object_drift

    def desired_acceleration(self, ctx: Context) -> np.ndarray:
        """``ν̇_des`` ``(6,)`` of this tick's :meth:`add_to` (run first if it has not)."""
        state = ctx.state
        if self._computed != (state, state.tick):
            nv = ctx.layout.nv
            self.add_to(ctx, np.zeros((nv, nv)), np.zeros(nv))
        return self._acceleration + self.drift(ctx)

    def add_to(self, ctx: Context, H: np.ndarray, g: np.ndarray) -> None:
        """Advance the reference and the stiffness, then add the cost to ``H``, ``g``.

        One kernel call (:func:`wbc.kernels.object_impedance`), on the
        closed-chain inertia of the tick (:attr:`wbc.state.State.object_inertia`):

        * the reference in force moves to the requested one as far as the
          tank pays for the spring energy it adds; the granted share also
          scales the reference velocity and acceleration
          (:attr:`reference_rate`), so a reference held back by an empty
          tank does not keep dragging the object through the feedforward;
        * the stiffness moves toward the requested one by at most
          :attr:`stiffness_rate` · dt per entry, gated the same way;
        * ``D`` of the damping ratio and ``Λ_c⁻¹ (K e + D ė)`` (seed 003).

        ``ν̇_des − J̇_o v`` goes into the task's own array (overwritten next
        tick); the reference rate, the stiffness flag, the spring energy and
        its power (read by :meth:`potential_energy` and :meth:`power` in the same tick).
        """
        if self._target is None:
            self.reset(ctx)
        state = ctx.state
        assert self._target is not None and self._requested is not None
        _check_object(state)
        gate = self.energy_gate
        if gate is None:
            books, gated = _NO_BOOKS, False
        elif isinstance(gate, EnergyGate):
            books, gated = gate.books, True
        else:
            raise ConfigurationError(
                f"energy_gate of {self.name!r} must be a wbc.tank.EnergyGate or None, "
                f"got {type(gate).__name__}"
            )
        object_impedance(
            state.T_world_object_homogeneous,
            state.v_object,
            state.J_object,
            state.object_inertia,
            self._target,
            self._requested,
            self.target_velocity,
            self.target_acceleration,
            self.K,
            self.K_target,
            self.stiffness_rate * ctx.dt,
            self.damping_ratio,
            self._row_weights(6),
            books,
            gated,
            H,
            g,
            self._e,
            self.D,
            self._basis,
            self._acceleration,
            self._terms,
        )
        self._error_key = self._computed = (state, state.tick)


def _check_object(state: State) -> None:
    if not state.robot.has_object:
        raise ConfigurationError("ObjectImpedance needs a model with an object")


_NO_BOOKS = np.zeros(4)  # the books passed when no tank gates the task
