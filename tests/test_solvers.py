"""Tests of wbc.solvers: every backend against ProxSuite, warm starts, failures."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fresh_process import output_of

from wbc.exceptions import ConfigurationError
from wbc.qp import QuadraticProgram
from wbc.solvers import (
    SOLVED,
    ActiveSetShortcut,
    Solver,
    SolverResult,
    active_rows,
    available_solvers,
    kkt_residuals,
    make_solver,
)
from wbc.solvers.base import OUT_OF_TIME
from wbc.solvers.shortcut import working_set_solve

pytest.importorskip("proxsuite")  # the reference backend

ALL_BACKENDS = ["proxsuite", "osqp", "clarabel", "daqp", "highs", "piqp", "proxqp", "quadprog"]
PERSISTENT = ["proxsuite", "osqp", "daqp"]
# Each persistent backend's names for its tolerance and iteration-limit options.
TOLERANCE_OPTION = {"proxsuite": "eps_abs", "osqp": "eps_abs", "daqp": "primal_tol"}
ITERATION_OPTION = {"proxsuite": "max_iter", "osqp": "max_iter", "daqp": "iter_limit"}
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


# -- KKT residuals --------------------------------------------------------------------


@pytest.mark.parametrize("lower_form", [False, True])
def test_kkt_residuals_vanish_at_the_optimum_only(lower_form: bool) -> None:
    qp = hand_qp(lower_form)
    x, y, z = np.array([1.0, 0.5]), np.array([-0.5]), np.array([-1.0 if lower_form else 1.0])
    assert kkt_residuals(qp, x, y, z) == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)

    primal, dual, _ = kkt_residuals(qp, x + np.array([0.25, 0.0]), y, z)
    assert primal == pytest.approx(0.25)  # x₀ = 1.25 violates x₀ ≤ 1 by 0.25
    assert dual == pytest.approx(0.25)
    _, dual, gap = kkt_residuals(qp, x, y, -z)  # wrong sign: multiplier on the infinite bound
    assert dual == pytest.approx(2.0)
    assert gap == pytest.approx(1.0)  # the infinite bound drops out: |1.25 - 2 - 0.25|
    primal, _, _ = kkt_residuals(qp, np.array([1.0, 0.7]), y, z)
    assert primal == pytest.approx(0.2)  # equality residual
    assert all(np.isnan(kkt_residuals(qp, np.array([np.nan, 0.5]), y, z)))


class _FixedSolver(Solver):
    """Returns a given point, to test the success rule shared by all backends."""

    name = "fixed"

    def __init__(self, x: np.ndarray, status: str) -> None:
        super().__init__(feasibility_tol=1e-6)
        self.x, self.status = x, status

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        return self._result(qp, self.x, np.array([-0.5]), np.array([1.0]), self.status, 3, 1e-6)

    def reset(self) -> None:
        pass


@pytest.mark.parametrize(
    ("x", "status", "success"),
    [
        ([1.0, 0.5], "solved", True),
        ([1.0, 0.5 + 1.5e-6], "solved", True),  # within 1e-6 · (1 + max|b, u|) = 2e-6
        ([1.0, 0.5 + 5e-6], "solved", False),  # primal residual too large
        ([1.0, 0.5], "solved_inaccurate", False),
        ([1.0, 0.5], "max_iter", False),
        ([np.nan, 0.5], "solved", False),
        ([np.inf, 0.5], "solved", False),
    ],
)
def test_success_requires_clean_status_finite_x_and_small_primal_residual(
    x: list, status: str, success: bool
) -> None:
    result = _FixedSolver(np.array(x), status).solve(hand_qp(lower_form=False))
    assert result.success is success
    assert result.status == status
    assert result.iterations == 3


# -- every backend against ProxSuite ----------------------------------------------------


@pytest.mark.parametrize("name", ALL_BACKENDS)
@pytest.mark.parametrize("lower_form", [False, True])
def test_multiplier_sign_convention(name: str, lower_form: bool) -> None:
    result = backend(name).solve(hand_qp(lower_form))
    assert_solved(result)
    np.testing.assert_allclose(result.x, [1.0, 0.5], atol=1e-6)
    np.testing.assert_allclose(result.y, [-0.5], atol=1e-6)
    np.testing.assert_allclose(result.z, [-1.0 if lower_form else 1.0], atol=1e-6)
    assert result.duality_gap <= 1e-6


def test_reference_problems_have_active_upper_and_lower_rows() -> None:
    for seed in range(4):
        qp = random_qp(seed)
        ref = reference(qp)
        assert ref.primal_residual <= 1e-8 and ref.dual_residual <= 1e-8
        assert ref.duality_gap <= 1e-6
        assert np.count_nonzero(ref.z > 1e-6) >= 1, "no active upper bound"
        assert np.count_nonzero(ref.z < -1e-6) >= 1, "no active lower bound"
        assert np.all(ref.z[np.isinf(qp.u)] <= 1e-9) and np.all(ref.z[np.isinf(qp.l)] >= -1e-9)


@pytest.mark.parametrize("name", ALL_BACKENDS)
def test_backend_matches_proxsuite(name: str) -> None:
    for seed in range(4):
        qp = random_qp(seed)
        result = backend(name).solve(qp)
        assert_solved(result)
        assert_close(result.x, reference(qp).x)
        assert result.x.shape == (qp.n,)
        assert result.y.shape == (qp.n_eq,)
        assert result.z.shape == (qp.n_in,)


@pytest.mark.parametrize("name", ALL_BACKENDS)
def test_repeated_solves_of_perturbed_problems_match_cold_solves(name: str) -> None:
    solver = backend(name)
    qp = random_qp(10)
    warm_iterations, cold_iterations = 0, 0
    for k in range(15):
        qp = perturbed(qp, seed=k, size=1e-3)  # a slowly drifting problem, as in control
        warm = solver.solve(qp)
        cold = backend(name).solve(qp)
        assert_solved(warm)
        assert_solved(cold)
        assert_close(warm.x, cold.x)
        warm_iterations += warm.iterations
        cold_iterations += cold.iterations
    if name in PERSISTENT:
        assert warm_iterations < cold_iterations, "warm start did not save iterations"


@pytest.mark.parametrize("name", PERSISTENT)
def test_entries_that_were_zero_may_become_nonzero(name: str) -> None:
    solver = backend(name)
    sparse = random_qp(20, density=0.3)
    dense = random_qp(20)
    assert np.count_nonzero(sparse.C == 0) > sparse.C.size // 2
    first = solver.solve(sparse)
    assert_solved(first)
    assert_close(first.x, reference(sparse).x)

    def persistent() -> object:
        return next(getattr(solver, a) for a in ("_solver", "_qp", "_model") if hasattr(solver, a))

    kept = persistent()
    assert kept is not None
    second = solver.solve(dense)
    assert_solved(second)
    assert_close(second.x, reference(dense).x)
    if name == "osqp":  # its pattern grew to the dense one: set up once more
        assert solver.setups == 2 and persistent() is not kept
        kept = persistent()
    third = solver.solve(sparse)  # and back
    assert_solved(third)
    assert_close(third.x, first.x)
    # The same backend object served the last problems: updated, not rebuilt.
    assert persistent() is kept
    if name == "osqp":
        assert solver.setups == 2


@pytest.mark.parametrize("name", ALL_BACKENDS)
def test_dimension_change_rebuilds(name: str) -> None:
    solver = backend(name)
    for n, n_eq, n_in in [(12, 4, 16), (8, 2, 10), (12, 4, 16), (10, 0, 8), (6, 3, 0)]:
        qp = random_qp(n + 3 * n_eq + n_in, n, n_eq, n_in)
        result = solver.solve(qp)
        assert_solved(result)
        assert_close(result.x, reference(qp).x)
        assert result.z.shape == (n_in,)
        assert result.y.shape == (n_eq,)


# -- failures -------------------------------------------------------------------------


def infeasible_equality_vs_inequality() -> QuadraticProgram:
    """``x₀ = 1`` and ``x₀ + x₁ ≤ 0`` and ``x₁ ≥ 0``: no solution."""
    return QuadraticProgram(
        np.eye(3),
        np.ones(3),
        np.array([[1.0, 0.0, 0.0]]),
        np.array([1.0]),
        np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]),
        np.array([-np.inf, 0.0]),
        np.array([0.0, np.inf]),
    )


def infeasible_inequalities() -> QuadraticProgram:
    """``x₀ + x₁ ≥ 1`` and ``x₀ + x₁ ≤ 0``: no solution."""
    C = np.array([[1.0, 1.0], [1.0, 1.0]])
    return QuadraticProgram(
        np.eye(2),
        np.zeros(2),
        np.zeros((0, 2)),
        np.zeros(0),
        C,
        np.array([1.0, -np.inf]),
        np.array([np.inf, 0.0]),
    )


@pytest.mark.parametrize("name", ALL_BACKENDS)
@pytest.mark.parametrize("make_qp", [infeasible_equality_vs_inequality, infeasible_inequalities])
def test_infeasible_problem_is_a_failure_not_an_exception(name: str, make_qp) -> None:
    solver = backend(name)
    infeasible = make_qp()
    # A feasible problem of the same size first, so the infeasible one is a warm update.
    feasible = random_qp(30, n=infeasible.n, n_eq=infeasible.n_eq, n_in=infeasible.n_in)
    assert_solved(solver.solve(feasible))
    result = solver.solve(infeasible)
    assert result.success is False
    assert result.status != SOLVED and result.status
    if name in PERSISTENT and make_qp is infeasible_equality_vs_inequality:
        assert result.status == "primal_infeasible"
    recovered = solver.solve(feasible)  # the failure must not poison the warm start
    assert_solved(recovered)
    assert_close(recovered.x, reference(feasible).x)


@pytest.mark.parametrize("name", ALL_BACKENDS)
@pytest.mark.parametrize(
    ("block", "cause"),
    [("H", "H is not finite"), ("g", "g is not finite"), ("l", "a bound l or u is NaN")],
)
def test_data_no_backend_can_take_is_refused_and_the_warm_start_kept(
    name: str, block: str, cause: str
) -> None:
    """A NaN entry is refused before the backend (ProxSuite ran 3 million
    iterations on a NaN g, DAQP called it solved); the next problem solves."""
    solver = backend(name)
    qp = random_qp(170)
    assert_solved(solver.solve(qp))
    data = {k: getattr(qp, k).copy() for k in ("H", "g", "A", "b", "C", "l", "u")}
    data[block].flat[0] = np.nan
    result = solver.solve(QuadraticProgram(**data))
    assert not result.success and result.status == f"refused: {cause}"
    assert result.iterations == 0 and np.all(np.isnan(result.x))
    assert_close(solver.solve(qp).x, reference(qp).x)


@pytest.mark.parametrize("name", PERSISTENT)
def test_iteration_limit_is_reported(name: str) -> None:
    limit = {ITERATION_OPTION[name]: 1}
    result = backend(name, **limit).solve(random_qp(40, n=20, n_eq=6, n_in=30))
    assert result.success is False
    assert result.status == "max_iter"


@pytest.mark.parametrize("block", ["H", "g", "b", "l", "u", "A", "C"])
def test_a_malformed_problem_is_refused_when_made(block: str) -> None:
    qp = random_qp(50)
    blocks = {k: getattr(qp, k) for k in ("H", "g", "A", "b", "C", "l", "u")}
    blocks[block] = blocks[block][..., :-1]  # drop the last column / entry
    with pytest.raises(ConfigurationError, match=f"QP block {block} has shape"):
        QuadraticProgram(**blocks)
    blocks[block] = blocks[block].tolist()
    with pytest.raises(ConfigurationError, match=f"QP block {block} must be a numpy array"):
        QuadraticProgram(**blocks)


def test_a_problems_blocks_cannot_be_replaced() -> None:
    import dataclasses

    qp = random_qp(50)
    with pytest.raises(dataclasses.FrozenInstanceError):
        qp.g = np.zeros(qp.n + 1)  # type: ignore[misc]
    qp.g[:] = 0.0  # values are written in place, as the assembly does


@pytest.mark.parametrize("name", ALL_BACKENDS)
@pytest.mark.parametrize("block", ["g", "b", "l", "A", "C"])
def test_malformed_problem_object_is_a_configuration_error(name: str, block: str) -> None:
    """Another object with a QP's fields is checked by every backend before its solve."""
    from types import SimpleNamespace

    qp = random_qp(50)
    blocks = {k: getattr(qp, k) for k in ("H", "g", "A", "b", "C", "l", "u")}
    blocks[block] = blocks[block][..., :-1]  # drop the last column / entry
    with pytest.raises(ConfigurationError, match=f"QP block {block} has shape"):
        backend(name).solve(SimpleNamespace(**blocks))  # type: ignore[arg-type]


def test_osqp_solved_inaccurate_is_a_failure() -> None:
    solver = backend("osqp", eps_abs=1e-12, eps_rel=1e-12, max_iter=50, polishing=False)
    result = solver.solve(random_qp(60, n=20, n_eq=6, n_in=30))
    assert result.status in {"solved_inaccurate", "max_iter"}
    assert result.success is False


# -- configuration --------------------------------------------------------------------


def test_unknown_solver_name_lists_available_ones() -> None:
    with pytest.raises(ConfigurationError, match="'no_such_solver'") as info:
        make_solver("no_such_solver")
    for name in available_solvers():
        assert name in str(info.value)


def test_a_qpsolvers_backend_made_directly_refuses_a_name_qpsolvers_lacks() -> None:
    """``QpsolversSolver`` names qpsolvers' own installed backends (``make_solver``
    lists every name it accepts, the direct backends first)."""
    qpsolvers = pytest.importorskip("qpsolvers")
    from wbc.solvers.qpsolvers_ import QpsolversSolver

    with pytest.raises(ConfigurationError, match="'no_such_solver' is not an installed") as info:
        QpsolversSolver("no_such_solver")
    for name in qpsolvers.available_solvers:
        assert name in str(info.value)


def test_available_solvers_lists_persistent_backends_first() -> None:
    names = available_solvers()
    assert names[:2] == ["proxsuite", "osqp"] or names[:1] == ["proxsuite"]
    assert len(names) == len(set(names))
    for name in names:
        assert make_solver(name).name == name
    assert make_solver().name == "proxsuite"


def test_a_direct_backend_is_made_without_importing_qpsolvers() -> None:
    """``make_solver("proxsuite")`` does not import qpsolvers, which imports every
    backend it finds (about 0.3 s at each start of ``wbc run``)."""
    probe = (
        "import sys\n"
        "from wbc.solvers import make_solver\n"
        "make_solver('proxsuite')\n"
        "print('qpsolvers' in sys.modules)\n"
    )
    assert output_of(probe) == "False"


@pytest.mark.parametrize("name", PERSISTENT)
def test_bad_options_are_configuration_errors(name: str) -> None:
    backend(name)  # skip if missing
    tolerance, iterations = TOLERANCE_OPTION[name], ITERATION_OPTION[name]
    with pytest.raises(ConfigurationError, match=f"{tolerance}=-1"):
        make_solver(name, **{tolerance: -1.0})
    with pytest.raises(ConfigurationError, match=f"{iterations}=0"):
        make_solver(name, **{iterations: 0})
    with pytest.raises(ConfigurationError, match="not_a_setting"):
        make_solver(name, not_a_setting=3)
    with pytest.raises(ConfigurationError, match="feasibility_tol=0"):
        make_solver(name, feasibility_tol=0)


def test_osqp_checks_termination_every_ten_iterations_unless_told() -> None:
    backend("osqp")  # skip if missing
    assert make_solver("osqp", shortcut=False).settings["check_termination"] == 10
    assert make_solver("osqp", check_termination=25).backend.settings["check_termination"] == 25
    with pytest.raises(ConfigurationError, match="check_termination=0"):
        make_solver("osqp", check_termination=0)


@pytest.mark.parametrize("bad", ["crossed_bounds", "nan_in_H", "inf_in_C"])
def test_osqp_fails_at_once_on_data_osqp_would_refuse(bad: str) -> None:
    """OSQP's public ``update`` drops the error code of an update that OSQP refuses,
    and OSQP keeps the previous data: solving then would answer the previous
    problem. With a lower bound a hair above an active upper bound, that old
    answer even passes the primal tolerance. The backend fails instead."""
    solver = backend("osqp")
    qp = random_qp(80)
    first = solver.solve(qp)
    assert_solved(first)
    blocks = {k: getattr(qp, k).copy() for k in ("H", "g", "A", "b", "C", "l", "u")}
    blocks["g"] += 1e-3  # the problem moved, too
    if bad == "crossed_bounds":
        row = int(np.flatnonzero(active_rows(qp, first.x, first.z) == 1)[0])
        blocks["l"][row] = blocks["u"][row] + 1e-9
    elif bad == "nan_in_H":
        blocks["H"][0, 0] = np.nan
    else:
        blocks["C"][0, 0] = np.inf
    result = solver.solve(QuadraticProgram(**blocks))
    assert result.success is False
    if bad == "crossed_bounds":
        assert result.status.startswith("error: WbcError: OSQP would refuse this data")
        assert result.iterations == -1  # OSQP did not run
    else:  # refused before OSQP, by every backend
        assert result.status.startswith("refused: ") and result.iterations == 0
    assert_solved(solver.solve(qp))  # the failure does not poison the next solve


def test_reset_drops_the_warm_start() -> None:
    solver = make_solver("proxsuite", shortcut=False)
    qp = random_qp(70)
    solver.solve(qp)
    warm = solver.solve(qp)
    solver.reset()
    cold = solver.solve(qp)
    assert warm.iterations < cold.iterations
    assert_close(warm.x, cold.x)


# -- the active-set shortcut ----------------------------------------------------------


def working_set(qp: QuadraticProgram, side: np.ndarray, tolerance: float = 1e-9):
    x, y, z = np.empty(qp.n), np.empty(qp.n_eq), np.empty(qp.n_in)
    status, *residuals = working_set_solve(
        qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u, side.astype(np.int8), tolerance, x, y, z
    )
    if status in (0, 4):
        assert residuals == list(kkt_residuals(qp, x, y, z))
    else:
        assert np.isnan(residuals).all()
    return status, x, y, z


@pytest.mark.parametrize("seed", range(5))
def test_the_true_active_set_gives_the_solution_to_round_off(seed: int) -> None:
    qp = random_qp(100 + seed)
    ref = reference(qp)
    side = active_rows(qp, ref.x, ref.z)
    assert np.count_nonzero(side) >= 2  # the unconstrained minimiser is far outside
    status, x, y, z = working_set(qp, side)
    assert status == 0
    assert_close(x, ref.x, rtol=1e-7)
    assert_close(z, ref.z, rtol=1e-6)
    assert_close(y, ref.y, rtol=1e-6)
    primal, dual, _ = kkt_residuals(qp, x, y, z)
    assert primal < 1e-12 and dual < 1e-12  # ProxSuite stops at eps_abs = 1e-8
    assert np.all(z[side == 0] == 0.0)


def test_a_wrong_guess_is_detected_and_named_by_its_status() -> None:
    qp = random_qp(110)
    ref = reference(qp)
    side = active_rows(qp, ref.x, ref.z)
    active = np.flatnonzero(side)
    # an active row dropped: the unconstrained direction violates it
    fewer = side.copy()
    fewer[active] = 0
    assert working_set(qp, fewer)[0] == 2
    # an inactive two-sided row held at its upper bound: pulls the other way
    inactive = [
        i for i in np.flatnonzero(side == 0) if np.isfinite(qp.l[i]) and np.isfinite(qp.u[i])
    ]
    statuses = set()
    for i in inactive:
        for s in (1, -1):
            more = side.copy()
            more[i] = s
            statuses.add(working_set(qp, more)[0])
    assert 3 in statuses and 0 not in statuses
    # a row held twice (dependent rows) or a Hessian that is not positive definite
    twice = QuadraticProgram(
        qp.H, qp.g, qp.A, qp.b, np.vstack([qp.C, qp.C[active[:1]]]),
        np.append(qp.l, qp.l[active[0]]), np.append(qp.u, qp.u[active[0]]),
    )  # fmt: skip
    assert working_set(twice, np.append(side, side[active[0]]))[0] == 1
    indefinite = QuadraticProgram(-qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u)
    assert working_set(indefinite, side)[0] == 1
    # the right guess, judged at a tolerance below round-off
    assert working_set(qp, side, tolerance=1e-30)[0] == 4


def test_active_rows_ignores_small_multipliers_away_from_the_bounds() -> None:
    qp = hand_qp(lower_form=False)
    x = np.array([0.5, 0.5])  # C x = 0.5, far from u = 1
    assert active_rows(qp, x, np.array([1e-9]))[0] == 0
    x = np.array([1.0, 0.5])
    assert active_rows(qp, x, np.array([1.0]))[0] == 1
    assert active_rows(qp, x, np.array([-1.0]))[0] == 0  # wrong sign for the upper bound
    lower = hand_qp(lower_form=True)
    assert active_rows(lower, x, np.array([-1.0]))[0] == -1


def test_shortcut_agrees_with_its_backend_on_a_jittering_sequence() -> None:
    solver = make_solver("proxsuite")
    assert isinstance(solver, ActiveSetShortcut) and solver.name == "proxsuite"
    qp = random_qp(120, n=20, n_eq=6, n_in=30)
    served = []
    for k in range(40):
        qp_k = perturbed(qp, k, size=1e-3)
        result = solver.solve(qp_k)
        assert_solved(result, tol=1e-8)
        assert_close(result.x, reference(qp_k).x)
        assert (result.iterations == 0) == result.shortcut
        served.append(result.shortcut)
    assert not served[0]  # the first guess, no active row, is infeasible here
    assert sum(served) >= 20  # the active set of a jittering problem rarely changes
    assert solver.hits == sum(served) and solver.calls == 40


def test_shortcut_hands_a_changed_active_set_to_the_backend_and_learns_it() -> None:
    solver = make_solver("proxsuite")
    qp = random_qp(130)
    first = solver.solve(qp)
    assert not first.shortcut
    assert solver.solve(qp).shortcut  # same problem: the guess is right
    # move the unconstrained minimiser elsewhere: another active set
    moved = QuadraticProgram(qp.H, -qp.g, qp.A, qp.b, qp.C, qp.l, qp.u)
    second = solver.solve(moved)
    assert not second.shortcut and second.success
    assert_close(second.x, reference(moved).x)
    assert solver.solve(moved).shortcut
    solver.reset()
    assert not solver.solve(moved).shortcut  # reset forgets the guess


def test_shortcut_reports_the_backend_failure_on_bad_data() -> None:
    solver = make_solver("proxsuite")
    qp = random_qp(140)
    solver.solve(qp)
    bad = QuadraticProgram(qp.H, np.full(qp.n, np.nan), qp.A, qp.b, qp.C, qp.l, qp.u)
    result = solver.solve(bad)
    assert not result.success and not result.shortcut
    assert not solver.solve(qp).shortcut  # a failed solve leaves no guess
    with pytest.raises(ConfigurationError, match="H has shape"):
        solver.solve(QuadraticProgram(qp.H[:3], qp.g, qp.A, qp.b, qp.C, qp.l, qp.u))


def test_shortcut_hands_its_backend_the_budget_left_or_stops() -> None:
    """Under a budget the backend gets the budget less the failed guess's time,
    and is not called when nothing is left (``out_of_time``); a right guess
    is served under any budget (its work is bounded)."""
    solver = make_solver("proxsuite")
    backend = solver.backend
    budgets: list[float | None] = []
    solve = backend.solve

    def spy(qp: QuadraticProgram) -> SolverResult:
        budgets.append(backend.budget)
        return solve(qp)

    backend.solve = spy  # type: ignore[method-assign]
    qp = random_qp(160)
    solver.budget = 0.5  # [s]
    t0 = time.perf_counter()
    first = solver.solve(qp)  # no guess yet: the backend solves
    wall = time.perf_counter() - t0
    assert not first.shortcut and first.success
    assert len(budgets) == 1 and 0.5 - wall <= budgets[0] < 0.5
    solver.budget = 1e-12  # [s]
    assert solver.solve(qp).shortcut  # the right guess, whatever the budget
    moved = QuadraticProgram(qp.H, -qp.g, qp.A, qp.b, qp.C, qp.l, qp.u)
    late = solver.solve(moved)  # a wrong guess used up the budget
    assert late.status == OUT_OF_TIME and not late.success and not late.shortcut
    assert len(budgets) == 1  # the backend was not called
    assert np.all(np.isnan(late.x))


def test_shortcut_options_are_checked_by_name() -> None:
    with pytest.raises(ConfigurationError, match="tolerance=0"):
        ActiveSetShortcut(make_solver("proxsuite", shortcut=False), tolerance=0)
    with pytest.raises(ConfigurationError, match="backend must be a wbc.solvers.Solver"):
        ActiveSetShortcut("proxsuite")  # type: ignore[arg-type]
    for name in PERSISTENT:
        backend(name)  # skip if missing
        assert not isinstance(make_solver(name, shortcut=False), ActiveSetShortcut)
        assert make_solver(name).backend.name == name  # type: ignore[attr-defined]


def test_shortcut_without_equalities_or_held_rows() -> None:
    """No row at all: ``x = −H⁻¹g``; inequality rows only, none active: the same point."""
    rng = np.random.default_rng(150)
    M = rng.standard_normal((6, 6))
    H, g = M @ M.T + np.eye(6), rng.standard_normal(6)
    x_free = -np.linalg.solve(H, g)
    empty = np.zeros((0, 6)), np.zeros(0)
    bare = QuadraticProgram(H, g, *empty, *empty, np.zeros(0))
    roomy = QuadraticProgram(H, g, *empty, np.eye(6), x_free - 1.0, x_free + 1.0)
    for qp in (bare, roomy):
        result = make_solver("proxsuite").solve(qp)
        assert result.shortcut and result.success
        np.testing.assert_allclose(result.x, x_free, rtol=1e-12)
        assert not result.z.any()


def test_osqp_scaling_is_an_option() -> None:
    backend("osqp")  # skip if missing
    with pytest.raises(ConfigurationError, match="scaling=-1"):
        make_solver("osqp", scaling=-1)
    qp = random_qp(160)
    for scaling in (0, 10):  # the default (none) and OSQP's own
        solver = make_solver("osqp", shortcut=False, scaling=scaling)
        assert solver.settings["scaling"] == scaling  # type: ignore[attr-defined]
        result = solver.solve(qp)
        assert_solved(result)
        assert_close(result.x, reference(qp).x, rtol=1e-5)
