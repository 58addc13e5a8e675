r"""Contact wrench cone of each rectangular pad (Caron, Pham, Nakamura, ICRA 2015).

For each grasp contact ``i``, ``U λ_i ≤ 0`` with the 16 rows of
:func:`wbc.wrench_cone.contact_wrench_cone`: friction, centre of pressure and
torsion, coupled. The cone is an inner approximation of the true one:

* the circular friction cone ``μ`` is replaced by the inscribed square
  pyramid ``μ̃ = s μ cos(π/4)`` (``s`` = ``friction_safety``);
* the pad half-sizes are multiplied by ``pad_shrink``.

With pad force–torque feedback (keyword ``feedback``, an
:class:`~wbc.force_control.InternalWrenchFeedback`), the rows bound the
wrench the pad is predicted to really apply, the plan plus the measured
mismatch ``δ̂_i`` of the feedback: ``U (λ_i + δ̂_i) ≤ 0``, i.e. ``U λ_i ≤ −U δ̂_i``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wbc.constraint import InequalityConstraint
from wbc.exceptions import ConfigurationError
from wbc.layout import Context
from wbc.wrench_cone import contact_wrench_cone, friction_pyramid, inner_friction_coefficient

if TYPE_CHECKING:
    from wbc.force_control import InternalWrenchFeedback


class ContactWrenchCone(InequalityConstraint):
    """``U λ_i ≤ 0`` for every grasp contact.

    Args:
        friction: Friction coefficient ``μ`` of the pad–object contact [-].

    Keyword Args:
        friction_safety: Factor ``s ∈ (0, 1]`` on the inscribed pyramid.
        pad_shrink: Factor ``∈ (0, 1]`` on the pad half-sizes.
        model: ``"wrench_cone"`` (16 coupled rows) or ``"friction_pyramid"``
            (4 friction rows only, no CoP or torsion limits: for comparison).
        feedback: Measured mismatch ``δ̂`` (its ``mismatch``, ``(k, 6)``) that
            shifts the rows; ``None``: they bound the plan ``λ``.
    """

    name = "contact_wrench_cone"

    def __init__(
        self,
        friction: float,
        *,
        friction_safety: float = 0.9,
        pad_shrink: float = 0.9,
        model: str = "wrench_cone",
        feedback: InternalWrenchFeedback | None = None,
    ) -> None:
        if not np.isfinite(friction) or friction <= 0:
            raise ConfigurationError(f"friction must be > 0, got {friction!r}")
        if not 0 < friction_safety <= 1:
            raise ConfigurationError(f"friction_safety must be in (0, 1], got {friction_safety!r}")
        if not 0 < pad_shrink <= 1:
            raise ConfigurationError(f"pad_shrink must be in (0, 1], got {pad_shrink!r}")
        if model not in ("wrench_cone", "friction_pyramid"):
            raise ConfigurationError(
                f"model must be 'wrench_cone' or 'friction_pyramid', got {model!r}"
            )
        self.friction = float(friction)
        self.mu = inner_friction_coefficient(friction, n_facets=4, safety=friction_safety)
        self.pad_shrink = float(pad_shrink)
        self.model = model
        self.feedback = feedback
        self._rows: tuple = (None, None)  # (key, C) of the last layout
        self._written: tuple = (None, None)  # (view, C): the rows last written into that view

    def matrix(self, half_length: float, half_width: float) -> np.ndarray:
        """Rows ``U`` for a pad of the given half-sizes [m]."""
        if self.model == "friction_pyramid":
            return friction_pyramid(self.mu)
        return contact_wrench_cone(
            self.mu, self.pad_shrink * half_length, self.pad_shrink * half_width
        )

    def _rows_of(self, ctx: Context) -> np.ndarray:
        """``C`` of all contacts ``(m, n)``, fixed while the grasp and the settings last."""
        layout = ctx.layout
        key = (ctx.state.grasp, layout.n, self.model, self.mu, self.pad_shrink)
        if self._rows[0] != key:
            blocks = [np.zeros((0, layout.n))]
            for k, contact in enumerate(ctx.state.grasp):
                U = self.matrix(contact.pad.half_length, contact.pad.half_width)
                blocks.append(np.zeros((U.shape[0], layout.n)))
                blocks[-1][:, layout.wrench(k)] = U
            self._rows = (key, np.vstack(blocks))
        return self._rows[1]

    def row_count(self, ctx: Context) -> int:
        return self._rows_of(ctx).shape[0]

    def compute_into(self, ctx: Context, C: np.ndarray, l: np.ndarray, u: np.ndarray) -> None:
        rows = self._rows_of(ctx)
        written_to, written = self._written
        if self.feedback is not None:
            self._shift(ctx, rows, u)
        if written_to is C and written is rows:  # these views already hold these rows
            return
        C[:] = rows
        l[:] = -np.inf
        if self.feedback is None:
            u[:] = 0.0
        self._written = (C, rows)

    def _shift(self, ctx: Context, rows: np.ndarray, u: np.ndarray) -> None:
        """``u = −U δ̂`` per contact, from the feedback's mismatch (zero before it has one)."""
        mismatch = self.feedback.mismatch  # type: ignore[union-attr]
        layout = ctx.layout
        if mismatch.shape != (layout.n_contacts, 6):
            u[:] = 0.0
            return
        u[:] = -(rows[:, layout.wrenches] @ mismatch.reshape(-1))
