r"""Decentralized impedance: a Hogan Cartesian impedance per arm, the naive dual-arm law (seed 000).

Each arm ``i`` pulls its pad toward where the pad should be if the object were
at its target, ``T_{d,i} = T_{world,target}\, T_{object,C_i}`` (the grasp
offsets ``T_object_contact`` of :attr:`wbc.state.State.grasp`), and adds two
feedforward forces: the squeeze ``s_d`` along the pad normal ``n_i`` (pad
``z``, into the object) and its share of the object's weight:

.. math::

    \tau = g_a + \sum_i J_i^T \big( -K_i e_i - D_i \dot e_i
        + s_d\, \begin{pmatrix} n_i \\ 0 \end{pmatrix}
        + \tfrac{m g}{k} \begin{pmatrix} \hat z \\ 0 \end{pmatrix} \big)
        + N^T \tau_0 ,

with ``J_i`` the world-aligned pad Jacobian, ``e_i`` the world-aligned pad pose
error (:func:`wbc.tasks.pose_error`), ``ė_i = ẋ_i − ẋ_{d,i}`` (the object's
target twist carried to the pad), ``K_i = K / k`` (``k`` arms) and ``D_i`` by
double diagonalisation of ``K_i`` and the pad's apparent inertia
``Λ_i = (J_i M_a^{-1} J_i^T)^{-1}`` of the arm alone (seed 003). ``N^T τ₀`` is a
null-space posture (dynamically consistent, ``τ₀ = M_a (K_n (q₀ − q) −
D_n q̇)``) for the arms' self-motion. Only position, velocity and the object's
mass are used: no model of the closed chain.

What it renders, and what it cannot do:

- **translation**: the ``k`` pad springs act in parallel on the rigid grasp, so
  the object sees ``Σ K_i = K_t``;
- **rotation**: a rotation ``θ`` of the object about an axis ``a`` through its
  origin also moves each pad by ``θ a × r_i`` (``r_i`` the pad's position in the
  object), so the rendered stiffness is
  ``K_r + (K_t / k) Σ_i (‖r_i‖² − (a·r_i)²)`` — for two pads ``±r`` on the
  object's ``y`` axis, ``K_r + K_t r²`` about ``x`` and ``z``: the lever arms
  stiffen it (``30 + 1000·0.1² = 40`` N·m/rad with the defaults);
- **internal wrenches** are not controlled: the squeeze is open-loop
  feedforward, and any disagreement between the pad springs (pad targets
  inconsistent with the actual grasp) is squeezed into the object;
- **inertia**: the damping ignores the object's inertia and the other arm,
  no acceleration feedforward, so the object lags its reference;
- no torque limits, cones or tank (as :class:`~wbc.baselines.ConstrainedOSC`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbc.damping import damping_from_ratio_fast
from wbc.linalg import cross, spd_inverse
from wbc.model import RobotModel
from wbc.se3 import pose_error_pullback
from wbc.state import State
from wbc.task import pose_error

from .grasp_law import EnergyBooks, GraspLaw, ObjectReference

_GRAVITY = 9.81  # [m/s²]


class PadTargets:
    """World-aligned kinematics of every grasping pad and its target, one tick.

    Attributes:
        J: Stacked world-aligned pad Jacobians on the actuated joints ``(6k, na)``.
        error: Stacked pad pose errors ``e_i`` ``(6k,)`` [m, rad].
        error_rate: Stacked ``ė_i`` ``(6k,)`` [m/s, rad/s].
        normals: Pad normals ``n_i`` (world) ``(k, 3)``.
    """

    def __init__(self, state: State, reference: ObjectReference) -> None:
        if reference.target is None:
            reference.reset(state)
        target = reference.target
        assert target is not None
        act = state.robot.actuated_v
        v_d, w_d = reference.target_velocity[:3], reference.target_velocity[3:]
        blocks, errors, rates, normals = [], [], [], []
        for contact in state.grasp:
            k = state.robot.pads.index(contact.pad)
            T_pad = state.T_world_pad[k]
            R = T_pad.rotation
            J_local = state.J_pad[k][:, act]
            blocks.append(np.vstack([R @ J_local[:3], R @ J_local[3:]]))
            T_des = target * contact.T_object_contact
            errors.append(pose_error(T_pad, T_des))
            v = state.v_pad[k]
            velocity = np.concatenate([R @ v[:3], R @ v[3:]])
            desired = np.concatenate(
                [v_d + cross(w_d, T_des.translation - target.translation), w_d]
            )
            rates.append(velocity - desired)
            normals.append(R[:, 2].copy())
        self.J = np.vstack(blocks)
        self.error = np.concatenate(errors)
        self.error_rate = np.concatenate(rates)
        self.normals = np.array(normals)


def _pad_targets(state: State, reference: ObjectReference) -> PadTargets:
    """:class:`PadTargets` of this tick, computed once per state tick and reference."""
    key = (id(state), state.tick, id(reference.target), reference.target_velocity.tobytes())
    cached = getattr(reference, "_pad_targets_cache", None)
    if cached is not None and cached[0] == key:
        return cached[1]
    pads = PadTargets(state, reference)
    reference._pad_targets_cache = (key, pads)  # type: ignore[attr-defined]
    return pads


class PadSprings:
    """The pad springs of :class:`DecentralizedImpedance`, seen by an energy tank.

    Fits the spring protocol of :class:`wbc.constraints.EnergyTank`
    (``potential_energy``, ``power``, ``energy_gradient``, ``energy_gate``):
    ``V = Σ ½ e_iᵀ K_i e_i``.
    """

    name = "pad_springs"

    def __init__(self, controller: DecentralizedImpedance) -> None:
        self._controller = controller
        self.energy_gate: object = None

    @property
    def K(self) -> np.ndarray:
        """Block-diagonal stiffness of the stacked pad errors ``(6k, 6k)``."""
        k = max(len(self._controller.robot.pads), 1)
        return np.kron(np.eye(k), self._controller.pad_stiffness)

    def error(self, ctx: Any) -> np.ndarray:
        return _pad_targets(ctx.state, self._controller.impedance).error

    def error_rate(self, ctx: Any) -> np.ndarray:
        return _pad_targets(ctx.state, self._controller.impedance).error_rate

    def potential_energy(self, ctx: Any) -> float:
        e = _pad_targets(ctx.state, self._controller.impedance).error.reshape(-1, 6)
        K = self._controller.pad_stiffness
        return 0.5 * float(np.einsum("ij,jk,ik->", e, K, e))

    def power(self, ctx: Any) -> float:
        targets = _pad_targets(ctx.state, self._controller.impedance)
        return float(targets.error @ self.K @ targets.error_rate)

    def energy_gradient(self, ctx: Any) -> np.ndarray:
        """``∂V/∂q = Σ_i J_iᵀ (∂ė_i/∂ẋ_i)ᵀ K_i e_i`` ``(nv,)`` [N·m, N], ``J_i`` the
        world-aligned pad Jacobians, the targets held fixed
        (:func:`wbc.se3.pose_error_pullback`): ``V̇ = (∂V/∂q)ᵀ v``."""
        state = ctx.state
        targets = _pad_targets(state, self._controller.impedance)
        K = self._controller.pad_stiffness
        errors = targets.error.reshape(-1, 6)
        pulled = np.empty_like(errors)
        for e, out in zip(errors, pulled, strict=True):
            pose_error_pullback(e, K @ e, out)
        gradient = np.zeros(state.model.nv)
        gradient[state.robot.actuated_v] = targets.J.T @ pulled.reshape(-1)
        return gradient


class DecentralizedImpedance(GraspLaw):
    """One Cartesian impedance per arm toward the pad targets of the object reference.

    See the module docstring for the law and what it renders.

    Args:
        robot: A setup with an object and pads.

    Keyword Args:
        translational_stiffness: Object ``K_t`` [N/m], split evenly over the arms.
        rotational_stiffness: Object ``K_r`` [N·m/rad], split evenly over the arms.
        damping_ratio: Damping ratio of each pad impedance [-].
        squeeze: Initial squeeze setpoint [N] (feedforward normal force per pad).
        posture_stiffness: ``K_n`` of the null-space posture [1/s²].
        posture_damping_ratio: ``ζ_n`` of the posture [-].
        weight_feedforward: Whether each arm carries its share ``m g / k`` of
            the object's weight as a feedforward force.
        dt: Control period [s] (rate of stiffness changes).
        tank: A books-only energy tank whose springs include :attr:`spring`.
        fallback_damping: See :class:`~wbc.controller.Controller`.

    Attributes:
        impedance: Object reference and stiffness (:class:`wbc.baselines.ObjectReference`).
        internal: Squeeze setpoint (:class:`wbc.baselines.SqueezeSetpoint`).
        spring: The pad springs (:class:`PadSprings`), for a tank's books.
    """

    name = "decentralized_impedance"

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
        weight_feedforward: bool = True,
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
        self.spring = PadSprings(self)
        self.weight_feedforward = bool(weight_feedforward)

    @property
    def pad_stiffness(self) -> np.ndarray:
        """``K_i = K / k`` of each pad ``(6, 6)``."""
        return self.impedance.K / max(len(self.robot.pads), 1)

    def compute(self, state: State) -> np.ndarray:
        if self._q0 is None:
            self.reset(state)
        assert self._q0 is not None
        act = state.robot.actuated_v
        self.impedance.advance(self.dt)
        pads = _pad_targets(state, self.impedance)
        n = len(state.grasp)
        K = self.pad_stiffness
        M_inv = state.M_inv[np.ix_(act, act)]
        MJt = M_inv @ pads.J.T
        Lambda = spd_inverse(pads.J @ MJt)  # block diagonal: the arms do not couple
        Lambda = 0.5 * (Lambda + Lambda.T)
        weight = np.array([0.0, 0.0, state.robot.object_mass * _GRAVITY / n])
        wrench = np.empty(6 * n)
        for i in range(n):
            rows = slice(6 * i, 6 * (i + 1))
            D = damping_from_ratio_fast(K, Lambda[rows, rows], self.impedance.damping_ratio)
            wrench[rows] = -K @ pads.error[rows] - D @ pads.error_rate[rows]
            wrench[6 * i : 6 * i + 3] += self.internal.squeeze * pads.normals[i]
            if self.weight_feedforward:
                wrench[6 * i : 6 * i + 3] += weight
        tau = state.g[act] + pads.J.T @ wrench
        if self.posture_stiffness > 0:
            N = np.eye(act.size) - MJt @ Lambda @ pads.J  # I − J̄ J
            damping = 2.0 * self.posture_damping_ratio * np.sqrt(self.posture_stiffness)
            qdd0 = self.posture_stiffness * (self._q0 - state.q_actuated) - damping * state.v[act]
            tau += N.T @ (state.M[np.ix_(act, act)] @ qdd0)
        self.keep_books(state)
        return tau
