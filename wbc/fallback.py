r"""The grasp-keeping fallback: the torque a controller sends when its law fails.

When a law fails (its solver fails, is late or returns a point that violates
its own problem, the state is not finite, the law raises or exceeds a
limit), :meth:`wbc.controller.Controller.step` sends this torque instead,
from the time :math:`t_f` of the failure on (an *episode*):

.. math::

    \tau = g_a(q) - \left[J_c^T \lambda(s)\right]_a + K (q_f - q)_a - D\, v_a,
    \qquad s = t - t_f,

    \lambda(s) = \alpha(s)\, \lambda_f + (1 - \alpha(s))\, \lambda_s,
    \qquad \alpha(s) = 1 - \operatorname{smoothstep}(s / T_d),

clipped to the controller's torque limits. ``g`` is the gravity torque,
``J_c`` the stacked contact Jacobians (``M q̈ + h = Sᵀτ + J_cᵀλ``, so
``[·]_a`` the actuated rows), ``q_f`` the configuration at the failure, ``K``
and ``D`` a joint stiffness and damping [N·m/rad, N·m·s/rad]:

- ``λ_f`` are the contact wrenches of the last valid step (squeeze and load
  share): the law's own (:attr:`StepInfo.wrenches`, the QP's ``λ``), or for a
  law that reports none, those its last torque produces on rigid contacts,
  ``λ = −Λ_c (J̇_c v + J_c M⁻¹ (Sᵀτ − h))``, ``Λ_c = (J_c M⁻¹ J_cᵀ)⁻¹``;
- ``λ_s = λ_f + B (BᵀB)⁻¹ (g_o − Bᵀλ_f)``, ``B = J_c[:, object]``: the
  smallest change of ``λ_f`` that makes the wrenches carry the object's
  weight at rest (``Bᵀλ = g_o``, the object rows of the dynamics at
  ``q̈ = 0, v = 0``). The change lies in ``range(B)``, orthogonal to the
  internal wrenches ``null(Bᵀ)``: the squeeze of ``λ_f`` is kept exactly. So
  over ``T_d`` the feedforward decays from the last plan (which may be
  accelerating the object) to a static hold: joint PD about ``q_f`` plus
  gravity plus the squeeze;
- the PD term is zero at ``s = 0`` (``q = q_f``), so the first fallback
  torque differs from the last valid one only by the law's acceleration and
  velocity terms.

Without a previous valid step or a grasp, ``λ`` is empty and the torque is
``g_a − D v_a`` (plus the PD), the classic safe torque.

Return to the law: on the first valid step after an episode the law's torque
is blended in over ``T_r``, ``τ = (1 − w) τ_law + w τ_fallback`` with ``w``
going linearly from 1 to 0; both are within the limits, so is the blend,
and the contact wrenches, linear in ``τ`` for a given state, are the same
blend of the two (within the cones when both are). A failure during the
blend starts a new episode from the law's latest valid step.

A state that is not finite: the terms (``g``, ``J_c``, ``q``) are those of
the last finite state, recomputed there with ``v = 0`` (no damping can be
computed without a velocity); before any finite state the torque is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .exceptions import ConfigurationError
from .state import State


@dataclass
class Episode:
    """One fallback episode: from a failure to the end of the blend back.

    Attributes:
        start: Time of the failure [s].
        q: Actuated joint positions at the failure ``(na,)`` [rad].
        wrenches: ``λ_f`` ``(k, 6)`` (empty without a grasp or a previous valid step).
        static: ``λ_s`` ``(k, 6)``, computed on the first cycle of the episode.
        returned: Time of the first valid step after the failure [s] (``None`` while failing).
        elapsed: Time since the failure at the latest cycle [s].
    """

    start: float
    q: np.ndarray
    wrenches: np.ndarray
    static: np.ndarray | None = None
    returned: float | None = None
    elapsed: float = 0.0


class GraspHold:
    """The fallback law of :mod:`wbc.fallback` (settings and the torque of an episode).

    Keyword Args:
        damping: Joint damping ``D`` [N·m·s/rad], ``≥ 0``.
        stiffness: Joint stiffness ``K`` of the hold about ``q_f`` [N·m/rad], ``≥ 0``.
        decay_time: ``T_d`` [s], ``> 0``: from the last valid wrenches to the static hold.
        blend_time: ``T_r`` [s], ``≥ 0``: from the fallback back to the law.

    Raises:
        ConfigurationError: On a value outside its range (the message names it).
    """

    def __init__(
        self,
        *,
        damping: float = 5.0,
        stiffness: float = 100.0,
        decay_time: float = 0.2,
        blend_time: float = 0.02,
    ) -> None:
        for name, value, positive in (
            ("fallback_damping", damping, False),
            ("fallback_stiffness", stiffness, False),
            ("fallback_decay_time", decay_time, True),
            ("fallback_blend_time", blend_time, False),
        ):
            if not np.isfinite(value) or value < 0 or (positive and value == 0):
                bound = "> 0" if positive else ">= 0"
                raise ConfigurationError(f"{name} must be {bound}, got {value!r}")
        self.damping = float(damping)
        self.stiffness = float(stiffness)
        self.decay_time = float(decay_time)
        self.blend_time = float(blend_time)

    def episode(
        self, state: State, t: float, tau: np.ndarray | None, wrenches: np.ndarray | None
    ) -> Episode:
        """A new episode at ``t`` [s] in ``state`` (finite), after the last valid
        torque ``tau`` ``(na,)`` and wrenches ``(k, 6)`` (``None``: no valid step yet;
        empty wrenches: a law that plans none)."""
        robot = state.robot
        k = len(state.grasp)
        if tau is None or k == 0:
            lam = np.zeros((0, 6))
        elif wrenches is not None and wrenches.shape == (k, 6):
            lam = wrenches.copy()
        else:
            lam = rigid_contact_wrenches(state, tau).reshape(k, 6)
        return Episode(start=t, q=state.q[robot.actuated_q].copy(), wrenches=lam)

    def torque(self, state: State, episode: Episode, *, damped: bool = True) -> np.ndarray:
        """The fallback torque ``(na,)`` [N·m] of ``episode`` in ``state`` (not clipped).

        ``damped=False`` leaves out ``−D v_a`` (a state whose ``v`` is not a measurement).
        """
        robot = state.robot
        act = robot.actuated_v
        tau = state.g[act] + self.stiffness * (episode.q - state.q[robot.actuated_q])
        if damped:
            tau -= self.damping * state.v[act]
        lam = episode.wrenches
        if lam.size and lam.shape[0] == len(state.grasp):
            J = state.J_contacts
            if episode.static is None:
                episode.static = static_wrenches(state, lam)
            a = 1.0 - smoothstep(episode.elapsed / self.decay_time)
            mixed = a * lam + (1.0 - a) * episode.static
            tau -= J[:, act].T @ mixed.ravel()
        return tau

    def blend_weight(self, episode: Episode, t: float) -> float:
        """Weight ``w`` of the fallback torque at ``t`` [s] once the law is back (0: done)."""
        if episode.returned is None:
            return 1.0
        if self.blend_time == 0.0:
            return 0.0
        return max(0.0, 1.0 - (t - episode.returned) / self.blend_time)


def smoothstep(s: float) -> float:
    """``3s² − 2s³`` on ``[0, 1]`` (0 below, 1 above): a ramp with zero end slopes."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def static_wrenches(state: State, wrenches: np.ndarray) -> np.ndarray:
    """``λ_s`` of :mod:`wbc.fallback`: ``wrenches`` ``(k, 6)`` changed least so that they
    hold the object at rest (``Bᵀλ = g_o``), internal part (squeeze) unchanged."""
    robot = state.robot
    if not robot.has_object:
        return wrenches.copy()
    i = robot.coordinates.object_v_pin
    B = state.J_contacts[:, i : i + 6]  # (6k, 6)
    lam = wrenches.ravel()
    residual = state.g[i : i + 6] - B.T @ lam
    return (lam + B @ np.linalg.solve(B.T @ B, residual)).reshape(wrenches.shape)


def rigid_contact_wrenches(state: State, tau: np.ndarray) -> np.ndarray:
    """Contact wrenches ``(6k,)`` that torque ``tau`` ``(na,)`` produces in ``state`` on
    rigid, sticking contacts: ``λ = −Λ_c (J̇_c v + J_c M⁻¹ (Sᵀτ − h))``."""
    J = state.J_contacts
    f = -state.h.copy()
    f[state.robot.actuated_v] += tau
    M_inv = state.M_inv
    JMi = J @ M_inv
    rhs = state.contact_drift + JMi @ f
    return -np.linalg.solve(JMi @ J.T, rhs)
