r"""What a robot measures, and a model of its sensors' faults.

A robot's driver reports, per control cycle, the joint positions and
velocities of its actuated joints and, where force–torque sensors are
fitted, the wrench at each pad: a :class:`Measurement`. It reports nothing
about the grasped object (:mod:`wbc.estimation` estimates that).

:class:`SensorModel` corrupts an exact measurement as real sensors would,
with one random generator seeded once (same seed, same bits):

.. math::

    q_m &= r \,\mathrm{round}\big((q + n_q) / r\big), \quad n_q \sim \mathcal N(0, σ_q^2 I)
    \qquad (q_m = q + n_q \text{ when } r = 0) \\
    v_m &= v + n_v, \quad n_v \sim \mathcal N(0, σ_v^2 I) \\
    f_m &= f + n_f, \quad n_f \sim \mathcal N(0, σ_f^2 I), \qquad
    τ_m = τ + n_τ, \quad n_τ \sim \mathcal N\big(0, (ℓ σ_f)^2 I\big)

with the encoder resolution ``r`` [rad] (a digital encoder reports a
multiple of its step: the quantisation comes last, after the analogue
noise), and the moment noise ``ℓ σ_f`` with ``ℓ =``
:data:`MOMENT_NOISE_ARM` = 0.02 m, about the ratio of torque to force
resolution of compact six-axis sensors (1/752 N·m to 1/16 N ≈ 0.021 m). A
delay of ``d`` cycles hands the controller, at cycle ``k``, the corrupted
reading sampled at cycle ``k − d`` (the first reading until ``d`` have been
taken). A parameter at 0 draws nothing and changes no bit: with all of them
at 0 the measurement passes through as it is.
"""

from __future__ import annotations

from collections import deque
from typing import NamedTuple

import numpy as np

from .exceptions import ConfigurationError, check_count

#: Lever [m] turning the force noise of an F/T sensor into its moment noise
#: (standard deviation ``MOMENT_NOISE_ARM * ft_noise`` [N·m]).
MOMENT_NOISE_ARM = 0.02


class Measurement(NamedTuple):
    """One cycle's reading of the robot's sensors.

    Attributes:
        t: Time the reading was sampled [s].
        q: Actuated joint positions ``(na,)`` [rad or m], in actuator order.
        v: Actuated joint velocities ``(na,)`` [rad/s or m/s], in actuator order.
        wrenches: Per pad (``robot.pads`` order), the wrench the pad applies to
            what it touches, in the pad site's frame about its origin, force
            first, ``(P, 6)`` [N, N·m]; ``(0, 6)`` where no F/T sensor is fitted.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    wrenches: np.ndarray


class SensorModel:
    """Gaussian noise, encoder quantisation and a delay on a :class:`Measurement`.

    Keyword Args:
        joint_noise_q: Standard deviation of the joint position noise [rad].
        joint_noise_v: Standard deviation of the joint velocity noise [rad/s].
        ft_noise: Standard deviation of the F/T force noise [N] (moments:
            ``MOMENT_NOISE_ARM * ft_noise`` [N·m]).
        delay: Cycles between sampling and the controller's reading (≥ 0).
        encoder_resolution: Step of the joint position encoders [rad] (0: none).
        seed: Seed of the noise generator.

    Raises:
        ConfigurationError: If a value is negative, not finite, or ``delay`` is
            not an integer.
    """

    def __init__(
        self,
        *,
        joint_noise_q: float = 0.0,
        joint_noise_v: float = 0.0,
        ft_noise: float = 0.0,
        delay: int = 0,
        encoder_resolution: float = 0.0,
        seed: int = 0,
    ) -> None:
        values = dict(
            joint_noise_q=joint_noise_q,
            joint_noise_v=joint_noise_v,
            ft_noise=ft_noise,
            encoder_resolution=encoder_resolution,
        )
        for name, value in values.items():
            if not (np.isfinite(value) and value >= 0.0):
                raise ConfigurationError(f"{name} = {value!r} must be finite and >= 0")
        delay = check_count("delay", delay, 0, "cycles")
        self.joint_noise_q = float(joint_noise_q)  # [rad]
        self.joint_noise_v = float(joint_noise_v)  # [rad/s]
        self.ft_noise = float(ft_noise)  # [N]
        self.delay = delay  # [cycles]
        self.encoder_resolution = float(encoder_resolution)  # [rad]
        self.seed = int(seed)
        self.reset()

    def reset(self) -> None:
        """Forget the readings in the delay line and restart the noise from the seed."""
        self._rng = np.random.default_rng(self.seed)
        self._line: deque[Measurement] = deque(maxlen=self.delay + 1)

    @property
    def ideal(self) -> bool:
        """Whether the model changes nothing (every parameter 0)."""
        return not (
            self.joint_noise_q
            or self.joint_noise_v
            or self.ft_noise
            or self.delay
            or self.encoder_resolution
        )

    def __call__(self, exact: Measurement) -> Measurement:
        """The reading the controller gets this cycle, given this cycle's exact one.

        Call once per control cycle: the delay counts calls. An :attr:`ideal`
        model returns ``exact`` itself.
        """
        if self.ideal:
            return exact
        q, v, wrenches = exact.q, exact.v, exact.wrenches
        rng = self._rng
        if self.joint_noise_q:
            q = q + self.joint_noise_q * rng.standard_normal(q.shape)
        if self.encoder_resolution:
            r = self.encoder_resolution
            q = r * np.round(q / r)
        if self.joint_noise_v:
            v = v + self.joint_noise_v * rng.standard_normal(v.shape)
        if self.ft_noise and wrenches.size:
            noise = self.ft_noise * rng.standard_normal(wrenches.shape)
            noise[:, 3:] *= MOMENT_NOISE_ARM
            wrenches = wrenches + noise
        reading = Measurement(exact.t, q, v, wrenches)
        if not self.delay:
            return reading
        line = self._line
        line.append(reading)
        return line[0]
