"""The grasp-keeping fallback, measured in MuJoCo (:mod:`wbc.fallback`, :mod:`wbc.faults`).

The lift scenario on a shortened schedule (lift 0.5 s, no circle, hold from
1.8 s): faults injected at t = 2 s, mid-hold. Slip is the log's
``pad_offset`` (MuJoCo poses, :meth:`GraspScenario.measured`), counted from
the fault's start; the box's error is against its target (MuJoCo pose).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.constraints import TorqueLimits
from wbc.controller import QPController
from wbc.exceptions import ConfigurationError
from wbc.faults import GarbageSolution, NaNState, SolverOutage
from wbc.loop import simulate
from wbc.qp import QuadraticProgram
from wbc.scenario import load_scenario
from wbc.solvers import make_solver

START = 2.0  # [s] the fault, 0.2 s into the hold
#: the shortened lift (these tests count the fallback cycles the faults cause; with
#: the tests' solve deadline, conftest, a slow machine adds none of its own)
SHORT = dict(lift_time=0.5, circle_radius=0.0, circle_time=0.5)


def run_lift(fault: str, length: float, duration: float, **params):
    """Run the shortened lift with ``fault`` from START; (scenario, controller, log)."""
    scenario = load_scenario("lift")(**SHORT, **params)
    world, state, controller = scenario.setup(solver="proxsuite", seed=0)
    on_tick = scenario.on_tick

    def clock() -> float:
        return state.t

    if fault == "outage":
        controller.solver = SolverOutage(
            controller.solver, start=START, duration=length, clock=clock
        )
    elif fault == "garbage":
        controller.solver = GarbageSolution(
            controller.solver, start=START, duration=length, clock=clock
        )
    elif fault == "nan":
        nan_state = NaNState(start=START, cycles=int(length))

        def on_tick(t, s, w) -> None:  # noqa: ANN001
            scenario.on_tick(t, s, w)
            nan_state(s)

    log = simulate(
        world, state, controller, duration=duration, on_tick=on_tick, record=scenario.record
    )
    return scenario, controller, log


def grasp_after(scenario, log, end: float) -> tuple[float, float, float]:
    """Slip growth from START [m], largest box error after ``end`` and at the end [m]."""
    t = log["t"]
    slip = scenario.measured(log)["slip"].max(axis=1)
    k0 = int(np.searchsorted(t, START))
    error = np.linalg.norm(log["object_position"] - log["target_position"], axis=1)
    after = t >= end
    return float(slip[k0:].max() - slip[k0]), float(error[after].max()), float(error[-1])


def check_torques(controller, log) -> None:
    tau = log["tau"]
    assert np.all(np.isfinite(tau))
    assert np.all(np.abs(tau) <= controller.torque_limit)
    assert log["tau_ratio"].max() <= 1.0


@pytest.mark.parametrize(("length", "slip_bound"), [(0.05, 1e-3), (0.5, 5e-3)])
def test_solver_outage_mid_hold_keeps_the_box(length: float, slip_bound: float) -> None:
    scenario, controller, log = run_lift("outage", length, START + length + 0.4)
    fallback = log["fallback"]
    assert fallback.sum() == round(length / 1e-3)  # every cycle of the outage, no other
    assert all("outage" in r for r, f in zip(log["reason"], fallback, strict=True) if f)
    check_torques(controller, log)
    slip, error_after, error_end = grasp_after(scenario, log, START + length)
    assert slip <= slip_bound
    assert error_after <= 2e-3 and error_end <= 2e-3
    # back to the QP at once, blended: the weight falls from 1 to 0 over the blend time
    blend = log["blend"]
    k = int(np.nonzero(fallback)[0][-1]) + 1
    assert not fallback[k] and 0.0 < blend[k] <= 1.0 and blend[k + 25] == 0.0


def test_safe_torque_alone_would_drop_the_grasp_height() -> None:
    """The check has teeth: with no wrench feedforward and no hold stiffness (the old
    safe torque), the same 50 ms outage moves the box far more than the bound."""
    scenario = load_scenario("lift")(**SHORT)
    world, state, controller = scenario.setup(solver="proxsuite", seed=0)
    controller.hold.stiffness = 0.0
    controller._new_episode = lambda s: controller.hold.episode(s, s.t, None, None)
    controller.solver = SolverOutage(
        controller.solver, start=START, duration=0.05, clock=lambda: state.t
    )
    log = simulate(
        world, state, controller, duration=START + 0.3, on_tick=scenario.on_tick,
        record=scenario.record,
    )  # fmt: skip
    slip, error_after, _ = grasp_after(scenario, log, START + 0.05)
    assert slip > 1e-3 or error_after > 2e-3


def test_nan_state_for_ten_cycles_gives_finite_torques_within_limits() -> None:
    scenario, controller, log = run_lift("nan", 10, START + 0.3)
    fallback = log["fallback"]
    assert fallback.sum() == 10
    reasons = [r for r, f in zip(log["reason"], fallback, strict=True) if f]
    assert all(r.startswith("non-finite state") for r in reasons)
    check_torques(controller, log)
    slip, error_after, _ = grasp_after(scenario, log, START + 0.01)
    assert slip <= 1e-3 and error_after <= 2e-3


def test_garbage_solution_reported_as_solved_is_refused() -> None:
    scenario, controller, log = run_lift("garbage", 0.05, START + 0.3)
    fallback = log["fallback"]
    reasons = {r for r, f in zip(log["reason"], fallback, strict=True) if f}
    assert any("reported 'solved' but x violates its QP" in r for r in reasons)
    assert fallback.sum() >= 50
    check_torques(controller, log)
    slip, error_after, _ = grasp_after(scenario, log, START + 0.05)
    assert slip <= 1e-3 and error_after <= 2e-3


def test_lowered_torque_limit_bounds_every_torque_sent(new_grasp_scene) -> None:
    """With TorqueLimits(scale=0.05) the QP cannot hold the arms up and falls back;
    neither the QP's torques nor the fallback's exceed 5 % of the hardware limit."""
    scene = new_grasp_scene()
    qp = scene.controller
    constraints = [c for c in qp.constraints if not isinstance(c, TorqueLimits)]
    controller = QPController(
        qp.robot, qp.tasks, [*constraints, TorqueLimits(scale=0.05)], solver="proxsuite"
    )
    limit = 0.05 * qp.robot.torque_limit
    np.testing.assert_allclose(controller.torque_limit, limit)
    controller.reset(scene.state)
    fallbacks = 0
    for _ in range(100):
        tau = controller.step(scene.state)
        fallbacks += controller.info.fallback
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limit)
        scene.world.write(tau)
        scene.world.advance()
        q, v = scene.scenario.object_state.estimate(scene.world.read(), scene.state.grasp)
        scene.state.update(q, v, scene.world.time)
        controller.after_step(scene.state)
    assert fallbacks > 0  # the bound was exercised by the fallback too


@pytest.mark.parametrize(
    ("block", "index", "message"),
    [
        ("H", (3, 3), "H is not finite"),
        ("g", 2, "g is not finite"),
        ("C", (2, 1), "C is not finite"),
        ("l", 4, "a bound l or u is NaN"),
    ],
)
def test_non_finite_qp_data_is_refused_before_the_solver(
    new_grasp_scene, block: str, index, message: str
) -> None:
    scene = new_grasp_scene()
    qp = scene.controller
    calls = []

    class Spy(type(qp.solver)):
        def solve(self, problem: QuadraticProgram):
            calls.append(1)
            return super().solve(problem)

    controller = QPController(qp.robot, qp.tasks, qp.constraints, solver=make_solver())
    controller.reset(scene.state)
    controller.step(scene.state)
    assert not controller.info.fallback
    controller.solver.__class__ = Spy
    assemble = controller.formulation.assemble

    def poisoned(*args, **kwargs):
        assembly = assemble(*args, **kwargs)
        getattr(assembly.qp, block)[index] = np.nan
        return assembly

    controller.formulation.assemble = poisoned
    tau = controller.step(scene.state)
    assert controller.info.fallback and message in controller.info.reason
    assert not calls  # the solver was not called
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= controller.torque_limit)


@pytest.mark.solve_deadline
def test_deadline_is_checked(robot) -> None:
    with pytest.raises(
        ConfigurationError, match=r"deadline must be > 0 s \(inf: none\), got -0.001"
    ):
        QPController(robot, [], deadline=-1e-3)
    with pytest.raises(ConfigurationError, match="got nan"):
        QPController(robot, [], deadline=math.nan)
    assert QPController(robot, [], dt=2e-3).deadline == 2e-3


@pytest.mark.solve_deadline
def test_a_scenario_gives_its_solves_the_control_period_by_default() -> None:
    _, _, controller = load_scenario("lift")(control_rate=500.0).setup(solver="proxsuite", seed=0)
    assert controller.dt == controller.deadline == 2e-3  # [s]
    _, _, controller = load_scenario("lift")(deadline=5e-4).setup(solver="proxsuite", seed=0)
    assert controller.deadline == 5e-4  # [s]
    # --set deadline=none: no deadline, the solver gets no budget
    Lift = load_scenario("lift")
    _, _, controller = Lift(deadline="none").setup(solver="proxsuite", seed=0)
    assert controller.deadline == math.inf
    with pytest.raises(ConfigurationError, match=r"deadline = 2 s is outside \[0, 1\] s or none"):
        Lift(deadline=2.0)


def test_a_solve_past_the_deadline_is_an_overrun_fallback(new_grasp_scene) -> None:
    """A valid solution that came too late is not sent: the cycle falls back,
    flagged ``overrun``, with the measured time in its reason."""
    scene = new_grasp_scene()
    qp = scene.controller
    controller = QPController(qp.robot, qp.tasks, qp.constraints, solver=make_solver())
    controller.reset(scene.state)
    controller.step(scene.state)
    assert not controller.info.fallback and not controller.info.overrun
    controller.deadline = 1e-9  # [s]: any solve takes longer
    tau = controller.step(scene.state)
    info = controller.info
    assert info.fallback and info.overrun
    assert "deadline overrun" in info.reason or "out_of_time" in info.reason
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= controller.torque_limit)
    controller.deadline = math.inf  # no deadline: the solver gets no budget
    controller.step(scene.state)
    assert not controller.info.overrun and controller.solver.budget is None
