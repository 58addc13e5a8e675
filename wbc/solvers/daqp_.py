"""The ``"daqp"`` backend: DAQP's dual active-set method through one persistent model."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..qp import QuadraticProgram
from .base import (
    SOLVED,
    Solver,
    SolverResult,
    _check_positive,
    _check_positive_int,
    _check_settings,
    _check_shapes,
)


class DaqpSolver(Solver):
    """DAQP (dual active set), called directly through a persistent ``daqp.Model``.

    Equalities and inequalities are stacked as ``[A; C]`` with DAQP's
    equality sense on the ``A`` rows; ``±inf`` bounds are passed as they are.
    The model is set up on the first solve and whenever ``(n, n_eq, n_in)``
    changes; later solves ``update`` its data and re-solve from the previous
    working set. The multipliers ``λ`` of DAQP have the sign convention of
    :mod:`wbc.solvers` (``Hx + g + [A; C]ᵀλ = 0``). Only ``exitflag == 1``
    (optimal) counts as solved.

    On these problems the solve inside DAQP takes a few µs; most of a call is
    the wrapper's conversion of the arrays.

    Args:
        primal_tol: DAQP primal feasibility tolerance.
        dual_tol: DAQP dual feasibility tolerance.
        iter_limit: DAQP iteration limit.
        feasibility_tol: See :class:`Solver`.
        **settings: Further DAQP settings (``zero_tol``, ``pivot_tol``,
            ``cycle_tol``, ``eps_prox``, ...).

    Raises:
        ConfigurationError: On a bad option value or unknown setting name.
    """

    name = "daqp"

    _STATUS = {
        1: SOLVED,
        2: "soft_optimal",
        -1: "primal_infeasible",
        -2: "cycling",
        -3: "unbounded",
        -4: "max_iter",
        -5: "nonconvex",
        -6: "overdetermined_initial_active_set",
    }

    def __init__(
        self,
        *,
        primal_tol: float = 1e-9,
        dual_tol: float = 1e-12,
        iter_limit: int = 1000,
        feasibility_tol: float = 1e-6,
        **settings: Any,
    ) -> None:
        super().__init__(feasibility_tol=feasibility_tol)
        import daqp

        _check_positive("primal_tol", primal_tol)
        _check_positive("dual_tol", dual_tol)
        _check_positive_int("iter_limit", iter_limit)
        _check_settings("DAQP", settings, set(daqp.Model().settings))
        self._daqp = daqp
        self.settings: dict[str, Any] = {
            "primal_tol": float(primal_tol),
            "dual_tol": float(dual_tol),
            "iter_limit": int(iter_limit),
            **settings,
        }
        self._model: Any = None
        self._dims: tuple[int, int, int] | None = None

    def reset(self) -> None:
        """Drop the DAQP model; the next solve sets it up again."""
        self._model = None
        self._dims = None

    def _stack(self, qp: QuadraticProgram) -> None:
        m = qp.n_eq
        np.concatenate((qp.A, qp.C), out=self._A)
        np.concatenate((qp.b, qp.u), out=self._upper)
        self._lower[:m] = qp.b
        self._lower[m:] = qp.l

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp`` (see :meth:`Solver.solve`)."""
        _check_shapes(qp)
        t0 = time.perf_counter()
        refused = self._refusal(qp, t0)
        if refused is not None:
            return refused
        n, n_eq, n_in = qp.n, qp.n_eq, qp.n_in
        try:
            if self._model is None or (n, n_eq, n_in) != self._dims:
                m = n_eq + n_in
                self._A, self._upper, self._lower = np.empty((m, n)), np.empty(m), np.empty(m)
                self._stack(qp)
                sense = np.zeros(m, dtype=np.intc)
                sense[:n_eq] = 5  # DAQP's "equality" (immutable active) flag
                model = self._daqp.Model()
                model.settings = self.settings
                flag, _ = model.setup(qp.H, qp.g, self._A, self._upper, self._lower, sense)
                if flag < 0:
                    raise RuntimeError(f"DAQP setup failed with exit flag {flag}")
                self._model, self._dims = model, (n, n_eq, n_in)
            else:
                self._stack(qp)
                self._model.update(
                    H=qp.H, f=qp.g, A=self._A, bupper=self._upper, blower=self._lower
                )
            x, _, flag, info = self._model.solve()
            x = np.array(x, dtype=float)
            lam = np.asarray(info["lam"], dtype=float)
            status = self._STATUS.get(int(flag), f"exit_flag_{int(flag)}")
            iterations = int(info["iterations"])
        except Exception as exc:  # backend failure must not escape solve()
            self.reset()
            return self._failure(qp, exc, t0)
        elapsed = time.perf_counter() - t0
        result = self._result(qp, x, lam[:n_eq], lam[n_eq:], status, iterations, elapsed)
        if not result.success:
            self.reset()
        return result
