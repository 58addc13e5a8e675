r"""QP solver backends with one contract: ``Solver.solve(qp) -> SolverResult``.

Every backend solves the :class:`~wbc.qp.QuadraticProgram`

.. math::

    \min_x \tfrac12 x^T H x + g^T x \quad \text{s.t.}\quad A x = b,\quad l \le C x \le u

and reports its multipliers in one sign convention,

.. math::

    H x + g + A^T y + C^T z = 0, \qquad z_i > 0 \text{ when } C_i x = u_i,
    \quad z_i < 0 \text{ when } C_i x = l_i,

so that :func:`kkt_residuals` judges every backend alike.

Backends:

- ``"proxsuite"``: ProxSuite dense ProxQP, one persistent ``QP`` object,
  ``init`` once then ``update`` + warm start from the previous result.
- ``"osqp"``: OSQP 1.x with a fixed, fully dense sparsity pattern for the
  upper triangle of ``H`` and for ``[A; C]``, updated in place each cycle.
- ``"daqp"`` (when the ``daqp`` package is installed): DAQP's dual active-set
  method through one persistent ``daqp.Model``, updated each cycle.
- any other name in ``qpsolvers.available_solvers``: a cold solve through
  ``qpsolvers.solve_problem`` (for comparisons, not for the hot path).

:func:`make_solver` puts the backend behind :class:`ActiveSetShortcut`
unless ``shortcut=False``: each solve first tries the previous solution's
active set and keeps the result only if it is a KKT point of the whole
problem, else the backend solves. In the control loop the guess serves nearly
every cycle; the backend is the solver of record whenever the active set
changes.

``solve`` never raises on a numerical failure: it returns a result with
``success=False`` and a descriptive ``status``.
"""

from __future__ import annotations

import abc
import importlib.util
import re
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from .exceptions import ConfigurationError, WbcError
from .kernels import active_sides, bound_scale, sparse_values, working_set_solve
from .kernels import kkt_residuals as kkt_residuals_kernel
from .qp import QuadraticProgram

#: Status string of a clean, accurate solve. Any other status is a failure.
SOLVED = "solved"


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
        shortcut: True when :class:`ActiveSetShortcut`'s certified guess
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
        name: Backend name, as accepted by :func:`make_solver`.
        feasibility_tol: Acceptance tolerance on the primal residual (before
            scaling, see :meth:`primal_tolerance`).
    """

    name: str

    def __init__(self, *, feasibility_tol: float = 1e-6) -> None:
        _check_positive("feasibility_tol", feasibility_tol)
        self.feasibility_tol = float(feasibility_tol)

    @abc.abstractmethod
    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp``, warm-started from the previous solve when possible.

        Never raises on a numerical failure (NaN data, infeasibility,
        iteration limit, an exception inside the backend); check
        ``result.success``. Only block shapes are validated here; values are
        not (call :meth:`QuadraticProgram.check` when assembling the problem).

        Raises:
            ConfigurationError: If the block shapes of ``qp`` disagree.
        """

    @abc.abstractmethod
    def reset(self) -> None:
        """Drop the warm start and every persistent structure."""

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


class ProxSuiteSolver(Solver):
    """ProxSuite dense ProxQP, built once and warm-started with ``update``.

    The ``proxsuite.proxqp.dense.QP`` object is built on the first solve and
    rebuilt only when ``(n, n_eq, n_in)`` changes or after a failed solve (so a
    diverged iterate never seeds the next one). Later solves call
    ``update(H, g, A, b, C, l, u, update_preconditioner=...)`` and start from
    the previous result (``InitialGuess.WARM_START_WITH_PREVIOUS_RESULT``),
    which also keeps the previous proximal parameters: 1 iteration when the
    problem barely changed. The default ``eps_abs = 1e-8`` leaves residuals
    of about 6e-9 on the grasp QP and takes one warm iteration where 1e-9
    takes two (48 instead of 68 µs). ProxSuite 0.8 accepts ``±inf`` in
    ``l``/``u`` directly (same iterates as with ``±1e20``).

    ProxSuite 0.8 sometimes declares a feasible problem primal infeasible,
    mostly after such a warm start (measured on random 32/18/60 problems whose
    solution is a vertex: 31 % of warm solves with its default
    ``eps_primal_inf = 1e-4``, 7 % with ``1e-8``, 0.7 % of cold solves). Hence
    the default ``eps_primal_inf = 1e-8`` and, with ``retry_cold``, one cold
    retry (fresh object, ``init``) in the same call when a warm-started solve
    does not end in ``"solved"``; the reported iterations are the sum of both.

    Args:
        eps_abs: ProxQP absolute stopping tolerance.
        eps_rel: ProxQP relative stopping tolerance.
        eps_primal_inf: ProxQP primal infeasibility detection tolerance.
        max_iter: ProxQP limit on outer iterations (each may run up to
            ``max_iter_in`` = 1500 inner ones; ProxSuite's own default of 10000
            took 5-15 s on a small infeasible problem, 1000 takes ~8 ms).
        update_preconditioner: Recompute the Ruiz equilibration on every
            ``update`` (slower; the first scaling stays a valid preconditioner).
        retry_cold: Retry a failed warm-started solve once from scratch.
        verbose: Let ProxQP print its iterations.
        feasibility_tol: See :class:`Solver`.
        **settings: Further ``proxsuite.proxqp.Settings`` attributes.

    Raises:
        ConfigurationError: On a bad option value or unknown setting name.
    """

    name = "proxsuite"

    _STATUS = {
        "PROXQP_SOLVED": SOLVED,
        "PROXQP_MAX_ITER_REACHED": "max_iter",
        "PROXQP_PRIMAL_INFEASIBLE": "primal_infeasible",
        "PROXQP_DUAL_INFEASIBLE": "dual_infeasible",
        "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE": "solved_closest_primal_feasible",
        "PROXQP_NOT_RUN": "not_run",
    }

    def __init__(
        self,
        *,
        eps_abs: float = 1e-8,
        eps_rel: float = 0.0,
        eps_primal_inf: float = 1e-8,
        max_iter: int = 1000,
        update_preconditioner: bool = False,
        retry_cold: bool = True,
        verbose: bool = False,
        feasibility_tol: float = 1e-6,
        **settings: Any,
    ) -> None:
        super().__init__(feasibility_tol=feasibility_tol)
        from proxsuite import proxqp

        _check_tolerances(eps_abs, eps_rel)
        _check_positive("eps_primal_inf", eps_primal_inf)
        _check_positive_int("max_iter", max_iter)
        known = {k for k in dir(proxqp.Settings) if not k.startswith("_")}
        _check_settings("ProxSuite", settings, known)
        self._proxqp = proxqp
        self.eps_abs = float(eps_abs)
        self.eps_rel = float(eps_rel)
        self.eps_primal_inf = float(eps_primal_inf)
        self.max_iter = int(max_iter)
        self.update_preconditioner = bool(update_preconditioner)
        self.retry_cold = bool(retry_cold)
        self.verbose = bool(verbose)
        self.settings = dict(settings)
        self._qp: Any = None
        self._dims: tuple[int, int, int] | None = None

    def reset(self) -> None:
        """Drop the ProxQP object; the next solve builds, initialises and cold-starts."""
        self._qp = None
        self._dims = None

    def _cold_solve(self, qp: QuadraticProgram) -> None:
        """Build a fresh ProxQP object, ``init`` it with ``qp`` and solve."""
        dims = (qp.n, qp.n_eq, qp.n_in)
        solver = self._proxqp.dense.QP(*dims)
        s = solver.settings
        s.eps_abs = self.eps_abs
        s.eps_rel = self.eps_rel
        s.eps_primal_inf = self.eps_primal_inf
        s.max_iter = self.max_iter
        s.verbose = self.verbose
        s.initial_guess = self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        for key, value in self.settings.items():
            setattr(s, key, value)
        self._qp, self._dims = solver, dims
        solver.init(qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u)
        solver.solve()

    def _status(self) -> str:
        raw = self._qp.results.info.status.name
        status = self._STATUS.get(raw)
        return _snake(raw) if status is None else status

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp`` (see :meth:`Solver.solve`)."""
        _check_shapes(qp)
        t0 = time.perf_counter()
        try:
            if self._qp is None or (qp.n, qp.n_eq, qp.n_in) != self._dims:
                self._cold_solve(qp)
                status = self._status()
                iterations = self._qp.results.info.iter
            else:
                self._qp.update(
                    qp.H,
                    qp.g,
                    qp.A,
                    qp.b,
                    qp.C,
                    qp.l,
                    qp.u,
                    update_preconditioner=self.update_preconditioner,
                )
                self._qp.solve()
                status = self._status()
                iterations = self._qp.results.info.iter
                if status != SOLVED and self.retry_cold:
                    self._cold_solve(qp)
                    status = self._status()
                    iterations += self._qp.results.info.iter
            res = self._qp.results
            x = np.array(res.x)
            y = np.array(res.y)
            z = np.array(res.z)
        except Exception as exc:  # backend failure must not escape solve()
            self.reset()
            return self._failure(qp, exc, t0)
        result = self._result(qp, x, y, z, status, iterations, time.perf_counter() - t0)
        if not result.success:
            self.reset()
        return result


class OSQPSolver(Solver):
    """OSQP 1.x on a sparsity pattern that is kept from cycle to cycle.

    On the first solve the solver is set up with the nonzeros of the upper
    triangle of ``H`` (its diagonal always) and of ``[A; C]`` as its CSC
    pattern. Later solves copy the new values into preallocated buffers in
    pattern order (:func:`wbc.kernels.sparse_values`) and call
    ``update(q=, l=, u=, Px=, Ax=)``; no sparse matrix is built again. If an
    entry outside the pattern has become nonzero, the pattern grows to the
    union of both and OSQP is set up again, warm-started from its last
    iterate (:attr:`setups` counts these; on the grasp QPs the pattern settles
    within the first cycles). The QPs of a whole-body controller are sparse
    (the cone rows touch one contact's wrench; a torque row, one arm), so
    OSQP factors a quarter of the dense matrix: about 110 µs a solve on the
    dual-arm grasp instead of about 270 µs with every entry stored
    (``benchmarks/cycle_anatomy.py``). Equality rows are ``b ≤ A x ≤ b``.
    OSQP warm-starts from its previous iterate (``warm_starting=True``);
    after a failed solve the iterate is reset to zero. ``±inf`` bounds are
    fine (clipped to ``±OSQP_INFTY = 1e30``). ``H`` is assumed
    symmetric (only its upper triangle is read). The updates and solves go
    to OSQP's extension object directly (``OSQP._solver`` of OSQP 1.x; the
    public API if it has none): the Python wrapper's ``update`` and
    ``solve`` add about 30 µs a cycle (clipping, a cache of the data for
    derivatives, a namespace of every info field), which is a quarter of
    the solve on the grasp QPs.

    Args:
        eps_abs: OSQP absolute tolerance.
        eps_rel: OSQP relative tolerance.
        max_iter: OSQP iteration limit.
        polishing: Run OSQP's solution polishing.
        adaptive_rho: Adapt the ADMM step size.
        scaling: OSQP's Ruiz equilibration iterations. ``0`` (not OSQP's 10):
            every ``update`` of ``Px``/``Ax`` rescales the matrices, and on
            the grasp QPs that made a solve about a quarter slower with the
            same iterations and solutions; pass ``scaling=10`` for badly
            scaled problems.
        check_termination: Iterations between OSQP's convergence checks. ``10``
            (not OSQP's 25): the grasp QPs converge within about 15 iterations
            from the previous cycle's iterate, so OSQP stops at 20 instead of
            25 (a solve about 7 % faster, the same polished solutions).
        verbose: Let OSQP print its iterations.
        feasibility_tol: See :class:`Solver`.
        **settings: Further OSQP settings (``rho``, ``sigma``,
            ``time_limit``, ...).

    Raises:
        ConfigurationError: On a bad option value or unknown setting name.
    """

    name = "osqp"

    def __init__(
        self,
        *,
        eps_abs: float = 1e-7,
        eps_rel: float = 1e-7,
        max_iter: int = 20000,
        polishing: bool = True,
        adaptive_rho: bool = True,
        scaling: int = 0,
        check_termination: int = 10,
        verbose: bool = False,
        feasibility_tol: float = 1e-6,
        **settings: Any,
    ) -> None:
        super().__init__(feasibility_tol=feasibility_tol)
        import osqp

        if not isinstance(scaling, (int, np.integer)) or isinstance(scaling, bool) or scaling < 0:
            raise ConfigurationError(f"Solver option scaling={scaling!r} must be an integer >= 0")

        _check_tolerances(eps_abs, eps_rel)
        _check_positive_int("max_iter", max_iter)
        _check_positive_int("check_termination", check_termination)
        ext = osqp.OSQP().ext
        known = {k for k in ext.OSQPSettings.__dict__ if not k.startswith("_")}
        known |= {"solver_type", "cg_preconditioner"}
        _check_settings("OSQP", settings, known)
        self._osqp_module = osqp
        self.settings: dict[str, Any] = {
            "eps_abs": float(eps_abs),
            "eps_rel": float(eps_rel),
            "max_iter": int(max_iter),
            "polishing": bool(polishing),
            "adaptive_rho": bool(adaptive_rho),
            "verbose": bool(verbose),
            "warm_starting": True,
            "scaling": int(scaling),
            "check_termination": int(check_termination),
            **settings,
        }
        self._status = {
            int(v): self._status_name(k) for k, v in osqp.SolverStatus.__members__.items()
        }
        self._infinity = float(osqp.constant("OSQP_INFTY"))
        self._solver: Any = None
        self._core: Any = None  # the wrapper's extension object (its update and solve)
        self._dims: tuple[int, int, int] | None = None
        self._masks: tuple[np.ndarray, np.ndarray] | None = None
        self._iterate: tuple[np.ndarray, np.ndarray] | None = None
        self._reset_iterate = False
        #: How many times the OSQP workspace was set up: the first solve, a
        #: change of ``(n, n_eq, n_in)``, or a nonzero outside the stored pattern.
        self.setups = 0

    @staticmethod
    def _status_name(member: str) -> str:
        special = {
            "OSQP_MAX_ITER_REACHED": "max_iter",
            "OSQP_TIME_LIMIT_REACHED": "time_limit",
            "OSQP_NON_CVX": "non_convex",
            "OSQP_SIGINT": "interrupted",
        }
        return special.get(member, member.removeprefix("OSQP_").lower())

    def reset(self) -> None:
        """Drop the OSQP workspace and its pattern; the next solve sets it up again."""
        self._solver = None
        self._core = None
        self._dims = None
        self._masks = None
        self._iterate = None
        self._reset_iterate = False

    def _setup(self, qp: QuadraticProgram) -> None:
        """Set OSQP up on the pattern of ``qp``'s nonzeros joined to the stored one."""
        import scipy.sparse as spa

        n, m = qp.n, qp.n_eq + qp.n_in
        AC = np.vstack([qp.A, qp.C]) if m else np.zeros((0, n))
        P_mask = np.triu(qp.H != 0.0) | np.eye(n, dtype=bool)
        AC_mask = AC != 0.0
        same_dims = self._dims == (n, qp.n_eq, qp.n_in)  # then grow the stored pattern
        if self._masks is not None and same_dims:
            P_mask |= self._masks[0]
            AC_mask |= self._masks[1]
        self._masks = (P_mask, AC_mask)
        self._Px, self._Ax = np.empty(int(P_mask.sum())), np.empty(int(AC_mask.sum()))
        self._l, self._u = np.empty(m), np.empty(m)
        full = sparse_values(
            qp.H, qp.A, qp.C, qp.b, qp.l, qp.u, P_mask, AC_mask, self._Px, self._Ax,
            self._l, self._u, self._infinity,
        )  # fmt: skip
        assert full  # the masks hold every nonzero of qp
        P = spa.csc_matrix((self._Px.copy(), *_csc_pattern(P_mask)), shape=(n, n))
        Amat = spa.csc_matrix((self._Ax.copy(), *_csc_pattern(AC_mask)), shape=(m, n))
        solver = self._osqp_module.OSQP()
        solver.setup(P, qp.g.copy(), Amat, self._l.copy(), self._u.copy(), **self.settings)
        if self._iterate is not None and same_dims:
            solver.warm_start(x=self._iterate[0], y=self._iterate[1])
        self._solver = solver
        self._core = self._extension(solver)
        self._dims = (n, qp.n_eq, qp.n_in)
        self.setups += 1

    @staticmethod
    def _extension(solver: Any) -> Any:
        """The wrapper's extension object (OSQP 1.x's ``OSQP._solver``), or ``None``
        if this OSQP has no such object: its public ``update`` and ``solve`` then serve."""
        core = getattr(solver, "_solver", None)
        names = ("update_data_vec", "update_data_mat", "solve", "info", "solution")
        return core if all(hasattr(type(core), name) for name in names) else None

    def _update(self, q: np.ndarray) -> None:
        """Hand OSQP this cycle's ``q`` and the gathered values and bounds."""
        core = self._core
        if core is None:
            self._solver.update(q=q, l=self._l, u=self._u, Px=self._Px, Ax=self._Ax)
        elif core.update_data_vec(q, self._l, self._u) or core.update_data_mat(
            self._Px, None, self._Ax, None
        ):
            raise WbcError("OSQP rejected the update of its data")

    def _run(self) -> tuple[np.ndarray, np.ndarray, Any]:
        """Solve; copies of ``x`` and ``y``, and OSQP's info."""
        core = self._core
        if core is None:
            out = self._solver.solve(raise_error=False)
            return np.array(out.x), np.array(out.y), out.info
        core.solve()
        solution = core.solution
        return np.array(solution.x), np.array(solution.y), core.info

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp`` (see :meth:`Solver.solve`)."""
        _check_shapes(qp)
        t0 = time.perf_counter()
        n_eq = qp.n_eq
        try:
            fresh = self._reset_iterate  # after a failure, start from zero
            if fresh:
                self._iterate = None
                self._reset_iterate = False
            masks = self._masks
            if self._solver is None or masks is None or (qp.n, n_eq, qp.n_in) != self._dims:
                self._setup(qp)
            elif sparse_values(
                qp.H, qp.A, qp.C, qp.b, qp.l, qp.u, masks[0], masks[1], self._Px, self._Ax,
                self._l, self._u, self._infinity,
            ):  # fmt: skip
                self._update(qp.g)
                if fresh:
                    m = n_eq + qp.n_in
                    self._solver.warm_start(x=np.zeros(qp.n), y=np.zeros(m))
            else:  # a nonzero outside the pattern: grow it
                self._setup(qp)
            x, y_all, info = self._run()
            status = self._status.get(int(info.status_val))
            if status is None:
                status = _snake(str(info.status))
            iterations = info.iter
        except Exception as exc:  # backend failure must not escape solve()
            self.reset()
            return self._failure(qp, exc, t0)
        elapsed = time.perf_counter() - t0
        result = self._result(qp, x, y_all[:n_eq], y_all[n_eq:], status, iterations, elapsed)
        if result.success:
            self._iterate = (x, y_all)
        else:
            self._reset_iterate = True
        return result


def _csc_pattern(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSC ``(indices, indptr)`` of the set entries of ``mask``, rows ascending per column
    (the order of :func:`wbc.kernels.sparse_values`)."""
    cols, rows = np.nonzero(mask.T)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=mask.shape[1]))])
    return rows.astype(np.int64), indptr.astype(np.int64)


class DaqpSolver(Solver):
    """DAQP (dual active set), called directly through a persistent ``daqp.Model``.

    Equalities and inequalities are stacked as ``[A; C]`` with DAQP's
    equality sense on the ``A`` rows; ``±inf`` bounds are passed as they are.
    The model is set up on the first solve and whenever ``(n, n_eq, n_in)``
    changes; later solves ``update`` its data and re-solve from the previous
    working set. The multipliers ``λ`` of DAQP have this module's sign
    convention (``Hx + g + [A; C]ᵀλ = 0``). Only ``exitflag == 1``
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
                f"Unknown QP solver {name!r}; available: {', '.join(available_solvers())}"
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
    * primal and dual residuals (:func:`kkt_residuals`) at most ``tolerance``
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

    :func:`make_solver` puts every backend behind this unless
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


def _installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def available_solvers() -> list[str]:
    """Installed backend names: ``"proxsuite"``, ``"osqp"`` and ``"daqp"`` (direct) first,
    then qpsolvers' others.

    Returns:
        Names accepted by :func:`make_solver`.
    """
    names = [name for name in ("proxsuite", "osqp", "daqp") if _installed(name)]
    if _installed("qpsolvers"):
        import qpsolvers

        names += [s for s in sorted(qpsolvers.available_solvers) if s not in names]
    return names


def check_solver(name: str) -> None:
    """Raise :class:`ConfigurationError` unless ``name`` is in :func:`available_solvers`.

    The message names ``name`` and lists the available backends.
    """
    available = available_solvers()
    if name not in available:
        raise ConfigurationError(
            f"Unknown QP solver {name!r}; available: {', '.join(available) or 'none'}"
        )


def make_solver(name: str = "proxsuite", *, shortcut: bool = True, **options: Any) -> Solver:
    """Create a QP backend by name.

    Args:
        name: ``"proxsuite"`` (persistent dense ProxQP), ``"osqp"`` (persistent
            OSQP), ``"daqp"`` (persistent DAQP model) or any other name in
            :func:`available_solvers` (qpsolvers).
        shortcut: Put the backend behind :class:`ActiveSetShortcut` (the
            default); ``False`` returns the backend alone, which then solves
            every problem.
        **options: Keyword options of :class:`ProxSuiteSolver`,
            :class:`OSQPSolver`, :class:`DaqpSolver` or :class:`QpsolversSolver`.

    Returns:
        A fresh solver with no warm start.

    Raises:
        ConfigurationError: If ``name`` is unknown or not installed (the message
            lists the available names), or an option is invalid.
    """
    check_solver(name)
    backend: Solver
    if name == "proxsuite":
        backend = ProxSuiteSolver(**options)
    elif name == "osqp":
        backend = OSQPSolver(**options)
    elif name == "daqp":
        backend = DaqpSolver(**options)
    else:
        backend = QpsolversSolver(name, **options)
    return ActiveSetShortcut(backend) if shortcut else backend


__all__ = [
    "SOLVED",
    "ActiveSetShortcut",
    "DaqpSolver",
    "OSQPSolver",
    "ProxSuiteSolver",
    "QpsolversSolver",
    "Solver",
    "SolverResult",
    "active_rows",
    "available_solvers",
    "check_solver",
    "kkt_residuals",
    "make_solver",
]
