"""The active-set shortcut: a backend behind a certified guess of its active set.

:class:`ActiveSetShortcut` and, below it, the compiled kernels only it uses:
:func:`working_set_solve` (the equality-constrained solve of a guessed
active set and its KKT checks, with its triangular solves) and
:func:`active_sides` (the active set of a solution, :func:`active_rows`).
"""

from __future__ import annotations

import time

import numpy as np

from ..exceptions import ConfigurationError
from ..jit import kernel, warm_up, warms
from ..linalg import cholesky_into, gram_cholesky_into, matvec
from ..qp import QuadraticProgram
from .base import (
    OUT_OF_TIME,
    SOLVED,
    Solver,
    SolverResult,
    _check_positive,
    _check_shapes,
    _finite_max_abs,
    _kkt_residuals,
    bound_scale,
)


class ActiveSetShortcut(Solver):
    """A backend behind a certified guess of the active set.

    In a control loop the active inequality rows rarely change from one cycle
    to the next (``wbc bench`` prints the share of cycles it served). Each solve
    first takes the rows active in the previous solution as the active set,
    holds them as equalities, drops the others and solves the resulting
    equality-constrained QP directly, in one compiled call
    (:func:`working_set_solve`: a Cholesky factor of ``H``, one of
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

    Its own work is bounded whatever the data: one factorization of ``H``
    ``(n³/6)`` and one of the ``m × m`` Schur complement with ``m ≤ n_eq + n_in``
    held rows, no iteration. Under a time budget
    (:attr:`~wbc.solvers.Solver.budget`) the backend gets what the guess left
    of it (the budget less the guess's wall time, which bounds its CPU time
    from above), and is not called at all when nothing is left (status
    ``"out_of_time"``).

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
        warm_up()  # no control cycle loads a compiled kernel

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
        self.setup_time = 0.0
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
            self.backend.observe_solution(x)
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
        budget = self.budget
        if budget is not None:
            # the attempt's wall time, at least its CPU time: the backend never gets more
            # than the budget left, and the hit path reads no CPU clock (a system call)
            budget -= time.perf_counter() - t0
            if budget <= 0.0:
                side.fill(0)
                x.fill(np.nan)
                return self._result(qp, x, y, z, OUT_OF_TIME, 0, time.perf_counter() - t0)
        self.backend.budget = budget
        result = self.backend.solve(qp)
        self.setup_time = self.backend.setup_time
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
    :func:`active_sides`).
    """
    side = np.zeros(qp.n_in, dtype=np.int8) if out is None else out
    x = np.ascontiguousarray(x, dtype=float)
    z = np.ascontiguousarray(z, dtype=float)
    active_sides(qp.C, qp.l, qp.u, x, z, side)
    return side


# -- compiled kernels (the conventions of wbc.jit: float64 in, no input checks) --


@kernel
def working_set_solve(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    C: np.ndarray,
    l: np.ndarray,
    u: np.ndarray,
    side: np.ndarray,
    tolerance: float,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
) -> tuple[int, float, float, float]:
    r"""Solve the QP with a guessed active set held as equalities, and check the guess.

    The rows ``i`` with ``side[i] = +1`` are held at ``C_i x = u_i``, those
    with ``side[i] = −1`` at ``C_i x = l_i``, the others are dropped; with
    ``E`` the equality rows and these, ``e`` their right-hand sides, the
    KKT system ``H x + g + Eᵀ ν = 0``, ``E x = e`` is solved by the
    range-space method (``H = L Lᵀ``, ``Y = L⁻¹Eᵀ``, ``YᵀY ν = −(e + Yᵀ L⁻¹ g)``,
    ``x = −L⁻ᵀ(L⁻¹g + Y ν)``). ``ν`` fills ``y`` and the held rows of ``z``
    (``z = 0`` on the dropped rows), in the sign convention of
    :mod:`wbc.solvers`.

    Returns:
        ``(status, primal, dual, gap)``. ``status`` is ``0`` if the point
        passes the sign and bound checks of a KKT point of the full QP up to
        ``tolerance``: every dropped row within ``[l − tol, u + tol]`` and
        every held row's multiplier of its side's sign (``side · z ≥ −tol``);
        ``1`` if ``H`` or ``E H⁻¹ Eᵀ`` is not positive definite (``x``, ``y``,
        ``z`` are then not written); ``2`` if a dropped row is violated;
        ``3`` if a held row's multiplier has the wrong sign; ``4`` if the
        point passes those checks but its primal residual exceeds
        ``tolerance · (1 + bound_scale(b, l, u))`` or its dual residual
        ``tolerance · (1 + max |g_i|)`` (round-off grows with the problem's
        numbers). With status ``0`` or ``4`` the others are
        :func:`~wbc.solvers.kkt_residuals` of the point, else NaN.
    """
    n, m_eq, m_in = H.shape[0], A.shape[0], C.shape[0]
    held = 0
    for i in range(m_in):
        if side[i] != 0:
            held += 1
    m = m_eq + held
    # the rows of [E; gᵀ], then L⁻¹ of each: [Yᵀ; wᵀ]
    Y = np.empty((m + 1, n))
    e = np.empty(m)
    for i in range(m_eq):
        for j in range(n):
            Y[i, j] = A[i, j]
        e[i] = b[i]
    k = m_eq
    for i in range(m_in):
        if side[i] != 0:
            for j in range(n):
                Y[k, j] = C[i, j]
            e[k] = u[i] if side[i] > 0 else l[i]
            k += 1
    for j in range(n):
        Y[m, j] = g[j]
    L = np.zeros((n, n))
    if not cholesky_into(H, L, 0.0):
        return 1, np.nan, np.nan, np.nan
    _forward_rows_into(L, Y)
    # S = YᵀY (lower triangle) and −r = −(e + Yᵀw)
    S = np.empty((m, m))
    nu = np.empty(m)
    for p in range(m):
        s = e[p]
        for j in range(n):
            s += Y[p, j] * Y[m, j]
        nu[p] = -s
        for q in range(p + 1):
            s = 0.0
            for j in range(n):
                s += Y[p, j] * Y[q, j]
            S[p, q] = s
    Ls = np.zeros((m, m))
    # a dependent row leaves a pivot at round-off level: treat it as singular
    if not gram_cholesky_into(S, Ls):
        return 1, np.nan, np.nan, np.nan
    _forward_vector_into(Ls, nu)  # S ν = −r
    _backward_vector_into(Ls, nu)
    for j in range(n):  # x = −L⁻ᵀ (w + Y ν)
        x[j] = -Y[m, j]
    for p in range(m):
        a = nu[p]
        for j in range(n):
            x[j] -= a * Y[p, j]
    _backward_vector_into(L, x)
    for i in range(m_eq):
        y[i] = nu[i]
    status = 0
    k = m_eq
    Cx = matvec(C, x)  # for the checks here and the residuals
    for i in range(m_in):
        if side[i] != 0:
            z[i] = nu[k]
            k += 1
            if side[i] * z[i] < -tolerance:
                status = 3
        else:
            z[i] = 0.0
            if (Cx[i] > u[i] + tolerance or Cx[i] < l[i] - tolerance) and status == 0:
                status = 2
    if status != 0:
        return status, np.nan, np.nan, np.nan
    primal, dual, gap = _kkt_residuals(H, g, A, b, C, l, u, x, y, z, Cx)
    # round-off grows with the problem's numbers
    if not (
        primal <= tolerance * (1.0 + bound_scale(b, l, u))
        and dual <= tolerance * (1.0 + _finite_max_abs(g))
    ):
        status = 4
    return status, primal, dual, gap


@kernel
def active_sides(
    C: np.ndarray, l: np.ndarray, u: np.ndarray, x: np.ndarray, z: np.ndarray, out: np.ndarray
) -> None:
    """Side of each row of ``l ≤ C x ≤ u`` in a solution (:func:`active_rows`).

    ``out[i]`` is ``+1`` if ``z_i > 0`` and ``C_i x ≥ u_i − 1e-6 (1 + |u_i|)``,
    ``−1`` if ``z_i < 0`` and ``C_i x ≤ l_i + 1e-6 (1 + |l_i|)``, else ``0``
    (an infinite bound is never active).
    """
    Cx = matvec(C, x)
    for i in range(C.shape[0]):
        s = Cx[i]
        side = 0
        if z[i] > 0.0 and np.isfinite(u[i]) and s >= u[i] - 1e-6 * (1.0 + abs(u[i])):
            side = 1
        elif z[i] < 0.0 and np.isfinite(l[i]) and s <= l[i] + 1e-6 * (1.0 + abs(l[i])):
            side = -1
        out[i] = side


@kernel
def _forward_rows_into(L: np.ndarray, B: np.ndarray) -> None:
    """``B ← B L⁻ᵀ`` in place for a lower-triangular ``L``: each row ``b`` of the
    ``(k, n)`` ``B`` becomes ``L⁻¹ b`` (dot products along contiguous rows, from
    the row's first nonzero: a contact row is zero on the other arm's columns)."""
    n = L.shape[0]
    for r in range(B.shape[0]):
        first = 0  # the leading zeros of a row stay zero
        while first < n and B[r, first] == 0.0:
            first += 1
        for i in range(first, n):
            s = B[r, i]
            for k in range(first, i):
                s -= L[i, k] * B[r, k]
            B[r, i] = s / L[i, i]


@kernel
def _forward_vector_into(L: np.ndarray, b: np.ndarray) -> None:
    """``b ← L⁻¹ b`` in place for a lower-triangular ``L``."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * b[k]
        b[i] = s / L[i, i]


@kernel
def _backward_vector_into(L: np.ndarray, b: np.ndarray) -> None:
    """``b ← L⁻ᵀ b`` in place for a lower-triangular ``L`` (by the rows of ``L``,
    which are contiguous, not its columns)."""
    for i in range(L.shape[0] - 1, -1, -1):
        bi = b[i] / L[i, i]
        b[i] = bi
        for k in range(i):
            b[k] -= L[i, k] * bi


@warms
def _warm_up() -> None:
    """This module's kernels with the cycle's argument types (:func:`wbc.jit.warm_up`)."""
    z1, z2, e = np.zeros(6), np.zeros((6, 6)), np.eye(6)
    side = np.zeros(6, dtype=np.int8)
    working_set_solve(e, z1, z2, z1, z2, z1, z1, side, 1e-9, z1.copy(), z1.copy(), z1.copy())
    active_sides(z2, z1, z1, z1, z1, side.copy())
