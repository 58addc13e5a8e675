"""Constraint base class: a constraint adds rows on ``x``.

A constraint returns an :class:`Equality` ``A x = b`` or an
:class:`Inequality` ``l ≤ C x ≤ u`` (``±inf`` for one-sided rows). "No
rows" is an empty value, never ``None``.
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

    def after_step(self, ctx: Context, info: object) -> None:  # noqa: B027 - optional hook
        """Called after each simulation step with measured quantities (e.g. energy tank)."""
