"""Any other backend of ``qpsolvers``, solved cold (for comparisons, not the hot path)."""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from ..exceptions import ConfigurationError
from ..qp import QuadraticProgram
from .base import SOLVED, Solver, SolverResult, _check_shapes, _snake


class QpsolversSolver(Solver):
    """Any backend of ``qpsolvers``, called cold through ``solve_problem``.

    The problem is converted with :meth:`QuadraticProgram.to_qpsolvers` (rows
    with a finite ``u`` as ``C x ≤ u``, then rows with a finite ``l`` as
    ``−C x ≤ −l``) and the ``G``-row multipliers are mapped back to the rows of
    ``C`` as ``z = z_upper − z_lower``. The status is ``"solved"`` when
    ``solution.found``, otherwise the backend's own status if ``extras`` carries
    one (in snake case), else ``"not_found"``.

    Args:
        name: A name in ``qpsolvers.available_solvers``.
        warm_start: Pass the previous ``x`` as ``initvals`` (some backends
            ignore it with a warning).
        feasibility_tol: See :class:`Solver`.
        **options: Forwarded to ``qpsolvers.solve_problem``.

    Raises:
        ConfigurationError: If ``name`` is not an installed qpsolvers backend.
    """

    def __init__(
        self,
        name: str,
        *,
        warm_start: bool = False,
        feasibility_tol: float = 1e-6,
        **options: Any,
    ) -> None:
        super().__init__(feasibility_tol=feasibility_tol)
        import qpsolvers

        if name not in qpsolvers.available_solvers:
            raise ConfigurationError(
                f"{name!r} is not an installed qpsolvers backend; installed: "
                f"{', '.join(sorted(qpsolvers.available_solvers)) or 'none'}"
            )
        self._qpsolvers = qpsolvers
        self.name = name
        self.warm_start = bool(warm_start)
        self.options = dict(options)
        self._x_prev: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the previous solution (used as ``initvals`` if ``warm_start``)."""
        self._x_prev = None

    @staticmethod
    def _extras_status(extras: dict) -> str | None:
        info = extras.get("info")
        raw = getattr(info, "status", None) if info is not None else extras.get("status")
        return None if raw is None else _snake(str(raw))

    @staticmethod
    def _extras_iterations(extras: dict) -> int:
        info = extras.get("info")
        if info is not None and hasattr(info, "iter"):
            return int(info.iter)
        its = extras.get("iterations")  # quadprog: [iterations, inactive-set drops]
        if its is not None:
            return int(np.ravel(its)[0])
        return -1

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp`` (see :meth:`Solver.solve`)."""
        from qpsolvers.warnings import SparseConversionWarning

        _check_shapes(qp)
        t0 = time.perf_counter()
        refused = self._refusal(qp, t0)
        if refused is not None:
            return refused
        n, n_eq, n_in = qp.n, qp.n_eq, qp.n_in
        initvals = self._x_prev if self.warm_start else None
        if initvals is not None and initvals.shape != (n,):
            initvals = None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SparseConversionWarning)
                sol = self._qpsolvers.solve_problem(
                    qp.to_qpsolvers(), solver=self.name, initvals=initvals, **self.options
                )
            x = np.full(n, np.nan) if sol.x is None else np.asarray(sol.x, dtype=float)
            y_raw = np.zeros(0) if sol.y is None else np.asarray(sol.y, dtype=float)
            z_raw = np.zeros(0) if sol.z is None else np.asarray(sol.z, dtype=float)
            y = y_raw if y_raw.size == n_eq else np.zeros(n_eq)
            z = np.zeros(n_in)
            upper = np.isfinite(qp.u)
            lower = np.isfinite(qp.l)
            n_upper = int(np.count_nonzero(upper))
            n_g = n_upper + int(np.count_nonzero(lower))
            if z_raw.size == n_g:
                z[upper] += z_raw[:n_upper]
                z[lower] -= z_raw[n_upper:]
            if sol.found:
                status = SOLVED
            else:
                status = self._extras_status(sol.extras) or "not_found"
                if status == SOLVED:  # backend says solved, qpsolvers disagrees
                    status = "not_found"
            iterations = self._extras_iterations(sol.extras)
        except Exception as exc:  # backend failure must not escape solve()
            self.reset()
            return self._failure(qp, exc, t0)
        result = self._result(qp, x, y, z, status, iterations, time.perf_counter() - t0)
        self._x_prev = x if result.success else None
        return result
