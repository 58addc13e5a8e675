"""System level: the scenarios meet their physical metrics in MuJoCo.

Every number judged here comes from MuJoCo (box and pad poses, contact
forces, kinetic energy), not from the QP's own variables.
"""

from __future__ import annotations

import gc

import numpy as np
import pytest

from wbc.exceptions import ConfigurationError
from wbc.loop import frozen_garbage, simulate
from wbc.scenario import RunResult, load_scenario
from wbc.solvers import available_solvers, make_solver


def failing(result: RunResult) -> list[str]:
    return [
        f"{m.name}={m.value:.4g} (bound {m.comparison} {m.bound:.4g})"
        for m in result.metrics
        if not m.ok
    ]


def metric(result: RunResult, name: str):
    return next(m for m in result.metrics if m.name == name)


#: Every backend that runs both scenarios closed loop in the test budget: the
#: persistent ones and the cold qpsolvers ones at 0.5x real time or faster
#: (clarabel, the slowest, takes about 30 s for both). Each runs alone
#: (``shortcut=False``), so it solves every cycle; ``"default"`` is the
#: controller's default, ProxSuite behind the active-set shortcut. HiGHS is
#: left out for time only: lift alone takes it 20 to 30 s (it meets every
#: metric there; the replay tests check its answers).
CLOSED_LOOP_SOLVERS = [
    "default", "proxsuite", "osqp", "daqp", "quadprog", "piqp", "proxqp", "clarabel"
]  # fmt: skip


def closed_loop(scenario: str, solver: str) -> RunResult:
    if solver == "default":
        return load_scenario(scenario)().run()
    if solver not in available_solvers():
        pytest.skip(f"QP backend {solver!r} is not installed")
    backend = make_solver(solver, shortcut=False)
    return load_scenario(scenario)().run(solver=backend)


@pytest.fixture(scope="module", params=CLOSED_LOOP_SOLVERS)
def lift(request: pytest.FixtureRequest) -> RunResult:
    return closed_loop("lift", request.param)


@pytest.fixture(scope="module", params=CLOSED_LOOP_SOLVERS)
def push(request: pytest.FixtureRequest) -> RunResult:
    return closed_loop("push", request.param)


def check_who_solved(run: RunResult, solver: str) -> None:
    served, iterations = run.log["shortcut"], run.log["iterations"]
    if solver == "default":
        # the active set changes a handful of times in a run; each time ProxSuite solves
        assert served.mean() >= 0.95, served.mean()
        assert np.all((iterations == 0) == served)
    else:
        assert not served.any()


def test_lift_is_solved_by_the_shortcut_or_the_backend_alone(
    lift: RunResult, request: pytest.FixtureRequest
) -> None:
    check_who_solved(lift, request.node.callspec.params["lift"])


def test_push_is_solved_by_the_shortcut_or_the_backend_alone(
    push: RunResult, request: pytest.FixtureRequest
) -> None:
    check_who_solved(push, request.node.callspec.params["push"])


def test_lift_meets_every_metric(lift: RunResult) -> None:
    assert lift.ok, failing(lift)
    # the box really went up 0.15 m and around the circle (MuJoCo pose)
    z = lift.log["object_position"][:, 2]
    assert z[-1] - z[0] == pytest.approx(0.15, abs=2e-3)
    x = lift.log["object_position"][:, 0]
    assert x.min() < x[0] - 0.09  # the circle's far side is 2 r = 0.1 m away


def test_lift_bounds_are_the_issue_bounds(lift: RunResult) -> None:
    bounds = {m.name: m.bound for m in lift.metrics}
    assert bounds["height_error_max"] == 2.0  # mm
    assert bounds["slip_max"] == 1.0  # mm
    assert bounds["cone_margin_min"] == 0.2
    assert bounds["squeeze_error_max"] == 10.0  # %
    assert bounds["qp_solved"] == 100.0


def test_push_renders_the_commanded_stiffness(push: RunResult) -> None:
    assert push.ok, failing(push)
    assert metric(push, "stiffness_translational").bound == 5.0
    assert metric(push, "stiffness_rotational").bound == 10.0
    # the push really displaced the box by about F / K = 10 mm
    x = push.log["object_position"][:, 0]
    assert 0.009 < x.max() - x[0] < 0.0115


@pytest.mark.parametrize("tank", [True, False])
def test_tank_keeps_a_non_passive_action_passive(tank: bool) -> None:
    # stiffness raised 10x (the parameter's maximum) while a 20 N push holds the
    # box 20 mm off its target: that would inject about 1.8 J, several times
    # what the tank holds
    result = load_scenario("push")(
        stiffen_to=1e4, push_force=20.0, tank_initial=0.5, tank=tank
    ).run(duration=5.0)
    audit = metric(result, "energy_audit")
    if tank:
        assert audit.ok, audit
        assert result.log["tank"].min() >= 0.1
        assert metric(result, "qp_solved").ok
    else:
        assert audit.value > 0.2  # J injected beyond the budget
        assert result.log["tank"].min() < 0.1  # the books show the overdraft


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"squeeze": 5.0}, "squeeze = 5 N cannot hold the box"),
        ({"object_friction": 0.0}, "object_friction"),
        ({"object_friction": -1.0}, "object_friction"),
        ({"stiffnes": 1.0}, "unknown parameter 'stiffnes'"),
        ({"object_mass": "heavy"}, "cannot read 'heavy'"),
        ({"control_rate": 300.0}, "control_rate"),
        ({"tank_minimum": 2.0}, "tank_minimum"),
    ],
)
def test_bad_parameters_are_rejected_by_name(overrides: dict, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        load_scenario("lift")(**overrides)


def test_unknown_scenario() -> None:
    with pytest.raises(ConfigurationError, match="unknown scenario 'lfit'"):
        load_scenario("lfit")


def test_reach_tracks_its_circle() -> None:
    result = load_scenario("reach")().run()
    assert result.ok, failing(result)
    pad = result.log["pad_position"]
    assert np.ptp(pad[:, 1]) > 0.09  # the pad really went around the 5 cm circle


def test_cone_model_parameter_switches_the_qp_rows() -> None:
    rows = {}
    for model in ("wrench_cone", "friction_pyramid"):
        _, state, controller = load_scenario("lift")(cone_model=model).setup(
            solver="proxsuite", seed=0
        )
        controller.reset(state)
        controller.step(state)
        assert controller.last_assembly is not None
        block = next(b for b in controller.last_assembly.blocks if b.name == "contact_wrench_cone")
        rows[model] = block.rows.stop - block.rows.start
    assert rows == {"wrench_cone": 32, "friction_pyramid": 8}
    with pytest.raises(ConfigurationError, match="cone_model"):
        load_scenario("lift")(cone_model="circle")


def test_simulate_freezes_the_garbage_collector_only_for_its_loop() -> None:
    scenario = load_scenario("lift")()
    world, state, controller = scenario.setup(solver="proxsuite", seed=0)
    assert gc.get_freeze_count() == 0
    frozen: list[int] = []
    simulate(
        world,
        state,
        controller,
        duration=0.005,
        observer=lambda t, w: frozen.append(gc.get_freeze_count()),
    )
    assert len(frozen) == 5 and min(frozen) > 1000  # the setup's objects, during the loop
    assert gc.get_freeze_count() == 0


def test_frozen_garbage_unfreezes_on_error_and_leaves_a_frozen_application_alone() -> None:
    with pytest.raises(RuntimeError), frozen_garbage():
        assert gc.get_freeze_count() > 0
        raise RuntimeError("inside the loop")
    assert gc.get_freeze_count() == 0
    gc.freeze()  # the application's own policy
    try:
        count = gc.get_freeze_count()
        with frozen_garbage():
            assert gc.get_freeze_count() == count
        assert gc.get_freeze_count() == count  # still frozen
    finally:
        gc.unfreeze()
