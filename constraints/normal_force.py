"""Bounds on the normal force of each grasp contact: ``f_min ≤ f_z,i ≤ f_max``."""

from __future__ import annotations

import numpy as np

from wbc.constraint import InequalityConstraint
from wbc.exceptions import ConfigurationError
from wbc.layout import Context
from wbc.wrench_cone import FZ


class NormalForceLimits(InequalityConstraint):
    """Unilateral contact with a minimum (and optional maximum) normal force.

    Args:
        minimum: ``f_min ≥ 0`` [N].

    Keyword Args:
        maximum: ``f_max > f_min`` [N] (``inf`` for none).
    """

    name = "normal_force"

    def __init__(self, minimum: float = 1.0, *, maximum: float = np.inf) -> None:
        if not np.isfinite(minimum) or minimum < 0:
            raise ConfigurationError(f"minimum normal force must be >= 0, got {minimum!r}")
        if not maximum > minimum:
            raise ConfigurationError(
                f"maximum normal force {maximum!r} must exceed the minimum {minimum!r}"
            )
        self.minimum = float(minimum)
        self.maximum = float(maximum)
        self._rows: tuple = (None, None)  # (key, (C, l, u)) of the last layout
        self._written: tuple = (None, None)  # (view, rows): the rows last written into that view

    def _rows_of(self, ctx: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(C, l, u)``, fixed while the grasp and the limits last."""
        layout = ctx.layout
        key = (layout.n, layout.contact_names, self.minimum, self.maximum)
        if self._rows[0] != key:
            k = layout.n_contacts
            C = np.zeros((k, layout.n))
            for i in range(k):
                C[i, layout.wrench(i).start + FZ] = 1.0
            self._rows = (key, (C, np.full(k, self.minimum), np.full(k, self.maximum)))
        return self._rows[1]

    def row_count(self, ctx: Context) -> int:
        return ctx.layout.n_contacts

    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        rows = self._rows_of(ctx)
        written_to, written = self._written
        if written_to is C and written is rows:  # these views already hold these rows
            return
        C[:], l[:], u[:] = rows
        self._written = (C, rows)
