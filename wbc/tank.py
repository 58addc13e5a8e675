"""The energy tank's books, shared by the tank and the springs it pays for.

A task whose virtual spring gains energy by a change no decision variable
controls (a moving reference, a stiffness ramp) asks the tank first: the
:class:`EnergyGate` returns the share of the request the tank can pay and
books it as granted for this tick. :class:`wbc.constraints.EnergyTank`
owns the gate, keeps its level in it and hands it to its springs as their
``energy_gate``.

The books are one float array, ``(T, T_min, δ, granted)``, so a task written
in Python calls the gate and a built-in task's kernel
(:func:`wbc.tasks.object_impedance.object_impedance`) draws on the same books inside its
kernel (:func:`wbc.tank.gate_energy`): both see one tank.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel, warms

#: Index of each entry of :attr:`EnergyGate.books`.
LEVEL, FLOOR, MARGIN, GRANTED = range(4)


class EnergyGate:
    """Grants spring-energy increases out of a tank, within one tick.

    Args:
        level: Tank level ``T`` [J].
        floor: ``T_min`` [J].
        margin: ``δ`` [J]; the gate keeps ``2 δ`` above the floor for the
            zero-order-hold error of the tank row.

    Attributes:
        books: ``(T, T_min, δ, granted)`` [J], float64 ``(4,)``.
    """

    def __init__(self, level: float, floor: float, margin: float) -> None:
        self.books = np.array([level, floor, margin, 0.0])

    def __call__(self, energy: float) -> float:
        """Share ``∈ [0, 1]`` of a requested spring-energy increase [J] the tank pays.

        Releasing energy (``energy ≤ 0``) is always granted. What is granted
        is booked, so later requests in the same tick see less.
        """
        return gate_energy(self.books, float(energy))

    @property
    def granted(self) -> float:
        """Energy granted since the last :meth:`new_tick` [J]."""
        return float(self.books[GRANTED])

    def new_tick(self) -> None:
        """Start a tick: nothing granted yet."""
        self.books[GRANTED] = 0.0


# ---------------------------------------------------------------- kernels


@kernel
def gate_energy(books: np.ndarray, energy: float) -> float:
    """Share ``∈ [0, 1]`` of a spring-energy increase the tank pays (:class:`wbc.tank.EnergyGate`).

    ``books = (T, T_min, δ, granted)``: the tank level, its floor, the
    zero-order-hold margin and what was already granted this tick (updated).
    """
    if energy <= 0.0:
        return 1.0
    available = books[0] - books[3] - books[1] - 2.0 * books[2]
    fraction = min(max(available / energy, 0.0), 1.0)
    books[3] += fraction * energy
    return fraction


@warms
def _warm_up() -> None:
    gate_energy(np.array([1.0, 0.0, 0.0, 0.0]), 0.5)
