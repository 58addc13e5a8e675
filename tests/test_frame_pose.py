"""Tests of wbc.tasks.PadPose on the single-arm scene (scenarios/assets/panda.xml)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from wbc.constraints import TorqueLimits
from wbc.controller import QPController
from wbc.exceptions import ConfigurationError
from wbc.formulation import Formulation
from wbc.layout import Context
from wbc.loop import simulate
from wbc.model import RobotModel
from wbc.state import State
from wbc.tasks import PadPose, Posture, Regularization
from wbc.world import MujocoWorld

ASSET = Path(__file__).resolve().parents[1] / "scenarios" / "assets" / "panda.xml"
DT = 1e-3


@pytest.fixture(scope="module")
def arm() -> RobotModel:
    return RobotModel.from_mjcf(ASSET, pads=("hand",), object_body=None)


def home(arm: RobotModel) -> np.ndarray:
    world = MujocoWorld(arm)
    world.reset_keyframe("home")
    return world.true_state()[0]


def state_at(arm: RobotModel, q: np.ndarray, v: np.ndarray) -> State:
    state = State(arm)
    state.update(q, v)
    return state


def context(state: State) -> Context:
    return Formulation().context(state, DT)


def test_single_arm_scene_loads_without_object(arm: RobotModel) -> None:
    assert arm.nv == arm.na == 7 and not arm.has_object
    assert [p.name for p in arm.pads] == ["hand"]
    np.testing.assert_array_equal(arm.torque_limit, [87.0] * 4 + [12.0] * 3)
    assert np.all(np.isfinite(arm.velocity_limit))
    # the formulation has no wrench block and no equality row without an object
    ctx = context(state_at(arm, home(arm), np.zeros(7)))
    assert ctx.layout.n == 7 and ctx.layout.n_contacts == 0
    assert Formulation().equalities(ctx) == []


def test_desired_acceleration_is_zero_at_target_at_rest(arm: RobotModel) -> None:
    ctx = context(state_at(arm, home(arm), np.zeros(7)))
    task = PadPose("hand", stiffness=np.array([100.0, 200.0, 300.0, 40.0, 50.0, 60.0]))
    task.reset(ctx)  # target: the current pad pose
    # R Rᵀ is the identity up to rounding: log3 of it is ~1e-16
    np.testing.assert_allclose(task.error(ctx), 0.0, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(task.drift(ctx), 0.0)
    np.testing.assert_allclose(task.desired_acceleration(ctx), 0.0, rtol=0, atol=1e-13)
    A, b, _ = task.compute(ctx)
    assert A.shape == (6, 7)
    np.testing.assert_allclose(b, 0.0, rtol=0, atol=1e-13)


def test_desired_acceleration_is_a_unit_inertia_spring_damper(arm: RobotModel) -> None:
    rng = np.random.default_rng(1)
    ctx = context(state_at(arm, home(arm), 0.3 * rng.standard_normal(7)))
    K = np.array([100.0, 200.0, 300.0, 40.0, 50.0, 60.0])
    task = PadPose("hand", stiffness=K, damping_ratio=0.7)
    T = ctx.state.T_world_pad[0]
    target = pin.SE3(pin.exp3(np.array([0.02, -0.01, 0.03])) @ T.rotation, T.translation + 0.01)
    nu_d, a_d = rng.standard_normal(6), rng.standard_normal(6)
    task.set_target(target, nu_d, a_d)
    e = np.r_[T.translation - target.translation, pin.log3(T.rotation @ target.rotation.T)]
    np.testing.assert_allclose(task.error(ctx), e, atol=1e-15)
    expected = a_d - K * e - 2 * 0.7 * np.sqrt(K) * task.error_rate(ctx)
    np.testing.assert_allclose(task.desired_acceleration(ctx), expected, rtol=1e-12)


def test_jacobian_and_drift_match_finite_differences(arm: RobotModel) -> None:
    """``J v = (ṗ, ω)`` and ``J̇ v = d/dt (J v)`` at ``q̈ = 0`` (world-aligned)."""
    rng = np.random.default_rng(0)
    q = home(arm) + 0.3 * rng.standard_normal(7)
    v = rng.standard_normal(7)
    task = PadPose("hand")
    ctx = context(state_at(arm, q, v))
    J, drift = task.jacobian(ctx), task.drift(ctx)
    eps = 1e-6
    ctx_p = context(state_at(arm, pin.integrate(arm.model, q, eps * v), v))
    ctx_m = context(state_at(arm, pin.integrate(arm.model, q, -eps * v), v))
    T_p, T_m = task.pose(ctx_p), task.pose(ctx_m)
    p_dot = (T_p.translation - T_m.translation) / (2 * eps)
    omega = pin.log3(T_p.rotation @ T_m.rotation.T) / (2 * eps)
    np.testing.assert_allclose(J @ v, np.r_[p_dot, omega], rtol=0, atol=1e-8)
    np.testing.assert_allclose(task.velocity(ctx), J @ v, atol=1e-12)
    Jdot_v = (task.jacobian(ctx_p) @ v - task.jacobian(ctx_m) @ v) / (2 * eps)
    np.testing.assert_allclose(drift, Jdot_v, rtol=0, atol=1e-7)
    assert np.abs(drift).max() > 0.1  # a real test: the drift is not negligible here


def test_inputs_are_checked(arm: RobotModel) -> None:
    ctx = context(state_at(arm, home(arm), np.zeros(7)))
    with pytest.raises(ConfigurationError, match="unknown pad 'left'"):
        PadPose("left").reset(ctx)
    with pytest.raises(ConfigurationError, match="unknown pad 'left'"):
        PadPose("left").compute(ctx)
    with pytest.raises(ConfigurationError, match="non-empty pad name"):
        PadPose("")
    with pytest.raises(ConfigurationError, match=r"stiffness must be a scalar or shape \(6,\)"):
        PadPose("hand", stiffness=np.ones(3))
    with pytest.raises(ConfigurationError, match="stiffness must be finite and >= 0"):
        PadPose("hand", stiffness=-1.0)
    with pytest.raises(ConfigurationError, match="damping_ratio"):
        PadPose("hand", damping_ratio=np.nan)
    with pytest.raises(ConfigurationError, match="weight"):
        PadPose("hand", weight=np.ones(4))
    task = PadPose("hand")
    with pytest.raises(ConfigurationError, match="pinocchio.SE3"):
        task.set_target(np.eye(4))
    with pytest.raises(ConfigurationError, match="target velocity"):
        task.set_target(pin.SE3.Identity(), velocity=np.zeros(3))
    with pytest.raises(ConfigurationError, match="target acceleration"):
        task.set_target(pin.SE3.Identity(), acceleration=np.full(6, np.inf))


def test_closed_loop_reaches_a_target_2cm_away(arm: RobotModel) -> None:
    """A QP with pad pose, null-space posture and torque limits, in MuJoCo, no contacts."""
    world = MujocoWorld(arm)
    world.reset_keyframe("home")
    state = State(arm)
    state.update(*world.true_state())  # the initial state (no object: the joints)
    pad = PadPose("hand", stiffness=100.0, damping_ratio=1.0)
    controller = QPController(
        arm,
        [pad, Posture(25.0, null_space_of=[pad]), Regularization()],
        [TorqueLimits()],
        solver="proxsuite",
    )
    start = world.pad_pose(0)
    step = 0.02 * np.array([1.0, -1.0, 1.0]) / np.sqrt(3.0)
    target = pin.SE3(start.rotation, start.translation + step)
    pad.set_target(target)
    log = simulate(world, state, controller, duration=2.0)
    assert not log["fallback"].any() and log["success"].all()
    assert controller.last_assembly is not None
    qp = controller.last_assembly.qp
    assert (qp.n, qp.n_eq, qp.n_in) == (7, 0, 7)
    end = world.pad_pose(0)  # measured by MuJoCo
    assert np.linalg.norm(end.translation - target.translation) <= 1e-3
    assert np.linalg.norm(pin.log3(end.rotation @ target.rotation.T)) <= 1e-3
    assert float(log["tau_ratio"].max()) <= 1.0


def test_add_to_adds_the_cost_of_compute(arm: RobotModel) -> None:
    """The one kernel call of ``add_to`` (what the QP uses) adds the least-squares cost
    of ``compute`` (J, J̇v and a_des from the state's pad kinematics)."""
    rng = np.random.default_rng(3)
    ctx = context(state_at(arm, home(arm) + 0.3 * rng.standard_normal(7), rng.standard_normal(7)))
    task = PadPose("hand", stiffness=np.array([100.0, 200.0, 300.0, 40.0, 50.0, 60.0]),
                   damping_ratio=0.7, weight=np.array([1.0, 2.0, 3.0, 0.5, 0.5, 0.5]))  # fmt: skip
    T = ctx.state.T_world_pad[0]
    target = pin.SE3(pin.exp3(np.array([0.02, -0.01, 0.03])) @ T.rotation, T.translation + 0.01)
    task.set_target(target, rng.standard_normal(6), rng.standard_normal(6))
    H, g = np.zeros((7, 7)), np.zeros(7)
    task.add_to(ctx, H, g)
    A, b, w = task.compute(ctx)
    W = np.diag(np.broadcast_to(w, (6,)))
    np.testing.assert_allclose(H, A.T @ W @ A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g, -A.T @ W @ b, rtol=1e-12, atol=1e-12)


def test_the_reach_posture_lives_in_the_pads_null_space() -> None:
    """In the closed loop of ``reach`` the posture projects on the null space of the
    pad's Jacobian, so it cannot pull the pad off its reference."""
    from wbc.scenario import load_scenario

    scenario = load_scenario("reach")()
    world, state, controller = scenario.setup(solver="proxsuite", seed=0)
    log = simulate(world, state, controller, duration=0.2, on_tick=scenario.on_tick)
    assert isinstance(controller, QPController)
    assert not log["fallback"].any()
    pad, posture = controller.tasks[0], controller.tasks[1]
    assert isinstance(pad, PadPose) and isinstance(posture, Posture)
    ctx = controller.formulation.context(state, controller.dt)
    J = pad.jacobian(ctx)
    np.testing.assert_allclose(J @ posture.projector(ctx), 0.0, atol=1e-10 * np.abs(J).max())
