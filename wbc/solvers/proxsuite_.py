"""The ``"proxsuite"`` backend: ProxSuite's dense ProxQP, one persistent ``QP`` object."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ..qp import QuadraticProgram
from .base import (
    OUT_OF_TIME,
    SOLVED,
    IterationCost,
    Solver,
    SolverResult,
    _check_positive,
    _check_positive_int,
    _check_settings,
    _check_shapes,
    _check_tolerances,
    _snake,
    cpu_clock,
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

    A new problem size (a contact added to or removed from the grasp: the
    decision vector ``x = (q̈, λ_1, …, λ_k)`` grows or shrinks at its end)
    builds a new object; building and ``init`` (preconditioner,
    factorisation) are one-off work reported as :attr:`Solver.setup_time`,
    outside the budget, and the solve starts from the last solution cut or
    padded with zeros to the new size: ``q̈`` as it was, a new contact's
    wrench at 0 (where a contact handed over from a support starts), and
    zero multipliers.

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
            ``max_iter_in`` inner ones; ProxSuite's own default of 10000
            took 5-15 s on a small infeasible problem, 1000 takes ~8 ms).
        max_iter_in: ProxQP limit on inner iterations per outer one.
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
        max_iter_in: int = 1500,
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
        _check_positive_int("max_iter_in", max_iter_in)
        known = {k for k in dir(proxqp.Settings) if not k.startswith("_")}
        _check_settings("ProxSuite", settings, known)
        self._proxqp = proxqp
        self.eps_abs = float(eps_abs)
        self.eps_rel = float(eps_rel)
        self.eps_primal_inf = float(eps_primal_inf)
        self.max_iter = int(max_iter)
        self.max_iter_in = int(max_iter_in)
        self.update_preconditioner = bool(update_preconditioner)
        self.retry_cold = bool(retry_cold)
        self.verbose = bool(verbose)
        self.settings = dict(settings)
        self._qp: Any = None
        self._dims: tuple[int, int, int] | None = None
        #: CPU time per (inner or outer) iteration, for the slices' caps
        self.iteration_cost = IterationCost(first=16)
        self._cold_cost = 0.0  # CPU time of the last cold solve [s] (0: none yet)
        self._last_x = np.zeros(0)  # the last successful solution, the guess of a new size

    def reset(self) -> None:
        """Drop the ProxQP object and the last solution; the next solve builds,
        initialises and cold-starts."""
        self._qp = None
        self._dims = None
        self._last_x = np.zeros(0)

    def observe_solution(self, x: np.ndarray) -> None:
        """Keep ``x`` as the last solution: the guess of a solve of a new size."""
        self._last_x = x

    def _cold_solve(
        self,
        qp: QuadraticProgram,
        deadline: float | None,
        guess: np.ndarray | None = None,
        *,
        setup_free: bool = True,
    ) -> tuple[str, int]:
        """Build a fresh ProxQP object, ``init`` it with ``qp`` and solve (until
        ``deadline``, a :data:`cpu_clock` time; from the primal ``guess`` ``(n,)``
        if given); the status and iterations. With ``setup_free`` building and
        ``init`` are :attr:`~Solver.setup_time`, outside the budget (a first
        solve, a new size; not a retry)."""
        c0 = cpu_clock()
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
        if setup_free:
            setup = cpu_clock() - c0
            self.setup_time += setup
            if deadline is not None:
                deadline += setup
        outcome = self._run(deadline, guess)
        self._cold_cost = cpu_clock() - c0
        return outcome

    def _run(self, deadline: float | None, guess: np.ndarray | None = None) -> tuple[str, int]:
        """Solve the loaded problem: at once with the configured caps without a
        ``deadline``, else in slices until it (see the class docstring); the
        first slice from the primal ``guess`` when one is given."""
        qp, s = self._qp, self._qp.settings
        if guess is not None:
            s.initial_guess = self._proxqp.InitialGuess.WARM_START
        if deadline is None:
            s.max_iter, s.max_iter_in = self.max_iter, self.max_iter_in
            self._solve_once(guess)
            return self._status(), qp.results.info.iter
        cost = self.iteration_cost
        iterations = outer = 0
        while True:
            c0 = cpu_clock()
            n = cost.cap(deadline - c0)
            inner = max(1, min(self.max_iter_in, math.isqrt(n)))
            s.max_iter_in = inner
            s.max_iter = max(1, min(self.max_iter - outer, n // (inner + 1)))
            self._solve_once(guess)
            guess = None  # the next slices go on from this one's result
            info = qp.results.info
            cost.observe(cpu_clock() - c0, info.iter)
            iterations += info.iter
            outer += info.iter_ext
            status = self._status()
            if status != "max_iter" or outer >= self.max_iter:
                return status, iterations
            if deadline - cpu_clock() < cost.value:  # not one more iteration
                return OUT_OF_TIME, iterations

    def _solve_once(self, guess: np.ndarray | None) -> None:
        """One ``solve`` call: from ``guess`` (then back to warm starts from the
        previous result), else from the previous result."""
        qp = self._qp
        if guess is None:
            qp.solve()
            return
        qp.solve(guess, None, None)
        qp.settings.initial_guess = self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT

    def _cold_fits(self, deadline: float | None) -> bool:
        """Whether a cold retry fits before ``deadline``: the last cold solve's CPU time."""
        return deadline is None or deadline - cpu_clock() >= self._cold_cost

    def _status(self) -> str:
        raw = self._qp.results.info.status.name
        status = self._STATUS.get(raw)
        return _snake(raw) if status is None else status

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp`` (see :meth:`Solver.solve`)."""
        _check_shapes(qp)
        t0 = time.perf_counter()
        refused = self._refusal(qp, t0)
        if refused is not None:
            return refused
        deadline = None if self.budget is None else cpu_clock() + self.budget
        self.setup_time = 0.0
        try:
            if self._qp is None and self._last_x.size == 0:
                status, iterations = self._cold_solve(qp, deadline)
            elif self._qp is None or (qp.n, qp.n_eq, qp.n_in) != self._dims:
                guess = np.zeros(qp.n)  # a new size: from the last x, cut or padded
                m = min(qp.n, self._last_x.size)
                guess[:m] = self._last_x[:m]
                status, iterations = self._cold_solve(qp, deadline, guess)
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
                status, iterations = self._run(deadline)
                if status != SOLVED and self.retry_cold and self._cold_fits(deadline):
                    status, more = self._cold_solve(qp, deadline, setup_free=False)
                    iterations += more
            res = self._qp.results
            x = np.array(res.x)
            y = np.array(res.y)
            z = np.array(res.z)
        except Exception as exc:  # backend failure must not escape solve()
            self.reset()
            return self._failure(qp, exc, t0)
        result = self._result(qp, x, y, z, status, iterations, time.perf_counter() - t0)
        if result.success:
            self._last_x = x
        else:
            self.reset()
        return result
