"""Constraint base class: a constraint adds rows on ``x``.

A constraint returns an :class:`Equality` ``A x = b`` or an
:class:`Inequality` ``l ≤ C x ≤ u`` (``±inf`` for one-sided rows). "No
rows" is an empty value, never ``None``.

An :class:`InequalityConstraint` also writes its rows straight into the
assembled QP's buffers (:meth:`~InequalityConstraint.compute_into`), which
spares the copy; the built-in constraints are all of this kind.
"""

from __future__ import annotations

import abc
from typing import NamedTuple

import numpy as np

from .layout import Context


class Equality(NamedTuple):
    """Rows ``A x = b``; ``A`` is ``(m, n)``, ``b`` is ``(m,)``."""

    A: np.ndarray
    b: np.ndarray


class Inequality(NamedTuple):
    """Rows ``l ≤ C x ≤ u``; ``C`` is ``(m, n)``, ``l``, ``u`` are ``(m,)``."""

    C: np.ndarray
    l: np.ndarray
    u: np.ndarray

    @classmethod
    def upper(cls, C: np.ndarray, u: np.ndarray) -> Inequality:
        """Rows ``C x ≤ u``."""
        return cls(C, np.full(C.shape[0], -np.inf), u)

    @classmethod
    def empty(cls, n: int) -> Inequality:
        """No rows."""
        return cls(np.zeros((0, n)), np.zeros(0), np.zeros(0))


class Constraint(abc.ABC):
    """Rows of the QP.

    Attributes:
        name: Name used in logs.
    """

    name: str = "constraint"

    @abc.abstractmethod
    def compute(self, ctx: Context) -> Equality | Inequality:
        """The constraint's rows at this tick."""

    def reset(self, ctx: Context) -> None:  # noqa: B027 - optional hook
        """Called once when the controller starts."""

    def torque_limit(self, robot_limit: np.ndarray) -> np.ndarray | None:
        """The actuator torques ``(na,)`` [N·m] this constraint keeps within, given the
        hardware's ``robot_limit``; ``None`` if it limits none. The controller
        clips and falls back within the smallest of these (its
        :attr:`~wbc.controller.Controller.torque_limit`)."""
        return None

    def after_step(self, ctx: Context, info: object) -> None:  # noqa: B027 - optional hook
        """Called after each simulation step with measured quantities (e.g. energy tank)."""


class InequalityConstraint(Constraint):
    """A constraint of inequality rows that it can write in place.

    Subclasses say how many rows they have at a tick (:meth:`row_count`) and
    write them (:meth:`compute_into`); :meth:`compute` returns the same rows
    in new arrays (for inspection and tests).
    :class:`wbc.formulation.Formulation` lays out the rows from the counts
    and has each such constraint write into views of the QP's buffers; the
    rows of any other constraint are copied in from its :meth:`compute`.
    """

    @abc.abstractmethod
    def row_count(self, ctx: Context) -> int:
        """Number of rows at this tick (no side effect; may be called more than once)."""

    @abc.abstractmethod
    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        """Do the tick's work of :meth:`compute` and write its rows ``l ≤ C x ≤ u``.

        Args:
            ctx: The tick.
            C: ``(m, n)`` with ``m =`` :meth:`row_count`.
            l, u: ``(m,)``.

        The formulation passes the same views every tick while the QP's
        layout holds; they then still hold what this constraint wrote at the
        previous tick (nothing else writes them), so rows that did not
        change need not be written again. New views (after a new layout)
        are zero. A constraint does its tick's work (e.g. the energy tank's
        booking) in exactly one of :meth:`compute` and this method per tick.
        """

    def compute(self, ctx: Context) -> Inequality:
        m = self.row_count(ctx)
        rows = Inequality(np.zeros((m, ctx.layout.n)), np.zeros(m), np.zeros(m))
        self.compute_into(ctx, *rows)
        return rows
