r"""Contact wrench cone of each rectangular pad (Caron, Pham, Nakamura, ICRA 2015).

For each grasp contact ``i``, ``U λ_i ≤ 0`` with the 16 rows of
:func:`wbc.wrench_cone.contact_wrench_cone`: friction, centre of pressure and
torsion, coupled. The cone is an inner approximation of the true one:

* the circular friction cone ``μ`` is replaced by the inscribed square
  pyramid ``μ̃ = s μ cos(π/4)`` (``s`` = ``friction_safety``);
* the pad half-sizes are multiplied by ``pad_shrink``.
"""

from __future__ import annotations

import numpy as np

from wbc.constraint import Constraint, Inequality
from wbc.exceptions import ConfigurationError
from wbc.layout import Context
from wbc.wrench_cone import contact_wrench_cone, friction_pyramid, inner_friction_coefficient


class ContactWrenchCone(Constraint):
    """``U λ_i ≤ 0`` for every grasp contact.

    Args:
        friction: Friction coefficient ``μ`` of the pad–object contact [-].

    Keyword Args:
        friction_safety: Factor ``s ∈ (0, 1]`` on the inscribed pyramid.
        pad_shrink: Factor ``∈ (0, 1]`` on the pad half-sizes.
        model: ``"wrench_cone"`` (16 coupled rows) or ``"friction_pyramid"``
            (4 friction rows only, no CoP or torsion limits: for comparison).
    """

    name = "contact_wrench_cone"

    def __init__(
        self,
        friction: float,
        *,
        friction_safety: float = 0.9,
        pad_shrink: float = 0.9,
        model: str = "wrench_cone",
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
        self._rows: tuple = (None, None)  # (key, rows) of the last layout

    def matrix(self, half_length: float, half_width: float) -> np.ndarray:
        """Rows ``U`` for a pad of the given half-sizes [m]."""
        if self.model == "friction_pyramid":
            return friction_pyramid(self.mu)
        return contact_wrench_cone(
            self.mu, self.pad_shrink * half_length, self.pad_shrink * half_width
        )

    def compute(self, ctx: Context) -> Inequality:
        layout = ctx.layout
        key = (ctx.state.grasp, layout.n, self.model, self.mu, self.pad_shrink)
        if self._rows[0] == key:  # fixed while the grasp lasts
            return self._rows[1]
        blocks = []
        for k, contact in enumerate(ctx.state.grasp):
            U = self.matrix(contact.pad.half_length, contact.pad.half_width)
            C = np.zeros((U.shape[0], layout.n))
            C[:, layout.wrench(k)] = U
            blocks.append(C)
        if not blocks:
            return Inequality.empty(layout.n)
        C = np.vstack(blocks)
        self._rows = (key, Inequality.upper(C, np.zeros(C.shape[0])))
        return self._rows[1]
