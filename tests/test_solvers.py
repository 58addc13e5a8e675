"""Tests of wbc.solvers: every backend against ProxSuite, warm starts, failures."""

from __future__ import annotations

import numpy as np
import pytest
from fresh_process import output_of
from qp_problems import (
    PERSISTENT,
    assert_close,
    assert_solved,
    backend,
    hand_qp,
    perturbed,
    random_qp,
    reference,
)

from wbc.exceptions import ConfigurationError
from wbc.qp import QuadraticProgram
from wbc.solvers import (
    SOLVED,
    Solver,
    SolverResult,
    active_rows,
    available_solvers,
    kkt_residuals,
    make_solver,
)

pytest.importorskip("proxsuite")  # the reference backend

ALL_BACKENDS = ["proxsuite", "osqp", "clarabel", "daqp", "highs", "piqp", "proxqp", "quadprog"]
# Each persistent backend's names for its tolerance and iteration-limit options.
TOLERANCE_OPTION = {"proxsuite": "eps_abs", "osqp": "eps_abs", "daqp": "primal_tol"}
ITERATION_OPTION = {"proxsuite": "max_iter", "osqp": "max_iter", "daqp": "iter_limit"}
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
