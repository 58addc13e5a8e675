"""Tests of wbc.constraints: rows on the right blocks, admissible vs inadmissible points, checks."""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wbc.constraints import ContactWrenchCone, EnergyTank, NormalForceLimits, TorqueLimits
from wbc.constraints.energy_tank import Spring
from wbc.controller import StepInfo
from wbc.exceptions import ConfigurationError
from wbc.formulation import Formulation
from wbc.layout import Context
from wbc.state import State
from wbc.tasks import ObjectImpedance
from wbc.wrench_cone import FX, FZ, MX, contact_wrench_cone, friction_pyramid

DT = 1e-3
MU = 0.8
MU_INNER = 0.9 * MU * math.cos(math.pi / 4)  # friction_safety 0.9, inscribed square


def context(state: State) -> Context:
    return Formulation().context(state, DT)


def holds(rows, x: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Per-row ``l ≤ C x ≤ u``."""
    Cx = rows.C @ x
    return (Cx <= rows.u + tol) & (Cx >= rows.l - tol)


def with_wrenches(ctx: Context, *wrenches: np.ndarray) -> np.ndarray:
    x = np.zeros(ctx.layout.n)
    x[ctx.layout.wrenches] = np.concatenate(wrenches)
    return x


def squeeze(fz: float = 20.0) -> np.ndarray:
    w = np.zeros(6)
    w[FZ] = fz
    return w


# ---------------------------------------------------------------- wrench cone


def test_cone_rows_sit_on_each_contact_block(grasp_state: State) -> None:
    ctx = context(grasp_state)
    rows = ContactWrenchCone(MU).compute(ctx)
    assert rows.C.shape == (32, ctx.layout.n)
    np.testing.assert_array_equal(rows.u, 0.0)
    assert np.all(rows.l == -np.inf)
    U = contact_wrench_cone(MU_INNER, 0.9 * 0.05, 0.9 * 0.05)
    for k, name in enumerate(("left", "right")):
        block = ctx.layout.wrench(name)
        own = rows.C[16 * k : 16 * (k + 1)]
        np.testing.assert_allclose(own[:, block], U, rtol=1e-15)
        others = np.delete(own, np.arange(block.start, block.stop), axis=1)
        np.testing.assert_array_equal(others, 0.0)


def test_cone_accepts_admissible_and_rejects_inadmissible_wrenches(grasp_state: State) -> None:
    ctx = context(grasp_state)
    rows = ContactWrenchCone(MU).compute(ctx)
    Y = 0.9 * 0.05  # shrunk half-width
    ok = squeeze()
    ok_shear = squeeze() + 0.95 * MU_INNER * 20.0 * np.eye(6)[FX]
    ok_moment = squeeze() + 0.95 * Y * 20.0 * np.eye(6)[MX]
    for good in (ok, ok_shear, ok_moment):
        assert np.all(holds(rows, with_wrenches(ctx, good, ok)))
        assert np.all(holds(rows, with_wrenches(ctx, ok, good)))
    slipping = squeeze() + 1.05 * MU_INNER * 20.0 * np.eye(6)[FX]
    tipping = squeeze() + 1.05 * Y * 20.0 * np.eye(6)[MX]
    pulling = -squeeze()
    for bad in (slipping, tipping, pulling):
        violated = ~holds(rows, with_wrenches(ctx, ok, bad))
        assert not violated[:16].any() and violated[16:].any()  # only the right contact's rows
        violated = ~holds(rows, with_wrenches(ctx, bad, ok))
        assert violated[:16].any() and not violated[16:].any()


def test_friction_pyramid_gives_four_rows_per_contact(grasp_state: State) -> None:
    ctx = context(grasp_state)
    rows = ContactWrenchCone(MU, model="friction_pyramid").compute(ctx)
    assert rows.C.shape == (8, ctx.layout.n)
    for k in range(2):
        np.testing.assert_array_equal(
            rows.C[4 * k : 4 * k + 4, ctx.layout.wrench(k)], friction_pyramid(MU_INNER)
        )
    # moments are free in this model: a wrench tipping the pad passes
    tipping = squeeze() + 10.0 * np.eye(6)[MX]
    assert np.all(holds(rows, with_wrenches(ctx, tipping, tipping)))


def test_cone_without_grasp_is_empty(grasp_state: State) -> None:
    state = State(grasp_state.robot)
    state.update(grasp_state.q, np.zeros(20))
    rows = ContactWrenchCone(MU).compute(context(state))
    assert rows.C.shape == (0, 20) and rows.l.shape == rows.u.shape == (0,)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"friction": 0.0}, "friction must be > 0, got 0.0"),
        ({"friction": np.nan}, "friction must be > 0, got nan"),
        ({"friction_safety": 0.0}, r"friction_safety must be in \(0, 1\], got 0.0"),
        ({"friction_safety": 1.5}, r"friction_safety must be in \(0, 1\], got 1.5"),
        ({"pad_shrink": 0.0}, r"pad_shrink must be in \(0, 1\], got 0.0"),
        ({"pad_shrink": 1.2}, r"pad_shrink must be in \(0, 1\], got 1.2"),
        ({"model": "cone"}, "model must be 'wrench_cone' or 'friction_pyramid', got 'cone'"),
    ],
)
def test_cone_rejects_bad_parameters(kwargs: dict, message: str) -> None:
    kwargs = {"friction": MU, **kwargs}
    with pytest.raises(ConfigurationError, match=message):
        ContactWrenchCone(**kwargs)


# ---------------------------------------------------------------- torque limits


@pytest.mark.parametrize("scale", [0.0, -0.5, 1.01, np.nan])
def test_torque_limits_reject_bad_scale(scale: float) -> None:
    with pytest.raises(ConfigurationError, match=rf"scale must be in \(0, 1\], got {scale}"):
        TorqueLimits(scale=scale)


def test_torque_limits_reject_bad_explicit_limits(grasp_state: State) -> None:
    with pytest.raises(ConfigurationError, match="torque limits must be finite and > 0"):
        TorqueLimits(limits=np.array([1.0, 0.0]))
    with pytest.raises(
        ConfigurationError, match=r"torque limits have shape \(3,\), expected \(14,\)"
    ):
        TorqueLimits(limits=np.ones(3)).compute(context(grasp_state))


def test_torque_limits_rows(grasp_state: State) -> None:
    ctx = context(grasp_state)
    limit = 0.99 * grasp_state.robot.torque_limit
    rows = TorqueLimits(scale=0.99).compute(ctx)
    rng = np.random.default_rng(0)

    def decision_for(tau: np.ndarray) -> np.ndarray:
        x = np.linalg.lstsq(ctx.tau_matrix, tau - ctx.tau_offset, rcond=None)[0]
        np.testing.assert_allclose(ctx.torques(x), tau, atol=1e-9)
        return x

    within = limit * rng.uniform(-0.95, 0.95, size=14)
    assert np.all(holds(rows, decision_for(within)))
    for j, sign in ((0, 1.0), (6, -1.0), (13, 1.0)):
        tau = within.copy()
        tau[j] = sign * 1.01 * limit[j]
        violated = ~holds(rows, decision_for(tau))
        assert np.flatnonzero(violated).tolist() == [j]


# ---------------------------------------------------------------- normal force


def test_normal_force_limits(grasp_state: State) -> None:
    ctx = context(grasp_state)
    rows = NormalForceLimits(2.0, maximum=50.0).compute(ctx)
    assert rows.C.shape == (2, ctx.layout.n)
    assert np.all(holds(rows, with_wrenches(ctx, squeeze(2.0), squeeze(50.0))))
    assert holds(rows, with_wrenches(ctx, squeeze(1.9), squeeze(20.0))).tolist() == [False, True]
    assert holds(rows, with_wrenches(ctx, squeeze(20.0), squeeze(50.1))).tolist() == [True, False]
    # only f_z counts
    shear = squeeze(20.0) + 100.0 * np.eye(6)[FX]
    assert np.all(holds(rows, with_wrenches(ctx, shear, shear)))


@pytest.mark.parametrize(
    ("minimum", "maximum", "message"),
    [
        (5.0, 5.0, "maximum normal force 5.0 must exceed the minimum 5.0"),
        (5.0, 1.0, "maximum normal force 1.0 must exceed the minimum 5.0"),
        (5.0, np.nan, "maximum normal force nan must exceed"),
        (-1.0, np.inf, "minimum normal force must be >= 0, got -1.0"),
        (np.inf, np.inf, "minimum normal force must be >= 0, got inf"),
    ],
)
def test_normal_force_rejects_bad_limits(minimum: float, maximum: float, message: str) -> None:
    with pytest.raises(ConfigurationError, match=message):
        NormalForceLimits(minimum, maximum=maximum)


# ---------------------------------------------------------------- energy tank


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"minimum": 1.0, "initial": 1.0}, "minimum < initial.*minimum=1.0, initial=1.0"),
        ({"minimum": 1.5, "initial": 1.0}, "minimum=1.5, initial=1.0"),
        ({"minimum": -0.1}, "0 <= minimum.*minimum=-0.1"),
        ({"initial": 3.0, "maximum": 2.0}, "initial <= maximum.*initial=3.0, maximum=2.0"),
        ({"initial": np.nan}, "tank initial must be finite, got nan"),
        ({"maximum": np.inf}, "tank maximum must be finite, got inf"),
        ({"minimum": -np.inf}, "tank minimum must be finite, got -inf"),
        ({"margin": -1e-3}, "tank margin must be >= 0, got -0.001"),
        ({"margin": np.nan}, "tank margin must be finite, got nan"),
    ],
)
def test_tank_rejects_bad_parameters(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigurationError, match=message):
        EnergyTank([], **kwargs)


def test_tank_attaches_its_gate_only_when_enabled() -> None:
    on, off = ObjectImpedance(), ObjectImpedance()
    tank = EnergyTank([on])
    EnergyTank([off], enabled=False)
    assert on.energy_gate == tank.gate and off.energy_gate is None


def test_gate_never_grants_more_than_the_tank_holds(grasp_state: State) -> None:
    ctx = context(grasp_state)
    tank = EnergyTank([], initial=1.0, minimum=0.1, margin=1e-3)
    tank.reset(ctx)
    tank.compute(ctx)  # a new tick
    available = tank.energy - tank.minimum
    requests = [0.3, 0.3, 0.3, 0.3, 2.0]
    fractions = [tank.gate(r) for r in requests]
    assert fractions[0] == 1.0 and fractions[1] == 1.0  # small requests are paid in full
    assert all(0.0 <= f <= 1.0 for f in fractions)
    granted = sum(f * r for f, r in zip(fractions, requests, strict=True))
    assert granted <= available
    # ... and nothing is held back beyond the margins
    assert granted == pytest.approx(available - 2 * tank.margin, rel=1e-12)
    assert fractions[-1] == 0.0  # empty for this tick
    assert tank.gate(-0.5) == 1.0 and tank.gate(0.0) == 1.0  # releasing energy is always allowed
    tank.compute(ctx)  # next tick: the (unspent) budget is available again
    assert tank.gate(0.3) == 1.0


def test_gated_stiffening_keeps_the_tank_above_its_floor(grasp_state: State) -> None:
    """A spring stiffened while stretched gets only the tank's energy; the tank ends ≥ T_min."""
    ctx = context(grasp_state)
    impedance = ObjectImpedance(1000.0, 30.0)
    T = grasp_state.T_world_object
    impedance.set_target(pin.SE3(T.rotation, T.translation + np.array([0.0, 0.0, 0.03])))
    tank = EnergyTank([impedance], initial=0.5, minimum=0.1, maximum=2.0)
    tank.reset(ctx)
    spring_start = tank.spring_energy(ctx)
    assert spring_start == pytest.approx(0.5 * 1000.0 * 0.03**2)
    for _ in range(3):
        tank.compute(ctx)
        impedance.set_stiffness(1e5)  # would add 44.55 J at once
        n = ctx.layout.n
        impedance.add_to(ctx, np.zeros((n, n)), np.zeros(n))  # one tick of the task
    tank.compute(ctx)  # books the spring energy the stiffening added
    assert tank.energy >= tank.minimum
    assert tank.energy == pytest.approx(tank.minimum + 2 * tank.margin, abs=1e-9)
    assert tank.spring_energy(ctx) - spring_start == pytest.approx(0.5 - tank.energy, rel=1e-9)
    assert tank.booked_spring_energy == tank.spring_energy(ctx)  # what the last booking saw
    assert 1000.0 < impedance.K[0, 0] < 1e5


def actuated_positions(state: State) -> np.ndarray:
    """Positions of the actuated joints, in actuator order, by joint name."""
    robot = state.robot
    m = robot.mj_model
    names = [m.joint(m.actuator_trnid[a, 0]).name for a in range(m.nu)]
    return np.array([state.q[robot.model.joints[robot.model.getJointId(n)].idx_q] for n in names])


def mujoco_potential_energy(state: State) -> float:
    """Gravitational potential energy of the state, computed by MuJoCo [J]."""
    robot = state.robot
    d = mujoco.MjData(robot.mj_model)
    robot.coordinates.qpos_from_pinocchio(state.q, d.qpos)
    mujoco.mj_forward(robot.mj_model, d)
    mujoco.mj_energyPos(robot.mj_model, d)
    return float(d.energy[0])


class TankCase:
    """A hand-made pair of states and a torque held between them.

    The step is one of semi-implicit Euler: it moves by ``DT`` times the
    velocity it ends with (``q⁺ = q ⊕ DT v⁺``), as MuJoCo's step does.
    """

    def __init__(self, grasp_state: State, **tank_options: float) -> None:
        robot = grasp_state.robot
        rng = np.random.default_rng(7)
        self.before = State(robot)
        self.before.update(grasp_state.q, np.zeros(20))
        self.after = State(robot)
        v_after = 0.01 * rng.normal(size=20) / DT
        self.after.update(pin.integrate(robot.model, grasp_state.q, DT * v_after), v_after)
        self.impedance = ObjectImpedance(1000.0, 30.0)
        T = grasp_state.T_world_object
        self.target = pin.SE3(T.rotation, T.translation + np.array([0.02, 0.0, 0.0]))
        self.impedance.set_target(self.target)
        self.tank = EnergyTank([self.impedance], **tank_options)
        ctx = context(self.before)
        self.tank.reset(ctx)
        self.tank.compute(ctx)
        self.energy_before = self.tank.energy

    def spring_energy(self, state: State) -> float:
        T = state.T_world_object
        e = np.concatenate(
            [T.translation - self.target.translation, pin.log3(T.rotation @ self.target.rotation.T)]
        )
        K = np.diag([1000.0] * 3 + [30.0] * 3)
        return 0.5 * e @ K @ e

    def spring_rate(self, state: State, v: np.ndarray, h: float = 1e-7) -> float:
        """``V̇`` [W] at ``state`` moving with ``v``, by central differences of
        :meth:`spring_energy` along ``q ⊕ s v`` (the target fixed)."""
        model = state.robot.model
        ends = []
        for sign in (1.0, -1.0):
            moved = State(state.robot)
            moved.update(pin.integrate(model, state.q, sign * h * v), np.zeros(model.nv))
            ends.append(self.spring_energy(moved))
        return (ends[0] - ends[1]) / (2 * h)

    def expected_booking(self, tau: np.ndarray) -> float:
        """``−(τᵀ Δq_a − ḡᵀ Δq + ΔV)``, ``ḡ`` the mean of the gravity torques at the
        two states (Pinocchio), ``Δq = q⁺ ⊖ q = DT v⁺`` and ``ΔV = ½ DT (V̇ + V̇⁺)``
        the trapezoid of the spring's rates at both states moving with ``v⁺``
        (:meth:`spring_rate`): the work of the held torque from the positions,
        every term computed here (the tank books it from ``v⁺`` and the springs'
        gradients)."""
        model = self.before.robot.model
        dq = actuated_positions(self.after) - actuated_positions(self.before)
        step = pin.difference(model, self.before.q, self.after.q)
        g = sum(pin.computeGeneralizedGravity(model, model.createData(), s.q) for s in self.states)
        v = self.after.v
        dV = 0.5 * DT * (self.spring_rate(self.before, v) + self.spring_rate(self.after, v))
        return -(tau @ dq - 0.5 * g @ step + dV)

    @property
    def states(self) -> tuple[State, State]:
        return self.before, self.after

    def step(self, tau: np.ndarray) -> None:
        self.tank.after_step(context(self.after), StepInfo(tau=tau))


def test_tank_books_the_energy_of_a_step(grasp_state: State) -> None:
    case = TankCase(grasp_state, initial=1.0, minimum=0.1, maximum=2.0)
    tau = np.random.default_rng(8).uniform(-5.0, 5.0, size=14)
    expected = case.expected_booking(tau)
    assert 0.01 < abs(expected) < 0.5  # a real booking that stays within [0, maximum]
    case.step(tau)
    # central differences of ``V`` ~ 0.2 J at h = 1e-7: round-off ~ 1e-9 W, times DT
    assert case.tank.energy - case.energy_before == pytest.approx(expected, rel=1e-9, abs=1e-11)
    # the booked ΔV is the trapezoid, not the difference of the two readings of V
    dV = case.spring_energy(case.after) - case.spring_energy(case.before)
    trapezoid = 0.5 * DT * sum(case.spring_rate(s, case.after.v) for s in case.states)
    assert abs(trapezoid - dV) > 1e-6 * abs(dV)
    assert case.tank.dissipated == 0.0
    # the next tick books nothing more for the same state
    energy = case.tank.energy
    case.tank.compute(context(case.after))
    assert case.tank.energy == pytest.approx(energy, abs=1e-12)


def test_booked_gravity_work_is_the_potential_change_to_third_order(grasp_state: State) -> None:
    """``ḡᵀ Δq`` (trapezoid) against MuJoCo's ``ΔU``: the error falls 8x when the step halves."""
    robot = grasp_state.robot
    model = robot.model
    direction = np.random.default_rng(11).normal(size=model.nv)
    U0 = mujoco_potential_energy(grasp_state)
    g0 = pin.computeGeneralizedGravity(model, model.createData(), grasp_state.q)
    errors = []
    for h in (0.04, 0.02, 0.01):
        q = pin.integrate(model, grasp_state.q, h * direction)
        after = State(robot)
        after.update(q, np.zeros(model.nv))
        g1 = pin.computeGeneralizedGravity(model, model.createData(), q)
        dU = mujoco_potential_energy(after) - U0
        errors.append(abs(0.5 * (g0 + g1) @ (h * direction) - dU))
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    assert all(6.0 < r < 10.0 for r in ratios), (errors, ratios)


def grasped_at(grasp_state: State, q: np.ndarray, v: np.ndarray) -> State:
    """A state at ``(q, v)`` holding the grasp fixed at ``grasp_state``'s configuration."""
    state = State(grasp_state.robot)
    state.update(grasp_state.q, np.zeros(grasp_state.model.nv))
    state.set_grasp()
    state.update(q, v)
    return state


def object_impedance_spring(grasp_state: State) -> ObjectImpedance:
    """A coupled, anisotropic object spring 20 mm and 0.4 rad off its target."""
    K_t = np.array([[800.0, 100.0, 0.0], [100.0, 1200.0, 50.0], [0.0, 50.0, 1000.0]])
    spring = ObjectImpedance(K_t, np.array([20.0, 30.0, 40.0]))
    spring.set_target(displaced_target(grasp_state))
    return spring


def displaced_target(grasp_state: State) -> pin.SE3:
    T = grasp_state.T_world_object
    R = pin.exp3(np.array([0.2, -0.3, 0.1])) @ T.rotation
    return pin.SE3(R, T.translation + np.array([0.02, -0.01, 0.005]))


def object_reference_spring(grasp_state: State) -> Spring:
    from wbc.baselines import ConstrainedOSC

    controller = ConstrainedOSC(
        grasp_state.robot, translational_stiffness=np.diag([800.0, 1000.0, 1200.0])
    )
    controller.impedance.set_target(displaced_target(grasp_state))
    return controller.spring


def pad_springs(grasp_state: State) -> Spring:
    from wbc.baselines import DecentralizedImpedance

    controller = DecentralizedImpedance(
        grasp_state.robot, translational_stiffness=1000.0, rotational_stiffness=30.0
    )
    controller.impedance.set_target(displaced_target(grasp_state))
    return controller.spring


@pytest.mark.parametrize("make", [object_impedance_spring, object_reference_spring, pad_springs])
def test_every_springs_gradient_is_the_rate_of_its_energy(
    grasp_state: State, make: Callable[[State], Spring]
) -> None:
    """``(∂V/∂q)ᵀ v`` against central differences of ``V`` along ``q ⊕ s v``, for
    the springs of the QP and of both grasp baselines."""
    spring = make(grasp_state)
    model = grasp_state.model
    rng = np.random.default_rng(4)
    q = pin.integrate(model, grasp_state.q, 0.05 * rng.normal(size=model.nv))
    at = grasped_at(grasp_state, q, np.zeros(model.nv))
    gradient = spring.energy_gradient(context(at)).copy()
    assert gradient.shape == (model.nv,) and np.abs(gradient).max() > 1.0
    h = 1e-6
    for _ in range(5):
        v = rng.normal(size=model.nv)
        # both states alive at once: the pad springs cache per id(state) and tick
        ends = [grasped_at(grasp_state, pin.integrate(model, q, s), v) for s in (h * v, -h * v)]
        rate = spring.potential_energy(context(ends[0])) - spring.potential_energy(context(ends[1]))
        rate /= 2 * h
        # O(h²) truncation; round-off ε V / h with V ~ 1 J
        assert gradient @ v == pytest.approx(rate, rel=1e-6, abs=1e-8)


def test_booked_spring_energy_is_its_change_to_third_order(grasp_state: State) -> None:
    """``½ (∂V/∂q|₀ + ∂V/∂q|₁)ᵀ Δq`` (trapezoid) against ``V₁ − V₀``: the error
    falls 8x when the step halves."""
    spring = object_impedance_spring(grasp_state)
    model = grasp_state.model
    direction = np.random.default_rng(12).normal(size=model.nv)
    start = grasped_at(grasp_state, grasp_state.q, np.zeros(model.nv))
    V0 = spring.potential_energy(context(start))
    g0 = spring.energy_gradient(context(start)).copy()
    errors = []
    for h in (0.04, 0.02, 0.01):
        end = grasped_at(grasp_state, pin.integrate(model, grasp_state.q, h * direction), direction)
        g1 = spring.energy_gradient(context(end))
        dV = spring.potential_energy(context(end)) - V0
        errors.append(abs(0.5 * (g0 + g1) @ (h * direction) - dV))
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    assert all(6.0 < r < 10.0 for r in ratios), (errors, ratios)


def test_tank_books_alike_springs_with_arrays_and_springs_asked_for_their_energy(
    grasp_state: State,
) -> None:
    """A spring that only answers the protocol (``potential_energy``, ``power``,
    ``energy_gradient``) books the same step as the impedance it wraps."""

    class Asked:
        """A Spring by the protocol only."""

        energy_gate: object = None

        def __init__(self, task: ObjectImpedance) -> None:
            self.task = task

        def potential_energy(self, ctx: Context) -> float:
            return self.task.potential_energy(ctx)

        def power(self, ctx: Context) -> float:
            return self.task.power(ctx)

        def energy_gradient(self, ctx: Context) -> np.ndarray:
            return self.task.energy_gradient(ctx)

    case = TankCase(grasp_state, initial=1.0, minimum=0.1, maximum=2.0)
    asked = EnergyTank([Asked(case.impedance)], initial=1.0, minimum=0.1, maximum=2.0)
    ctx = context(case.before)
    asked.reset(ctx)
    asked.compute(ctx)
    tau = np.random.default_rng(9).uniform(-5.0, 5.0, size=14)
    case.step(tau)
    asked.after_step(context(case.after), StepInfo(tau=tau))
    assert asked.energy == pytest.approx(case.tank.energy, rel=0, abs=1e-14)
    assert asked.energy - case.energy_before == pytest.approx(
        case.expected_booking(tau), rel=1e-9, abs=1e-12
    )


def test_a_cap_lowered_between_steps_caps_the_next_booking(grasp_state: State) -> None:
    """Settings are plain attributes: a lowered cap takes effect at the next booking."""
    case = TankCase(grasp_state, initial=1.0, minimum=0.1, maximum=2.0)
    dq = actuated_positions(case.after) - actuated_positions(case.before)
    base = case.expected_booking(np.zeros(14))
    tau = dq * (base - 0.5) / (dq @ dq)  # the step gives 0.5 J to the tank
    case.step(tau)
    assert case.tank.energy == pytest.approx(1.5, rel=1e-9)
    case.tank.maximum = 1.6
    case.step(tau)  # the same step booked again: 2.0 J, over the new cap
    assert case.tank.energy == 1.6


def test_tank_is_capped_and_the_excess_dissipated(grasp_state: State) -> None:
    case = TankCase(grasp_state, initial=1.9, minimum=0.1, maximum=2.0)
    dq = actuated_positions(case.after) - actuated_positions(case.before)
    # a torque that brakes the motion: the step gives 0.5 J back to the tank
    base = case.expected_booking(np.zeros(14))
    tau = dq * (base - 0.5) / (dq @ dq)
    assert case.expected_booking(tau) == pytest.approx(0.5, rel=1e-12)
    case.step(tau)
    assert case.tank.energy == 2.0
    assert case.tank.dissipated == pytest.approx(1.9 + 0.5 - 2.0, rel=1e-9)
