r"""The 1-DoF interaction example of seed 000: stable alone, unstable when coupled.

A mass ``m`` with viscous friction ``b`` under PI position control

.. math::

    m \ddot x + b \dot x = F, \qquad F = K_P (R - X) + K_I \int (R - X)\, dt

has the closed loop ``X/R = (K_P s + K_I) / (m s^3 + b s^2 + K_P s + K_I)``. By
Routh–Hurwitz it is stable iff

.. math::

    K_I < \frac{b K_P}{m} .

Coupled rigidly to a second, frictionless mass ``m_2`` the plant becomes
``(m + m_2) s^2 + b s`` and the same controller is stable only while
``K_I < b K_P / (m + m_2)``: a gain that is stable in isolation can be
unstable in interaction. The integral action is not passive (it can store and
release energy the port never received); the passive PD law
``F = K_P (R − X) − K_D \dot X`` (a spring and a damper) is stable with any
``m``, ``m_2 ≥ 0``, because its closed loop
``(m + m_2) s^2 + (b + K_D) s + K_P`` has positive coefficients.

The controllers act on every actuated joint with scalar or per-joint gains.
They use no model term (the slider's friction is MuJoCo joint damping, which
the Pinocchio model and :attr:`wbc.state.State.h` do not contain).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from wbc.controller import Controller
from wbc.exceptions import ConfigurationError
from wbc.gains import check_period, check_vector
from wbc.model import RobotModel
from wbc.state import State


def _gains(value: ArrayLike, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    arr = np.full(n, float(arr)) if arr.ndim == 0 else arr
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigurationError(
            f"{name} must be a finite scalar or ({n},) vector >= 0, "
            f"got {np.asarray(value).tolist()}"
        )
    return arr.copy()


class _JointLaw(Controller):
    def __init__(self, robot: RobotModel, *, reference: ArrayLike | None, dt: float) -> None:
        super().__init__(robot)
        check_period(dt)
        self.dt = float(dt)
        self.reference = (
            None if reference is None else check_vector(reference, robot.na, "reference")
        )

    def set_reference(self, reference: ArrayLike) -> None:
        """Set ``R`` ``(na,)`` [m or rad]."""
        na = self.robot.na
        self.reference = check_vector(np.broadcast_to(reference, (na,)), na, "reference")

    def reset(self, state: State) -> None:
        if self.reference is None:
            self.reference = state.q_actuated.copy()

    def _error(self, state: State) -> np.ndarray:
        if self.reference is None:
            self.reset(state)
        assert self.reference is not None
        return self.reference - state.q_actuated


class PIPosition(_JointLaw):
    """PI position control ``F = K_P (R − X) + K_I ∫ (R − X) dt`` (module doc).

    Args:
        robot: The setup.

    Keyword Args:
        kp: ``K_P`` [N/m or N·m/rad], scalar or ``(na,)``.
        ki: ``K_I`` [N/(m·s) or N·m/(rad·s)], scalar or ``(na,)``.
        reference: ``R`` ``(na,)`` (default: the position at :meth:`reset`).
        dt: Control period [s] (rectangle rule for the integral).

    Attributes:
        integral: ``∫ (R − X) dt`` ``(na,)`` [m·s or rad·s].
    """

    name = "pi_position"

    def __init__(
        self,
        robot: RobotModel,
        *,
        kp: ArrayLike,
        ki: ArrayLike,
        reference: ArrayLike | None = None,
        dt: float = 1e-3,
    ) -> None:
        super().__init__(robot, reference=reference, dt=dt)
        self.kp = _gains(kp, robot.na, "kp")
        self.ki = _gains(ki, robot.na, "ki")
        self.integral = np.zeros(robot.na)

    def reset(self, state: State) -> None:
        super().reset(state)
        self.integral[:] = 0.0

    def compute(self, state: State) -> np.ndarray:
        error = self._error(state)
        self.integral += self.dt * error
        return self.kp * error + self.ki * self.integral


class PDPosition(_JointLaw):
    """Passive PD position control ``F = K_P (R − X) − K_D Ẋ`` (module doc).

    Args:
        robot: The setup.

    Keyword Args:
        kp: ``K_P``, scalar or ``(na,)``.
        kd: ``K_D`` [N·s/m or N·m·s/rad], scalar or ``(na,)``.
        reference: ``R`` ``(na,)`` (default: the position at :meth:`reset`).
        dt: Control period [s] (unused; kept for a uniform interface).
    """

    name = "pd_position"

    def __init__(
        self,
        robot: RobotModel,
        *,
        kp: ArrayLike,
        kd: ArrayLike,
        reference: ArrayLike | None = None,
        dt: float = 1e-3,
    ) -> None:
        super().__init__(robot, reference=reference, dt=dt)
        self.kp = _gains(kp, robot.na, "kp")
        self.kd = _gains(kd, robot.na, "kd")

    def compute(self, state: State) -> np.ndarray:
        return self.kp * self._error(state) - self.kd * state.v_actuated


def pi_stability_limit(mass: float, damping: float, kp: float) -> float:
    """Largest stable integral gain ``K_I = b K_P / m`` of the PI loop on ``m s² + b s``.

    Args:
        mass: ``m`` (for a coupled load, ``m + m₂``) [kg], ``> 0``.
        damping: ``b`` [N·s/m], ``≥ 0``.
        kp: ``K_P`` [N/m], ``≥ 0``.
    """
    if not mass > 0 or damping < 0 or kp < 0:
        raise ConfigurationError(
            f"need mass > 0, damping >= 0, kp >= 0, got {mass!r}, {damping!r}, {kp!r}"
        )
    return damping * kp / mass


def pi_closed_loop_poles(mass: float, damping: float, kp: float, ki: float) -> np.ndarray:
    """Roots of ``m s³ + b s² + K_P s + K_I`` [1/s], sorted by decreasing real part."""
    roots = np.roots([mass, damping, kp, ki])
    return roots[np.argsort(-roots.real)]


def envelope_growth_rate(t: np.ndarray, signal: np.ndarray, *, start: float = 0.0) -> float:
    """Exponential rate ``σ`` [1/s] of an oscillation's envelope, from its peaks.

    Fits ``log |peak| = σ t + c`` (least squares) over the local maxima of
    ``|signal|`` after ``start`` (pass a signal that oscillates about zero,
    e.g. the tracking error): ``σ > 0`` for a growing oscillation, ``σ < 0``
    for a decaying one.

    Raises:
        ConfigurationError: If fewer than three peaks are found.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(signal, dtype=float)
    keep = t >= start
    t, x = t[keep], x[keep]
    a = np.abs(x)
    peaks = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]) & (a[1:-1] > 0)) + 1
    if peaks.size < 3:
        raise ConfigurationError(f"need at least 3 peaks to fit an envelope, found {peaks.size}")
    slope, _ = np.polyfit(t[peaks], np.log(a[peaks]), 1)
    return float(slope)
