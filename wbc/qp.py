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


@dataclass(frozen=True)
class QuadraticProgram:
    """Dense QP ``min ½xᵀHx + gᵀx  s.t.  Ax = b,  l ≤ Cx ≤ u``.

    The blocks' shapes are checked when the problem is made (a backend's
    compiled code trusts them), and the blocks cannot be replaced afterwards
    (their values can be overwritten in place, as the assembly does every tick).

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

    def __post_init__(self) -> None:
        self.check_shapes()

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

    def check_shapes(self) -> None:
        """Raise :class:`ConfigurationError` naming the first block whose shape disagrees."""
        for name in ("H", "g", "A", "b", "C", "l", "u"):
            block = getattr(self, name)
            if not isinstance(block, np.ndarray):
                raise ConfigurationError(
                    f"QP block {name} must be a numpy array, got {type(block).__name__}"
                )
        H, A, C = self.H.shape, self.A.shape, self.C.shape
        n = H[0] if len(H) == 2 else -1
        m_eq = A[0] if len(A) == 2 else -1
        m_in = C[0] if len(C) == 2 else -1
        shapes = {
            "H": (H, (n, n)),
            "g": (self.g.shape, (n,)),
            "A": (A, (m_eq, n)),
            "b": (self.b.shape, (m_eq,)),
            "C": (C, (m_in, n)),
            "l": (self.l.shape, (m_in,)),
            "u": (self.u.shape, (m_in,)),
        }
        for name, (got, want) in shapes.items():
            if got != want:
                raise ConfigurationError(f"QP block {name} has shape {got}, expected {want}")

    def check(self) -> None:
        """Raise :class:`ConfigurationError` if shapes disagree or values are not finite."""
        self.check_shapes()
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
