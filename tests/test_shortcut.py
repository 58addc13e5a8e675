"""Tests of wbc.solvers.shortcut: the certified active-set guess, and the backend behind it."""

from __future__ import annotations

import time

import numpy as np
import pytest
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
    ActiveSetShortcut,
    SolverResult,
    active_rows,
    kkt_residuals,
    make_solver,
)
from wbc.solvers.base import OUT_OF_TIME
from wbc.solvers.shortcut import working_set_solve

pytest.importorskip("proxsuite")  # the reference backend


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
