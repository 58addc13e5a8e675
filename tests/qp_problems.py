"""QP problems and checks shared by the solver tests (``test_solvers``, ``test_shortcut``)."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.qp import QuadraticProgram
from wbc.solvers import SOLVED, Solver, SolverResult, available_solvers, make_solver

#: The backends wbc drives directly, with a persistent workspace.
PERSISTENT = ["proxsuite", "osqp", "daqp"]
# Tight tolerances for the qpsolvers backends, so that they can be compared at 1e-6.
OPTIONS: dict[str, dict] = {
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
    "piqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "highs": {"qp_regularization_value": 1e-12},  # default 1e-7 leaves dual residuals ~1e-6
}


def backend(name: str, **options) -> Solver:
    """``make_solver`` or skip if ``name`` is not installed."""
    if name not in available_solvers():
        pytest.skip(f"QP backend {name!r} is not installed")
    return make_solver(name, **{"shortcut": False, **OPTIONS.get(name, {}), **options})


def random_qp(
    seed: int, n: int = 12, n_eq: int = 4, n_in: int = 16, *, density: float = 1.0
) -> QuadraticProgram:
    """Strictly convex, feasible QP with two-sided, upper-only, lower-only and free rows.

    The unconstrained minimiser lies far outside the feasible set, so several
    inequality rows are active at the solution. With ``density < 1`` the
    off-diagonal of ``H`` is zero and ``A``, ``C`` keep only that fraction of
    their entries (row 3 of ``C`` is all zero); the same seed gives the same
    nonzero values and the same interior point ``x0`` for every density.
    """
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((n, n))
    H = M @ M.T / n + 0.1 * np.eye(n)
    x0 = rng.standard_normal(n)
    A = rng.standard_normal((n_eq, n))
    C = rng.standard_normal((n_in, n))
    margin_l = rng.uniform(0.1, 1.0, n_in)
    margin_u = rng.uniform(0.1, 1.0, n_in)
    noise = 10.0 * rng.standard_normal(n)
    if density < 1.0:
        H = np.diag(np.diag(H))
        A = A * (rng.uniform(size=A.shape) < density)
        C = C * (rng.uniform(size=C.shape) < density)
        if n_in > 3:
            C[3] = 0.0
    Cx0 = C @ x0
    l = Cx0 - margin_l
    u = Cx0 + margin_u
    k = n_in // 4
    u[k : 2 * k] = np.inf  # lower-only rows
    l[2 * k : 3 * k] = -np.inf  # upper-only rows
    if n_in > 4:
        l[-1], u[-1] = -np.inf, np.inf  # a free row
    g = -H @ x0 + noise
    return QuadraticProgram(H, g, A, A @ x0, C, l, u)


def perturbed(qp: QuadraticProgram, seed: int, size: float = 1e-2) -> QuadraticProgram:
    rng = np.random.default_rng(seed)
    dH = size * rng.standard_normal(qp.H.shape)
    return QuadraticProgram(
        qp.H + dH @ dH.T,
        qp.g + size * 10 * rng.standard_normal(qp.n),
        qp.A + size * rng.standard_normal(qp.A.shape),
        qp.b + size * rng.standard_normal(qp.n_eq),
        qp.C + size * rng.standard_normal(qp.C.shape),
        qp.l,
        qp.u,
    )


def reference(qp: QuadraticProgram) -> SolverResult:
    result = make_solver("proxsuite", shortcut=False).solve(qp)
    assert result.success, result.status
    return result


def assert_close(x: np.ndarray, x_ref: np.ndarray, rtol: float = 1e-6) -> None:
    err = np.max(np.abs(x - x_ref))
    assert err <= rtol * (1.0 + np.max(np.abs(x_ref))), f"max |x - x_ref| = {err:.2e}"


def assert_solved(result: SolverResult, tol: float = 1e-6) -> None:
    assert result.success, f"status {result.status!r}, primal {result.primal_residual:.1e}"
    assert result.status == SOLVED
    assert result.primal_residual <= tol
    assert result.dual_residual <= tol
    assert result.solve_time > 0.0


def hand_qp(lower_form: bool) -> QuadraticProgram:
    """``min ½‖x‖² − 2 x₀  s.t.  x₁ = 0.5,  x₀ ≤ 1`` (or ``−x₀ ≥ −1``).

    Solution ``x = (1, 0.5)``, ``y = −0.5``, ``z = +1`` (upper form) or ``z = −1``
    (lower form).
    """
    C = np.array([[-1.0, 0.0]]) if lower_form else np.array([[1.0, 0.0]])
    l = np.array([-1.0]) if lower_form else np.array([-np.inf])
    u = np.array([np.inf]) if lower_form else np.array([1.0])
    return QuadraticProgram(
        np.eye(2), np.array([-2.0, 0.0]), np.array([[0.0, 1.0]]), np.array([0.5]), C, l, u
    )
