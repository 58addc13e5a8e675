r"""Grip reflex: the squeeze follows the load the pads measure (grip–load coupling).

A person holding an object raises the grip force within tens of
milliseconds when the load on the fingertips grows and lets it fall back
slowly once the load is gone (grip–load force coupling, Johansson &
Westling); a robot hand with fingertip F/T sensors can do the same with
explicit force control on the measured contact wrenches (seed 002). Here
the measured wrench each pad applies to the object,
``w_i = (f_x, f_y, f_z, τ_x, τ_y, τ_z)`` in its grasp contact frame (the
output of :class:`wbc.pad_load.PadLoadCompensation`, never the simulator's
contact list), gives the normal force the pad needs to carry its
tangential force and its torsion inside the friction cone with a margin
``m``:

.. math::

    F_i = \frac{1}{1 - m} \max\Big( \frac{\lVert f_{t,i} \rVert}{\mu_s},\;
          \frac{|τ_{z,i}| + Y_i |f_{x,i}| + X_i |f_{y,i}|}{\mu_s (X_i + Y_i)} \Big),
    \qquad \mu_s = s\,\mu,

with ``s`` the friction safety factor on the controller's ``μ`` (the
circular Coulomb cone for the force) and ``X_i, Y_i`` the pad's
half-sizes. The second term is the torsion rows of the contact wrench cone
(:func:`wbc.wrench_cone.contact_wrench_cone`, rows 8–15) with the pressure
centred: torsion and tangential force share the pad's friction. The centre
of pressure is not the reflex's: a pad tipped by opposing moments from the
arms needs its moments corrected (:mod:`wbc.force_control`), and squeezing
harder against a torque limit would take from the arms what holds the
object up. ``F_i`` is the smallest normal force at which both ratios are
at most ``1 − m`` (the gauge of the cone-margin metric).

Raising the squeeze by ``Δ`` raises each pad's normal force by ``Δ`` (for
opposed pads the squeeze direction of the internal wrenches has equal
normal components), so the squeeze that gives every pad its ``F_i`` is

.. math::

    s^\star = \bar f_z + \max_i (F_i - f_{z,i}), \qquad
    \bar f_z = \tfrac1k \textstyle\sum_i f_{z,i},

algebraic in the tick's measurement: a normal force that lags its command
does not wind ``s*`` up. While a pad slides its tangential force is
``μ f_z`` with the true ``μ``, and ``s*`` exceeds the measured squeeze by
the factor ``μ / (μ_s (1 − m))``: the target climbs every tick until the
pads stick. The reflex holds the largest ``s*`` (peak hold) and lets its
excess over the setpoint ``s_d`` decay with the time constant ``T_d``:

.. math::

    h_k = \max\big(s_d + (h_{k-1} - s_d)\, e^{-\Delta t / T_d},\; s^\star_k\big)
    \ \text{if } h_{k-1} > s_d, \text{ else } s^\star_k, \qquad
    s_{ref} = \max\big(s_d,\; \min(h_k,\; s_{\max})\big),

so the target rises at once to what the load needs, at most to ``s_max``
(the QP's torque rows bound what the arms can give beyond that), returns to
the setpoint with ``T_d`` once the load is gone, and is the setpoint itself
whenever that already covers the load (a held value below the setpoint is
forgotten, so a setpoint lowered later, a release, is not held up by an
old load). The reflex acts only in contact:
while a pad measures less than ``contact_force`` no new ``s*`` is taken
(the ratio of a vanishing normal force means nothing), and the held one
keeps decaying. So on a tick without F/T readings (``State.pad_wrenches``
empty: a loop that passes none): the target returns to the setpoint as the
held value decays.

Settings are plain attributes, checked by :meth:`GripReflex.check` (the
constructor calls it):

* ``friction`` ``μ`` > 0 [-] and ``friction_safety`` ``s`` ∈ (0, 1] [-]: the
  controller's friction and safety factor (those of the contact cone);
* ``margin`` ``m`` ∈ [0, 1) [-]: the margin kept (0.2: the cone-margin
  metric's bound);
* ``maximum_squeeze`` ``s_max`` > 0 [N];
* ``decay_time`` ``T_d`` ∈ (0, 60] [s];
* ``contact_force`` ≥ 0 [N].
"""

from __future__ import annotations

import math

import numpy as np

from .exceptions import check_interval
from .jit import kernel, read_only, warms
from .pad_load import PadLoadCompensation
from .state import State

#: :attr:`GripReflex.measured` of a tick without F/T readings
_NO_READING = read_only(np.zeros((0, 6)))


class GripReflex:
    """Peak-hold squeeze target from the pads' measured wrenches (module docstring).

    :class:`wbc.tasks.InternalForce` drives it: :meth:`update` after each
    step with the tick's measured state, :meth:`target` when it sets the
    squeeze row's target.

    Args:
        compensation: Turns the raw F/T readings into the pads' wrenches on
            the object (:class:`~wbc.pad_load.PadLoadCompensation`).
        friction: The controller's friction coefficient ``μ`` [-].

    Keyword Args:
        friction_safety: Factor ``s`` on ``μ`` [-].
        margin: Margin ``m`` kept [-].
        maximum_squeeze: ``s_max`` [N].
        decay_time: ``T_d`` [s].
        contact_force: Measured normal force [N] below which a pad is out of
            contact and no new ``s*`` is taken.

    Attributes:
        measured: The pads' wrenches on the object of the last update ``(k, 6)``
            [N, N·m], grasp contact frames.
        required: ``s*`` of the last update in contact [N] (``nan`` before one).
        held: The held squeeze ``h`` [N] (0 before any).

    Raises:
        ConfigurationError: If a setting is outside its range.
    """

    def __init__(
        self,
        compensation: PadLoadCompensation,
        friction: float,
        *,
        friction_safety: float = 0.9,
        margin: float = 0.2,
        maximum_squeeze: float = 80.0,
        decay_time: float = 0.5,
        contact_force: float = 2.0,
    ) -> None:
        self.compensation = compensation
        self.friction = friction
        self.friction_safety = friction_safety
        self.margin = margin
        self.maximum_squeeze = maximum_squeeze
        self.decay_time = decay_time
        self.contact_force = contact_force
        self.check()
        self.reset()

    def check(self) -> None:
        """Raise :class:`ConfigurationError` naming the first setting outside its range."""
        for name, low, high, unit, brackets in (
            ("friction", 0.0, math.inf, "-", "()"),
            ("friction_safety", 0.0, 1.0, "-", "(]"),
            ("margin", 0.0, 1.0, "-", "[)"),
            ("maximum_squeeze", 0.0, math.inf, "N", "()"),
            ("decay_time", 0.0, 60.0, "s", "(]"),
            ("contact_force", 0.0, math.inf, "N", "[)"),
        ):
            check_interval(
                name, getattr(self, name), low, high, unit, brackets, prefix="grip reflex "
            )

    def reset(self) -> None:
        """Forget the held squeeze and the last measurement (a new run or grasp)."""
        self.held = 0.0
        self.required = math.nan
        self.measured = np.zeros((0, 6))
        self._setpoint = 0.0  # s_d of the last target asked [N]
        self._t = math.nan
        self._grasp: tuple = ()
        self._half_sizes = np.zeros((0, 2))

    @property
    def mu(self) -> float:
        """``μ_s = s μ`` [-], the friction the reflex keeps the pads within."""
        return float(self.friction_safety) * float(self.friction)

    def update(self, state: State) -> None:
        """Measure the pads of ``state`` and update the held squeeze (module doc).

        Args:
            state: The tick's state, measured after the last torques acted
                (its ``pad_wrenches``, none or one row per pad, and ``grasp``).

        Raises:
            ConfigurationError: If ``state.pad_wrenches`` has rows but not one per pad.
        """
        if state.grasp is not self._grasp:
            self.reset()
            self._grasp = state.grasp
            self._half_sizes = np.array(
                [(c.pad.half_length, c.pad.half_width) for c in state.grasp], dtype=float
            ).reshape(-1, 2)
        # a tick without F/T readings (a loop that passes none): no new s*, as out of contact
        w = self.compensation.update(state) if state.pad_wrenches.shape[0] else _NO_READING
        w = self.measured = read_only(w)  # the one kind the warm-up compiles
        dt = state.t - self._t
        if not math.isnan(self._t) and not dt > 0.0:
            return  # the same tick again
        self._t = state.t
        s_d = self._setpoint
        if self.held <= s_d:
            self.held = 0.0  # the setpoint covers it: nothing to hold (nor after it falls)
        elif not math.isnan(dt):
            self.held = s_d + (self.held - s_d) * math.exp(-dt / self.decay_time)
        required = reflex_squeeze(
            w, self._half_sizes, self.mu, float(self.margin), float(self.contact_force)
        )
        if required == required:  # nan: out of contact (or no reading): hold and decay
            self.required = required
            self.held = max(self.held, required)

    def target(self, setpoint: float) -> float:
        """The squeeze target ``s_ref`` [N] for the setpoint ``s_d`` [N] (module doc).

        Remembers ``s_d`` for the next :meth:`update`.
        """
        self._setpoint = float(setpoint)
        return max(self._setpoint, min(self.held, float(self.maximum_squeeze)))


# ---------------------------------------------------------------- kernels


@kernel
def reflex_squeeze(
    wrenches: np.ndarray,
    half_sizes: np.ndarray,
    mu: float,
    margin: float,
    contact_force: float,
) -> float:
    r"""The squeeze ``s* = f̄_z + max_i (F_i − f_z,i)`` [N] that gives every pad the
    normal force ``F_i`` its measured wrench needs (module doc); with one pad,
    ``F_1`` itself.

    Args:
        wrenches: Measured wrenches the pads apply ``(k, 6)`` [N, N·m], contact frames.
        half_sizes: Pad half-sizes ``(k, 2)`` ``(X, Y)`` [m].
        mu: Friction coefficient ``μ_s`` of the circular cone, > 0 [-].
        margin: Margin ``m`` ∈ [0, 1) kept [-].
        contact_force: Normal force [N] below which a pad is out of contact.

    Returns:
        ``s*``, or ``nan`` when there is no pad, a wrench is not finite or a
        pad's ``f_z`` is below ``contact_force`` (out of contact:
        :class:`GripReflex` takes no new ``s*``).
    """
    k = wrenches.shape[0]
    if k == 0:
        return np.nan
    total, deficit = 0.0, -np.inf
    for i in range(k):
        for c in range(6):
            if not np.isfinite(wrenches[i, c]):
                return np.nan
        fz = wrenches[i, 2]
        if fz < contact_force:
            return np.nan
        fx, fy = abs(wrenches[i, 0]), abs(wrenches[i, 1])
        X, Y = half_sizes[i, 0], half_sizes[i, 1]
        friction = np.sqrt(fx * fx + fy * fy) / mu
        torsion = (abs(wrenches[i, 5]) + Y * fx + X * fy) / (mu * (X + Y))
        need = max(friction, torsion) / (1.0 - margin)
        total += fz
        deficit = max(deficit, need - fz)
    return total / k + deficit


@warms
def _warm_up() -> None:
    measured = read_only(np.zeros((2, 6)))  # as GripReflex.update hands them over
    reflex_squeeze(measured, np.full((2, 2), 0.05), 0.72, 0.2, 2.0)
