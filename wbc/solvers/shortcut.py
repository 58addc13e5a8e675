"""The active-set shortcut: a backend behind a certified guess of its active set."""

from __future__ import annotations

import time

import numpy as np

from ..exceptions import ConfigurationError
from ..kernels import active_sides, working_set_solve
from ..qp import QuadraticProgram
from .base import SOLVED, Solver, SolverResult, _check_positive, _check_shapes


class ActiveSetShortcut(Solver):
    """A backend behind a certified guess of the active set.

    In a control loop the active inequality rows rarely change from one cycle
    to the next (``wbc bench`` prints the share of cycles it served). Each solve
    first takes the rows active in the previous solution as the active set,
    holds them as equalities, drops the others and solves the resulting
    equality-constrained QP directly, in one compiled call
    (:func:`wbc.kernels.working_set_solve`: a Cholesky factor of ``H``, one of
    the ``m × m`` Schur complement, no iteration). The point is accepted only
    if it is a KKT point of the whole problem:

    * every dropped row within ``[l − tolerance, u + tolerance]``;
    * the multiplier of every held row of its side's sign, up to ``tolerance``;
    * primal and dual residuals (:func:`~wbc.solvers.kkt_residuals`) at most ``tolerance``
      times one plus the largest magnitude among the finite entries of
      ``b``, ``l``, ``u`` (primal) or of ``g`` (dual): round-off grows with
      the problem's numbers (on the grasp QP, whose largest bound is ~900,
      the primal residuals reach 2e-10 and the dual ones 4e-16).

    A strictly convex QP has one KKT point, so an accepted point is the
    solution the backend would converge to, and a more accurate one (the
    residuals are round-off, ~1e-14 on the grasp QP, against the backend's
    stopping tolerance). Otherwise (a row became active or inactive, the
    guess holds dependent rows, ``H`` is not positive definite, a value is
    NaN) the backend solves, and its active set is the next guess (the first
    guess, and the one after a failed solve or :meth:`reset`, is that no row
    is active). A failed guess costs one extra compiled call (about 12 µs on
    the grasp QP) before the backend's solve, which warm-starts from the
    backend's own last solution, however old.

    :func:`~wbc.solvers.make_solver` puts every backend behind this unless
    ``shortcut=False``. :attr:`SolverResult.shortcut` tells which path served a
    solve; :attr:`hits` and :attr:`calls` count them.

    Args:
        backend: The solver of record.
        tolerance: Acceptance tolerance of the KKT conditions: absolute for
            the bound and sign checks, scaled as above for the residuals.

    Raises:
        ConfigurationError: If ``tolerance`` is not a positive number.
    """

    def __init__(self, backend: Solver, *, tolerance: float = 1e-9) -> None:
        if not isinstance(backend, Solver):
            raise ConfigurationError(
                f"backend must be a wbc.solvers.Solver, got {type(backend).__name__}"
            )
        _check_positive("tolerance", tolerance)
        super().__init__(feasibility_tol=backend.feasibility_tol)
        self.backend = backend
        self.name = backend.name
        self.tolerance = float(tolerance)
        self.hits = 0
        self.calls = 0
        self._side = np.zeros(0, dtype=np.int8)

    def reset(self) -> None:
        """Forget the guess and reset the backend."""
        self._side = np.zeros(0, dtype=np.int8)
        self.backend.reset()

    def primal_tolerance(self, qp: QuadraticProgram) -> float:
        return self.backend.primal_tolerance(qp)

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp``: the certified guess, else the backend (see :meth:`Solver.solve`)."""
        _check_shapes(qp)
        t0 = time.perf_counter()
        self.calls += 1
        side, n_in = self._side, qp.C.shape[0]
        if side.shape[0] != n_in:
            side = self._side = np.zeros(n_in, dtype=np.int8)
        x, y, z = np.empty(qp.H.shape[0]), np.empty(qp.A.shape[0]), np.empty(n_in)
        tol = self.tolerance
        status, primal, dual, gap = working_set_solve(
            qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u, side, tol, x, y, z
        )
        if status == 0:
            self.hits += 1
            return SolverResult(
                x=x,
                y=y,
                z=z,
                success=True,
                status=SOLVED,
                iterations=0,
                solve_time=time.perf_counter() - t0,
                primal_residual=primal,
                dual_residual=dual,
                duality_gap=gap,
                shortcut=True,
            )
        result = self.backend.solve(qp)
        result.solve_time = time.perf_counter() - t0
        if result.success:
            active_rows(qp, result.x, result.z, out=side)
        else:
            side.fill(0)
        return result


def active_rows(
    qp: QuadraticProgram, x: np.ndarray, z: np.ndarray, *, out: np.ndarray | None = None
) -> np.ndarray:
    """Side of each inequality row in a solution: ``+1`` at ``u``, ``−1`` at ``l``, else ``0``.

    A row counts as active when its multiplier has the side's sign and
    ``C_i x`` is within ``1e-6 (1 + |bound|)`` of the bound, so the small
    multipliers that interior-point backends leave on inactive rows do not
    count. Returns ``out`` (int8, ``(n_in,)``) filled in (one compiled call,
    :func:`wbc.kernels.active_sides`).
    """
    side = np.zeros(qp.n_in, dtype=np.int8) if out is None else out
    x = np.ascontiguousarray(x, dtype=float)
    z = np.ascontiguousarray(z, dtype=float)
    active_sides(qp.C, qp.l, qp.u, x, z, side)
    return side
