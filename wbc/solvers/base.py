r"""The contract of every backend: :class:`Solver`, :class:`SolverResult`, the KKT residuals.

A backend solves the :class:`~wbc.qp.QuadraticProgram`

.. math::

    \min_x \tfrac12 x^T H x + g^T x \quad \text{s.t.}\quad A x = b,\quad l \le C x \le u

and reports its multipliers in the sign convention of :mod:`wbc.solvers`,

.. math::

    H x + g + A^T y + C^T z = 0, \qquad z_i > 0 \text{ when } C_i x = u_i,
    \quad z_i < 0 \text{ when } C_i x = l_i,

so that :func:`kkt_residuals` judges every backend alike. The small checks
of options and problem shapes shared by the backends live here too, and the
compiled kernels of the residuals (:func:`kkt_residuals_kernel`, also part
of the shortcut's :func:`~wbc.solvers.shortcut.working_set_solve`) and of
:meth:`Solver.primal_tolerance` (:func:`bound_scale`).

Time budget: :attr:`Solver.budget` is the CPU time [s] one call of
:meth:`Solver.solve` may spend (``None``: no bound), measured with
:data:`cpu_clock`, the calling thread's CPU time, so that the other
processes of a shared machine do not count against it (a wall-clock
deadline there would fail whenever the scheduler preempts the solve). A
backend bounds its work to about the budget by solving in slices: each
slice's iteration cap is the remaining budget over the backend's measured
CPU time per iteration (:class:`IterationCost`), and a slice that stops on
its cap is continued, warm, while budget remains. The work past the
budget is then at most one slice's misestimate (the first slice, before any
measurement, is a fixed small number of iterations).
"""

from __future__ import annotations

import abc
import re
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ConfigurationError
from ..jit import kernel, warm_up, warms
from ..linalg import affine, matvec
from ..qp import QuadraticProgram

#: Status string of a clean, accurate solve. Any other status is a failure.
SOLVED = "solved"
#: Status of a solve stopped because its time budget (:attr:`Solver.budget`) ran out.
OUT_OF_TIME = "out_of_time"

#: The clock of time budgets: the calling thread's CPU time [s].
cpu_clock = time.thread_time


class IterationCost:
    """A backend's CPU time per iteration [s]: a running, conservative estimate.

    Each solve reports its CPU time and iterations (:meth:`observe`); the
    estimate jumps up to a costlier sample at once and decays towards cheaper
    ones by ``decay`` a solve, so that one quick warm solve does not open the
    cap of the next, ill-conditioned one. A warm solve of 0 or 1 iteration
    counts as one, its update included: an overestimate, so a cap that is too
    small, which the next slice corrects.

    Args:
        first: Iterations of a slice before any measurement.
        decay: Factor of the estimate per cheaper sample, in ``(0, 1]``.
    """

    def __init__(self, *, first: int, decay: float = 0.98) -> None:
        self.first = int(first)
        self.decay = float(decay)
        self.value = 0.0  # [s] per iteration; 0 before any measurement

    def observe(self, seconds: float, iterations: int) -> None:
        """Take the CPU time ``seconds`` [s] of a slice that ran ``iterations``."""
        sample = seconds / max(int(iterations), 1)
        self.value = max(sample, self.decay * self.value)

    def cap(self, seconds: float) -> int:
        """Iterations that fit in ``seconds`` [s] (at least 1; :attr:`first` before any
        measurement)."""
        if self.value <= 0.0:
            return self.first
        return max(1, int(seconds / self.value))


@dataclass(slots=True)
class SolverResult:
    """Outcome of one QP solve.

    Attributes:
        x: Primal solution, shape ``(n,)`` (NaN when the backend returned none).
        y: Equality multipliers, shape ``(n_eq,)``.
        z: Inequality multipliers, shape ``(n_in,)``, with
            ``H x + g + Aᵀ y + Cᵀ z = 0`` (``z > 0`` on an active upper bound,
            ``z < 0`` on an active lower bound).
        success: True only if ``status == "solved"``, ``x`` is finite and the
            primal residual is within the solver's ``feasibility_tol`` (scaled,
            see :meth:`Solver.primal_tolerance`).
        status: Backend status in snake case, e.g. ``"solved"``, ``"max_iter"``,
            ``"primal_infeasible"``, ``"solved_inaccurate"``, or
            ``"error: <exception>"`` if the backend raised.
        iterations: Iterations reported by the backend, ``-1`` if unknown.
        solve_time: Wall time of the backend part of :meth:`Solver.solve`:
            data conversion, ``init``/``update``, ``solve`` and copying the
            solution out; the residual computation is not included. [s]
        primal_residual: ``max(‖Ax−b‖∞, ‖max(Cx−u,0)‖∞, ‖max(l−Cx,0)‖∞)``.
        dual_residual: ``‖Hx + g + Aᵀy + Cᵀz‖∞``.
        duality_gap: ``|xᵀHx + gᵀx + bᵀy + uᵀ[z]⁺ + lᵀ[z]⁻|``, see
            :func:`kkt_residuals`.
        shortcut: True when :class:`~wbc.solvers.ActiveSetShortcut`'s certified guess
            served the solve (``iterations`` is then 0), False when the
            backend solved.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time: float
    primal_residual: float
    dual_residual: float
    duality_gap: float
    shortcut: bool = False


def kkt_residuals(
    qp: QuadraticProgram, x: np.ndarray, y: np.ndarray, z: np.ndarray
) -> tuple[float, float, float]:
    r"""Unscaled KKT residuals of a primal-dual point, the same for every backend.

    .. math::

        r_p &= \max\left(\|Ax-b\|_\infty,\ \|[Cx-u]^+\|_\infty,\ \|[l-Cx]^+\|_\infty\right) \\
        r_d &= \|Hx + g + A^T y + C^T z\|_\infty \\
        r_g &= \left|x^T H x + g^T x + b^T y + u^T [z]^+ + l^T [z]^-\right|

    with :math:`v^+ = \max(v, 0)` and :math:`v^- = \min(v, 0)`. The gap is the
    difference between the primal objective and the Lagrange dual objective; it
    is the same formula as ``qpsolvers.Solution.duality_gap`` once ``l ≤ Cx ≤ u``
    is split into ``Cx ≤ u`` and ``−Cx ≤ −l``. Infinite bounds contribute
    nothing to the gap (a correct multiplier is zero there); a multiplier of the
    wrong sign is not detected by the gap.

    Args:
        qp: The problem.
        x: Primal point, shape ``(n,)``.
        y: Equality multipliers, shape ``(n_eq,)``.
        z: Inequality multipliers, shape ``(n_in,)``.

    Returns:
        ``(primal_residual, dual_residual, duality_gap)``, all NaN if ``x`` is
        not finite.
    """
    # one compiled call: in NumPy this is ~15 calls, ~20 µs per solve
    return kkt_residuals_kernel(qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u, x, y, z)


def _bound_scale(qp: QuadraticProgram) -> float:
    """Largest magnitude among the finite entries of ``b``, ``l`` and ``u``."""
    return bound_scale(qp.b, qp.l, qp.u)


def _check_shapes(qp: QuadraticProgram) -> None:
    """Raise :class:`ConfigurationError` naming the block whose shape is wrong.

    Only shapes matter here: a wrong shape can crash a C extension or a
    compiled kernel, whereas NaN values merely make the solve fail. A
    :class:`QuadraticProgram` checked its shapes when it was made and cannot
    have its blocks replaced, so only another object is checked here
    (:meth:`QuadraticProgram.check` also checks values, at about the cost of
    a warm solve).
    """
    if type(qp) is not QuadraticProgram:
        QuadraticProgram.check_shapes(qp)


def _snake(status: str) -> str:
    """``"QPSolverOutput.PROXQP_MAX_ITER"`` / ``"MaxIterations"`` → snake case."""
    s = status.rsplit(".", 1)[-1]
    s = re.sub(r"^(PROXQP|OSQP|PIQP)_", "", s)
    s = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", s)
    return re.sub(r"[\s\-]+", "_", s.strip()).lower()


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
        raise ConfigurationError(f"Solver option {name}={value!r} must be a positive number")


def _check_tolerances(eps_abs: float, eps_rel: float) -> None:
    """Stopping tolerances of ProxSuite and OSQP: ``eps_abs > 0``, ``eps_rel ≥ 0``."""
    _check_positive("eps_abs", eps_abs)
    if not (isinstance(eps_rel, (int, float)) and eps_rel >= 0):
        raise ConfigurationError(f"Solver option eps_rel={eps_rel!r} must be >= 0")


def _check_settings(backend: str, settings: dict[str, Any], known: set[str]) -> None:
    unknown = sorted(set(settings) - known)
    if unknown:
        raise ConfigurationError(f"Unknown {backend} settings {unknown}; known: {sorted(known)}")


def _check_positive_int(name: str, value: int) -> None:
    if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value > 0):
        raise ConfigurationError(f"Solver option {name}={value!r} must be a positive integer")


class Solver(abc.ABC):
    """A QP backend with a persistent, warm-started state.

    Attributes:
        name: Backend name, as accepted by :func:`~wbc.solvers.make_solver`.
        feasibility_tol: Acceptance tolerance on the primal residual (before
            scaling, see :meth:`primal_tolerance`).
    """

    name: str
    #: CPU time [s] one :meth:`solve` may spend (see the module's docstring); ``None``:
    #: unbounded. Set by the caller before a solve (:class:`~wbc.controller.QPController`
    #: sets it every cycle); backends that cannot bound their work ignore it.
    budget: float | None = None
    #: CPU time [s] the last :meth:`solve` spent setting up a workspace (a first
    #: solve, a new problem size, a grown sparsity pattern): one-off work that the
    #: budget does not cover and the caller does not count against it.
    setup_time: float = 0.0

    def __init__(self, *, feasibility_tol: float = 1e-6) -> None:
        _check_positive("feasibility_tol", feasibility_tol)
        self.feasibility_tol = float(feasibility_tol)
        self.budget = None
        self.setup_time = 0.0
        warm_up()  # no control cycle loads a compiled kernel

    @abc.abstractmethod
    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp``, warm-started from the previous solve when possible.

        Never raises on a numerical failure (NaN data, infeasibility,
        iteration limit, an exception inside the backend); check
        ``result.success``. Data no backend can be given (a NaN or infinite
        entry, a NaN bound: codes 1 to 6 of :func:`data_fault`) is refused
        without calling the backend, status ``"refused: <cause>"``: ProxSuite
        ran 3 million iterations (over 10 s) on a NaN ``g``, and DAQP called
        it solved.

        Raises:
            ConfigurationError: If the block shapes of ``qp`` disagree.
        """

    @abc.abstractmethod
    def reset(self) -> None:
        """Drop the warm start and every persistent structure."""

    def observe_solution(self, x: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Take note of a solution ``(n,)`` of the current problem found elsewhere
        (:class:`~wbc.solvers.ActiveSetShortcut`'s guess), as a starting point for
        a later solve; a backend may ignore it."""

    def primal_tolerance(self, qp: QuadraticProgram) -> float:
        """Largest primal residual accepted as success.

        ``feasibility_tol · (1 + max |finite entries of b, l, u|)``: absolute for
        small right-hand sides, relative for large ones, so that a problem in
        newtons and one in kilonewtons are judged alike.
        """
        return self.feasibility_tol * (1.0 + _bound_scale(qp))

    def _result(
        self,
        qp: QuadraticProgram,
        x: np.ndarray,
        y: np.ndarray,
        z: np.ndarray,
        status: str,
        iterations: int,
        solve_time: float,
    ) -> SolverResult:
        primal, dual, gap = kkt_residuals(qp, x, y, z)
        # a non-finite x has NaN residuals, and NaN <= tol is False
        success = status == SOLVED and primal <= self.primal_tolerance(qp)
        return SolverResult(
            x=x,
            y=y,
            z=z,
            success=success,
            status=status,
            iterations=int(iterations),
            solve_time=solve_time,
            primal_residual=primal,
            dual_residual=dual,
            duality_gap=gap,
        )

    def _refusal(self, qp: QuadraticProgram, t0: float) -> SolverResult | None:
        """The failed result of data no backend can be given (see :meth:`solve`), or
        ``None`` when the data may go to the backend (infeasible bounds may: the
        backend reports them)."""
        fault = data_fault(qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u)
        if fault == 0 or fault == 7:
            return None
        self.setup_time = 0.0
        return self._result(
            qp,
            np.full(qp.n, np.nan),
            np.zeros(qp.n_eq),
            np.zeros(qp.n_in),
            f"refused: {DATA_FAULTS[fault]}",
            0,
            time.perf_counter() - t0,
        )

    def _failure(self, qp: QuadraticProgram, exc: Exception, t0: float) -> SolverResult:
        nan = np.full(qp.n, np.nan)
        return self._result(
            qp,
            nan,
            np.zeros(qp.n_eq),
            np.zeros(qp.n_in),
            f"error: {type(exc).__name__}: {exc}",
            -1,
            time.perf_counter() - t0,
        )


# -- compiled kernels (the conventions of wbc.jit: float64 in, no input checks) --


@kernel
def kkt_residuals_kernel(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    C: np.ndarray,
    l: np.ndarray,
    u: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
) -> tuple[float, float, float]:
    """Primal residual, dual residual and duality gap (:func:`kkt_residuals`).

    All three are NaN if ``x`` is not finite.
    """
    return _kkt_residuals(H, g, A, b, C, l, u, x, y, z, matvec(C, x))


@kernel
def _kkt_residuals(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    C: np.ndarray,
    l: np.ndarray,
    u: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    Cx: np.ndarray,
) -> tuple[float, float, float]:
    """:func:`kkt_residuals_kernel` with ``C x`` given (a caller that has it already)."""
    n = x.shape[0]
    for j in range(n):
        if not np.isfinite(x[j]):
            return np.nan, np.nan, np.nan
    dual = np.empty(n)
    affine(H, x, g, dual)  # H x + g, in loops (a BLAS call costs more at these sizes)
    gap = 0.0
    for j in range(n):
        gap += x[j] * dual[j]
    primal = 0.0
    for i in range(A.shape[0]):
        r = -b[i]
        for j in range(n):
            r += A[i, j] * x[j]
            dual[j] += A[i, j] * y[i]
        primal = max(primal, abs(r))
        gap += b[i] * y[i]
    for i in range(C.shape[0]):
        r = Cx[i]
        zi = z[i]
        if zi != 0.0:  # an inactive row adds nothing to Hx + g + Aᵀy + Cᵀz
            for j in range(n):
                dual[j] += C[i, j] * zi
        primal = max(primal, r - u[i], l[i] - r)
        # u·[z]⁺ + l·[z]⁻ over finite bounds
        if zi > 0.0 and np.isfinite(u[i]):
            gap += u[i] * zi
        elif zi < 0.0 and np.isfinite(l[i]):
            gap += l[i] * zi
    dual_residual = 0.0
    for j in range(n):
        dual_residual = max(dual_residual, abs(dual[j]))
    return primal, dual_residual, abs(gap)


@kernel
def data_fault(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    C: np.ndarray,
    l: np.ndarray,
    u: np.ndarray,
) -> int:
    """What a backend must not be given, in one pass over the problem's data.

    Returns:
        ``0`` if the data is fit to solve; ``1 + k`` for the first block, in the
        order ``H, g, A, b, C`` (``k`` = 0..4), with a NaN or an infinite entry;
        ``6`` if a bound ``l`` or ``u`` is NaN (infinite bounds are fine);
        ``7`` if a row has ``l > u`` (see :data:`DATA_FAULTS`).
    """
    n = H.shape[0]
    for i in range(n):
        for j in range(n):
            if not np.isfinite(H[i, j]):
                return 1
    if not _all_finite(g):
        return 2
    for i in range(A.shape[0]):
        for j in range(n):
            if not np.isfinite(A[i, j]):
                return 3
    if not _all_finite(b):
        return 4
    for i in range(C.shape[0]):
        for j in range(n):
            if not np.isfinite(C[i, j]):
                return 5
    for i in range(l.shape[0]):
        if np.isnan(l[i]) or np.isnan(u[i]):
            return 6
    for i in range(l.shape[0]):
        if l[i] > u[i]:
            return 7
    return 0


#: Messages of :func:`data_fault`'s codes.
DATA_FAULTS = {
    1: "H is not finite",
    2: "g is not finite",
    3: "A is not finite",
    4: "b is not finite",
    5: "C is not finite",
    6: "a bound l or u is NaN",
    7: "a row has l > u",
}


@kernel
def _all_finite(v: np.ndarray) -> bool:
    for i in range(v.shape[0]):  # noqa: SIM110 - a generator does not compile in nopython mode
        if not np.isfinite(v[i]):
            return False
    return True


@kernel
def primal_violation(
    A: np.ndarray, b: np.ndarray, C: np.ndarray, l: np.ndarray, u: np.ndarray, x: np.ndarray
) -> float:
    """``max(‖Ax − b‖∞, ‖[Cx − u]⁺‖∞, ‖[l − Cx]⁺‖∞)`` (NaN if ``x`` is not finite).

    The primal residual of :func:`kkt_residuals` without the multipliers: the
    check of a returned point against its own problem's rows (``(m_eq + m_in) n``
    multiply-adds).
    """
    n = x.shape[0]
    if not _all_finite(x):
        return np.nan
    worst = 0.0
    for i in range(A.shape[0]):
        r = -b[i]
        for j in range(n):
            r += A[i, j] * x[j]
        worst = max(worst, abs(r))
    for i in range(C.shape[0]):
        r = 0.0
        for j in range(n):
            r += C[i, j] * x[j]
        worst = max(worst, r - u[i], l[i] - r)
    return worst


@kernel
def bound_scale(b: np.ndarray, l: np.ndarray, u: np.ndarray) -> float:
    """Largest magnitude among the finite entries of ``b``, ``l`` and ``u`` (0 if none)."""
    return max(_finite_max_abs(b), _finite_max_abs(l), _finite_max_abs(u))


@kernel
def _finite_max_abs(v: np.ndarray) -> float:
    scale = 0.0
    for i in range(v.shape[0]):
        a = abs(v[i])
        if a < np.inf and a > scale:
            scale = a
    return scale


@warms
def _warm_up() -> None:
    """This module's kernels with the cycle's argument types (:func:`wbc.jit.warm_up`)."""
    z1, z2, e = np.zeros(6), np.zeros((6, 6)), np.eye(6)
    bound_scale(z1, z1, z1)
    kkt_residuals_kernel(e, z1, z2, z1, z2, z1, z1, z1, z1, z1)
    data_fault(e, z1, z2, z1, z2, z1, z1)
    primal_violation(z2, z1, z2, z1, z1, z1)
