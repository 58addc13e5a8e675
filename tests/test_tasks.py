"""Tests of wbc.tasks: each task's objective at and away from its target, and its checks."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.damping import damping_from_ratio
from wbc.exceptions import ConfigurationError
from wbc.formulation import Formulation
from wbc.layout import Context
from wbc.state import State
from wbc.tank import EnergyGate
from wbc.tasks import InternalForce, ObjectImpedance, Posture, Regularization, pose_error

DT = 1e-3


def context(state: State) -> Context:
    return Formulation().context(state, DT)


def moved_state(grasp_state: State, v: np.ndarray) -> State:
    """A grasped state at the scenario's grasp configuration with velocity ``v``."""
    state = State(grasp_state.robot)
    state.update(grasp_state.q, np.zeros(20))
    state.set_grasp()
    state.update(grasp_state.q, v)
    return state


def offset(
    T: pin.SE3, dp: tuple[float, float, float], dtheta: tuple[float, float, float]
) -> pin.SE3:
    """``T`` moved by ``dp`` [m] and rotated by ``exp(dθ)`` [rad], both in the world frame."""
    return pin.SE3(pin.exp3(np.array(dtheta)) @ T.rotation, T.translation + np.array(dp))


# ---------------------------------------------------------------- object impedance


def test_impedance_is_zero_at_rest_on_target(grasp_state: State) -> None:
    ctx = context(grasp_state)
    task = ObjectImpedance()
    task.reset(ctx)  # target: the current pose
    np.testing.assert_array_equal(task.error(ctx), 0.0)
    np.testing.assert_array_equal(task.desired_acceleration(ctx), 0.0)
    A, b, w = task.compute(ctx)
    assert A.shape == (6, ctx.layout.n) and w == 1.0
    np.testing.assert_array_equal(A[:, ctx.layout.qdd], grasp_state.J_object)
    np.testing.assert_array_equal(A[:, ctx.layout.wrenches], 0.0)
    np.testing.assert_array_equal(b, 0.0)
    assert task.potential_energy(ctx) == 0.0


def test_impedance_renders_spring_and_damper(grasp_state: State) -> None:
    """``Λ_c ν̇_des = −K e − D ė`` with ``D`` of the requested damping ratio."""
    rng = np.random.default_rng(0)
    state = moved_state(grasp_state, 0.1 * rng.normal(size=20))
    ctx = context(state)
    K_t = np.array([[800.0, 100.0, 0.0], [100.0, 1200.0, 50.0], [0.0, 50.0, 1000.0]])
    task = ObjectImpedance(K_t, np.array([20.0, 30.0, 40.0]), damping_ratio=0.7)
    target = offset(state.T_world_object, (0.01, -0.02, 0.005), (0.02, 0.0, -0.03))
    nu_d = rng.normal(size=6)
    task.set_target(target, nu_d, np.zeros(6))
    e = np.concatenate(
        [
            state.T_world_object.translation - target.translation,
            pin.log3(state.T_world_object.rotation @ target.rotation.T),
        ]
    )
    np.testing.assert_allclose(task.error(ctx), e, atol=1e-15)
    np.testing.assert_allclose(task.error_rate(ctx), state.v_object - nu_d, atol=1e-15)
    K = np.zeros((6, 6))
    K[:3, :3], K[3:, 3:] = K_t, np.diag([20.0, 30.0, 40.0])
    Lambda = state.object_inertia
    D = damping_from_ratio(K, Lambda, 0.7)
    a_des = task.desired_acceleration(ctx)
    np.testing.assert_allclose(Lambda @ a_des, -K @ e - D @ (state.v_object - nu_d), rtol=1e-10)
    assert task.potential_energy(ctx) == pytest.approx(0.5 * e @ K @ e, rel=1e-12)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (np.diag([100.0, 100.0, -1.0]), "positive definite"),
        (np.zeros((3, 3)), "positive definite"),
        (np.array([[100.0, 10.0, 0.0], [0.0, 100.0, 0.0], [0.0, 0.0, 100.0]]), "symmetric"),
        (np.eye(2), r"shape \(2, 2\)"),
        (np.ones(4), r"shape \(4,\)"),
        (np.full(3, np.nan), "finite"),
        (-5.0, "positive definite"),
    ],
)
@pytest.mark.parametrize("name", ["translational_stiffness", "rotational_stiffness"])
def test_impedance_rejects_bad_stiffness(name: str, value: np.ndarray, message: str) -> None:
    with pytest.raises(ConfigurationError, match=f"{name} must .*{message}"):
        ObjectImpedance(**{name: value})
    task = ObjectImpedance()
    with pytest.raises(ConfigurationError, match=f"{name} must .*{message}"):
        task.set_stiffness(**{name.split("_")[0]: value})
    np.testing.assert_array_equal(task.K_target, task.K)  # a rejected request changes nothing


@pytest.mark.parametrize("ratio", [-0.1, np.nan, np.inf])
def test_impedance_rejects_bad_damping_ratio(ratio: float) -> None:
    with pytest.raises(ConfigurationError, match="damping_ratio must be finite and >= 0"):
        ObjectImpedance(damping_ratio=ratio)


def test_impedance_rejects_bad_targets() -> None:
    task = ObjectImpedance()
    with pytest.raises(ConfigurationError, match="target must be a pinocchio.SE3"):
        task.set_target(np.eye(4))  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="target velocity must be finite with shape"):
        task.set_target(pin.SE3.Identity(), np.zeros(3))
    with pytest.raises(ConfigurationError, match="target acceleration must be finite"):
        task.set_target(pin.SE3.Identity(), None, np.full(6, np.nan))


def _cost(ctx) -> tuple[np.ndarray, np.ndarray]:
    """A zero cost ``H``, ``g`` of the QP's size, for one :meth:`add_to`."""
    n = ctx.layout.n
    return np.zeros((n, n)), np.zeros(n)


@pytest.mark.parametrize("grant", [0.0, 0.5, 1.0])
def test_energy_gate_holds_or_releases_stiffness_and_target(
    grasp_state: State, grant: float
) -> None:
    state = moved_state(grasp_state, np.zeros(20))  # a state of our own, to tick it
    ctx = context(state)
    task = ObjectImpedance(1000.0, 30.0)
    start = offset(grasp_state.T_world_object, (0.0, 0.0, 0.01), (0.0, 0.0, 0.0))
    task.set_target(start)
    K0 = task.K.copy()
    new_target = offset(grasp_state.T_world_object, (0.0, 0.0, 0.03), (0.0, 0.0, 0.1))
    # the energy each change adds to the spring
    e_old = pose_error(grasp_state.T_world_object, start)
    e_new = pose_error(grasp_state.T_world_object, new_target)
    dV_target = 0.5 * (e_new @ K0 @ e_new - e_old @ K0 @ e_old)
    assert dV_target > 0.0
    # a tank that can pay `grant` of the target step (and nothing more)
    floor, margin = 0.1, 1e-3
    gate = EnergyGate(floor + 2 * margin + grant * dV_target, floor, margin)
    task.energy_gate = gate
    task.set_target(new_target)
    task.set_stiffness(2000.0, 60.0)
    assert task.target.isApprox(start, 1e-14)  # set_target alone does not move a gated target
    task.add_to(ctx, *_cost(ctx))  # one tick of the task
    assert task.reference_rate == pytest.approx(grant, abs=1e-12)
    assert gate.granted == pytest.approx(grant * dV_target, rel=1e-12, abs=1e-15)
    np.testing.assert_array_equal(task.K, K0)  # nothing left for the stiffness
    if grant == 0.0:
        assert task.target.isApprox(start, 1e-14)
    elif grant == 1.0:
        assert task.target.isApprox(new_target, 1e-12)
    else:  # part of the way along the SE(3) geodesic
        expected = start * pin.exp6(grant * pin.log6(start.actInv(new_target)))
        assert task.target.isApprox(expected, 1e-12)
    # with the tank refilled, the rest of the target step and the stiffness step
    # (½ eᵀ ΔK e at the new target) are paid in full
    e_held = pose_error(grasp_state.T_world_object, task.target)
    gate.level += 10.0
    gate.new_tick()
    task.add_to(ctx, *_cost(ctx))  # the same tick again: the law ran, nothing moves
    assert task.reference_rate == pytest.approx(grant, abs=1e-12)
    state.update(grasp_state.q, np.zeros(20))  # the next tick, at the same pose
    ctx = context(state)
    task.add_to(ctx, *_cost(ctx))  # one tick of the task
    assert task.reference_rate == 1.0 and task.target.isApprox(new_target, 1e-12)
    dV_rest = 0.5 * (e_new @ K0 @ e_new - e_held @ K0 @ e_held)
    dV_stiffness = 0.5 * e_new @ (task.K_target - K0) @ e_new
    assert gate.granted == pytest.approx(dV_rest + dV_stiffness, rel=1e-12)
    np.testing.assert_allclose(task.K, task.K_target, rtol=1e-15)
    assert task.K[0, 0] == pytest.approx(2000.0) and task.K[3, 3] == pytest.approx(60.0)


def test_energy_gate_must_be_an_energy_gate(grasp_state: State) -> None:
    task = ObjectImpedance(1000.0, 30.0)
    task.reset(context(grasp_state))
    task.energy_gate = lambda energy: 1.0  # type: ignore[assignment]
    with pytest.raises(ConfigurationError, match="EnergyGate"):
        task.desired_acceleration(context(grasp_state))


def test_the_law_runs_once_a_tick_whoever_asks_first(grasp_state: State) -> None:
    """``desired_acceleration`` before the assembly, then ``add_to`` at the same
    tick: one stiffness step, and the cost of ``add_to`` alone. A ``set_target``
    in between is a new request, for which the law runs again."""
    ctx = context(grasp_state)

    def ramping() -> ObjectImpedance:
        task = ObjectImpedance(1000.0, 30.0, stiffness_rate=1e4)  # [N/m/s]: 10 N/m a tick
        task.reset(ctx)
        task.set_stiffness(2000.0)
        return task

    alone, asked = ramping(), ramping()
    H, g = _cost(ctx)
    alone.add_to(ctx, H, g)
    acceleration = asked.desired_acceleration(ctx).copy()
    H_asked, g_asked = _cost(ctx)
    asked.add_to(ctx, H_asked, g_asked)
    np.testing.assert_allclose(np.diag(asked.K), [1010.0] * 3 + [30.0] * 3, rtol=1e-15)
    np.testing.assert_array_equal(acceleration, alone.desired_acceleration(ctx))
    scale = np.abs(H).max()
    np.testing.assert_allclose(H_asked, H, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(g_asked, g, rtol=1e-12, atol=1e-12 * np.abs(g).max())
    asked.set_target(asked.requested_target)
    asked.add_to(ctx, *_cost(ctx))
    np.testing.assert_allclose(np.diag(asked.K), [1020.0] * 3 + [30.0] * 3, rtol=1e-15)


def test_stiffness_rate_limits_the_change(grasp_state: State) -> None:
    ctx = context(grasp_state)
    task = ObjectImpedance(1000.0, 30.0, stiffness_rate=1e4)  # [N/m/s]: 10 N/m per 1 ms tick
    task.reset(ctx)
    task.set_stiffness(2000.0)
    task.desired_acceleration(ctx)
    np.testing.assert_allclose(np.diag(task.K), [1010.0] * 3 + [30.0] * 3, rtol=1e-15)


# ---------------------------------------------------------------- posture


def test_posture_projector_keeps_contacts_and_object_still(grasp_state: State) -> None:
    ctx = context(grasp_state)
    impedance = ObjectImpedance()
    posture = Posture(25.0, null_space_of=[impedance])
    posture.reset(ctx)
    N = posture.projector(ctx)
    np.testing.assert_allclose(grasp_state.J_contacts @ N, 0.0, atol=1e-10)
    np.testing.assert_allclose(grasp_state.J_object @ N, 0.0, atol=1e-10)
    np.testing.assert_allclose(N @ N, N, atol=1e-10)
    np.testing.assert_allclose(N, N.T, atol=1e-10)
    # what is left is one self-motion per 7-DoF arm: 20 − rank [J_c; J_o] = 20 − 18 = 2
    assert np.trace(N) == pytest.approx(2.0, abs=1e-8)
    # the object columns carry no self-motion
    i = grasp_state.robot.coordinates.object_v_pin
    np.testing.assert_allclose(N[i : i + 6], 0.0, atol=1e-10)


def test_posture_objective_is_zero_at_target(grasp_state: State) -> None:
    ctx = context(grasp_state)
    posture = Posture(25.0)
    posture.reset(ctx)  # target: the current posture
    np.testing.assert_array_equal(posture.error(ctx), 0.0)
    A, b, _ = posture.compute(ctx)
    np.testing.assert_array_equal(b, 0.0)
    # away from the target, the desired acceleration is the projected PD law
    target = grasp_state.q_actuated + 0.1
    posture = Posture(25.0, target=target, damping_ratio=1.0)
    posture.reset(ctx)
    A, b, _ = posture.compute(ctx)
    qdd_des = np.zeros(20)
    qdd_des[grasp_state.robot.actuated_v] = 25.0 * 0.1
    np.testing.assert_allclose(b, posture.projector(ctx) @ qdd_des, atol=1e-12)
    assert np.abs(b).max() > 0.1


def test_posture_rejects_bad_targets_and_gains(grasp_state: State) -> None:
    ctx = context(grasp_state)
    with pytest.raises(
        ConfigurationError, match=r"posture target has shape \(3,\), expected \(14,\)"
    ):
        Posture(target=np.zeros(3)).reset(ctx)
    with pytest.raises(ConfigurationError, match=r"posture stiffness has shape \(5,\)"):
        Posture(np.ones(5)).reset(ctx)
    with pytest.raises(ConfigurationError, match="posture stiffness must be >= 0"):
        Posture(-1.0)
    with pytest.raises(ConfigurationError, match="damping_ratio must be finite and >= 0"):
        Posture(damping_ratio=-1.0)


# ---------------------------------------------------------------- internal force


def wrench_vector(ctx: Context, lam: np.ndarray) -> np.ndarray:
    x = np.zeros(ctx.layout.n)
    x[ctx.layout.wrenches] = lam
    return x


def test_internal_force_objective_is_zero_at_the_squeeze(grasp_state: State) -> None:
    ctx = context(grasp_state)
    task = InternalForce(25.0)
    A, b, w = task.compute(ctx)
    assert A.shape == (6, ctx.layout.n)  # squeeze + 2 shears + 3 opposing moments
    np.testing.assert_array_equal(A[:, ctx.layout.qdd], 0.0)
    assert w[0] == 1e-2 and np.all(w[1:] == 1e-3)
    squeeze = np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], 2)
    # equal opposed normal forces are internal: they do not move the box
    np.testing.assert_allclose(grasp_state.G @ squeeze, 0.0, atol=1e-9)
    np.testing.assert_allclose(A @ wrench_vector(ctx, 25.0 * squeeze) - b, 0.0, atol=1e-12)
    for other in (0.0, 10.0, 40.0):
        r = A @ wrench_vector(ctx, other * squeeze) - b
        assert abs(r[0]) == pytest.approx(abs(other - 25.0) * np.sqrt(2.0), rel=1e-9)
    # a wrench that moves the box leaves the internal rows alone
    lam_external = np.linalg.pinv(grasp_state.G) @ np.array([0.0, 0.0, 9.81, 0.0, 0.0, 0.0])
    r = A @ wrench_vector(ctx, 25.0 * squeeze + lam_external) - b
    np.testing.assert_allclose(r, 0.0, atol=1e-9)
    # an internal shear or twist is penalised by the other rows
    twist = np.zeros(12)
    twist[5], twist[11] = 1.0, 1.0
    np.testing.assert_allclose(grasp_state.G @ twist, 0.0, atol=1e-9)  # opposed pads: internal
    r = A @ wrench_vector(ctx, 25.0 * squeeze + twist) - b
    assert r[0] == pytest.approx(0.0, abs=1e-12) and np.linalg.norm(r[1:]) == pytest.approx(
        np.sqrt(2.0), rel=1e-9
    )


def test_internal_force_needs_two_contacts(grasp_state: State) -> None:
    state = moved_state(grasp_state, np.zeros(20))
    state.set_grasp(["left"])
    ctx = context(state)
    A, b, _ = InternalForce(25.0).compute(ctx)
    assert A.shape == (0, ctx.layout.n) and b.shape == (0,)


@pytest.mark.parametrize("squeeze", [-1.0, np.nan, np.inf])
def test_internal_force_rejects_bad_squeeze(squeeze: float) -> None:
    with pytest.raises(ConfigurationError, match=f"squeeze must be finite and >= 0, got {squeeze}"):
        InternalForce(squeeze)
    task = InternalForce(10.0)
    with pytest.raises(ConfigurationError, match="squeeze must be finite and >= 0"):
        task.set_squeeze(squeeze)
    with pytest.raises(ConfigurationError, match="squeeze must be finite and >= 0"):
        task.squeeze = squeeze  # the attribute a schedule writes: the same check
    assert task.squeeze == 10.0 and task.squeeze_target == 10.0


# ---------------------------------------------------------------- regularization


def test_regularization_objective(grasp_state: State) -> None:
    ctx = context(grasp_state)
    A, b, w = Regularization(acceleration=1.0, wrench=2.0, torque=3.0).compute(ctx)
    x = np.random.default_rng(1).normal(size=ctx.layout.n)
    cost = 0.5 * np.sum(w * (A @ x - b) ** 2)
    qdd, lam, tau = x[:20], x[20:], ctx.torques(x)
    assert cost == pytest.approx(0.5 * (qdd @ qdd + 2 * lam @ lam + 3 * tau @ tau), rel=1e-12)


@pytest.mark.parametrize("key", ["acceleration", "wrench", "torque"])
@pytest.mark.parametrize("value", [-1e-6, np.nan])
def test_regularization_rejects_negative_weights(key: str, value: float) -> None:
    with pytest.raises(ConfigurationError, match=f"regularization {key} weight must be >= 0"):
        Regularization(**{key: value})


# ---------------------------------------------------------------- in-place cost


@pytest.mark.parametrize(
    "make",
    [
        lambda: ObjectImpedance(800.0, 20.0, damping_ratio=0.7, weight=2.0),
        lambda: Posture(25.0, weight=0.03),
        lambda: InternalForce(17.0, weight=0.02, rest_weight=0.004),
        lambda: Regularization(acceleration=1e-3, wrench=2e-3, torque=3e-3),
    ],
    ids=["object_impedance", "posture", "internal_force", "regularization"],
)
def test_add_to_adds_the_objective_of_compute(grasp_state: State, make) -> None:
    """A task's fast ``add_to`` adds exactly ``½‖Ax − b‖²_W`` of its ``compute``."""
    from wbc.task import add_objective

    rng = np.random.default_rng(3)
    state = moved_state(grasp_state, 0.1 * rng.normal(size=20))
    ctx = context(state)
    task = make()
    task.reset(ctx)
    if isinstance(task, ObjectImpedance):
        task.set_target(offset(task.target, (0.01, -0.02, 0.005), (0.02, 0.0, -0.03)))
    n = ctx.layout.n
    H0 = rng.normal(size=(n, n))
    g0 = rng.normal(size=n)
    H_fast, g_fast = H0.copy(), g0.copy()
    task.add_to(ctx, H_fast, g_fast)
    H_ref, g_ref = H0.copy(), g0.copy()
    A, b, w = task.compute(ctx)
    add_objective(H_ref, g_ref, A, b, w)
    assert not np.allclose(H_fast, H0) and not np.allclose(g_fast, g0)
    np.testing.assert_allclose(H_fast, H_ref, rtol=0, atol=1e-12 * np.abs(H_ref - H0).max())
    np.testing.assert_allclose(g_fast, g_ref, rtol=0, atol=1e-12 * np.abs(g_ref - g0).max())


def test_add_objective_names_the_task_with_a_bad_shape() -> None:
    from wbc.task import add_objective

    with pytest.raises(ConfigurationError, match="'bad'.*A \\(2, 3\\)"):
        add_objective(np.zeros((4, 4)), np.zeros(4), np.zeros((2, 3)), np.zeros(2), 1.0, "bad")


def test_spring_energy_and_power_of_the_tick_match_their_definitions(grasp_state: State) -> None:
    """The values the compiled tick reports to the tank are ½ eᵀKe and eᵀKė."""
    ctx = context(grasp_state)
    task = ObjectImpedance(np.diag([900.0, 1000.0, 1100.0]), 30.0)
    task.set_target(
        offset(grasp_state.T_world_object, (0.01, -0.02, 0.005), (0.02, 0.0, -0.03)),
        velocity=np.array([0.1, 0.0, -0.05, 0.0, 0.2, 0.0]),
    )
    n = ctx.layout.n
    task.add_to(ctx, np.zeros((n, n)), np.zeros(n))
    e = pose_error(grasp_state.T_world_object, task.target)
    e_dot = grasp_state.v_object - task.target_velocity
    assert task.potential_energy(ctx) == pytest.approx(0.5 * e @ task.K @ e, rel=1e-13)
    assert task.power(ctx) == pytest.approx(e @ task.K @ e_dot, rel=1e-12, abs=1e-15)
    assert 0.5 * e @ task.K @ e > 0.0


def test_object_impedance_without_object_is_a_configuration_error() -> None:
    """A target set by hand does not let the task run on a model without object."""
    import _grasp
    from wbc.model import RobotModel

    robot = RobotModel.from_mjcf(_grasp.ASSET, object_body=None)
    state = State(robot)
    state.update(pin.neutral(robot.model), np.zeros(robot.nv))
    ctx = Formulation().context(state, 1e-3)
    task = ObjectImpedance()
    with pytest.raises(ConfigurationError, match="needs a model with an object"):
        task.reset(ctx)
    task.set_target(pin.SE3.Identity())
    n = ctx.layout.n
    for call in (lambda: task.add_to(ctx, np.zeros((n, n)), np.zeros(n)), lambda: task.error(ctx)):
        with pytest.raises(ConfigurationError, match="needs a model with an object"):
            call()
