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
from wbc.jit import kernel, warms
from wbc.layout import Context
from wbc.linalg import (
    add_least_squares,
    cholesky,
    copy_matrix,
    copy_vector,
    matmul,
    matvec,
    quadratic_form,
    symmetric_eigen_from,
)
from wbc.se3 import pose_error, pose_error_pullback, se3_interpolate, se3_is_approx
from wbc.se3 import pose_error as pose_error_kernel
from wbc.state import State
from wbc.tank import EnergyGate, gate_energy, new_books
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
        self._requested_view: np.ndarray | None = None  # ... read-only (requested_pose)
        self.target_velocity = np.zeros(6)
        self.target_acceleration = np.zeros(6)
        self.energy_gate: EnergyGate | None = None  # set by wbc.constraints.EnergyTank
        self.D = np.zeros((6, 6))  # of the last tick, written in place
        # eigenvectors of the last damping design, its next one's starting guess
        self._basis = np.eye(6)
        self._acceleration = np.empty(6)  # ν̇_des − J̇_o v of the last tick, written in place
        self._gradient = np.zeros(0)  # ∂V/∂q of the last energy_gradient, ``(nv,)``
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

    @property
    def requested_pose(self) -> np.ndarray | None:
        """:attr:`requested_target` as the task's own ``(4, 4)`` homogeneous array:
        a read-only view that each :meth:`set_target` overwrites (no copy, for
        per-cycle readers such as :class:`wbc.monitor.GraspMonitor`)."""
        return self._requested_view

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
        pose, twist, rate = check_pose_reference(T_world_target, velocity, acceleration)
        if self._requested is None:
            self._requested = pose
            self._requested_view = self._requested.view()
            self._requested_view.flags.writeable = False
        else:
            self._requested[:] = pose
        self.target_velocity[:] = twist
        self.target_acceleration[:] = rate
        if self._target is None:
            self._target = self._requested.copy()
        elif self.energy_gate is None:
            self._target[:] = self._requested
        self._error_key = None
        self._computed = (None, -1)  # a new request: this tick's law runs (again)

    def set_stiffness(
        self,
        translational: float | np.ndarray | None = None,
        rotational: float | np.ndarray | None = None,
    ) -> None:
        """Request a new stiffness; it is reached at :attr:`stiffness_rate`, gated by the tank."""
        spatial_stiffness(translational, rotational, out=self.K_target)
        self._terms[1] = 0.0  # not reached: the next tick compares and ramps
        self._computed = (None, -1)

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

    def energy_gradient(self, ctx: Context) -> np.ndarray:
        r"""``∂V/∂q = J_oᵀ (∂ė/∂ν)ᵀ K e`` ``(nv,)`` [N, N·m]: the gradient of
        :meth:`potential_energy` in the model's velocity coordinates, at this
        tick's state with the reference and the stiffness held fixed, so that
        ``V̇ = (∂V/∂q)ᵀ v`` for any velocity ``v`` (:func:`spring_gradient`).

        Unlike :meth:`power` it has no reference-velocity term: the energy
        tank books the reference's moves at its ticks, as changes of ``V`` at
        one state. The array is the task's own, overwritten by the next call.
        """
        state = ctx.state
        e = self.error(ctx)
        if self._gradient.shape != (state.model.nv,):
            self._gradient = np.zeros(state.model.nv)
        spring_gradient(e, self.K, state.J_object, self._gradient)
        return self._gradient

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

        The law runs once a tick: asked again at the same (state, tick), by
        :meth:`desired_acceleration` before the assembly or by the controller's
        priming solve and first step, it adds the cost it computed (a
        :meth:`set_target` or :meth:`set_stiffness` in between makes it run again).

        One kernel call (:func:`wbc.tasks.object_impedance.object_impedance`), on the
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
        state = ctx.state
        if self._computed == (state, state.tick):
            add_least_squares(H, g, state.J_object, self._acceleration, self._row_weights(6))
            return
        if self._target is None:
            self.reset(ctx)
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


_NO_BOOKS = new_books()  # the books passed when no tank gates the task


# ---------------------------------------------------------------- kernels


@kernel
def impedance_terms(
    K: np.ndarray,
    Lambda: np.ndarray,
    zeta: float,
    e: np.ndarray,
    e_dot: np.ndarray,
    basis: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Damping of ratio ``ζ`` and the acceleration ``Λ⁻¹ (K e + D ė)``.

    With ``Λ = L Lᵀ`` and ``L⁻¹ K L⁻ᵀ = W diag(ω²) Wᵀ``,
    ``D = 2 ζ L W diag(ω) Wᵀ Lᵀ`` (double diagonalisation,
    :func:`wbc.damping.damping_from_ratio`).

    Args:
        K: Stiffness, symmetric positive semi-definite, ``(n, n)``.
        Lambda: Inertia, symmetric positive definite, ``(n, n)``.
        zeta: Damping ratio ``ζ ≥ 0``.
        e: Error ``(n,)``.
        e_dot: Error rate ``(n,)``.
        basis: Guess of ``W`` ``(n, n)``, orthonormal (the identity, or the
            ``W`` of the previous control tick: ``Λ`` and ``K`` change
            little between ticks, so the eigen-decomposition starts almost
            done, :func:`symmetric_eigen_from`); overwritten with ``W``.

    Returns:
        ``(D, Λ⁻¹ (K e + D ė))``.
    """
    n = K.shape[0]
    L = cholesky(Lambda)
    Li = np.zeros((n, n))  # L⁻¹ by forward substitution (L is lower triangular)
    for c in range(n):
        for i in range(n):
            s = 1.0 if i == c else 0.0
            for k in range(i):
                s -= L[i, k] * Li[k, c]
            Li[i, c] = s / L[i, i]
    K_tilde = matmul(matmul(Li, K), Li.T)
    # element by element, no array expressions (each costs a tenth of a second or so
    # of compile time on a fresh machine)
    S = np.empty((n, n))  # K̃ symmetrised
    for i in range(n):
        for j in range(n):
            S[i, j] = 0.5 * (K_tilde[i, j] + K_tilde[j, i])
    omega2 = symmetric_eigen_from(S, basis)
    LW = matmul(L, basis)
    LW_scaled = np.empty((n, n))  # L W diag(2 ζ ω)
    for j in range(n):
        scale = 2.0 * zeta * np.sqrt(max(omega2[j], 0.0))
        for i in range(n):
            LW_scaled[i, j] = LW[i, j] * scale
    D_raw = matmul(LW_scaled, LW.T)
    D = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            D[i, j] = 0.5 * (D_raw[i, j] + D_raw[j, i])
    wrench = matvec(K, e)
    damping = matvec(D, e_dot)
    for i in range(n):
        wrench[i] += damping[i]
    return D, matvec(Li.T, matvec(Li, wrench))


@kernel
def spring_energy(T: np.ndarray, T_target: np.ndarray, K: np.ndarray) -> float:
    """``½ eᵀ K e`` of the pose error ``e`` of ``T`` to ``T_target`` (:func:`pose_error`)."""
    e = np.empty(6)
    pose_error(T, T_target, e)
    return 0.5 * quadratic_form(K, e, e)


@kernel
def spring_gradient(e: np.ndarray, K: np.ndarray, J_object: np.ndarray, out: np.ndarray) -> None:
    r"""``out = J_oᵀ (∂ė/∂ν)ᵀ K e`` ``(nv,)``: the gradient of ``V = ½ eᵀ K e`` in ``v``.

    ``e`` ``(6,)`` is the pose error (:func:`wbc.se3.pose_error`), ``K``
    ``(6, 6)`` the stiffness and ``J_object`` ``(6, nv)`` the Jacobian of the
    world-frame object twist ``ν = J_o v``; with the reference fixed,
    ``V̇ = (K e)ᵀ ė = ((∂ė/∂ν)ᵀ K e)ᵀ ν`` (:func:`wbc.se3.pose_error_pullback`).
    """
    w = np.empty(6)
    pose_error_pullback(e, matvec(K, e), w)
    for j in range(out.shape[0]):
        s = 0.0
        for i in range(6):
            s += J_object[i, j] * w[i]
        out[j] = s


@kernel
def object_impedance(
    T_object: np.ndarray,
    v_object: np.ndarray,
    J_object: np.ndarray,
    Lambda: np.ndarray,
    target: np.ndarray,
    requested: np.ndarray,
    target_velocity: np.ndarray,
    target_acceleration: np.ndarray,
    K: np.ndarray,
    K_target: np.ndarray,
    stiffness_step: float,
    zeta: float,
    weights: np.ndarray,
    books: np.ndarray,
    gated: bool,
    H: np.ndarray,
    g: np.ndarray,
    e: np.ndarray,
    D: np.ndarray,
    basis: np.ndarray,
    r: np.ndarray,
    terms: np.ndarray,
) -> None:
    r"""One tick of :class:`wbc.tasks.ObjectImpedance`, its cost added to ``H``, ``g``.

    In order: move ``target`` toward ``requested`` as far as the tank pays
    (``gated``; the granted share is the reference rate), move ``K`` toward
    ``K_target`` by at most ``stiffness_step`` per entry, gated the same way
    (if ``terms[1]`` is 0: ``K`` had not reached ``K_target``, or a new one was
    asked for), then the pose error ``e``, the damping ``D`` of ratio ``ζ``
    (:func:`impedance_terms`) and ``½‖J_o q̈ + J̇_o v − ν̇_des‖²_W`` with
    ``ν̇_des = r a_d − Λ⁻¹(K e + D ė)``, ``ė = ν − r ν_d``. ``target``, ``K``,
    ``books``, ``H``, ``g``, ``e`` and ``D`` are updated in place, and
    ``basis``, the eigenvectors of the damping design, warm-starts it
    (:func:`impedance_terms`).

    ``ν̇_des − J̇_o v`` is written into ``r`` ``(6,)``, and into ``terms``
    ``(4,)``: the reference rate, whether ``K`` has reached ``K_target``
    (1 or 0), the spring energy ``½ eᵀKe`` and the spring power ``eᵀKė``,
    with the ``K``, ``e`` and ``ė`` of the tick (the task's
    :meth:`~ObjectImpedance.potential_energy` and :meth:`~ObjectImpedance.power`
    return the last two in the same tick: what the energy tank books, through
    the :class:`~wbc.constraints.Spring` protocol).
    """
    rate = 1.0
    pose_error(T_object, target, e)
    if gated and not se3_is_approx(requested, target, 1e-12):
        e_new = np.empty(6)
        pose_error(T_object, requested, e_new)
        rate = gate_energy(books, 0.5 * (quadratic_form(K, e_new, e_new) - quadratic_form(K, e, e)))
        if rate == 1.0:  # the whole step is paid for
            copy_matrix(requested, target)
            copy_vector(e_new, e)
        else:
            se3_interpolate(target.copy(), requested, rate, target)
            pose_error(T_object, target, e)
    ramp = terms[1] == 0.0  # K had not reached K_target at the last tick, or it changed
    reached = not ramp
    if ramp:
        reached = True
        for i in range(6):
            for j in range(6):
                if K[i, j] != K_target[i, j]:
                    reached = False
        if not reached:
            dK = np.empty((6, 6))
            for i in range(6):
                for j in range(6):
                    dK[i, j] = min(max(K_target[i, j] - K[i, j], -stiffness_step), stiffness_step)
            if gated:
                share = gate_energy(books, 0.5 * quadratic_form(dK, e, e))
                for i in range(6):
                    for j in range(6):
                        dK[i, j] *= share
            for i in range(6):
                for j in range(6):
                    dK[i, j] += K[i, j]  # K + dK
            for i in range(6):
                for j in range(6):
                    K[i, j] = 0.5 * (dK[i, j] + dK[j, i])
    e_dot = np.empty(6)
    for i in range(6):
        e_dot[i] = v_object[i] - rate * target_velocity[i]
    D_new, acceleration = impedance_terms(K, Lambda, zeta, e, e_dot, basis)
    copy_matrix(D_new, D)
    vx, vy, vz = v_object[0], v_object[1], v_object[2]
    wx, wy, wz = v_object[3], v_object[4], v_object[5]
    for i in range(6):
        r[i] = rate * target_acceleration[i] - acceleration[i]
    r[0] -= wy * vz - wz * vy  # − J̇_o v = −(ω × ṗ, 0)
    r[1] -= wz * vx - wx * vz
    r[2] -= wx * vy - wy * vx
    add_least_squares(H, g, J_object, r, weights)
    terms[0] = rate
    terms[1] = 1.0 if reached else 0.0
    terms[2] = 0.5 * quadratic_form(K, e, e)
    terms[3] = quadratic_form(K, e, e_dot)


@warms
def _warm_up() -> None:
    z1, e, T = np.zeros(6), np.eye(6), np.eye(4)
    H, g = np.zeros((12, 12)), np.zeros(12)
    books = new_books(1.0)
    object_impedance(
        T, z1, np.zeros((6, 12)), e, T.copy(), T.copy(), z1, z1, e.copy(), e.copy(),
        1.0, 1.0, z1 + 1.0, books, True, H, g, z1.copy(), e.copy(), e.copy(), z1.copy(),
        np.zeros(4),
    )  # fmt: skip
    spring_energy(T, T, e)
    spring_gradient(z1, e, np.zeros((6, 12)), g)
