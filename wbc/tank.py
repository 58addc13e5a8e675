"""The energy tank's books, shared by the tank and the springs it pays for.

A task whose virtual spring gains energy by a change no decision variable
controls (a moving reference, a stiffness ramp) asks the tank first: the
:class:`EnergyGate` returns the share of the request the tank can pay and
books it as granted for this tick. :class:`wbc.constraints.EnergyTank`
owns the gate, keeps its level in it and hands it to its springs as their
``energy_gate``.

The books are one NumPy record of named fields (:data:`BOOKS`: the level
``T``, its floor ``T_min``, the margin ``δ``, what was granted this tick and
the springs' energy at the last booking), so a task written in Python calls
the gate and a built-in task's kernel
(:func:`wbc.tasks.object_impedance.object_impedance`) draws on the same books
inside its kernel (:func:`gate_energy`, which reads ``books[0].level``):
both see one tank.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel, warms

#: The fields of the tank's books [J]: the level ``T``, the floor ``T_min``, the
#: zero-order-hold margin ``δ``, what the gate granted this tick, and the
#: springs' energy ``V`` at the tank's last booking.
BOOKS = np.dtype(
    [
        ("level", "f8"),
        ("floor", "f8"),
        ("margin", "f8"),
        ("granted", "f8"),
        ("spring_energy", "f8"),
    ]
)


def new_books(level: float = 0.0, floor: float = 0.0, margin: float = 0.0) -> np.ndarray:
    """Books of one tank: a ``(1,)`` array of :data:`BOOKS` (kernels write ``books[0]``)."""
    books = np.zeros(1, dtype=BOOKS)
    books[0]["level"], books[0]["floor"], books[0]["margin"] = level, floor, margin
    return books


class EnergyGate:
    """Grants spring-energy increases out of a tank, within one tick.

    Args:
        level: Tank level ``T`` [J].
        floor: ``T_min`` [J].
        margin: ``δ`` [J]; the gate keeps ``2 δ`` above the floor for the
            zero-order-hold error of the tank row.

    Attributes:
        books: The tank's books, ``(1,)`` of :data:`BOOKS` [J].
    """

    def __init__(self, level: float, floor: float, margin: float) -> None:
        self.books = new_books(level, floor, margin)

    def __call__(self, energy: float) -> float:
        """Share ``∈ [0, 1]`` of a requested spring-energy increase [J] the tank pays.

        Releasing energy (``energy ≤ 0``) is always granted. What is granted
        is booked, so later requests in the same tick see less.
        """
        return gate_energy(self.books, float(energy))

    @property
    def level(self) -> float:
        """Tank level ``T`` [J]."""
        return float(self.books[0]["level"])

    @level.setter
    def level(self, value: float) -> None:
        self.books[0]["level"] = value

    @property
    def floor(self) -> float:
        """``T_min`` [J]."""
        return float(self.books[0]["floor"])

    @property
    def margin(self) -> float:
        """``δ`` [J]."""
        return float(self.books[0]["margin"])

    @property
    def granted(self) -> float:
        """Energy granted since the last :meth:`new_tick` [J]."""
        return float(self.books[0]["granted"])

    def new_tick(self) -> None:
        """Start a tick: nothing granted yet."""
        self.books[0]["granted"] = 0.0


# ---------------------------------------------------------------- kernels


@kernel
def gate_energy(books: np.ndarray, energy: float) -> float:
    """Share ``∈ [0, 1]`` of a spring-energy increase the tank pays (:class:`wbc.tank.EnergyGate`).

    ``books[0]`` (:data:`BOOKS`): the level, its floor, the zero-order-hold
    margin and what was already granted this tick (updated).
    """
    if energy <= 0.0:
        return 1.0
    b = books[0]
    available = b.level - b.granted - b.floor - 2.0 * b.margin
    fraction = min(max(available / energy, 0.0), 1.0)
    b.granted += fraction * energy
    return fraction


@warms
def _warm_up() -> None:
    gate_energy(new_books(1.0), 0.5)
