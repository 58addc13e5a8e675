r"""Time scalings of reference trajectories.

A path ``x(s)`` from ``x_0`` to ``x_1`` is followed over a duration ``T`` as
``x(t) = x_0 + s(t/T) (x_1 − x_0)``; its velocity and acceleration are
``ṡ (x_1 − x_0)/T`` and ``s̈ (x_1 − x_0)/T²``. The minimum-jerk scaling
(Flash & Hogan 1985; Lynch & Park §9.2.2) is the quintic

.. math::

    s(u) = 10 u^3 - 15 u^4 + 6 u^5, \qquad u \in [0, 1],

with zero velocity and acceleration at both ends.
"""

from __future__ import annotations


def min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk scaling at ``s`` (clipped to ``[0, 1]``): value, first and second
    derivative with respect to ``s`` [-]."""
    s = min(max(s, 0.0), 1.0)
    return (
        10 * s**3 - 15 * s**4 + 6 * s**5,
        30 * s**2 - 60 * s**3 + 30 * s**4,
        60 * s - 180 * s**2 + 120 * s**3,
    )
