"""The ``"osqp"`` backend: OSQP 1.x on a sparsity pattern kept from cycle to cycle.

:class:`OSQPSolver` and the compiled kernel that gathers a dense QP's values
in that pattern (:func:`sparse_values`).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ..exceptions import ConfigurationError, WbcError
from ..jit import kernel, used
from ..qp import QuadraticProgram
from .base import (
    OUT_OF_TIME,
    IterationCost,
    Solver,
    SolverResult,
    _check_positive_int,
    _check_settings,
    _check_shapes,
    _check_tolerances,
    _snake,
    cpu_clock,
)

#: Outcomes of :func:`sparse_values`: all written; a nonzero outside the pattern;
#: written, but data that OSQP would refuse.
WRITTEN, OUTSIDE, REFUSED = 0, 1, 2


class OSQPSolver(Solver):
    """OSQP 1.x on a sparsity pattern that is kept from cycle to cycle.

    On the first solve the solver is set up with the nonzeros of the upper
    triangle of ``H`` (its diagonal always) and of ``[A; C]`` as its CSC
    pattern. Later solves copy the new values into preallocated buffers in
    pattern order (:func:`sparse_values`) and call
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
    symmetric (only its upper triangle is read).

    Updates and solves go through OSQP's public ``update`` and
    ``solve(raise_error=False)``. Their Python layer costs about 12 µs a
    solve over the extension object beneath (it clips the bounds again, keeps
    the data for derivatives and copies every info field into a namespace;
    on 3,000 QPs recorded from ``lift``, a median of 94 instead of 82 µs).
    The public ``update`` also drops the error code of OSQP's own update,
    which then keeps the previous data, so that the next ``solve`` would
    answer the previous problem. Hence :func:`sparse_values` reports the data
    OSQP refuses (a non-finite matrix entry, a lower bound above its upper
    bound), and such a problem fails at once, without reaching OSQP.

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
        members = osqp.SolverStatus.__members__
        self._stopped = {  # the statuses of a slice that ran out of iterations or time
            int(members[k]) for k in ("OSQP_MAX_ITER_REACHED", "OSQP_TIME_LIMIT_REACHED")
        }
        self._solver: Any = None
        self._dims: tuple[int, int, int] | None = None
        self._masks: tuple[np.ndarray, np.ndarray] | None = None
        self._iterate: tuple[np.ndarray, np.ndarray] | None = None
        self._reset_iterate = False
        #: CPU time per iteration, for the slices' caps
        self.iteration_cost = IterationCost(first=32)
        self._caps: tuple[int, float] | None = None  # (max_iter, time_limit) set in OSQP
        #: How many times the OSQP workspace was set up: the first solve, a
        #: change of ``(n, n_eq, n_in)``, or a nonzero outside the stored pattern.
        self.setups = 0
        # its kernel: loaded now, after Solver.__init__ ran the other warm-ups
        used(_warm_up)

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
        outcome = sparse_values(
            qp.H, qp.A, qp.C, qp.b, qp.l, qp.u, P_mask, AC_mask, self._Px, self._Ax,
            self._l, self._u, self._infinity,
        )  # fmt: skip
        assert outcome != OUTSIDE  # the masks hold every nonzero of qp
        if outcome == REFUSED:
            raise WbcError(_REFUSED_MESSAGE)
        P = spa.csc_matrix((self._Px.copy(), *_csc_pattern(P_mask)), shape=(n, n))
        Amat = spa.csc_matrix((self._Ax.copy(), *_csc_pattern(AC_mask)), shape=(m, n))
        solver = self._osqp_module.OSQP()
        solver.setup(P, qp.g.copy(), Amat, self._l.copy(), self._u.copy(), **self.settings)
        if self._iterate is not None and same_dims:
            solver.warm_start(x=self._iterate[0], y=self._iterate[1])
        self._solver = solver
        self._caps = None
        self._dims = (n, qp.n_eq, qp.n_in)
        self.setups += 1

    def _set_caps(self, max_iter: int, time_limit: float) -> None:
        """``max_iter`` and ``time_limit`` [s] of the next solve, written only when changed."""
        if self._caps != (max_iter, time_limit):
            self._solver.update_settings(max_iter=max_iter, time_limit=time_limit)
            self._caps = (max_iter, time_limit)

    def _run(self, deadline: float | None) -> tuple[Any, str | None, np.ndarray, np.ndarray]:
        """Solve the loaded problem, in slices until ``deadline`` (a :data:`cpu_clock`
        time) if given; OSQP's info, the status (``None``: OSQP's own), ``x``, ``y``."""
        max_iter = self.settings["max_iter"]
        if deadline is None:
            self._set_caps(max_iter, float(self.settings.get("time_limit", 1e10)))
            out = self._solver.solve(raise_error=False)
            return out.info, None, np.array(out.x), np.array(out.y)
        cost = self.iteration_cost
        iterations = 0
        while True:
            c0 = cpu_clock()
            remaining = deadline - c0
            cap = min(cost.cap(remaining), max_iter - iterations)
            cap = 1 << (cap.bit_length() - 1)  # a power of two
            limit = 2.0 ** math.floor(math.log2(max(remaining, 1e-6)))
            self._set_caps(cap, limit)
            out = self._solver.solve(raise_error=False)
            info = out.info
            cost.observe(cpu_clock() - c0, info.iter)
            iterations += info.iter
            stopped = int(info.status_val) in self._stopped
            if not stopped or iterations >= max_iter:
                info.iter = iterations
                return info, None, np.array(out.x), np.array(out.y)
            if deadline - cpu_clock() < cost.value:  # not one more iteration
                info.iter = iterations
                return info, OUT_OF_TIME, np.array(out.x), np.array(out.y)

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        """Solve ``qp`` (see :meth:`Solver.solve`)."""
        _check_shapes(qp)
        t0 = time.perf_counter()
        refused = self._refusal(qp, t0)
        if refused is not None:
            return refused
        c0 = cpu_clock()
        n_eq = qp.n_eq
        setups = self.setups
        self.setup_time = 0.0
        try:
            fresh = self._reset_iterate  # after a failure, start from zero
            if fresh:
                self._iterate = None
                self._reset_iterate = False
            masks = self._masks
            if self._solver is None or masks is None or (qp.n, n_eq, qp.n_in) != self._dims:
                self._setup(qp)
            else:
                outcome = sparse_values(
                    qp.H, qp.A, qp.C, qp.b, qp.l, qp.u, masks[0], masks[1], self._Px, self._Ax,
                    self._l, self._u, self._infinity,
                )  # fmt: skip
                if outcome == OUTSIDE:  # a nonzero outside the pattern: grow it
                    self._setup(qp)
                elif outcome == REFUSED:
                    raise WbcError(_REFUSED_MESSAGE)
                else:
                    self._solver.update(q=qp.g, l=self._l, u=self._u, Px=self._Px, Ax=self._Ax)
                    if fresh:
                        m = n_eq + qp.n_in
                        self._solver.warm_start(x=np.zeros(qp.n), y=np.zeros(m))
            # the budget is for iterating: a workspace set up in this call (the first
            # solve, a grown pattern: a few per run, ~2-3 ms here) is not counted
            if self.setups != setups:
                self.setup_time = cpu_clock() - c0
            deadline = None if self.budget is None else cpu_clock() + self.budget
            info, status, x, y_all = self._run(deadline)  # copies, kept past the next solve
            if status is None:
                status = self._status.get(int(info.status_val))
            if status is None:
                status = _snake(str(info.status))
            iterations = info.iter
        except Exception as exc:  # backend failure must not escape solve()
            self.reset()
            return self._failure(qp, exc, t0)
        elapsed = time.perf_counter() - t0
        result = self._result(qp, x, y_all[:n_eq], y_all[n_eq:], status, iterations, elapsed)
        if result.success or status == OUT_OF_TIME:
            # a slice stopped by the budget is a better start than zero: starting the
            # next cycle cold after an overrun only made the next one overrun too
            self._iterate = (x, y_all)
        else:
            self._reset_iterate = True
        return result


_REFUSED_MESSAGE = "OSQP would refuse this data: a matrix entry not finite, or a bound l > u"


def _csc_pattern(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSC ``(indices, indptr)`` of the set entries of ``mask``, rows ascending per column
    (the order of :func:`sparse_values`)."""
    cols, rows = np.nonzero(mask.T)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=mask.shape[1]))])
    return rows.astype(np.int64), indptr.astype(np.int64)


# -- compiled kernels (the conventions of wbc.jit: float64 in, no input checks) --


@kernel
def sparse_values(
    H: np.ndarray,
    A: np.ndarray,
    C: np.ndarray,
    b: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    P_mask: np.ndarray,
    AC_mask: np.ndarray,
    Px: np.ndarray,
    Ax: np.ndarray,
    l_out: np.ndarray,
    u_out: np.ndarray,
    infinity: float,
) -> int:
    """Values of a dense QP in a fixed CSC pattern (:class:`OSQPSolver`).

    Writes, column by column and in each column by ascending row, the entries
    of the upper triangle of ``H`` where ``P_mask`` is set into ``Px`` and
    those of ``[A; C]`` where ``AC_mask`` is set into ``Ax``; and the bounds
    ``l = [b; lower]``, ``u = [b; upper]``, clipped to ``[−infinity, infinity]``
    (OSQP's ``OSQP_INFTY``, which it reads as no bound).

    Returns:
        :data:`WRITTEN` (``0``) when done; :data:`OUTSIDE` (``1``) when an
        entry outside the masks is nonzero (``Px`` and ``Ax`` are then
        incomplete: the pattern must grow); :data:`REFUSED` (``2``) when all
        is written but OSQP would refuse the data: an entry in the masks is
        not finite (its KKT matrix is then not quasi-definite) or a row's
        clipped ``l`` exceeds its ``u`` (a NaN bound is passed on, as OSQP
        accepts it).
    """
    n = H.shape[0]
    m_eq = A.shape[0]
    m = m_eq + C.shape[0]
    refused = False
    pos = 0
    for j in range(n):
        for i in range(j + 1):
            value = H[i, j]
            if P_mask[i, j]:
                Px[pos] = value
                pos += 1
                if not np.isfinite(value):
                    refused = True
            elif value != 0.0:
                return OUTSIDE
    pos = 0
    for j in range(n):
        for i in range(m):
            value = A[i, j] if i < m_eq else C[i - m_eq, j]
            if AC_mask[i, j]:
                Ax[pos] = value
                pos += 1
                if not np.isfinite(value):
                    refused = True
            elif value != 0.0:
                return OUTSIDE
    for i in range(m):
        lo = b[i] if i < m_eq else lower[i - m_eq]
        up = b[i] if i < m_eq else upper[i - m_eq]
        l_out[i] = -infinity if lo < -infinity else lo  # (a NaN bound stays NaN)
        u_out[i] = infinity if up > infinity else up
        if l_out[i] > u_out[i]:
            refused = True
    return REFUSED if refused else WRITTEN


def _warm_up() -> None:
    """This module's kernels with the cycle's argument types (:func:`wbc.jit.warm_up`)."""
    z1, z2, e = np.zeros(6), np.zeros((6, 6)), np.eye(6)
    P_mask, AC_mask = np.ones((6, 6), dtype=np.bool_), np.ones((12, 6), dtype=np.bool_)
    sparse_values(e, z2, z2, z1, z1, z1, P_mask, AC_mask, np.zeros(21), np.zeros(72),
                  np.zeros(12), np.zeros(12), 1e30)  # fmt: skip
