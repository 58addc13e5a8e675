r"""Constrained operational-space control of the held object (Mistry & Righetti 2012, seed 000).

The analytic counterpart of the QP: the same object impedance "without inertia
shaping" and the same squeeze regulation, computed in closed form from the
projected (constrained) dynamics instead of by optimisation.

Model. ``v = (q̇_arms, ν_object)``; the object is an unactuated free-flyer,
``S = [I 0]`` selects the actuated rows. With ``J_c`` the stacked relative
pad–object Jacobians (:attr:`wbc.state.State.J_contacts`) and ``λ`` the wrenches
the pads apply to the object (contact frames),

.. math::

    M \ddot q + h = S^T \tau + J_c^T \lambda + J_x^T F_x, \qquad
    J_c \ddot q = a_c := -\dot J_c v - K_d J_c v - K_p e_c ,

``J_x`` the object Jacobian (:attr:`~wbc.state.State.J_object`, world-aligned)
and ``F_x`` an external wrench on the object (the interaction port).

Projection (seed 000). ``P = I − J_c^+ J_c`` projects onto the motions the grasp
allows, so ``P J_c^T = 0`` removes ``λ``:

.. math::

    P (M \ddot q + h) = P S^T \tau + P J_x^T F_x, \qquad
    (I - P) \ddot q = J_c^+ a_c, \qquad
    M_c = P M + I - P \ \text{(invertible)} ,

and the object's closed-chain inertia is ``Λ_c = (J_x M_c^{-1} P J_x^T)^{-1}``
(equal to :attr:`~wbc.state.State.object_inertia`).

Object impedance without inertia shaping. The desired object acceleration is

.. math::

    a_x = \ddot x_d - \Lambda_c^{-1} (K e + D \dot e),

``e`` the world-aligned pose error of :func:`wbc.tasks.pose_error`, ``D`` by
double diagonalisation of ``K`` and ``Λ_c`` (seed 003). If the torque realises
``a_x`` when ``F_x = 0``, then by linearity of the constrained dynamics in the
forces (fixed ``τ``) ``ẍ = a_x + Λ_c^{-1} F_x``, i.e.
``Λ_c ë + D ė + K e = F_x``: passive, and no force sensor is needed.

Torque law for an unactuated object. ``S^T τ`` cannot act on the object
directly; the object moves only through ``λ``. The law therefore picks

1. the accelerations ``q̈* = J_c^+ a_c + (J_x P)^+ (a_x − J̇_x v − J_x J_c^+ a_c)
   + N q̈_posture``, which satisfy the grasp rows and ``J_x q̈* + J̇_x v = a_x``;
   ``N = P − (J_x P)^+ J_x P`` projects a joint posture
   ``q̈_posture = K_n (q_0 − q) − D_n q̇`` onto the arms' self-motion;
2. the contact wrenches from the seed's internal-force optimisation without its
   inequality rows: ``min ‖λ‖`` subject to the object's Newton–Euler rows
   ``G_u λ = M_u q̈* + h_u`` (``G_u = J_{c,u}^T``, the grasp map in object
   coordinates, same null space as :attr:`~wbc.state.State.G`) plus the squeeze
   ``ŝ^T λ = s_d\, ŝ^T n`` along the squeeze direction of
   :func:`wbc.grasp.internal_wrench_basis` (the convention of
   :class:`wbc.tasks.InternalForce`; the other five internal wrenches are zero):

   .. math::

       \lambda^* = G_u^+ (M_u \ddot q^* + h_u) + \hat s\, (\hat s^T n)\, s_d ;

3. the torques from the actuated rows, ``τ = S (M q̈* + h − J_c^T λ*)``.

The pair ``(q̈*, λ*)`` solves the constrained dynamics for this ``τ``, so the
plant realises both (up to model error): the object obeys the impedance and
the internal wrench is the commanded one. In the seed's operational-space form
this ``τ`` gives ``Λ_c J_x M_c^{-1} P S^T τ = Λ_c a_x + h_c`` (the 6 task rows),
and the 8 remaining torque directions (6 internal wrenches, 2 self-motions)
are fixed by the squeeze setpoint and the posture.

What an analytic law cannot do (the QP can):

- **no torque limits**: ``τ`` is not bounded; :meth:`wbc.controller.Controller.step`
  sends the safe torque when it exceeds a limit;
- **no cone guarantee**: ``λ*`` is the least-norm wrench, not one inside the
  contact wrench cones or above a minimum normal force. When the squeeze is too
  small for the required tangential force (e.g. at the start of a squeeze
  ramp, while the table still carries the box) the pads slip. The option
  ``friction_coefficient`` raises the squeeze to the closed-form least value
  that satisfies the friction part of the cones (not CoP or torsion);
- **no energy tank**: nothing bounds the energy injected by reference or
  stiffness changes (pass an ``EnergyTank(enabled=False)`` to keep the books).
"""

from __future__ import annotations

import numpy as np

from wbc.damping import damping_from_ratio_fast
from wbc.exceptions import ConfigurationError
from wbc.gains import check_gain
from wbc.grasp import internal_wrench_basis
from wbc.linalg import spd_inverse, spd_solve
from wbc.model import RobotModel
from wbc.state import State

from .grasp_law import EnergyBooks, GraspLaw


def _posture_acceleration(
    state: State, q0: np.ndarray, stiffness: float, damping_ratio: float
) -> np.ndarray:
    """``q̈ = K_n (q₀ − q) − 2ζ√K_n q̇`` on the actuated joints, zero elsewhere, ``(nv,)``."""
    act = state.robot.actuated_v
    qdd = np.zeros(state.model.nv)
    damping = 2.0 * damping_ratio * np.sqrt(stiffness)
    qdd[act] = stiffness * (q0 - state.q_actuated) - damping * state.v[act]
    return qdd


def constrained_dynamics(
    state: State, tau: np.ndarray, constraint_acceleration: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    r"""Accelerations and contact wrenches a torque produces, by the projected dynamics.

    Seed 000 (Aghili 2005; Mistry & Righetti 2012): with ``P = I − J_c^+ J_c``
    and ``M_c = P M + I − P``,

    .. math::

        M_c \ddot q = P (S^T \tau - h) + J_c^+ a_c, \qquad
        \lambda = (J_c^T)^+ \left(M \ddot q + h - S^T \tau\right),

    the second being the seed's "equation of internal forces". A cross-check
    of any controller's ``(τ, λ)``: the QP's or :class:`ConstrainedOSC`'s.

    Args:
        state: Grasped state.
        tau: Joint torques in actuator order ``(na,)`` [N·m].
        constraint_acceleration: ``a_c = J_c q̈`` ``(6k,)``; default ``−J̇_c v``
            (rigid grasp, no Baumgarte term).

    Returns:
        ``(q̈ (nv,), λ (k, 6))``, the wrenches in contact frames.

    Raises:
        ConfigurationError: If nothing is grasped or a shape is wrong.
    """
    Jc = state.J_contacts
    if Jc.shape[0] == 0:
        raise ConfigurationError("constrained_dynamics needs a grasp (state.set_grasp())")
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (state.robot.na,):
        raise ConfigurationError(f"tau must have shape ({state.robot.na},), got {tau.shape}")
    a_c = (
        -np.concatenate([c.drift for c in state.contacts])
        if constraint_acceleration is None
        else np.asarray(constraint_acceleration, dtype=float)
    )
    if a_c.shape != (Jc.shape[0],):
        raise ConfigurationError(
            f"constraint_acceleration must have shape ({Jc.shape[0]},), got {a_c.shape}"
        )
    nv = state.model.nv
    Jc_pinv = Jc.T @ spd_inverse(Jc @ Jc.T)
    P = np.eye(nv) - Jc_pinv @ Jc
    Mc = P @ state.M + np.eye(nv) - P
    f = np.zeros(nv)
    f[state.robot.actuated_v] = tau
    qdd = np.linalg.solve(Mc, P @ (f - state.h) + Jc_pinv @ a_c)
    wrenches = Jc_pinv.T @ (state.M @ qdd + state.h - f)
    return qdd, wrenches.reshape(-1, 6)


class ConstrainedOSC(GraspLaw):
    """Constrained operational-space control of the grasped object (see the module doc).

    Args:
        robot: A setup with an object and at least two pads.

    Keyword Args:
        translational_stiffness: ``K_t`` [N/m].
        rotational_stiffness: ``K_r`` [N·m/rad].
        damping_ratio: Modal damping ratio of the object impedance [-].
        squeeze: Initial squeeze setpoint [N].
        posture_stiffness: ``K_n`` of the null-space posture [1/s²].
        posture_damping_ratio: ``ζ_n`` of the posture [-].
        contact_stiffness: Baumgarte ``K_p`` on the pad–object drift [1/s²]
            (as :class:`wbc.formulation.Formulation`).
        contact_damping: Baumgarte ``K_d`` on the relative twist [1/s].
        friction_coefficient: If given (``μ̃ > 0``), the squeeze is raised each
            tick to the least value that puts every pad's tangential force
            inside its friction cone ``‖f_t‖ ≤ μ̃ f_z`` (closed form; a floor on
            the friction part of the cone only, not CoP or torsion). ``None``
            (default): the seed's law, squeeze = setpoint.
        dt: Control period [s].
        tank: A books-only energy tank (``EnergyTank(..., enabled=False)``) whose
            springs include :attr:`impedance`; ``None`` for no books.
        fallback_damping: See :class:`~wbc.controller.Controller`.

    Attributes:
        impedance: The object reference and spring (:class:`wbc.baselines.ObjectReference`).
        internal: The squeeze setpoint (:class:`wbc.baselines.SqueezeSetpoint`).
        spring: What a tank should account for (here :attr:`impedance`).
        wrenches: ``λ*`` of the last step, ``(k, 6)`` [N, N·m], contact frames.
        squeeze: Squeeze used at the last step [N] (the setpoint, or the
            friction floor when that is higher).
        qdd: ``q̈*`` of the last step ``(nv,)``.
        object_acceleration: ``a_x`` of the last step ``(6,)``.
        object_inertia: ``Λ_c = (J_x M_c⁻¹ P J_xᵀ)⁻¹`` of the last step ``(6, 6)``.
    """

    name = "constrained_osc"
    min_pads = 2

    def __init__(
        self,
        robot: RobotModel,
        *,
        translational_stiffness: float | np.ndarray = 1000.0,
        rotational_stiffness: float | np.ndarray = 30.0,
        damping_ratio: float = 1.0,
        squeeze: float = 0.0,
        posture_stiffness: float = 25.0,
        posture_damping_ratio: float = 1.0,
        contact_stiffness: float = 100.0,
        contact_damping: float = 20.0,
        friction_coefficient: float | None = None,
        dt: float = 1e-3,
        tank: EnergyBooks | None = None,
        fallback_damping: float = 5.0,
    ) -> None:
        super().__init__(
            robot,
            translational_stiffness=translational_stiffness,
            rotational_stiffness=rotational_stiffness,
            damping_ratio=damping_ratio,
            squeeze=squeeze,
            posture_stiffness=posture_stiffness,
            posture_damping_ratio=posture_damping_ratio,
            dt=dt,
            tank=tank,
            fallback_damping=fallback_damping,
        )
        if friction_coefficient is not None and not (
            np.isfinite(friction_coefficient) and friction_coefficient > 0
        ):
            raise ConfigurationError(
                f"friction_coefficient must be None or > 0, got {friction_coefficient!r}"
            )
        self.friction_coefficient = (
            None if friction_coefficient is None else float(friction_coefficient)
        )
        self.squeeze = 0.0  # squeeze used at the last step [N] (>= the setpoint)
        self.contact_stiffness = check_gain("contact_stiffness", contact_stiffness)
        self.contact_damping = check_gain("contact_damping", contact_damping)
        self._basis: tuple = (None, None, 0.0)  # (grasp, squeeze direction, ŝᵀn)
        self.wrenches = np.zeros((0, 6))
        self.qdd = np.zeros(robot.nv)
        self.object_acceleration = np.zeros(6)
        self.object_inertia = np.eye(6)

    def _squeeze_direction(self, state: State) -> tuple[np.ndarray, float]:
        grasp, s_hat, scale = self._basis
        if grasp is not state.grasp:
            s_hat = internal_wrench_basis(state.G).squeeze
            normal = np.zeros(s_hat.size)
            normal[2::6] = 1.0
            scale = float(s_hat @ normal)
            self._basis = (state.grasp, s_hat, scale)
        return s_hat, scale

    def object_law(self, state: State) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q̈*, λ*, a_x)`` of this tick (see the module doc); advances the stiffness."""
        if self._q0 is None:
            self.reset(state)
        assert self._q0 is not None
        nv = state.model.nv
        un = state.robot.unactuated_v
        M, h = state.M, state.h
        Jc, Jx = state.J_contacts, state.J_object
        # grasp rows (Baumgarte on the drift since grasp, as the QP's formulation)
        a_c = np.concatenate(
            [
                -c.drift - self.contact_damping * c.velocity - self.contact_stiffness * c.error
                for c in state.contacts
            ]
        )
        # projector onto the motions the grasp allows, and the constrained inertia
        Jc_pinv = Jc.T @ spd_inverse(Jc @ Jc.T)
        P = np.eye(nv) - Jc_pinv @ Jc
        Mc = P @ M + np.eye(nv) - P
        JxP = Jx @ P
        Lambda = spd_inverse(Jx @ np.linalg.solve(Mc, P @ Jx.T))  # (J_x M_c⁻¹ P J_xᵀ)⁻¹
        Lambda = 0.5 * (Lambda + Lambda.T)
        self.object_inertia = Lambda
        # object impedance without inertia shaping
        imp = self.impedance
        imp.advance(self.dt)
        imp.D = damping_from_ratio_fast(imp.K, Lambda, imp.damping_ratio)
        ctx = _StateOnly(state)
        wrench = imp.K @ imp.error(ctx) + imp.D @ imp.error_rate(ctx)
        a_x = imp.target_acceleration - spd_solve(Lambda, wrench)
        # accelerations: grasp rows, object task, posture in the remaining null space
        JxP_pinv = JxP.T @ spd_inverse(JxP @ JxP.T)  # = P J_xᵀ (J_x P J_xᵀ)⁻¹
        qdd_c = Jc_pinv @ a_c
        qdd = qdd_c + JxP_pinv @ (a_x - state.a_object_drift - Jx @ qdd_c)
        if self.posture_stiffness > 0:
            N = P - JxP_pinv @ JxP
            qdd += N @ _posture_acceleration(
                state, self._q0, self.posture_stiffness, self.posture_damping_ratio
            )
        # least-norm wrenches that move the object so, plus the squeeze
        G_u = Jc[:, un].T
        w_u = M[un, :] @ qdd + h[un]
        lam = G_u.T @ spd_solve(G_u @ G_u.T, w_u)
        s_hat, scale = self._squeeze_direction(state)
        self.squeeze = self.internal.squeeze
        if self.friction_coefficient is not None:
            self.squeeze = max(self.squeeze, self._friction_floor(lam, s_hat * scale))
        lam = lam + s_hat * (scale * self.squeeze)
        return qdd, lam, a_x

    def _friction_floor(self, lam: np.ndarray, direction: np.ndarray) -> float:
        """Least squeeze ``s`` with ``‖f_t,i‖ ≤ μ̃ f_z,i`` at every pad for ``λ + s d``.

        With ``‖f_t0 + s d_t‖ ≤ ‖f_t0‖ + s ‖d_t‖`` the per-pad bound
        ``s ≥ (‖f_t0‖ − μ̃ f_z0) / (μ̃ d_z − ‖d_t‖)`` is sufficient (exact for
        opposed pads, whose squeeze has no tangential part).
        """
        mu = self.friction_coefficient
        assert mu is not None
        L, d = lam.reshape(-1, 6), direction.reshape(-1, 6)
        d_t = np.hypot(d[:, 0], d[:, 1])
        gain = mu * d[:, 2] - d_t
        if np.any(gain <= 0):
            return 0.0  # the squeeze direction cannot close these cones
        need = (np.hypot(L[:, 0], L[:, 1]) - mu * L[:, 2]) / gain
        return float(max(need.max(), 0.0))

    def compute(self, state: State) -> np.ndarray:
        qdd, lam, a_x = self.object_law(state)
        act = state.robot.actuated_v
        tau = state.M[act, :] @ qdd + state.h[act] - state.J_contacts[:, act].T @ lam
        self.qdd, self.object_acceleration = qdd, a_x
        self.wrenches = lam.reshape(-1, 6)
        self.info.qdd = qdd.copy()
        self.info.wrenches = self.wrenches.copy()
        self.keep_books(state)
        return tau


class _StateOnly:
    """A minimal context (``.state``) for the spring protocol."""

    __slots__ = ("state",)

    def __init__(self, state: State) -> None:
        self.state = state
