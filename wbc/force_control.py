r"""Explicit force feedback on the internal wrenches of a grasp, from pad F/T sensors.

The QP plans contact wrenches ``λ`` with a rigid, known model. The pads'
real wrenches ``w`` differ by a mismatch ``δ = w − λ`` that the model does
not see: under an unmeasured push the arms' inertia shares the load between
the pads otherwise than planned, and opposing pad moments build up that tip
the pads (seed 002, "explicit force control"; DESIGN §9). With the grasp
map's internal basis ``R = [ŝ, E_r]ᵀ`` ``(6k − 6, 6k)`` (orthonormal rows,
:func:`wbc.grasp.internal_wrench_basis`) and the internal-force task's
target ``r_d`` (the squeeze and zeros, :class:`wbc.tasks.InternalForce`),
the error of the measured internal wrenches and the corrected reference the
task asks the QP for are

.. math::

    e = r_d - R\,w_{meas}, \qquad
    r_{ref} = r_d + \operatorname{sat}\Big(K_P\, e + K_I \!\int\! e\,dt\Big),

a PI law (Lynch & Park eq. 11.51 on the internal subspace; no derivative:
F/T readings are too noisy to differentiate). Internal wrenches do not move
the object in the QP's model, so the loop changes only how the pads share
the load; the damping of the motion is the object impedance's and the grasp
equality's (Baumgarte ``K_d``), which the loop leaves alone.

The correction is limited in wrench space (``sat``: each contact's force
components to ``±force_limit`` [N], moments to ``±moment_limit`` [N·m], the
clipped correction projected back on null(G)), and the integral is kept
from winding up by back-calculation: with ``r_QP = R λ`` what the QP
achieved of the last reference (its cone or torque limits may refuse part
of it) and the tracking time ``T_t``,

.. math::

    \dot\imath = K_I\, e + (r_{QP} - r_{ref}) / T_t,

and, after the saturation, ``ı`` is reset to the saturated correction minus
its proportional part. Because the QP's own cone bounds ``λ``, not ``w``,
the filtered mismatch ``δ̂ = LP(w_{meas} − λ)`` (time constant
``mismatch_filter``) is offered to :class:`wbc.constraints.ContactWrenchCone`,
which then bounds the predicted real wrench ``λ + δ̂`` (a pad is kept inside
its cone and CoP polygon by what it really applies).

The loop acts only in contact (seed 002: a force loop without contact
accelerates the robot "from nothing"): while any pad's measured normal force
is below ``contact_force``, it neither integrates nor applies its
proportional part, and the correction holds its last integral (bounded by
the limits). The QP keeps the pads on the object meanwhile (the grasp
equality and its damping).

Gains and limits are plain attributes (checked in :meth:`check`, which the
constructor calls):

* ``proportional_gain`` ``K_P`` ∈ [0, 1) [-]: the loop w → λ is algebraic
  within a control period, so ``K_P ≥ 1`` would oscillate;
* ``integral_gain`` ``K_I`` ∈ [0, 1000] [1/s]: ``1/K_I`` is the time constant
  with which a constant mismatch is cancelled;
* ``tracking_time`` ``T_t`` ∈ (0, 10] [s];
* ``force_limit`` [N] and ``moment_limit`` [N·m] > 0;
* ``mismatch_filter`` ∈ [0, 1] [s]: ``w`` and ``λ`` are paired in the
  same tick, so a sensor delay makes ``δ̂`` see the plan's own changes; 50 ms
  keeps the cone shift from feeding them back (a 5 ms filter with a 2 ms
  sensor delay dropped the box), while the mismatch of a push settles slower;
* ``contact_force`` ∈ [0, inf) [N].
"""

from __future__ import annotations

import math

import numpy as np

from .exceptions import check_interval
from .pad_load import PadLoadCompensation
from .state import State


class InternalWrenchFeedback:
    """PI loop from measured pad wrenches to the internal-force task's reference.

    :class:`wbc.tasks.InternalForce` drives it: :meth:`update` after each
    step with the tick's measured state and the wrenches the QP planned for
    the period that just ended, :meth:`reference` when it adds its cost.

    Args:
        compensation: Turns the raw F/T readings into the pads' wrenches on
            the object (:class:`~wbc.pad_load.PadLoadCompensation`).

    Keyword Args:
        proportional_gain: ``K_P`` [-].
        integral_gain: ``K_I`` [1/s].
        tracking_time: Anti-windup tracking time ``T_t`` [s].
        force_limit: Largest force component of the correction per contact [N].
        moment_limit: Largest moment component of the correction per contact [N·m].
        mismatch_filter: Time constant of the low-pass on ``w − λ`` [s] (0: none).
        contact_force: Measured normal force [N] below which a pad is out of
            contact and the loop pauses.

    Attributes:
        measured: The pads' wrenches on the object of the last update ``(k, 6)``
            [N, N·m], grasp contact frames.
        mismatch: Filtered ``w_meas − λ`` ``(k, 6)`` [N, N·m] (zeros before
            the first planned step).
        correction: The last saturated correction ``r_ref − r_d`` ``(6k − 6,)``.

    Raises:
        ConfigurationError: If a gain or limit is outside its range.
    """

    def __init__(
        self,
        compensation: PadLoadCompensation,
        *,
        proportional_gain: float = 0.5,
        integral_gain: float = 200.0,
        tracking_time: float = 0.02,
        force_limit: float = 30.0,
        moment_limit: float = 3.0,
        mismatch_filter: float = 0.05,
        contact_force: float = 2.0,
    ) -> None:
        self.compensation = compensation
        self.proportional_gain = proportional_gain
        self.integral_gain = integral_gain
        self.tracking_time = tracking_time
        self.force_limit = force_limit
        self.moment_limit = moment_limit
        self.mismatch_filter = mismatch_filter
        self.contact_force = contact_force
        self.check()
        self.reset()

    def check(self) -> None:
        """Raise :class:`ConfigurationError` naming the first attribute outside its range."""
        for name, low, high, unit, brackets in (
            ("proportional_gain", 0.0, 1.0, "-", "[)"),
            ("integral_gain", 0.0, 1000.0, "1/s", "[]"),
            ("tracking_time", 0.0, 10.0, "s", "(]"),
            ("force_limit", 0.0, math.inf, "N", "(]"),
            ("moment_limit", 0.0, math.inf, "N·m", "(]"),
            ("mismatch_filter", 0.0, 1.0, "s", "[]"),
            ("contact_force", 0.0, math.inf, "N", "[)"),
        ):
            check_interval(name, getattr(self, name), low, high, unit, brackets)

    def reset(self) -> None:
        """Clear the integral, the mismatch and the last reference (a new run or grasp)."""
        self._integral = np.zeros(0)
        self._error = np.zeros(0)
        self._reference: tuple[np.ndarray, np.ndarray] | None = None  # (r_d, r_ref) last asked
        self._key: object = None
        self._t = math.nan
        self.measured = np.zeros((0, 6))
        self.mismatch = np.zeros((0, 6))
        self.correction = np.zeros(0)

    def _fit(self, key: object, rows: np.ndarray) -> None:
        """Start over when the grasp (its internal basis ``rows``) changed."""
        if self._key is not key:
            self.reset()
            self._key = key
            m, n = rows.shape
            self._integral = np.zeros(m)
            self._error = np.zeros(m)
            self.correction = np.zeros(m)
            self.mismatch = np.zeros((n // 6, 6))

    def update(self, state: State, rows: np.ndarray, planned: np.ndarray | None) -> None:
        """Measure the pads and integrate the error of the reference last asked.

        Args:
            state: The tick's state, measured after the last torques acted
                (its ``pad_wrenches`` and ``grasp``).
            rows: The internal basis ``R`` ``(6k − 6, 6k)`` of ``state.grasp``.
            planned: The wrenches ``λ`` ``(k, 6)`` the QP planned for the
                period that just ended; ``None`` when there were none (a
                fallback cycle): the loop then measures but does not integrate.
        """
        self._fit(state.grasp, rows)
        w = self.compensation.update(state)
        self.measured = w
        dt = state.t - self._t
        self._t = state.t
        if self._reference is None or not dt > 0.0:
            return  # nothing was asked yet (or the same tick again)
        r_d, r_ref = self._reference
        if w.shape[0] == 0 or w[:, 2].min() < self.contact_force:
            self._error = np.zeros_like(self._error)  # out of contact: pause
            return
        e = r_d - rows @ w.reshape(-1)
        self._error = e
        if planned is None or planned.shape != w.shape:
            return
        blend = dt / (self.mismatch_filter + dt)
        self.mismatch += blend * ((w - planned) - self.mismatch)
        achieved = rows @ planned.reshape(-1)
        self._integral += dt * (self.integral_gain * e + (achieved - r_ref) / self.tracking_time)

    def reference(self, r_d: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """The corrected reference ``r_ref`` ``(6k − 6,)`` for the target ``r_d`` (module doc).

        Remembers ``(r_d, r_ref)`` for the next :meth:`update`.
        """
        if self._integral.shape != r_d.shape:  # before the first update of this grasp
            self._integral = np.zeros(r_d.shape)
            self._error = np.zeros(r_d.shape)
        raw = self.proportional_gain * self._error + self._integral
        wrench = (rows.T @ raw).reshape(-1, 6)
        limited = wrench.copy()
        np.clip(limited[:, :3], -self.force_limit, self.force_limit, out=limited[:, :3])
        np.clip(limited[:, 3:], -self.moment_limit, self.moment_limit, out=limited[:, 3:])
        if not np.array_equal(limited, wrench):
            raw = rows @ limited.reshape(-1)
            self._integral = raw - self.proportional_gain * self._error
        self.correction = raw
        r_ref = r_d + raw
        self._reference = (r_d.copy(), r_ref)
        return r_ref
