r"""The quadratic program handed to every solver backend.

.. math::

    \min_x \tfrac12 x^T H x + g^T x \quad \text{s.t.}\quad A x = b,\quad l \le C x \le u

One-sided rows use ``l = -inf`` or ``u = +inf``. Assembling a problem is
separate from solving it: the same :class:`QuadraticProgram` can be handed to
any backend in :mod:`wbc.solvers`, or converted to a ``qpsolvers.Problem``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .exceptions import ConfigurationError


@dataclass
class QuadraticProgram:
    """Dense QP ``min ½xᵀHx + gᵀx  s.t.  Ax = b,  l ≤ Cx ≤ u``.

    Attributes:
        H: Hessian, symmetric positive semi-definite, shape ``(n, n)``.
        g: Linear cost, shape ``(n,)``.
        A: Equality matrix, shape ``(n_eq, n)``.
        b: Equality vector, shape ``(n_eq,)``.
        C: Inequality matrix, shape ``(n_in, n)``.
        l: Inequality lower bounds (``-inf`` for none), shape ``(n_in,)``.
        u: Inequality upper bounds (``+inf`` for none), shape ``(n_in,)``.
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray

    @property
    def n(self) -> int:
        """Number of decision variables."""
        return int(self.H.shape[0])

    @property
    def n_eq(self) -> int:
        """Number of equality rows."""
        return int(self.A.shape[0])

    @property
    def n_in(self) -> int:
        """Number of inequality rows."""
        return int(self.C.shape[0])

    def copy(self) -> QuadraticProgram:
        """A deep copy (an assembled problem's arrays are reused by the next tick)."""
        return QuadraticProgram(
            self.H.copy(),
            self.g.copy(),
            self.A.copy(),
            self.b.copy(),
            self.C.copy(),
            self.l.copy(),
            self.u.copy(),
        )

    def check(self) -> None:
        """Raise :class:`ConfigurationError` if shapes disagree or values are not finite."""
        n = self.n
        shapes = {
            "H": (self.H.shape, (n, n)),
            "g": (self.g.shape, (n,)),
            "A": (self.A.shape, (self.A.shape[0], n)),
            "b": (self.b.shape, (self.A.shape[0],)),
            "C": (self.C.shape, (self.C.shape[0], n)),
            "l": (self.l.shape, (self.C.shape[0],)),
            "u": (self.u.shape, (self.C.shape[0],)),
        }
        for name, (got, want) in shapes.items():
            if got != want:
                raise ConfigurationError(f"QP block {name} has shape {got}, expected {want}")
        for name in ("H", "g", "A", "b", "C"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ConfigurationError(f"QP block {name} contains NaN or inf")
        if np.any(np.isnan(self.l)) or np.any(np.isnan(self.u)):
            raise ConfigurationError("QP bounds l/u contain NaN")
        if np.any(self.l > self.u):
            i = int(np.argmax(self.l > self.u))
            raise ConfigurationError(f"QP row {i} has l={self.l[i]} > u={self.u[i]}")

    def to_qpsolvers(self):  # noqa: ANN201 - qpsolvers is imported lazily
        """Convert to a ``qpsolvers.Problem`` (two-sided rows become ``G x ≤ h``)."""
        import qpsolvers

        upper = np.isfinite(self.u)
        lower = np.isfinite(self.l)
        G = np.vstack([self.C[upper], -self.C[lower]])
        h = np.concatenate([self.u[upper], -self.l[lower]])
        return qpsolvers.Problem(
            self.H,
            self.g,
            G if G.shape[0] else None,
            h if G.shape[0] else None,
            self.A if self.n_eq else None,
            self.b if self.n_eq else None,
        )
