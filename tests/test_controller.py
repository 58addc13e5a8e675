"""Tests of wbc.controller: the safety contract of ``step`` and construction checks.

Whatever the law does, ``step`` returns a finite torque within the actuator
limits: the law's when it is valid, otherwise the fallback torque, which
with no previous valid step is ``clip(g_a − d v_a, ±τ_max)`` with
``info.fallback`` set and a reason; ``τ_max`` is the controller's limit (the
hardware's lowered by the stack's ``TorqueLimits``).
"""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

from wbc.constraints import NormalForceLimits
from wbc.controller import CLIP_TOLERANCE, Controller, QPController
from wbc.exceptions import ConfigurationError, StateError
from wbc.metrics import controller_metrics
from wbc.model import RobotModel
from wbc.qp import QuadraticProgram
from wbc.solvers import Solver, SolverResult
from wbc.state import State

DAMPING = 5.0  # [N·m·s/rad], the default fallback damping


def actuated_v(robot: RobotModel) -> np.ndarray:
    """Pinocchio ``v`` index of each actuator's joint, by joint name."""
    m = robot.mj_model
    names = [m.joint(m.actuator_trnid[a, 0]).name for a in range(m.nu)]
    return np.array([robot.model.joints[robot.model.getJointId(n)].idx_v for n in names])


def expected_safe_torque(
    state: State, damping: float = DAMPING, limit: np.ndarray | None = None
) -> np.ndarray:
    robot = state.robot
    limit = robot.torque_limit if limit is None else limit
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), state.q)
    act = actuated_v(robot)
    return np.clip(g[act] - damping * state.v[act], -limit, limit)


@pytest.fixture(scope="module")
def moving_state(grasp_state: State) -> State:
    """The grasp configuration with joint velocities, one fast enough for its damping to clip."""
    state = State(grasp_state.robot)
    v = np.random.default_rng(0).normal(size=20)
    v[actuated_v(grasp_state.robot)[2]] = 30.0  # 5 × 30 = 150 N·m > 87 N·m
    state.update(grasp_state.q, v)
    state.set_grasp()
    return state


def check_contract(controller: Controller, tau: np.ndarray) -> None:
    limit = controller.torque_limit
    assert np.all(limit <= controller.robot.torque_limit)
    assert tau.shape == (controller.robot.na,)
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limit)
    np.testing.assert_array_equal(controller.info.tau, tau)


class Law(Controller):
    """A law that returns a fixed output (or raises it)."""

    name = "fixed"

    def __init__(self, robot: RobotModel, output, **options: float) -> None:
        super().__init__(robot, **options)
        self.output = output

    def compute(self, state: State) -> np.ndarray:
        if isinstance(self.output, Exception):
            raise self.output
        return self.output


class FailingSolver(Solver):
    name = "failing"

    def solve(self, qp: QuadraticProgram) -> SolverResult:
        return SolverResult(
            x=np.full(qp.n, np.nan),
            y=np.zeros(qp.n_eq),
            z=np.zeros(qp.n_in),
            success=False,
            status="max_iter",
            iterations=1000,
            solve_time=0.0,
            primal_residual=np.inf,
            dual_residual=np.inf,
            duality_gap=np.inf,
        )

    def reset(self) -> None:
        pass


def test_safe_torque_is_clipped_gravity_compensation_minus_damping(moving_state: State) -> None:
    controller = Law(moving_state.robot, np.zeros(14))
    tau = controller.safe_torque(moving_state)
    np.testing.assert_allclose(tau, expected_safe_torque(moving_state), atol=1e-12)
    assert tau[2] == -87.0  # clipped
    unclipped = np.abs(tau) < moving_state.robot.torque_limit
    assert unclipped.sum() >= 10


def test_step_refuses_a_state_of_poses_only(moving_state: State) -> None:
    """A state last updated by update_poses has stale dynamics: step raises, it does
    not compute torques from them."""
    state = State(moving_state.robot)
    state.update(moving_state.q, moving_state.v)
    state.update_poses(moving_state.q, moving_state.v)
    controller = Law(moving_state.robot, np.zeros(14))
    with pytest.raises(StateError, match="update_poses"):
        controller.step(state)
    state.update(moving_state.q, moving_state.v)
    check_contract(controller, controller.step(state))


def test_failed_solve_falls_back(new_grasp_scene, moving_state: State) -> None:
    qp = new_grasp_scene().controller
    controller = QPController(qp.robot, qp.tasks, qp.constraints, solver=FailingSolver())
    controller.reset(moving_state)
    tau = controller.step(moving_state)
    check_contract(controller, tau)
    info = controller.info
    assert info.fallback and not info.success
    assert "'failing'" in info.reason and "max_iter" in info.reason
    assert info.status == "max_iter" and info.iterations == 1000
    # the stack's TorqueLimits() (scale 0.99) lowers the limit the fallback keeps to
    np.testing.assert_allclose(controller.torque_limit, 0.99 * qp.robot.torque_limit)
    expected = expected_safe_torque(moving_state, limit=controller.torque_limit)
    np.testing.assert_allclose(tau, expected, atol=1e-12)


def test_infeasible_qp_falls_back(new_grasp_scene) -> None:
    """10 kN per pad needs far more torque than the arms have: no solution."""
    scene = new_grasp_scene()
    qp = scene.controller
    controller = QPController(
        qp.robot, qp.tasks, [*qp.constraints, NormalForceLimits(1e4)], solver="proxsuite"
    )
    controller.reset(scene.state)
    tau = controller.step(scene.state)
    check_contract(controller, tau)
    assert controller.info.fallback and not controller.info.success
    assert "no acceptable solution" in controller.info.reason
    assert controller.info.status != "solved"
    expected = expected_safe_torque(scene.state, limit=controller.torque_limit)
    np.testing.assert_allclose(tau, expected, atol=1e-12)
    # the same stack without the impossible bound solves
    tau = qp.step(scene.state)
    assert not qp.info.fallback and qp.info.status == "solved"


@pytest.mark.parametrize(
    ("output", "reason"),
    [
        (np.full(14, np.nan), "non-finite torques"),
        (np.r_[np.full(13, 1.0), np.inf], "non-finite torques"),
        (np.zeros(13), r"torques of shape \(13,\)"),
        (np.zeros((14, 1)), r"torques of shape \(14, 1\)"),
        ("limit+1", "exceeded a torque limit by 1 N·m"),
        ("-limit-20", "exceeded a torque limit by 20 N·m"),
        (ConfigurationError("law needs a grasp"), "law needs a grasp"),
    ],
    ids=["nan", "inf", "short", "column", "above", "below", "raises"],
)
def test_invalid_law_output_falls_back(moving_state: State, output, reason: str) -> None:
    limit = moving_state.robot.torque_limit
    if isinstance(output, str):
        output = (
            limit + 1.0 if output == "limit+1" else np.r_[-limit[:5], -limit[5] - 20.0, limit[6:]]
        )
    controller = Law(moving_state.robot, output)
    tau = controller.step(moving_state)
    check_contract(controller, tau)
    assert controller.info.fallback and not controller.info.success
    assert re.search(reason, controller.info.reason), controller.info.reason
    np.testing.assert_allclose(tau, expected_safe_torque(moving_state), atol=1e-12)


def test_valid_law_output_passes_unchanged(moving_state: State) -> None:
    limit = moving_state.robot.torque_limit
    for output in (np.random.default_rng(1).uniform(-1, 1, 14) * limit, limit.copy(), -limit):
        controller = Law(moving_state.robot, output)
        tau = controller.step(moving_state)
        check_contract(controller, tau)
        np.testing.assert_array_equal(tau, output)
        assert not controller.info.fallback and controller.info.reason == ""
        assert controller.info.clipped == 0.0


def test_rounding_excess_is_clipped_not_a_failure(moving_state: State) -> None:
    limit = moving_state.robot.torque_limit
    output = 0.5 * limit
    output[3] = limit[3] + 5e-4  # below the 1e-3 N·m clip tolerance
    controller = Law(moving_state.robot, output)
    tau = controller.step(moving_state)
    check_contract(controller, tau)
    assert not controller.info.fallback
    assert tau[3] == limit[3] and controller.info.clipped == pytest.approx(5e-4)
    np.testing.assert_array_equal(np.delete(tau, 3), np.delete(output, 3))


# ---------------------------------------------------------------- construction


@pytest.mark.parametrize("dt", [0.0, -1e-3, np.nan, np.inf])
def test_qp_controller_rejects_bad_dt(robot: RobotModel, dt: float) -> None:
    with pytest.raises(ConfigurationError, match=f"dt must be > 0, got {dt}"):
        QPController(robot, [], dt=dt)


def test_qp_controller_rejects_unknown_solver(robot: RobotModel) -> None:
    with pytest.raises(
        ConfigurationError, match="Unknown QP solver 'simplex9'; available: proxsuite"
    ):
        QPController(robot, [], solver="simplex9")


@pytest.mark.parametrize("damping", [-1.0, np.nan])
def test_controller_rejects_bad_fallback_damping(robot: RobotModel, damping: float) -> None:
    with pytest.raises(ConfigurationError, match=f"fallback_damping must be >= 0, got {damping}"):
        Law(robot, np.zeros(14), fallback_damping=damping)


def test_fallback_uses_the_configured_damping(moving_state: State) -> None:
    controller = Law(moving_state.robot, np.full(14, np.nan), fallback_damping=0.5)
    tau = controller.step(moving_state)
    check_contract(controller, tau)
    np.testing.assert_allclose(tau, expected_safe_torque(moving_state, damping=0.5), atol=1e-12)
    assert not np.allclose(tau, expected_safe_torque(moving_state))


def test_any_exception_in_the_law_gives_the_safe_torque(grasp_state) -> None:
    import numpy as np

    from wbc.controller import Controller

    class Broken(Controller):
        def compute(self, state):
            raise np.linalg.LinAlgError("Singular matrix")

    controller = Broken(grasp_state.robot)
    tau = controller.step(grasp_state)
    assert controller.info.fallback
    assert "LinAlgError: Singular matrix" in controller.info.reason
    np.testing.assert_allclose(tau, controller.safe_torque(grasp_state))


def test_a_pad_cannot_be_grasped_twice(new_grasp_scene) -> None:
    import pytest

    from wbc.exceptions import ConfigurationError

    scene = new_grasp_scene()
    with pytest.raises(ConfigurationError, match=r"more than once.*'left'"):
        scene.state.set_grasp(["left", "left"])


def test_after_step_hooks_follow_the_stack(grasp_state: State) -> None:
    """A constraint added to (or removed from) the stack between steps gets
    (or no longer gets) its after_step call."""
    from wbc.constraint import Constraint, Inequality
    from wbc.tasks import Regularization

    class Counting(Constraint):
        name = "counting"

        def __init__(self) -> None:
            self.calls = 0

        def compute(self, ctx):
            return Inequality.empty(ctx.layout.n)

        def after_step(self, ctx, info) -> None:
            self.calls += 1

    controller = QPController(grasp_state.robot, [Regularization()], [])
    controller.reset(grasp_state)
    first, second = Counting(), Counting()
    for constraints, expected in (
        ([], (0, 0)),
        ([first], (1, 0)),
        ([first, second], (2, 1)),
        ([second], (2, 2)),
    ):
        controller.constraints = constraints
        controller.step(grasp_state)
        controller.after_step(grasp_state)
        assert (first.calls, second.calls) == expected


@pytest.mark.parametrize(
    ("excess", "ok"), [(0.0, True), (2e-11, True), (CLIP_TOLERANCE, True), (2e-3, False)]
)
def test_the_torque_excess_metric_allows_the_rounding_that_clipping_removes(
    excess: float, ok: bool
) -> None:
    """The law's torque over its limit by a solver's rounding (2e-11 N·m seen) is
    clipped as rounding by the controller, so the metric passes it; an excess above
    the controller's clip tolerance, which makes the cycle fall back, fails it."""
    n = 4
    log = {
        "tau_ratio": np.full(n, 0.5),
        "clipped": np.array([0.0, excess, 0.0, 0.0]),
        "success": np.ones(n, bool),
        "fallback": np.zeros(n, bool),
        "tau": np.zeros((n, 2)),
    }
    metric = {m.name: m for m in controller_metrics(log)}["torque_limit_excess"]
    assert metric.ok is ok
