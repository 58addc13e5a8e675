r"""Every installed QP backend on the same recorded sequence of controller QPs.

The QPs are recorded once per session from the closed loop of two scenarios
(ProxSuite alone in the loop, ``shortcut=False``): the first 0.6 s of
``lift`` (squeeze ramp, normal force rows active) and a window around the
onset of the 10 N push in ``push``. Every 20th QP is kept, a deep copy of
``controller.last_assembly.qp`` with the torque map ``τ = T x + t₀`` of its
tick and the controller's own solution. Each backend (a fresh
:func:`~wbc.solvers.make_solver` per backend and sequence with
``shortcut=False``, fed the QPs in order, so ProxSuite's and OSQP's warm
starts are exercised), and the default solver (ProxSuite behind
:class:`~wbc.solvers.ActiveSetShortcut`), must report success, scaled KKT
residuals ≤ 1e-6 and torques within ``‖τ − τ_ref‖ ≤ 1e-4 ‖τ_ref‖`` of
ProxSuite's in the loop.

**Scaled residuals.** The unscaled residuals of :func:`wbc.solvers.kkt_residuals`
are divided by one plus the magnitude of the terms that must cancel (OSQP's
relative criteria, Stellato et al. 2020, §3.4):

.. math::

    \hat r_p &= \max\left(\frac{\|Ax-b\|_\infty}{1+\max(\|Ax\|_\infty, \|b\|_\infty)},\
        \frac{\|[Cx-u]^+, [l-Cx]^+\|_\infty}{1+\max(\|Cx\|_\infty, |l|_{fin}, |u|_{fin})}\right) \\
    \hat r_d &= \frac{\|Hx+g+A^Ty+C^Tz\|_\infty}
        {1+\max(\|Hx\|_\infty, \|g\|_\infty, \|A^Ty\|_\infty, \|C^Tz\|_\infty)} \\
    \hat r_g &= \frac{|x^THx + g^Tx + b^Ty + u^T[z]^+ + l^T[z]^-|}
        {1+\max(|x^THx|, |g^Tx|, |b^Ty|, |u^T[z]^+|, |l^T[z]^-|)}

(``|·|_fin``: largest finite bound). Equalities and inequalities are scaled
separately so the dynamics rows (newtons) are not judged against the torque
bounds (up to ~900 in the energy-tank row).

**Options.** These QPs are weakly regularised (smallest Hessian eigenvalue
~1e-6, condition number ~1e6), so a solver stopping at its default 1e-5..1e-7
tolerance can return torques far from the optimum. Backends whose defaults
cannot meet the bounds get tighter options in :data:`OPTIONS` (not looser
bounds); :data:`KNOWN_FAILURES` lists what no option fixes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from wbc.controller import Controller, QPController
from wbc.loop import simulate
from wbc.qp import QuadraticProgram
from wbc.scenario import load_scenario
from wbc.solvers import SolverResult, available_solvers, kkt_residuals, make_solver
from wbc.state import State
from wbc.world import MujocoWorld

pytest.importorskip("proxsuite")  # the reference backend runs the recording loop

KNOWN_BACKENDS = ["proxsuite", "osqp", "clarabel", "daqp", "highs", "piqp", "proxqp", "quadprog"]
BACKENDS = KNOWN_BACKENDS + [s for s in available_solvers() if s not in KNOWN_BACKENDS]
#: The default solver: ProxSuite behind the certified active-set shortcut.
SHORTCUT = "proxsuite+shortcut"
EVERY = 20  # keep every 20th QP of the closed loop
KKT_TOL = 1e-6  # scaled, see the module docstring
TAU_RTOL = 1e-4  # ‖τ − τ_ref‖ ≤ TAU_RTOL ‖τ_ref‖

#: Options for backends whose defaults cannot meet the bounds on these QPs.
OPTIONS: dict[str, dict] = {
    # ProxQP through qpsolvers runs with ProxSuite's default eps_abs = 1e-5:
    # torques 1e-2 off in the squeeze ramp of lift. (The "proxsuite" backend
    # of wbc defaults to eps_abs = 1e-8.)
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
    # HiGHS adds qp_regularization_value = 1e-7 to the Hessian, a tenth of its
    # smallest eigenvalue here: scaled dual residuals ~2e-6, gap ~1e-5.
    "highs": {"qp_regularization_value": 1e-12},
}

#: Backends that fail a bound with every option tried, and why: each is an
#: expected failure (``xfail``) of the replay test. None with the tested
#: versions: HiGHS was one on earlier recordings (its own KKT check rejected
#: some of its solutions); highspy 1.16.1 solves all of today's within the bounds.
KNOWN_FAILURES: dict[str, str] = {}


@dataclass(frozen=True)
class Recorded:
    """One QP of the closed loop and what ProxSuite made of it in the loop."""

    t: float
    qp: QuadraticProgram
    tau_matrix: np.ndarray
    tau_offset: np.ndarray
    x: np.ndarray

    def torques(self, x: np.ndarray) -> np.ndarray:
        return self.tau_matrix @ x + self.tau_offset


def record(name: str, start: float, end: float) -> list[Recorded]:
    """Every ``EVERY``-th QP of ``name`` in ``[start, end)`` (closed loop from ``t = 0``)."""
    scenario = load_scenario(name)()
    world, state, controller = scenario.setup(
        solver=make_solver("proxsuite", shortcut=False), seed=0
    )
    out: list[Recorded] = []
    tick = iter(range(10**9))

    def keep(t: float, state: State, world: MujocoWorld, controller: Controller) -> dict:
        if next(tick) % EVERY == 0 and t >= start - 1e-9:
            assert isinstance(controller, QPController)
            assembly, result = controller.last_assembly, controller.last_result
            assert assembly is not None and result is not None and result.success, result
            out.append(
                Recorded(
                    t,
                    assembly.qp.copy(),  # the assembly reuses its buffers
                    assembly.ctx.tau_matrix.copy(),
                    assembly.ctx.tau_offset.copy(),
                    result.x.copy(),
                )
            )
        return {}

    simulate(world, state, controller, duration=end, on_tick=scenario.on_tick, record=keep)
    return out


@pytest.fixture(scope="session")
def sequences() -> dict[str, list[Recorded]]:
    """The recorded QPs, once per session: 30 from lift, 30 from push."""
    onset = load_scenario("push")().phases["force"]  # type: ignore[attr-defined]
    # the 10 N push starts at `onset` (2 s)
    return {
        "lift": record("lift", 0.0, 0.6),
        "push": record("push", onset - 0.2, onset + 0.4),
    }


def scaled_residuals(qp: QuadraticProgram, r: SolverResult) -> tuple[float, float, float]:
    """Scaled primal, dual and gap residuals (module docstring)."""
    x, y, z = r.x, r.y, r.z
    primal, dual, gap = kkt_residuals(qp, x, y, z)
    if not np.isfinite([primal, dual, gap]).all():
        return np.inf, np.inf, np.inf
    inf_norm = lambda v: float(np.abs(v).max(initial=0.0))  # noqa: E731
    Hx, Ax, Cx = qp.H @ x, qp.A @ x, qp.C @ x
    eq = inf_norm(Ax - qp.b) / (1.0 + max(inf_norm(Ax), inf_norm(qp.b)))
    viol = max(inf_norm(np.maximum(Cx - qp.u, 0.0)), inf_norm(np.maximum(qp.l - Cx, 0.0)))
    bounds = np.concatenate([qp.l[np.isfinite(qp.l)], qp.u[np.isfinite(qp.u)]])
    ineq = viol / (1.0 + max(inf_norm(Cx), inf_norm(bounds)))
    dual_scale = max(inf_norm(Hx), inf_norm(qp.g), inf_norm(y @ qp.A), inf_norm(z @ qp.C))
    z_up, z_lo = np.maximum(z, 0.0), np.minimum(z, 0.0)
    fin_u, fin_l = np.isfinite(qp.u), np.isfinite(qp.l)
    terms = [x @ Hx, qp.g @ x, qp.b @ y, qp.u[fin_u] @ z_up[fin_u], qp.l[fin_l] @ z_lo[fin_l]]
    gap_scale = max(abs(float(v)) for v in terms)
    return max(eq, ineq), dual / (1.0 + dual_scale), gap / (1.0 + gap_scale)


@dataclass
class Replay:
    results: list[SolverResult]
    residuals: np.ndarray  # (k, 3) scaled primal, dual, gap
    tau_error: np.ndarray  # (k,) ‖τ − τ_ref‖ / ‖τ_ref‖


_REPLAYS: dict[tuple[str, str], Replay] = {}


def replay(name: str, sequence: str, sequences: dict[str, list[Recorded]]) -> Replay:
    """All QPs of ``sequence`` through a fresh ``name`` backend, in order (cached)."""
    if name != SHORTCUT and name not in available_solvers():
        pytest.skip(f"QP backend {name!r} is not installed")
    key = (name, sequence)
    if key not in _REPLAYS:
        solver = (
            make_solver("proxsuite")
            if name == SHORTCUT
            else make_solver(name, shortcut=False, **OPTIONS.get(name, {}))
        )
        results, residuals, errors = [], [], []
        for item in sequences[sequence]:
            r = solver.solve(item.qp)
            tau_ref = item.torques(item.x)
            tau = item.torques(r.x)
            results.append(r)
            residuals.append(scaled_residuals(item.qp, r))
            errors.append(np.linalg.norm(tau - tau_ref) / np.linalg.norm(tau_ref))
        _REPLAYS[key] = Replay(results, np.array(residuals), np.array(errors))
    return _REPLAYS[key]


def known_failure(name: str) -> list[pytest.MarkDecorator]:
    reason = KNOWN_FAILURES.get(name)
    return [pytest.mark.xfail(reason=reason, strict=False)] if reason else []


CASES = [(b, s) for b in [*BACKENDS, SHORTCUT] for s in ("lift", "push")]
IDS = [f"{b}-{s}" for b, s in CASES]


def test_recorded_sequences_are_meaningful(sequences: dict[str, list[Recorded]]) -> None:
    """Same-size QPs, the grasp's dimensions, and some with active inequality rows."""
    assert [len(s) for s in sequences.values()] == [30, 30]
    dims = {(r.qp.n, r.qp.n_eq, r.qp.n_in) for s in sequences.values() for r in s}
    assert len(dims) == 1
    n, n_eq, _ = dims.pop()
    assert n == 32 and n_eq == 18  # x = (q̈ ∈ R^20, λ ∈ R^12); 6 dynamics + 12 no-slip rows
    active = [
        np.any(np.isclose(r.qp.C @ r.x, r.qp.u, atol=1e-7, rtol=0))
        or np.any(np.isclose(r.qp.C @ r.x, r.qp.l, atol=1e-7, rtol=0))
        for r in sequences["lift"]
    ]
    assert any(active) and not all(active)


@pytest.mark.parametrize(
    ("name", "sequence"), [pytest.param(b, s, marks=known_failure(b)) for b, s in CASES], ids=IDS
)
def test_backend_solves_every_recorded_qp(
    name: str, sequence: str, sequences: dict[str, list[Recorded]]
) -> None:
    rep = replay(name, sequence, sequences)
    failed = [(i, r.status) for i, r in enumerate(rep.results) if not r.success]
    assert not failed, f"{name}: failed solves (index, status): {failed}"
    worst = rep.residuals.max(axis=0)
    assert np.all(worst <= KKT_TOL), (
        f"{name}: worst scaled primal/dual/gap residuals {worst.tolist()} > {KKT_TOL}"
    )


@pytest.mark.parametrize(("name", "sequence"), CASES, ids=IDS)
def test_backend_torques_agree_with_proxsuite(
    name: str, sequence: str, sequences: dict[str, list[Recorded]]
) -> None:
    """On the QPs the backend reports solved: a failed solve's torques are never
    sent (the controller falls back), and failures are the other test's subject."""
    rep = replay(name, sequence, sequences)
    solved = np.array([r.success for r in rep.results])
    assert solved.sum() >= len(solved) // 2, f"{name}: solved {solved.sum()} of {len(solved)}"
    error = np.where(solved, rep.tau_error, 0.0)
    worst = float(np.max(error))
    assert worst <= TAU_RTOL, (
        f"{name}: torques differ from ProxSuite's by {worst:.3g} (relative) at QP "
        f"{int(np.argmax(error))}"
    )


@pytest.mark.parametrize("sequence", ["lift", "push"])
def test_shortcut_serves_the_unchanged_active_sets_and_the_backend_the_rest(
    sequence: str, sequences: dict[str, list[Recorded]]
) -> None:
    """Between every 20th QP the active set changes now and then: there ProxSuite solves."""
    rep = replay(SHORTCUT, sequence, sequences)
    served = [r.shortcut for r in rep.results]
    assert sum(served) >= len(served) // 2, served
    if sequence == "lift":  # rows become active and inactive in the squeeze ramp
        assert not all(served[1:]), served
    for r in rep.results:
        assert (r.iterations == 0) == r.shortcut
